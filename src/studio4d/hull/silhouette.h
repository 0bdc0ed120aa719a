// One camera's silhouette as the visual hull sees it: a fast float projection
// with the lens model, the exact point test (a point is foreground, background
// or not seen at all), and the conservative footprint test that lets the
// octree decide whole cells at once.
//
// The footprint of a cell is bounded by the rectangle around its projected
// corners, widened by a bound on how far the lens distortion can bend the
// projection of the cell away from that rectangle: for a twice differentiable
// map D with |second directional derivative| <= H, any convex combination x
// of corners c_i satisfies |D(x) - sum l_i D(c_i)| <= H/2 * diam^2 (Taylor with
// remainder about x). Tall rectangles first ask summed-area tables of
// all-foreground and all-background 8x8 tiles (O(1)); otherwise the
// rectangle is scanned in a bit-packed copy of
// the mask's foreground bounding box, 64 pixels per word, stopping at the
// first row that holds both foreground and background; the packed copy of a
// person's silhouette is a few tens of kilobytes, so the point and cell tests
// of all cameras stay in cache (the 8-bit masks of 13 cameras are 26 MB).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/core/camera.h"

namespace studio4d::hull {

// What one camera says about one point.
enum class PointView : uint8_t {
  kUnseen = 0,      // behind the camera or outside its image: no vote
  kForeground = 1,  // projects onto a mask pixel > 127
  kBackground = 2,  // projects onto a mask pixel <= 127: carves the point
};

// What one camera says about every point of a closed cell.
enum class CellView : uint8_t {
  kCarve = 0,         // every point seen, every point background
  kKeepSeen = 1,      // every point seen, every point foreground
  kUnseen = 2,        // no point seen
  kKeepPartial = 3,   // no point background; some points may be unseen
  kMixed = 4,         // undecided at this size: refine
  kCarvePartial = 5,  // no point foreground; some points may be unseen
};

// Up to 5^3 lattice points projected into one camera, as structure of
// arrays so that the projection vectorises. Flags are 0 or 1.
struct Lattice {
  static constexpr int kMax = 128;
  alignas(16) float u[kMax];  // distorted pixels (meaningful where region)
  alignas(16) float v[kMax];
  alignas(16) float xn[kMax];  // undistorted normalised (meaningful where front)
  alignas(16) float yn[kMax];
  alignas(16) float z[kMax];         // depth (clamped to the near plane)
  alignas(16) int32_t front[kMax];   // in front of the camera
  alignas(16) int32_t region[kMax];  // in front and where the lens model is trusted
  // Filled by ProjectCorners() only: whether the point's nearest pixel is in
  // the image (a vote), and the index of that pixel's bit in the packed mask
  // (a zero bit past the mask's end when the pixel is outside the foreground
  // box), so that the point test is one load, without branches.
  alignas(16) int32_t seen[kMax];
  alignas(16) int32_t bit[kMax];
};

struct ProjectionModel;  // silhouette.cc
struct PointModel;       // silhouette.cc

class CameraSilhouette {
 public:
  // Precomputes what depends on the camera only (once per rig).
  explicit CameraSilhouette(const core::Camera& camera);

  // Per frame: the mask (CV_8U, the camera's size, foreground > 127; the
  // caller checks). Packs its foreground bounding box into bits; keeps no
  // reference to the mask. `within`, if not empty, is a rectangle outside of
  // which the mask is known to be background (a segmenter's foreground box):
  // only its rows and the words over its columns are read.
  void SetMask(const cv::Mat& mask, const cv::Rect& within = {});

  const core::Camera& camera() const { return camera_; }
  // Foreground pixels of the current mask.
  int64_t foreground_pixels() const { return foreground_pixels_; }

  // Projects the (n+1)^3 lattice origin + step * (i, j, k), i fastest, for
  // n = 1 or 2 (the octree's cells and their children).
  void ProjectLattice(const Eigen::Vector3f& origin, float step, int n,
                      Lattice* out) const;
  // The (n+1)^3 lattice for n = 2 or 4 with the pixel codes of every point
  // as well, for the corner tests (LatticeSeen, LatticeForeground); the mask
  // must be set.
  void ProjectCorners(const Eigen::Vector3f& origin, float step, int n,
                      Lattice* out) const;
  // Point p of a lattice from ProjectCorners(): 1 when the camera sees it as
  // foreground, and whether it sees it at all. Equal to TestLatticePoint().
  int LatticeSeen(const Lattice& lattice, int p) const { return lattice.seen[p]; }
  int LatticeForeground(const Lattice& lattice, int p) const {
    const int32_t b = lattice.bit[p];
    return static_cast<int>(bits_[static_cast<size_t>(b) >> 6] >> (b & 63) & 1);
  }
  // The votes of this camera (number `camera` in the masks) on the first
  // `count` points of a lattice from ProjectCorners(), added to every point's
  // tally: views += seen, background += seen background, bit `camera` of
  // carvers set where the point is seen as background. Vectorised over all
  // points (cheaper than picking the ones still unknown); count <= kMax.
  void AddVotes(const Lattice& lattice, int count, int camera, int32_t* views,
                int32_t* background, uint64_t* carvers) const;

  PointView TestPoint(const Eigen::Vector3f& point) const;
  // The votes of TestPoint's verdicts on `count` points (x, y, z triplets),
  // added up: seen[i] += 1 where point i is seen, background[i] += 1 where
  // it is seen as background. Vectorised over the points, the pixel lookup
  // included (a branch-free gather of the mask bits), for the many-point
  // tests of the smoothing (VisualHull::AreInside).
  void AddPointVotes(const float* points, int count, int32_t* seen,
                     int32_t* background) const;
  // The parameter t in [0, 1] of the first point of the segment a -> b that
  // this camera sees as background (1 if none), found by walking the pixels
  // that the segment's image crosses (Amanatides & Woo, "A fast voxel
  // traversal algorithm", 1987) and mapping the entry back through the
  // perspective division. Exact for the nearest-pixel test up to the bend of
  // the segment's image by the lens, far below a pixel for a voxel-long
  // segment. False when a or b is outside the trusted region (bisect then).
  bool FirstBackground(const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                       float* t) const;
  // The same from already projected ends (pixel position and depth).
  float FirstBackground(float ua, float va, float za, float ub, float vb, float zb) const;
  // The same for point p of a projected lattice.
  PointView TestLatticePoint(const Lattice& lattice, int p) const {
    if (!lattice.region[p]) return PointView::kUnseen;
    return ViewOfPixel(lattice.u[p], lattice.v[p]);
  }
  // The verdict on the closed cell whose eight corners are points `corners`
  // of the lattice.
  CellView TestCell(const Lattice& lattice, const int corners[8]) const;

 private:
  // The camera and mask as the vectorised projection reads them.
  ProjectionModel Model(const Eigen::Vector3f& origin, float step) const;
  PointModel PointModelOf() const;
  // Pixel position and depth; false when not in the trusted region.
  bool ProjectPoint(const Eigen::Vector3f& p, float* u, float* v, float* z) const;
  bool InRegion(float xn, float yn) const {
    return xn >= region_[0] && xn <= region_[2] && yn >= region_[1] && yn <= region_[3];
  }
  PointView ViewOfPixel(float u, float v) const {
    // The nearest pixel floor(u + 0.5) is in [0, width) exactly when u + 0.5
    // is, and there truncation is the floor: no floor call (without SSE4.1 it
    // is a long sequence) on the hottest test.
    const float x = u + 0.5f, y = v + 0.5f;
    if (!(x >= 0.0f && y >= 0.0f && x < width_f_ && y < height_f_)) {
      return PointView::kUnseen;
    }
    return Foreground(static_cast<int>(x), static_cast<int>(y)) ? PointView::kForeground
                                                                : PointView::kBackground;
  }
  // Whether the inclusive rectangle (clipped to the image) holds foreground
  // and whether it holds background pixels, scanning until both are found.
  void ScanRect(int x0, int y0, int x1, int y1, bool* any_foreground,
                bool* any_background) const;
  bool Foreground(int x, int y) const {
    if (x < box_x0_ || x > box_x1_ || y < box_y0_ || y > box_y1_) return false;
    const int lx = x - box_x0_;
    return (bits_[static_cast<size_t>(y - box_y0_) * words_per_row_ + (lx >> 6)] >>
            (lx & 63)) &
           1;
  }

  core::Camera camera_;
  // Float copies of the model for the hot loops.
  float r_[9], t_[3];
  float fx_, fy_, cx_, cy_, skew_;
  float k1_, k2_, p1_, p2_, k3_;
  bool distorted_;
  // Bounding box of the undistorted image (xmin, ymin, xmax, ymax) and the
  // larger region in which the distortion polynomial is monotonic and trusted.
  float image_box_[4];
  float region_[4];
  // Bound on the second directional derivative of the distortion over the
  // region, in normalised units, and the largest pixel scale of K.
  float curvature_;
  float pixel_scale_;
  float width_f_, height_f_;  // the image size, exact in float

  // Foreground bits over [box_x0_, box_x1_] x [box_y0_, box_y1_], row-major,
  // bit x of a row in word x / 64; outside the box everything is background.
  // One zero word follows the rows (Lattice::bit of pixels outside the box).
  int box_x0_ = 0, box_y0_ = 0, box_x1_ = -1, box_y1_ = -1;
  int words_per_row_ = 0;
  std::vector<uint64_t> bits_;
  // Summed-area tables over 8x8-pixel tiles of the box: how many tiles are
  // all foreground and how many all background above and left of each tile
  // corner, row-major with (tiles_x_ + 1) entries a row. They answer "does
  // this rectangle surely hold foreground / background" in O(1), so a coarse
  // cell inside or outside the silhouette needs no row scan.
  static constexpr int kTileShift = 3;
  static constexpr int kTile = 1 << kTileShift;
  struct TileSum {
    uint16_t fg = 0, bg = 0;
  };
  void BuildTiles();
  int tiles_x_ = 0, tiles_y_ = 0;
  std::vector<TileSum> tile_sums_;
  int64_t foreground_pixels_ = 0;
};

}  // namespace studio4d::hull
