// Chessboard detection for calibration: coarse search with OpenCV's
// findChessboardCorners on a downscaled copy, sub-pixel refinement at full
// resolution, rejection of partial or ambiguous boards, and one canonical
// corner order so that every camera that sees a board pose numbers its corners
// alike (Zhang 2000, "A flexible new technique for camera calibration", needs
// point correspondences between the board and each image; a multi-camera rig
// needs them across cameras too).
//
// Board frame: corner (i, j) (column i in [0, cols), row j in [0, rows)) sits at
// (i * square, j * square, 0); corners are numbered j * cols + i. The square
// whose corners are 0, 1, cols, cols + 1 is black. Z = X x Y points into the
// board, away from a camera that sees its printed face. With cols + rows odd
// the 180-degree rotated board has the opposite colour in that square, so the
// colour fixes the order; with cols + rows even it cannot, and only
// single-camera calibration accepts such a board.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace cv {
class Mat;
}

namespace studio4d::calib {

struct Board {
  int cols = 9;          // inner corners along X
  int rows = 6;          // inner corners along Y
  double square = 0.05;  // side of a square, metres
  // Throws studio4d::Error naming the bad field (cols or rows < 2, square <= 0).
  void Check() const;
  int num_corners() const { return cols * rows; }
  // The 180-degree ambiguity is resolved by colour only when cols + rows is odd.
  bool Unambiguous() const { return (cols + rows) % 2 == 1; }
  // Corner k in the board frame (z = 0).
  Eigen::Vector3d Corner(int k) const {
    return {(k % cols) * square, (k / cols) * square, 0.0};
  }
  // Centre of the corner grid in the board frame.
  Eigen::Vector3d Centre() const {
    return {0.5 * (cols - 1) * square, 0.5 * (rows - 1) * square, 0.0};
  }
};

struct DetectorOptions {
  // The coarse search runs on a copy downscaled so that its longer side is at
  // most this many pixels (findChessboardCorners' cost grows with the area and
  // it needs only whole-pixel accuracy; 1000 keeps 1624x1236 at half size).
  int search_max_side_px = 1000;
  // ... and upscaled so that it is at least this long: findChessboardCorners
  // misses squares smaller than ~8 px, which small images (320x240 with a
  // board across a room) have.
  int search_min_side_px = 640;
  // When the search copy was upscaled (a small image), refine the corners in
  // it rather than in the image: squares of ~6 px leave the 3 px minimum
  // window no room. Measured on synth's small preset, whose floor board has
  // such squares: the world frame is off by 1.25 degrees refining in the
  // image, 0.2 degrees in the upscaled copy. (On OpenCV's 640x480 photos,
  // upscaled to 800 for a test, it cost a little: RMS 0.184 against 0.178 px;
  // at the default 640 they are not upscaled.)
  bool refine_upscaled = true;
  // DetectRig: a view that fewer than this many cameras found at the search
  // scale is searched again at full resolution in the cameras that missed it
  // (a board far away, like the floor board seen from the ring, has squares
  // too small for the downscaled copy; retrying every miss would cost ~0.4 s
  // per 1624x1236 image). With one camera every miss is retried.
  int full_resolution_retry_below = 2;
  // The retry searches at full resolution, upscaled so that the longer side
  // is at least this long (small presets' distant boards need ~3x).
  int retry_min_side_px = 1200;
  // A second coarse pass with adaptive thresholding when the plain one finds
  // nothing (uneven light). It costs ~25x more on images without a full board,
  // so it can be turned off for speed where the lighting is even.
  bool adaptive_fallback = true;
  // Refinement window half-size as a fraction of the smallest corner spacing
  // seen in the image (a larger window averages more edge pixels but must not
  // reach the neighbouring corners), clamped to [min, max] pixels. Measured on
  // OpenCV's left01..14.jpg: RMS 0.191 px at 0.2, 0.178 at 0.3, 0.177 at 0.35,
  // then a cliff (0.244 at 0.4, 0.434 at 0.45); 0.3 keeps a margin from it.
  double window_fraction = 0.3;
  // The floor of 5 px only matters where the smallest spacing is under ~17
  // px, i.e. on boards seen steeply (a floor board across the room, a board
  // tilted 40 degrees): their spacing is that small in one direction only,
  // and a window sized by it wastes the edge pixels of the other. It still
  // stays clear of the neighbours, since the search finds no board whose
  // squares are under ~8 px in the image refined (the upscaled copy for
  // small images). Measured on synth's small preset against a floor of 3 px:
  // corner noise 0.078 -> 0.064 px (the floor board's 0.22 -> 0.14 px), the
  // world frame's tilt error 0.022 -> 0.015 degrees, the worst camera's
  // rotation error 0.042 -> 0.027 degrees; OpenCV's photos are unchanged.
  int min_window_px = 5;
  int max_window_px = 12;
  // A corner closer than this to the image border is unreliable (its window
  // is cut); such a board counts as partial and is rejected.
  double border_margin_px = 4.0;
  // Grid regularity: an interior corner may stray from the midpoint of its two
  // neighbours by at most this fraction of their distance (perspective and lens
  // distortion bend rows only a little; a wrong match bends them a lot).
  double max_bend = 0.2;
  // Mean grey-level difference between dark and light squares below which the
  // colour (hence the orientation) is called ambiguous.
  double min_contrast = 15.0;
  // Sub-pixel refinement: iterations and stopping step (pixels).
  int refine_iterations = 40;
  double refine_epsilon_px = 1e-3;
  void Check() const;
};

struct Detection {
  bool found = false;
  // Canonical order (see above), pixel centres at integer coordinates.
  std::vector<Eigen::Vector2d> corners;
  // Why no board was accepted ("no board", "partial", "ambiguous colour", ...).
  std::string reason;
};

// Detects the board in an 8-bit grey (or BGR, converted) image.
Detection DetectChessboard(const cv::Mat& image, const Board& board,
                           const DetectorOptions& options = {});

// Detects the board in a raw RGGB mosaic (8-bit, one channel): searched in
// the debayered image, refined in the mosaic itself. Debayering interpolates
// two of every three samples, which blurs and zips the board's edges and
// moved the corners by twice the colour image's error (calib/bayer_test);
// a black-and-white board has one reflectance behind all four sites of a
// Bayer quad, so the mosaic with each site's gain levelled is a full-resolution
// grey image of the board with no interpolation at all. The gains are
// measured on the board (inside its corners' box) against the debayered grey,
// since the rest of a green room is far from grey.
Detection DetectChessboardInMosaic(const cv::Mat& mosaic_rggb, const Board& board,
                                   const DetectorOptions& options = {});

// Puts `corners` (cols * rows, row-major in some of the four orders OpenCV may
// return: either start corner, either traversal direction) into the canonical
// order using the image for the colour test. Returns false with `reason` set
// if the colour is ambiguous. Exposed for tests.
bool CanonicalizeCorners(const cv::Mat& gray, const Board& board,
                         const DetectorOptions& options,
                         std::vector<Eigen::Vector2d>* corners, std::string* reason);

}  // namespace studio4d::calib
