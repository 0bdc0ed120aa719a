// Live frames from cameras (acquire::FrameStream: GigE Vision through
// Aravis, or any other stream): one receiving thread per camera keeps that
// camera's newest frame; an instant is complete when every camera has a
// frame taken within half a frame period of the others (a triggered rig's
// cameras deliver one per trigger), and is then converted to BGR
// (debayered and white-balanced) and offered to the live pipeline, or, with
// `raw`, offered as the cameras' RGGB mosaics (capture::FrameSet::bayer)
// for the pipeline to halve by quads and balance itself
// (FrameProcessorOptions::raw_rggb, raw_gains_rgb): no full-size colour
// image is made, and an instant the pipeline drops costs one copy. A
// camera whose frame of an instant never comes holds the instant back until
// its next frame replaces the stale ones: the pipeline never sees a frame
// set mixed from two instants.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "studio4d/acquire/recorder.h"
#include "studio4d/pipeline/live.h"

namespace studio4d::pipeline {

class CameraLiveSource : public LiveSource {
 public:
  // `streams[c]` delivers camera `names[c]` (the calibration's name) at
  // `fps`; `white_balance[c]` are its R, G, B gains. `seconds` > 0 stops
  // after that long (0: until stop()). `raw`: every stream must deliver
  // BayerRG8 (InputError naming the camera otherwise), and the gains are left
  // to the pipeline.
  CameraLiveSource(std::vector<std::unique_ptr<acquire::FrameStream>> streams,
                   std::vector<std::string> names,
                   std::vector<std::array<double, 3>> white_balance, double fps,
                   double seconds, bool raw = false);
  ~CameraLiveSource() override;
  const std::vector<std::string>& cameras() const override { return names_; }
  double fps() const override { return fps_; }
  // Throws InputError when a camera is lost (unplugged, gone from the
  // network), naming it.
  void Run(const Offer& offer, const std::function<bool()>& stop) override;
  // Instants dropped because a camera's frame was missing or late.
  int64_t incomplete_instants() const { return incomplete_; }

 private:
  std::vector<std::unique_ptr<acquire::FrameStream>> streams_;
  std::vector<std::string> names_;
  std::vector<std::array<double, 3>> white_balance_;
  double fps_;
  double seconds_;
  bool raw_;
  int64_t incomplete_ = 0;
};

}  // namespace studio4d::pipeline
