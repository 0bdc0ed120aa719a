// The capture folder (DESIGN.md "Data on disk"): what a studio session
// recorded, and the reader that validates it before any stage runs.
//
//   capture.json                       cameras, fps, chessboard, optional
//                                      "volume": {"min": [x,y,z], "max": [x,y,z]}
//   calibration/<cam>/NNNNNN.<ext>     board images; same index = same instant
//   background/<cam>/NNNNNN.<ext>      the empty studio
//   frames/<cam>/NNNNNN.<ext>          the take, or
//   frames/<cam>.mp4 (.mkv, .avi)      the take as one video per camera
//   truth/                             synthetic captures only
//
// Every camera must have the same indices in each folder and one image size
// across all its images; otherwise OpenCapture() throws an InputError that
// names the camera and the frame.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace studio4d::capture {

// The calibration chessboard: inner corners and square size (metres).
struct BoardSpec {
  int cols = 9;
  int rows = 6;
  double square = 0.05;
};

// Raw sensor layout of the stored images: kNone for colour images, or a
// Bayer mosaic stored as 8-bit single-channel images, debayered on read.
enum class Bayer { kNone, kRGGB };

// The capture volume (world frame, metres): where the actor can be. Stages
// that need a bounding box (the hull) default to it.
struct CaptureVolume {
  std::array<double, 3> min{};
  std::array<double, 3> max{};
};

struct CaptureInfo {
  std::filesystem::path root;
  std::vector<std::string> cameras;
  double fps = 25.0;
  BoardSpec board;
  // capture.json "bayer": "RGGB" for raw frames (frames/ only; calibration and
  // background images are raw too when set).
  Bayer bayer = Bayer::kNone;
  // capture.json "volume", if it declares one.
  std::optional<CaptureVolume> volume;
  // frames/<cam>.mp4 (.mkv, .avi) per camera when the take is stored as
  // videos (empty for image folders); frame i is the videos' i-th frame.
  std::vector<std::filesystem::path> frame_videos;
  // Sorted indices present for every camera (empty when the folder is absent).
  std::vector<int> frame_indices;
  std::vector<int> background_indices;
  std::vector<int> calibration_indices;
  // Image size of each camera (from the first image read; all must agree).
  std::vector<cv::Size> image_sizes;
  bool has_truth = false;

  int num_cameras() const { return static_cast<int>(cameras.size()); }
  int CameraIndex(const std::string& name) const;  // -1 if absent

  std::filesystem::path FramePath(int camera, int index) const;
  std::filesystem::path BackgroundPath(int camera, int index) const;
  std::filesystem::path CalibrationPath(int camera, int index) const;
  // truth/: calib.json, masks/<cam>/NNNNNN.png, meshes/NNNNNN.ply
  std::filesystem::path TruthCalibPath() const;
  std::filesystem::path TruthMaskPath(int camera, int index) const;
  std::filesystem::path TruthMeshPath(int index) const;
};

struct OpenCaptureOptions {
  // Read every image header to verify sizes (slower on long takes; on by
  // default because a wrong-size image would otherwise fail deep in a stage).
  bool check_all_sizes = true;
};

// Reads capture.json and indexes the folders. InputError on a missing or
// malformed capture.json, a camera folder that is missing, cameras whose
// indices disagree, or images whose size differs within a camera.
CaptureInfo OpenCapture(const std::filesystem::path& root,
                        const OpenCaptureOptions& options = {});

// The frame indices of an image tree `dir`/<camera>/NNNNNN.<ext> (a masks
// folder, say), with the same checks as OpenCapture: every camera needs a
// folder and the same indices. InputError naming the camera otherwise.
std::vector<int> IndexCameraFolders(const std::filesystem::path& dir,
                                    const std::vector<std::string>& cameras);

// Colour images (BGR 8-bit) of one camera; InputError naming the file if bad.
// A take stored as videos is read through capture::OpenFrameSource.
cv::Mat ReadFrame(const CaptureInfo& capture, int camera, int index);
cv::Mat ReadBackground(const CaptureInfo& capture, int camera, int index);
cv::Mat ReadCalibrationImage(const CaptureInfo& capture, int camera, int index);

// Writes capture.json (atomically).
void WriteCaptureJson(const std::filesystem::path& root,
                      const std::vector<std::string>& cameras, double fps,
                      const BoardSpec& board, Bayer bayer = Bayer::kNone,
                      const std::optional<CaptureVolume>& volume = std::nullopt);

// Debayers an 8-bit RGGB mosaic to BGR (bilinear, OpenCV), and the inverse
// (samples a BGR image into a mosaic), which the synthetic studio uses.
cv::Mat DebayerRggb(const cv::Mat& mosaic);
cv::Mat MosaicRggb(const cv::Mat& bgr);

// Encodes `images` (BGR, one size) in order as the video `path` at `fps`,
// atomically, through OpenCV's FFmpeg backend: .mp4 as H.264, .avi as Motion
// JPEG, .mkv as FFV1 (lossless). InputError naming the file if an image is
// unreadable or of another size, or the encoder is not available.
void WriteVideo(const std::filesystem::path& path,
                const std::vector<std::filesystem::path>& images, double fps);

// Frame ranges on the command line: "A:B" (B exclusive), "A:" or "" (all).
// Returns the indices of `available` inside the range; InputError if malformed.
std::vector<int> SelectFrames(const std::vector<int>& available,
                              const std::string& range);

}  // namespace studio4d::capture
