// Segmentation of a whole capture folder: one background model per camera
// from background/, one mask per camera and frame written to
// <out>/masks/<camera>/NNNNNN.png (CV_8U, 0/255), and, on synthetic captures,
// the masks scored against truth/masks. This is what `studio4d segment` and
// the pipeline call.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "studio4d/capture/capture.h"
#include "studio4d/segment/segmenter.h"

namespace studio4d::segment {

struct SegmentCaptureOptions {
  SegmentOptions segment;
  // Frame range "A:B" (B exclusive), "A:" or "" for all (capture::SelectFrames).
  std::string frames;
  // Write the masks (off: score only).
  bool write_masks = true;
  // Score against truth/masks when the capture has them.
  bool score_truth = true;
  // Cameras in parallel (TBB); off runs them one after another.
  bool parallel = true;

  void Check() const;
};

struct SegmentCaptureReport {
  int num_cameras = 0;
  int num_frames = 0;
  int num_warnings = 0;
  // Filled when truth was scored: mean over all cameras and frames, the
  // worst single mask, and the mean per camera (capture order).
  bool scored = false;
  double mean_f1 = 0;
  double mean_iou = 0;
  double min_f1 = 0;
  std::vector<double> camera_mean_f1;
  double seconds = 0;
};

// InputError on a capture without background frames (for the methods that
// need them), frames whose size
// differs from the background's, or a malformed frame range.
SegmentCaptureReport SegmentCapture(const capture::CaptureInfo& capture,
                                    const SegmentCaptureOptions& options,
                                    const std::filesystem::path& out_dir);

// <out_dir>/masks/<camera>/NNNNNN.png
std::filesystem::path MaskPath(const std::filesystem::path& out_dir,
                               const std::string& camera, int index);

}  // namespace studio4d::segment
