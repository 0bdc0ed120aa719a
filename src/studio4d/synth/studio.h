// The synthetic studio: a virtual green box with the reference studio's
// cameras (12 on a ring of 5 m diameter plus one on top, wide-angle lenses with
// real radial distortion), overhead lights, the articulated actor of actor.h,
// a printed chessboard for calibration, and full ground truth.
//
// It is three things at once: the default input of `studio4d demo`, the test
// data of every stage, and the ground truth behind every quality figure. So
// it carries what makes real studios hard: non-uniform background shading,
// soft floor shadows of the actor, illumination that differs a few percent
// between the background capture and the take and flickers frame to frame,
// sensor noise, lens distortion, a garment close to the background hue, and
// limbs that touch. docs/synthetic-studio.md documents the generator.
//
// Everything is a pure function of (options, seed, camera, frame): frames can
// be rendered in any order or in parallel, and a capture streams to disk.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/rig.h"
#include "studio4d/mesh/mesh.h"
#include "studio4d/render/rasterizer.h"
#include "studio4d/synth/actor.h"

namespace studio4d::synth {

enum class Preset {
  kTiny,    // 5 cameras at 320x240: unit tests (a capture in well under 2 s)
  kSmall,   // the 13-camera rig at 406x309: integration tests
  kStudio,  // the reference studio: 13 cameras at 1624x1236
};
Preset ParsePreset(const std::string& name);  // InputError on unknown names
const char* PresetName(Preset preset);

// kMp4: the take as frames/<camera>.mp4 (H.264), encoded from the very
// images kPng stores; calibration and background images stay PNG.
enum class ImageFormat { kPng, kJpeg, kBayerPng, kMp4 };
ImageFormat ParseImageFormat(const std::string& name);  // png, jpg, bayer, mp4

struct SynthOptions {
  Preset preset = Preset::kSmall;
  Motion motion = Motion::kMixed;
  // Frames of the take (25 fps). Default 10.
  int frames = 10;
  // Chessboard poses of the calibration sequence, the floor pose included;
  // -1 picks by preset: 183 for small (13 rounds of the 14 showings: 12 ring
  // pairs, the top camera twice; each camera then holds ~35 views), 57 for
  // tiny and studio. The 406x309 cameras need the many views: with fewer,
  // the principal point and with it the rotation miss issue 4's bars.
  int calibration_frames = -1;
  // Frames of the empty studio. Default 5.
  int background_frames = 5;
  uint64_t seed = 1;
  ImageFormat format = ImageFormat::kPng;
  // Sensor noise, standard deviation in 8-bit levels. Default 2.
  double noise_sigma = 2.0;
  // Gain of the take relative to the background capture (illumination change),
  // and the amplitude of the frame-to-frame flicker. Defaults 1.03 and 0.01.
  double take_gain = 1.03;
  double flicker = 0.01;
  // Auto-exposure and auto white balance of cameras that react when a person
  // walks in: during the take each camera's gain steps between 1, 1.2 and
  // 0.8 (every other frame, out of phase across cameras) and its red and
  // blue shift by up to 6% against each other; highlights clip at 255. The
  // background frames are unaffected. Default false.
  bool auto_exposure = false;
  // Strength of the actor's floor shadows in [0, 1]. Default 1.
  double shadow_strength = 1.0;
  // Marching-cubes step of the truth surface; 0 picks by preset (tiny 2 cm,
  // small 1.2 cm, studio 8 mm).
  double mesh_voxel_m = 0.0;
  // Chessboard: inner corners and square size (m); square 0 picks by preset,
  // as a real studio picks a bigger board for low-resolution cameras: 11x8
  // with 11 cm squares (a 1.54 x 1.21 m plate) for tiny and small, whose
  // ring cameras see the floor board 3.4 m away with squares of ~5 px; 9x6
  // with 8 cm squares for studio.
  capture::BoardSpec board{0, 0, 0.0};
  void Check() const;
};

// A chessboard pose: board frame (x along cols, y along rows, z out of the
// printed face; origin at the board centre) to world.
struct BoardPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  bool on_floor = false;
  // World position of inner corner (c, r), c along cols, r along rows.
  Eigen::Vector3d Corner(const capture::BoardSpec& board, int c, int r) const;
};

// One frame of the take as every camera saw it.
struct FrameImages {
  std::vector<cv::Mat> images;  // BGR 8-bit (before any Bayer mosaicking)
  std::vector<cv::Mat> masks;   // truth masks, CV_8U 0/255
  mesh::Mesh mesh;              // truth surface, world frame
};

class SyntheticStudio {
 public:
  explicit SyntheticStudio(const SynthOptions& options);
  ~SyntheticStudio();

  // The options in use: the fields that pick by preset hold their values.
  const SynthOptions& options() const { return options_; }
  const core::Rig& rig() const { return rig_; }
  double fps() const { return 25.0; }
  int num_cameras() const { return rig_.size(); }

  // The take: frame f at time f / fps.
  Actor ActorAt(int frame) const;
  FrameImages RenderFrame(int frame) const;
  // The empty studio, background frame b (independent noise per frame).
  cv::Mat RenderBackground(int camera, int index) const;
  // The calibration sequence: board pose i (the last one lies on the floor at
  // the origin and defines the world frame), and its image in a camera.
  const std::vector<BoardPose>& board_poses() const { return board_poses_; }
  cv::Mat RenderCalibration(int camera, int index) const;

  // Writes a whole capture folder (DESIGN.md layout, truth/ included),
  // streaming frame by frame (memory does not grow with the number of frames)
  // and in parallel over frames. The folder is built under a temporary name
  // and renamed at the end, so a failure leaves nothing half-written; an
  // existing folder is replaced only if it is a capture (has capture.json),
  // otherwise InputError.
  void WriteCapture(const std::filesystem::path& out_dir) const;

 private:
  struct CameraCache;
  // `gain` per channel (BGR): exposure times white balance.
  cv::Mat Finish(int camera, const cv::Mat& radiance, const cv::Vec3f& gain,
                 uint64_t noise_key) const;

  SynthOptions options_;
  core::Rig rig_;
  std::vector<BoardPose> board_poses_;
  std::vector<std::unique_ptr<CameraCache>> cache_;
};

// InputError unless `out_dir` is absent or a capture folder (has capture.json)
// that may be replaced. WriteCapture checks it too; callers check it first to
// fail before any rendering.
void CheckCaptureOutput(const std::filesystem::path& out_dir);

// The rig of a preset (seeded per-camera variations), without the studio.
core::Rig MakeStudioRig(Preset preset, uint64_t seed);

}  // namespace studio4d::synth
