// Where frames come from: one interface for every driver (run, segment,
// texture, live), so a frame's images from all cameras are read and decoded
// once, debayered where capture.json says so, and handed on in memory.
//
// ImageFolderSource reads a capture folder's frames/, background/ or
// calibration/ images; VideoFileSource its frames/<camera>.mp4 (.mkv, .avi)
// through OpenCV's FFmpeg backend. OpenFrameSource picks the one a capture
// holds. Later sources (raw recordings, GigE cameras) implement the same
// interface.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "studio4d/capture/capture.h"

namespace studio4d::capture {

// One instant as every camera saw it.
struct FrameSet {
  int index = 0;
  double time_s = 0;  // index / fps
  // BGR 8-bit per camera, in the source's camera order, or the raw 8-bit
  // mosaics when `bayer` says so. An empty Mat: that camera's image is
  // missing or unreadable, and errors[c] says why.
  std::vector<cv::Mat> images;
  // kRGGB: `images` are RGGB mosaics as the sensors gave them (a source
  // asked for raw frames, ImageFolderSource's `raw`), not debayered.
  Bayer bayer = Bayer::kNone;
  std::vector<std::string> errors;
  int num_missing() const;
  // "cam03: <why>; cam07: <why>" (empty when every image is there).
  std::string MissingSummary(const std::vector<std::string>& cameras) const;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual const std::vector<std::string>& cameras() const = 0;
  // The frame indices the source holds, ascending.
  virtual const std::vector<int>& indices() const = 0;
  virtual double fps() const = 0;
  // Reads and decodes one frame from every camera. Never throws for a
  // missing or corrupt image (see FrameSet::errors); safe to call from
  // several threads at once.
  virtual FrameSet Read(int index) const = 0;
  // A digest (core::Fingerprint, hex) of the stored data Read(index) decodes,
  // computed without decoding: the same digest means the same images, so a
  // resumed run may keep that frame's results.
  virtual std::string Fingerprint(int index) const = 0;
  // True when Read is fastest called in increasing index order from one
  // thread at a time (a video decodes forward); drivers then read in order.
  virtual bool sequential() const { return false; }
};

enum class FrameKind { kTake, kBackground, kCalibration };

// The images of one of a capture folder's kinds (frames/, background/,
// calibration/), decoded as capture::ReadFrame does (debayered when
// capture.json has "bayer": "RGGB"). With `raw`, a Bayer capture's images
// come as the stored mosaics instead (FrameSet::bayer), for a reader that
// debayers them its own way (the live path's half-size quads).
class ImageFolderSource : public FrameSource {
 public:
  ImageFolderSource(CaptureInfo capture, FrameKind kind, bool raw = false);
  const std::vector<std::string>& cameras() const override { return capture_.cameras; }
  const std::vector<int>& indices() const override;
  double fps() const override { return capture_.fps; }
  FrameSet Read(int index) const override;
  std::string Fingerprint(int index) const override;
  const CaptureInfo& capture() const { return capture_; }

 private:
  std::filesystem::path Path(int camera, int index) const;
  CaptureInfo capture_;
  FrameKind kind_;
  bool raw_;
};

// The take of a capture whose frames/ holds one video per camera
// (CaptureInfo::frame_videos). Frame index i is the video's i-th frame (from
// 0). Reading forward decodes each frame once; reading backwards reopens the
// video. Its fingerprint covers the video files' whole bytes (computed once),
// so a change to a video redoes every frame.
class VideoFileSource : public FrameSource {
 public:
  explicit VideoFileSource(CaptureInfo capture);
  ~VideoFileSource() override;
  const std::vector<std::string>& cameras() const override { return capture_.cameras; }
  const std::vector<int>& indices() const override { return capture_.frame_indices; }
  double fps() const override { return capture_.fps; }
  FrameSet Read(int index) const override;
  std::string Fingerprint(int index) const override;
  bool sequential() const override { return true; }

 private:
  struct Impl;
  CaptureInfo capture_;
  std::unique_ptr<Impl> impl_;
};

// The source of one of a capture's kinds: videos for a take stored as
// videos, image folders otherwise.
std::unique_ptr<FrameSource> OpenFrameSource(const CaptureInfo& capture, FrameKind kind);

// Every camera's background frames ([camera][frame], the capture's camera
// order), each instant decoded once. InputError naming the frame and the
// cameras when an image is missing or unreadable. When `digests` is given,
// each frame's FrameSource::Fingerprint is appended to it (a result made
// from these backgrounds depends on them). With `raw`, a Bayer capture's
// backgrounds are its stored mosaics (see ImageFolderSource).
std::vector<std::vector<cv::Mat>> ReadBackgrounds(
    const CaptureInfo& capture, std::vector<std::string>* digests = nullptr,
    bool raw = false);

}  // namespace studio4d::capture
