// Raw recording -> capture folder (DESIGN.md "Data on disk"): step 1 of the
// pipeline. Frames are synchronised by timestamp (sync.h), debayered,
// white-balanced per camera and written as
//   CAPTURE/capture.json, CAPTURE/<kind>/<cam>/NNNNNN.png, CAPTURE/sync_<kind>.json
// where NNNNNN is the trigger tick from the first instant (time = N / fps),
// so dropped instants leave gaps in the numbering rather than shifting time.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "studio4d/acquire/raw_format.h"
#include "studio4d/acquire/sync.h"

namespace cv {
class Mat;
}

namespace studio4d::acquire {

enum class Debayer {
  kBilinear,   // OpenCV's bilinear: fastest, zips along edges
  kEdgeAware,  // OpenCV's edge-aware (EA): interpolates along edges
  kVng,        // OpenCV's variable number of gradients: sharpest, slowest
};
Debayer ParseDebayer(const std::string& name);  // bilinear, ea, vng

enum class WhiteBalance {
  kRig,        // the gains in RIG.json (copied into recording.json)
  kGrayWorld,  // gains that make each camera's mean colour grey, over its take
  kNone,
};
WhiteBalance ParseWhiteBalance(const std::string& name);  // rig, gray-world, none

struct ExtractOptions {
  std::filesystem::path raw_dir;  // the recording. Required.
  std::filesystem::path out_dir;  // the capture folder. Required.
  // Which part of the capture this take is: frames (the take), background
  // (the empty studio) or calibration (chessboard). Default frames.
  std::string kind = "frames";
  Debayer debayer = Debayer::kEdgeAware;
  WhiteBalance white_balance = WhiteBalance::kRig;
  // Instants some camera missed are dropped and reported (the capture
  // folder's cameras must share their frame indices).
  SyncOptions sync;
  void Check() const;  // InputError naming the field
};

struct ExtractReport {
  std::vector<std::string> cameras;
  int instants = 0;  // ticks of the take
  int written = 0;   // instants written
  int dropped = 0;   // instants some camera missed, not written
  // "cam01 missed 42 instants (ticks 25-66)" per camera that missed any.
  std::vector<std::string> misses;
  std::vector<std::array<double, 3>> gains;  // R, G, B per camera, as applied
  SyncResult sync;
};

// InputError (nothing written) for a bad recording, a capture folder whose
// capture.json names other cameras, or a <kind> folder that exists already.
ExtractReport Extract(const ExtractOptions& options);

// One raw payload to a BGR 8-bit image with the camera's R, G, B gains.
cv::Mat DecodeFrame(const std::vector<uint8_t>& payload, const StreamFormat& format,
                    Debayer debayer, const std::array<double, 3>& gains_rgb);

}  // namespace studio4d::acquire
