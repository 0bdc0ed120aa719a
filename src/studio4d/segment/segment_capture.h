// Segmentation of a whole capture folder: one background model per camera
// from background/, one mask per camera and frame written to
// <out>/masks/<camera>/NNNNNN.png (CV_8U, 0/255), and, on synthetic captures,
// the masks scored against truth/masks. This is what `studio4d segment`
// calls: a driver over the frame path's pieces, frames read once from all
// cameras (capture::FrameSource: image folders or videos) and segmented by
// the same segment::FrameSegmenter as `run` and `live`.
#pragma once

#include <filesystem>
#include <functional>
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
  // Frames in parallel (TBB; each frame's cameras are in parallel anyway);
  // off runs the frames one after another. A video take is read in order
  // either way.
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

// Called after each frame's masks, from one thread at a time.
using SegmentProgress = std::function<void(int done, int total)>;

// InputError on a capture without background frames (for the methods that
// need them), a missing or unreadable image (naming camera and frame),
// frames whose size differs from the background's, or a malformed frame
// range.
SegmentCaptureReport SegmentCapture(const capture::CaptureInfo& capture,
                                    const SegmentCaptureOptions& options,
                                    const std::filesystem::path& out_dir,
                                    const SegmentProgress& progress = nullptr);

// <out_dir>/masks/<camera>/NNNNNN.png
std::filesystem::path MaskPath(const std::filesystem::path& out_dir,
                               const std::string& camera, int index);

}  // namespace studio4d::segment
