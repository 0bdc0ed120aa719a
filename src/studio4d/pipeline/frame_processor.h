// The frame path every driver shares: one instant's images from all cameras
// -> masks (segment) -> visual hull (hull) -> cleanup (mesh) -> texture ->
// a FrameResult in memory. Drivers (run, demo, live) decide where frames come
// from (capture::FrameSource) and where results go (files, memory, a viewer);
// the processor only computes.
//
// It holds what depends on the rig and the background only, built once: the
// background models, the texturer's rasterizers, and per worker thread the
// segmenters and the hull's silhouette tables. Process() may be called from
// several threads at once (frames in parallel); each call also uses the
// remaining cores for its cameras.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "studio4d/capture/frame_source.h"
#include "studio4d/core/rig.h"
#include "studio4d/hull/smooth.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/mesh.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/segment/frame_segmenter.h"
#include "studio4d/segment/segmenter.h"
#include "studio4d/texture/texturer.h"

namespace studio4d::pipeline {

enum class TextureChoice { kAtlas, kVertex, kOff };
TextureChoice ParseTextureChoice(const std::string& name);  // atlas, vertex, off
const char* TextureChoiceName(TextureChoice choice);

struct CleanupOptions {
  // Components below this fraction of the mesh's area go (default 0.01: a
  // hull's floaters; 0 keeps everything).
  double min_component_area_fraction = 0.01;
  // Taubin lambda|mu pairs, kept inside the hull (hull/smooth.h; default 30:
  // a hull's creases and cut voxels smoothed away, the silhouettes kept).
  int smooth_iterations = 30;
  // Normal-guided rounds after the pairs (hull/smooth.h; default 1, which
  // takes the studio preset at 1 cm from 5.8 to 5.4 degrees of normal error;
  // 5 suit 5 mm voxels).
  int normal_rounds = 1;
  // Decimate to at most this many triangles (mesh::Decimate; 0: off).
  // Default 100000: a 5 mm hull's 250k triangles halve the texturer's work
  // and a frame's GLB (9.5 -> 4.1 MB, 100 MB/s to stream at 25 fps) for 0.4
  // degrees of normal error and 0.1 dB of texture PSNR on the studio
  // preset, with the distance to the truth and the silhouettes unchanged; a
  // 1 cm hull (about 60k) is left as it is.
  int target_triangles = 100000;
  void Check() const;  // InputError naming the field
};

struct FrameProcessorOptions {
  // Process every image at 1/downscale of the cameras' resolution (default 1:
  // full). Segmentation, the hull's silhouettes and the texture all see the
  // shrunk images through the matching cameras (core::DownscaledCamera); 2
  // is the live mode's default, a quarter of the pixels for a silhouette
  // that moves by half a full-resolution pixel.
  int downscale = 1;
  // The images given (backgrounds and frames) are raw RGGB mosaics, 8-bit
  // one-channel (capture::FrameSet::bayer), not BGR. Default false. At
  // downscale 2 each 2x2 quad becomes one pixel (core::HalveRggb: a third
  // of the bytes read that debayering and then halving reads, and no
  // full-size colour image made); at other factors they are debayered first
  // (capture::DebayerRggb), as a capture's reader would.
  bool raw_rggb = false;
  // With raw_rggb: each camera's R, G, B gains (its white balance, as a
  // camera's own colour pipeline would apply them), in the rig's camera
  // order; empty (default): none. Colour images given with raw frames (a
  // capture's backgrounds, already balanced) are taken as they are.
  std::vector<std::array<double, 3>> raw_gains_rgb;
  segment::SegmentOptions segment;
  hull::HullOptions hull;
  CleanupOptions cleanup;
  TextureChoice texture = TextureChoice::kAtlas;
  // Mode is set from `texture`; the rest are the texturer's options.
  texture::TextureOptions texturing;
  // Keep the masks in the result (the driver may write them).
  bool keep_masks = false;
  // Threads one frame's stages may use (default 0: all of the caller's).
  // 1 runs each frame on the thread that calls Process: right when frames
  // in flight already keep every core busy, since spreading a frame's
  // cameras as well then only adds waiting (a quarter of a live frame's
  // CPU time on two cores).
  int threads_per_frame = 0;
  // Check the mesh's topology (FrameResult::topology: closed, manifold;
  // default true). Live skips it: a report figure that costs as much as the
  // cleanup itself.
  bool analyze_topology = true;
  // Segment each camera only around its silhouette in the latest frame done
  // (its bounding box widened by kRegionMargin), the threshold still from
  // the whole image (segment::Segmenter::SegmentWithin). Default false. The
  // live mode's: an actor covers a tenth to a fifth of each image, so most
  // of segmentation's time went to pixels no silhouette reaches. A
  // silhouette that reaches its region's edge is segmented again in a
  // larger region or whole. What enters from outside is found in the
  // threshold's sample rows (every 15th row at half size: a run of 8
  // foreground pixels there outside the region has the image segmented
  // whole), and, for what is too small for the sample, each camera's every
  // `region_refresh_frames`-th image is segmented whole, the cameras in turn
  // (default 250: every 10 s at 25 fps; at once a second the refreshes were
  // a sixth of the live segmentation's time).
  bool track_regions = false;
  int region_refresh_frames = 250;
  void Check() const;  // InputError naming the field
};

// Whether raw RGGB frames of `rig` at `downscale` go through the half-size
// quads (FrameProcessorOptions::raw_rggb) rather than a full-size debayer:
// downscale 2 and every camera a whole number of quads. The drivers then
// ask their sources for the raw mosaics.
bool HalvesRawMosaics(const core::Rig& rig, int downscale);

struct StageTimes {
  // segment_ms includes shrinking the images when downscale > 1.
  double segment_ms = 0, hull_ms = 0, cleanup_ms = 0, texture_ms = 0, total_ms = 0;
};

struct FrameResult {
  int index = 0;
  // False when the frame could not be made (a camera's image unreadable):
  // `error` says why; the driver reports it and goes on.
  bool ok = true;
  std::string error;
  bool empty = false;          // no surface: no mesh
  std::vector<cv::Mat> masks;  // with keep_masks, at the processing resolution
  mesh::Mesh mesh;             // textured unless texture is kOff
  hull::HullSummary hull;
  hull::HullSmoothingStats smoothing;
  int components_removed = 0;
  int triangles_removed = 0;  // with those components
  mesh::TopologyReport topology;
  texture::TextureSummary texture;
  std::vector<int> labels;              // texture camera per triangle (atlas)
  double mask_foreground_fraction = 0;  // mean over cameras
  // With track_regions: cameras segmented within a region only, and those
  // whose silhouette reached the region's edge (segmented whole again).
  int cameras_within_region = 0;
  int region_overflows = 0;
  StageTimes times;
  std::vector<std::string> warnings;
};

// capture.json's "volume" as the hull's box (the default of every driver).
hull::Box VolumeBox(const capture::CaptureVolume& volume);

// The warning FrameResult::warnings carries for a frame without a surface.
inline constexpr char kEmptyHullWarning[] = "empty visual hull: no mesh";

class FrameProcessor {
 public:
  // `backgrounds[c]`: the background frames of camera c (BGR 8-bit), the
  // rig's order. InputError on bad options, a rig/background mismatch.
  FrameProcessor(const core::Rig& rig, std::vector<std::vector<cv::Mat>> backgrounds,
                 const FrameProcessorOptions& options);
  // A processor for frames whose masks already exist (`reconstruct`): no
  // segmentation, so only ProcessMasks may be called.
  FrameProcessor(const core::Rig& rig, const FrameProcessorOptions& options);
  ~FrameProcessor();
  FrameProcessor(const FrameProcessor&) = delete;
  FrameProcessor& operator=(const FrameProcessor&) = delete;

  const core::Rig& rig() const;
  // The rig the stages work in: rig() with every camera downscaled.
  const core::Rig& processing_rig() const;
  const FrameProcessorOptions& options() const;
  // Builds what `frames` frames in flight at once need (their segmenters
  // and hull scratch) now, so that the first frames do not pay for it: the
  // live mode, whose first frames would otherwise miss their slots.
  void Reserve(int frames) const;

  // One frame. Never throws for a frame's own data (a missing image, an
  // empty hull): the result says what happened. `previous` (may be null) is
  // the previous frame's texture state for temporal stability.
  FrameResult Process(const capture::FrameSet& frame,
                      const texture::TemporalState* previous = nullptr) const;
  // The same from the hull on, for masks made elsewhere (CV_8UC1 0/255 at
  // processing_rig()'s sizes, the rig's order). `images` (at the same
  // sizes) are needed only to texture. InputError naming the frame when a
  // mask does not fit its camera.
  FrameResult ProcessMasks(int index, std::vector<cv::Mat> masks,
                           const std::vector<cv::Mat>& images = {},
                           const texture::TemporalState* previous = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace studio4d::pipeline
