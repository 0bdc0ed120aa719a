// The synthetic studio: rig presets, room and lights, shadows, chessboard,
// sensor model, and the streaming capture writer.
#include "studio4d/synth/studio.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <random>

#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/logging.h"
#include "studio4d/mesh/ply.h"

namespace fs = std::filesystem;

namespace studio4d::synth {

namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

constexpr double kPi = 3.14159265358979323846;

// The room: a green box around the ring of cameras.
constexpr double kRoomHalf = 3.3;
constexpr double kRoomHeight = 3.2;
// Exposure: radiance 1 maps to this 8-bit level.
constexpr double kExposure = 200.0;

struct Light {
  Vector3d position;
  double intensity;
};

const std::vector<Light>& Lights() {
  static const std::vector<Light> lights = {{{1.4, 1.4, 3.05}, 0.32},
                                            {{-1.4, 1.4, 3.05}, 0.30},
                                            {{-1.4, -1.4, 3.05}, 0.33},
                                            {{1.4, -1.4, 3.05}, 0.31},
                                            {{0.0, 0.0, 3.1}, 0.22}};
  return lights;
}
constexpr double kAmbient = 0.30;
constexpr double kFalloffReference =
    2.2;  // m; a light at this distance gives its intensity

// Irradiance from one light at a point with unit normal n (Lambert, inverse
// square falloff relative to kFalloffReference).
double LightTerm(const Light& light, const Vector3d& point, const Vector3d& n) {
  const Vector3d to_light = light.position - point;
  const double d2 = to_light.squaredNorm();
  const double cosine = n.dot(to_light) / std::sqrt(d2);
  if (cosine <= 0) return 0.0;
  return light.intensity * cosine * (kFalloffReference * kFalloffReference) / d2;
}

double Irradiance(const Vector3d& point, const Vector3d& n) {
  double e = kAmbient;
  for (const Light& light : Lights()) e += LightTerm(light, point, n);
  return e;
}

// SplitMix64: a counter-based hash, so every random quantity is a pure
// function of (seed, what, camera, frame) whatever the rendering order.
uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
uint64_t Key(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0) {
  return Mix(Mix(Mix(seed ^ Mix(a)) ^ b) ^ c);
}

// A table of standard normal samples; noise draws table entries with a fast
// xorshift, which is plenty for sensor noise and ~10x faster than
// std::normal_distribution on 6 million samples per studio image.
const std::vector<float>& GaussianTable() {
  static const std::vector<float> table = [] {
    std::mt19937_64 rng(12345);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    std::vector<float> t(1 << 16);
    for (float& v : t) v = normal(rng);
    return t;
  }();
  return table;
}

// Albedo of the room at a point on its boundary with the given normal.
Vector3d RoomAlbedo(const Vector3d& p, const Vector3d& n) {
  if (n.z() > 0.5) {  // floor: green carpet, faint weave
    const double weave = 1.0 + 0.03 * std::sin(p.x() * 40.0) * std::sin(p.y() * 40.0);
    return weave * Vector3d(0.16, 0.50, 0.21);
  }
  if (n.z() < -0.5) return Vector3d(0.22, 0.40, 0.25);  // ceiling
  // Curtains: vertical folds modulate the green.
  const double s = std::abs(n.x()) > 0.5 ? p.y() : p.x();
  const double folds =
      1.0 + 0.07 * std::sin(2 * kPi * s / 0.31) + 0.03 * std::sin(2 * kPi * s / 0.13);
  return folds * Vector3d(0.18, 0.56, 0.23);
}

// Where a ray from inside the room leaves it: the hit point and normal.
void HitRoom(const Vector3d& origin, const Vector3d& dir, Vector3d* point,
             Vector3d* normal) {
  double best = 1e30;
  int axis = 0;
  double sign = 1;
  const Vector3d lo(-kRoomHalf, -kRoomHalf, 0.0), hi(kRoomHalf, kRoomHalf, kRoomHeight);
  for (int k = 0; k < 3; ++k) {
    if (dir[k] > 1e-12) {
      const double t = (hi[k] - origin[k]) / dir[k];
      if (t < best) best = t, axis = k, sign = -1;
    } else if (dir[k] < -1e-12) {
      const double t = (lo[k] - origin[k]) / dir[k];
      if (t < best) best = t, axis = k, sign = 1;
    }
  }
  *point = origin + best * dir;
  *normal = Vector3d::Zero();
  (*normal)[axis] = sign;  // pointing into the room
}

cv::Vec3f ToBgr(const Vector3d& rgb) {
  return cv::Vec3f(float(rgb.z()), float(rgb.y()), float(rgb.x()));
}

// Preset geometry, and the calibration board and sequence length that suit
// it (SynthOptions documents why).
struct PresetSpec {
  int width, height;
  double focal;
  int ring_cameras;
  bool top_camera;
  double mesh_voxel;
  capture::BoardSpec board;
  int calibration_frames;
};
PresetSpec Spec(Preset preset) {
  switch (preset) {
    case Preset::kTiny:
      return {320, 240, 1000.0 * 320 / 1624, 4, true, 0.02, {11, 8, 0.11}, 57};
    case Preset::kSmall:
      return {406, 309, 1000.0 * 406 / 1624, 12, true, 0.012, {11, 8, 0.11}, 183};
    case Preset::kStudio:
      return {1624, 1236, 1000.0, 12, true, 0.008, {9, 6, 0.08}, 57};
  }
  return {406, 309, 250.0, 12, true, 0.012, {11, 8, 0.11}, 183};
}

// Board rotation (world_from_board) whose printed face (board z) looks along
// `facing`, turned by `roll` about it.
Eigen::Matrix3d FacingRotation(const Vector3d& facing, double roll) {
  const Vector3d reference =
      std::abs(facing.z()) > 0.9 ? Vector3d::UnitY() : Vector3d::UnitZ();
  const Vector3d x_axis = reference.cross(facing).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x_axis;
  R.col(1) = facing.cross(x_axis);
  R.col(2) = facing;
  return R * Eigen::AngleAxisd(roll, Vector3d::UnitZ()).toRotationMatrix();
}

// Does `camera` see every inner corner of the board, `margin` px inside the
// image, with the printed face turned to it by less than acos(min_cos)?
bool SeesWholeBoard(const core::Camera& camera, const BoardPose& pose,
                    const capture::BoardSpec& board, double margin, double min_cos) {
  if (pose.R.col(2).dot((camera.CentreInWorld() - pose.t).normalized()) < min_cos)
    return false;
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      Vector2d p;
      if (!camera.Project(pose.Corner(board, c, r), &p) || p.x() < margin ||
          p.y() < margin || p.x() > camera.width - 1 - margin ||
          p.y() > camera.height - 1 - margin) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace

Preset ParsePreset(const std::string& name) {
  if (name == "tiny") return Preset::kTiny;
  if (name == "small") return Preset::kSmall;
  if (name == "studio") return Preset::kStudio;
  ThrowInputError("unknown preset '{}'; use tiny, small or studio", name);
}

const char* PresetName(Preset preset) {
  switch (preset) {
    case Preset::kTiny:
      return "tiny";
    case Preset::kSmall:
      return "small";
    case Preset::kStudio:
      return "studio";
  }
  return "?";
}

ImageFormat ParseImageFormat(const std::string& name) {
  if (name == "png") return ImageFormat::kPng;
  if (name == "jpg" || name == "jpeg") return ImageFormat::kJpeg;
  if (name == "bayer") return ImageFormat::kBayerPng;
  if (name == "mp4") return ImageFormat::kMp4;
  ThrowInputError("unknown image format '{}'; use png, jpg, bayer or mp4", name);
}

void SynthOptions::Check() const {
  S4D_CHECK(frames >= 1, "SynthOptions::frames must be >= 1, got {}", frames);
  S4D_CHECK(calibration_frames >= -1,
            "SynthOptions::calibration_frames must be >= 0 (or -1: by preset)");
  S4D_CHECK(background_frames >= 1, "SynthOptions::background_frames must be >= 1");
  S4D_CHECK(noise_sigma >= 0 && noise_sigma < 50,
            "SynthOptions::noise_sigma must be in [0, 50)");
  S4D_CHECK(take_gain > 0.5 && take_gain < 2,
            "SynthOptions::take_gain must be in (0.5, 2)");
  S4D_CHECK(flicker >= 0 && flicker < 0.2, "SynthOptions::flicker must be in [0, 0.2)");
  S4D_CHECK(shadow_strength >= 0 && shadow_strength <= 1,
            "SynthOptions::shadow_strength must be in [0, 1]");
  S4D_CHECK(mesh_voxel_m == 0 || (mesh_voxel_m >= 0.002 && mesh_voxel_m <= 0.05),
            "SynthOptions::mesh_voxel_m must be 0 (auto) or in [0.002, 0.05]");
  S4D_CHECK(board.square == 0 || (board.cols >= 3 && board.rows >= 3 && board.square > 0),
            "SynthOptions::board needs cols, rows >= 3 and square > 0 (or square 0: by "
            "preset)");
}

Vector3d BoardPose::Corner(const capture::BoardSpec& board, int c, int r) const {
  const Vector3d local((c - 0.5 * (board.cols - 1)) * board.square,
                       (r - 0.5 * (board.rows - 1)) * board.square, 0.0);
  return R * local + t;
}

core::Rig MakeStudioRig(Preset preset, uint64_t seed) {
  const PresetSpec spec = Spec(preset);
  std::mt19937_64 rng(Key(seed, 0x7269));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double scale = spec.width / 1624.0;
  core::Rig rig;
  const int total = spec.ring_cameras + (spec.top_camera ? 1 : 0);
  for (int i = 0; i < total; ++i) {
    core::Camera c;
    c.name = fmt::format("cam{:02d}", i);
    c.width = spec.width;
    c.height = spec.height;
    const double f = spec.focal * (1.0 + 0.02 * u(rng));
    c.K << f * (1.0 + 0.002 * u(rng)), 0, (spec.width - 1) / 2.0 + 8 * scale * u(rng), 0,
        f, (spec.height - 1) / 2.0 + 8 * scale * u(rng), 0, 0, 1;
    // Wide-angle lens: strong barrel distortion, k2 > 0 keeps it monotone
    // over the whole image.
    c.dist = {-0.245 + 0.025 * u(rng), 0.085 + 0.015 * u(rng), 0.0004 * u(rng),
              0.0004 * u(rng), 0.0};
    Vector3d centre, target;
    Vector3d up = Vector3d::UnitZ();
    if (i < spec.ring_cameras) {
      const double angle = 2 * kPi * i / spec.ring_cameras + 0.01 * u(rng);
      const double height = (i % 2 == 0 ? 2.25 : 2.45) + 0.03 * u(rng);
      centre = Vector3d(2.5 * std::cos(angle), 2.5 * std::sin(angle), height) +
               0.02 * Vector3d(u(rng), u(rng), 0);
      target = Vector3d(0.05 * u(rng), 0.05 * u(rng), 0.95 + 0.05 * u(rng));
    } else {
      centre = Vector3d(0.02 * u(rng), 0.02 * u(rng), 3.0);
      target = Vector3d(0.03 * u(rng), 0.03 * u(rng), 0.0);
      up = Vector3d::UnitY();
    }
    Eigen::Matrix3d R = core::LookAtRotation(centre, target, up);
    // Roll by up to a degree: real mounts are never level.
    R = Eigen::AngleAxisd(u(rng) * kPi / 180.0, Vector3d::UnitZ()).toRotationMatrix() * R;
    c.R = R;
    c.t = -R * centre;
    c.Check();
    rig.cameras.push_back(c);
  }
  return rig;
}

// Per-camera data computed once: the rasterizer (undistortion map), the
// unshadowed background radiance, and the floor point seen at each pixel.
struct SyntheticStudio::CameraCache {
  explicit CameraCache(const core::Camera& camera) : rasterizer(camera) {}
  render::Rasterizer rasterizer;
  cv::Mat background;  // CV_32FC3 radiance (BGR), before gain and noise
  cv::Mat floor_xy;    // CV_32FC2 world XY of the floor point, NaN elsewhere
};

SyntheticStudio::SyntheticStudio(const SynthOptions& options) : options_(options) {
  options_.Check();
  const PresetSpec spec = Spec(options_.preset);
  if (options_.board.square == 0) options_.board = spec.board;
  if (options_.calibration_frames < 0)
    options_.calibration_frames = spec.calibration_frames;
  rig_ = MakeStudioRig(options_.preset, options_.seed);
  cache_.resize(rig_.cameras.size());
  tbb::parallel_for(0, rig_.size(), [&](int i) {
    const core::Camera& camera = rig_.cameras[i];
    auto cache = std::make_unique<CameraCache>(camera);
    cache->background.create(camera.height, camera.width, CV_32FC3);
    cache->floor_xy.create(camera.height, camera.width, CV_32FC2);
    const Vector3d centre = camera.CentreInWorld();
    const Eigen::Matrix3d world_from_cam = camera.R.transpose();
    const cv::Mat& map = cache->rasterizer.undistorted_map();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const cv::Vec2f u = map.at<cv::Vec2f>(y, x);
        const Vector3d dir = (world_from_cam * Vector3d(u[0], u[1], 1.0)).normalized();
        Vector3d p, n;
        HitRoom(centre, dir, &p, &n);
        cache->background.at<cv::Vec3f>(y, x) =
            ToBgr(RoomAlbedo(p, n) * Irradiance(p, n));
        cache->floor_xy.at<cv::Vec2f>(y, x) =
            n.z() > 0.5 ? cv::Vec2f(float(p.x()), float(p.y())) : cv::Vec2f(nan, nan);
      }
    }
    cache_[i] = std::move(cache);
  });
  // Calibration poses, as an operator shows the board round the ring, one
  // showing per pair of neighbouring ring cameras and two per round for the
  // top camera with a ring camera. Each showing puts the board into one
  // region of one camera's image (the eight along the border, where the
  // wide-angle lens distorts most, and the centre, in turn), 1.2-1.6 m from
  // it (1.0-1.5 m from the top camera), tilted 30-45 degrees from facing it
  // about a random axis: the tilt is what pins the focal length and the
  // principal point in Zhang's method, and a principal point error turns
  // into a rotation error of the camera. The operator checks on the monitors
  // that both cameras see the whole board, so pairs share views and the
  // camera graph is connected; other cameras see it steeply, from the back,
  // or not at all. Last, the board lies on the floor at the origin.
  std::mt19937_64 rng(Key(options_.seed, 0x626f));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const capture::BoardSpec& board = options_.board;
  const int ring = rig_.size() - 1;  // the last camera is the top one
  const int showings = ring + 2;
  // Image regions in units of the half image size; the border first.
  static constexpr double kRegions[9][2] = {{-1, -1}, {1, 1},  {1, -1}, {-1, 1}, {0, -1},
                                            {0, 1},   {-1, 0}, {1, 0},  {0, 0}};
  constexpr int kTries = 200;
  // The detector needs the face within ~53 degrees of the line of sight at
  // the small preset (measured: 90% found at cos > 0.6, 50% at 0.5-0.6).
  constexpr double kMinCos = 0.6, kMarginPx = 10;
  for (int i = 0; i + 1 < options_.calibration_frames; ++i) {
    const int slot = i % showings, round = i / showings;
    const bool top = slot >= ring;
    // The pair's cameras take turns at having the board placed in their image.
    const int primary = top ? ring : (slot + round % 2) % ring;
    const int partner = top ? (5 * i + 3) % ring : (slot + 1 - round % 2) % ring;
    const core::Camera& cam = rig_.cameras[primary];
    const int first_region = (5 * round + 2 * slot) % 9;
    BoardPose pose, fallback;
    bool placed = false, has_fallback = false;
    for (int k = 0; k < kTries && !placed; ++k) {
      const double* region = kRegions[(first_region + k / 10) % 9];
      const double distance = top ? 1.25 + 0.25 * u(rng) : 1.4 + 0.2 * u(rng);
      const double tilt = (37.5 + 7.5 * u(rng)) * kPi / 180.0;
      const double tilt_axis = kPi * u(rng), roll = 0.4 * u(rng);
      const double reach = 0.675 + 0.325 * u(rng);  // of the way to the border
      const Vector2d pixel(
          cam.cx() + reach * (region[0] + 0.2 * u(rng)) * 0.5 * cam.width,
          cam.cy() + reach * (region[1] + 0.2 * u(rng)) * 0.5 * cam.height);
      const std::optional<Vector2d> ray_cam = cam.PixelToUndistorted(pixel);
      if (!ray_cam) continue;
      const Vector3d ray =
          (cam.R.transpose() * Vector3d(ray_cam->x(), ray_cam->y(), 1.0)).normalized();
      BoardPose candidate;
      candidate.t = cam.CentreInWorld() + distance * ray;
      if (candidate.t.z() < 0.4 || candidate.t.z() > 2.4) continue;  // held by hand
      // Tilt the facing direction (-ray) about an axis in the board's plane.
      Vector3d across = ray.cross(Vector3d::UnitZ());
      if (across.norm() < 0.1) across = Vector3d::UnitX();
      across.normalize();
      const Vector3d axis =
          std::cos(tilt_axis) * across + std::sin(tilt_axis) * ray.cross(across);
      candidate.R =
          FacingRotation((Eigen::AngleAxisd(tilt, axis) * -ray).normalized(), roll);
      if (!SeesWholeBoard(cam, candidate, board, kMarginPx, kMinCos)) continue;
      if (SeesWholeBoard(rig_.cameras[partner], candidate, board, kMarginPx, kMinCos)) {
        pose = candidate;
        placed = true;
      } else if (!has_fallback) {
        fallback = candidate;
        has_fallback = true;
      }
    }
    if (!placed && has_fallback) {
      pose = fallback;     // the partner misses this one (small rigs, big boards)
    } else if (!placed) {  // face-on at the image centre, a last resort
      const Vector3d axis = cam.R.transpose() * Vector3d::UnitZ();
      pose.t = cam.CentreInWorld() + 1.4 * axis;
      pose.R = FacingRotation(-axis, 0.0);
    }
    board_poses_.push_back(pose);
  }
  if (options_.calibration_frames > 0) {
    BoardPose floor;
    floor.on_floor = true;
    floor.t = Vector3d(0, 0, 0.002);  // printed on a 2 mm plate
    board_poses_.push_back(floor);
  }
}

SyntheticStudio::~SyntheticStudio() = default;

Actor SyntheticStudio::ActorAt(int frame) const {
  ActorOptions actor_options;
  actor_options.mesh_voxel_m = options_.mesh_voxel_m > 0
                                   ? options_.mesh_voxel_m
                                   : Spec(options_.preset).mesh_voxel;
  return Actor(options_.motion, frame / fps(), actor_options);
}

cv::Mat SyntheticStudio::Finish(int camera, const cv::Mat& radiance,
                                const cv::Vec3f& gain, uint64_t noise_key) const {
  (void)camera;
  // A slight optical blur (real lenses are not perfectly sharp; it also mixes
  // colours across the silhouette like a real sensor's pixel footprint). The
  // buffer is kept per thread: a fresh 1.5-24 MB one page-faults in on every
  // image (measured: ~7% of rendering a calibration sequence).
  thread_local cv::Mat blurred;
  cv::GaussianBlur(radiance, blurred, cv::Size(3, 3), 0.55);
  cv::Mat out(radiance.size(), CV_8UC3);
  const std::vector<float>& gauss = GaussianTable();
  uint64_t state = noise_key | 1;
  const cv::Vec3f scale = gain * float(kExposure);
  const float sigma = float(options_.noise_sigma);
  for (int y = 0; y < out.rows; ++y) {
    const cv::Vec3f* in = blurred.ptr<cv::Vec3f>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < out.cols; ++x) {
      for (int k = 0; k < 3; ++k) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        const float v = in[x][k] * scale[k] + sigma * gauss[state & 0xffff];
        o[x][k] = cv::saturate_cast<uint8_t>(v);
      }
    }
  }
  return out;
}

cv::Mat SyntheticStudio::RenderBackground(int camera, int index) const {
  S4D_CHECK(camera >= 0 && camera < num_cameras(), "camera {} out of range", camera);
  return Finish(camera, cache_[camera]->background, cv::Vec3f::all(1.0f),
                Key(options_.seed, 0x6267, camera, index));
}

cv::Mat SyntheticStudio::RenderCalibration(int camera, int index) const {
  S4D_CHECK(index >= 0 && index < static_cast<int>(board_poses_.size()),
            "board pose {} out of range", index);
  const core::Camera& cam = rig_.cameras[camera];
  const CameraCache& cache = *cache_[camera];
  const BoardPose& pose = board_poses_[index];
  const capture::BoardSpec& board = options_.board;
  // The plate: the chessboard's (cols+1) x (rows+1) squares plus a white
  // border of one square.
  const double half_w = 0.5 * (board.cols + 3) * board.square;
  const double half_h = 0.5 * (board.rows + 3) * board.square;
  // Pixel bounding box of the plate (its corners, edges sampled for distortion).
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  bool any = false;
  for (int s = 0; s <= 64; ++s) {
    const double f = s / 64.0;
    for (const Vector2d& local : {Vector2d(-half_w + 2 * half_w * f, -half_h),
                                  Vector2d(-half_w + 2 * half_w * f, half_h),
                                  Vector2d(-half_w, -half_h + 2 * half_h * f),
                                  Vector2d(half_w, -half_h + 2 * half_h * f)}) {
      Vector2d pixel;
      if (!cam.Project(pose.R * Vector3d(local.x(), local.y(), 0) + pose.t, &pixel))
        continue;
      any = true;
      x0 = std::min(x0, pixel.x()), y0 = std::min(y0, pixel.y());
      x1 = std::max(x1, pixel.x()), y1 = std::max(y1, pixel.y());
    }
  }
  const double gain = 1.0;
  const uint64_t noise_key = Key(options_.seed, 0x6362, camera, index);
  // Most cameras do not see a handheld board at all: the empty room.
  if (!any || x1 < -2 || y1 < -2 || x0 > cam.width + 1 || y0 > cam.height + 1)
    return Finish(camera, cache.background, cv::Vec3f::all(float(gain)), noise_key);
  const int px0 = std::max(0, int(std::floor(x0)) - 2),
            py0 = std::max(0, int(std::floor(y0)) - 2);
  const int px1 = std::min(cam.width - 1, int(std::ceil(x1)) + 2);
  const int py1 = std::min(cam.height - 1, int(std::ceil(y1)) + 2);
  // Kept per thread like Finish's buffer, for the same page faults (~6%).
  thread_local cv::Mat radiance;
  cache.background.copyTo(radiance);
  const Vector3d centre = cam.CentreInWorld();
  const Eigen::Matrix3d world_from_cam = cam.R.transpose();
  const Vector3d normal = pose.R.col(2);
  const cv::Mat& map = cache.rasterizer.undistorted_map();
  const double front_light = Irradiance(pose.t, normal);
  const double back_light = Irradiance(pose.t, -normal);
  // Board coordinates seen at undistorted normalised (u, v); false when the
  // ray misses the board plane. *back is set when the plate's back is seen.
  auto board_point = [&](double u, double v, Vector2d* local, bool* back) {
    const Vector3d dir = world_from_cam * Vector3d(u, v, 1.0);
    const double denom = normal.dot(dir);
    if (std::abs(denom) < 1e-12) return false;
    const double s = normal.dot(pose.t - centre) / denom;
    if (s <= 0) return false;
    *local = (pose.R.transpose() * (centre + s * dir - pose.t)).head<2>();
    *back = denom > 0;
    return true;
  };
  // Radiance of the board at a point (plate coordinates), or -1 off the plate.
  auto board_radiance = [&](const Vector2d& local, bool back) {
    if (std::abs(local.x()) > half_w || std::abs(local.y()) > half_h) return -1.0;
    if (back) return 0.45 * back_light;
    // Square i along x spans [(i - (cols+1)/2) sq, (i + 1 - (cols+1)/2) sq).
    const int i = int(std::floor(local.x() / board.square + 0.5 * (board.cols + 1)));
    const int j = int(std::floor(local.y() / board.square + 0.5 * (board.rows + 1)));
    const bool inside = i >= 0 && i <= board.cols && j >= 0 && j <= board.rows;
    return ((inside && (i + j) % 2 == 0) ? 0.04 : 0.88) * front_light;
  };
  // Square edges lie at (i - (cols+1)/2) squares from the centre: on integer
  // multiples of the square for odd cols (rows), half-way for even ones.
  const Vector2d grid_shift(0.5 * ((board.cols + 1) % 2) * board.square,
                            0.5 * ((board.rows + 1) % 2) * board.square);
  // Does the box [lo, hi] in plate coordinates cross a square edge or the
  // plate border? If not, one sample gives the whole pixel's colour.
  auto crosses_edge = [&](const Vector2d& lo, const Vector2d& hi) {
    for (int k = 0; k < 2; ++k) {
      const double half = k == 0 ? half_w : half_h;
      if ((lo[k] < -half && hi[k] > -half) || (lo[k] < half && hi[k] > half)) return true;
      if (std::floor((lo[k] + grid_shift[k]) / board.square) !=
          std::floor((hi[k] + grid_shift[k]) / board.square)) {
        return true;
      }
    }
    return false;
  };
  // Plate coordinates at the pixel centres of whole rows of the box and one
  // pixel beyond: a pixel's footprint needs its right and lower neighbours,
  // so each centre is mapped once instead of three times (~25% of rendering
  // a calibration sequence). Rows y - 1, y, y + 1 fall in distinct slots.
  struct PlatePoint {
    Vector2d local;
    bool ok = false, back = false;
  };
  const int row_x1 = std::min(cam.width - 1, px1 + 1);
  std::array<std::vector<PlatePoint>, 3> rows;
  std::array<int, 3> row_index = {-1, -1, -1};
  auto plate_row = [&](int y) -> const std::vector<PlatePoint>& {
    const int slot = y % 3;
    if (row_index[slot] != y) {
      rows[slot].resize(row_x1 - px0 + 1);
      for (int x = px0; x <= row_x1; ++x) {
        const cv::Vec2f m = map.at<cv::Vec2f>(y, x);
        PlatePoint& p = rows[slot][x - px0];
        p.ok = board_point(m[0], m[1], &p.local, &p.back);
      }
      row_index[slot] = y;
    }
    return rows[slot];
  };
  // The point at (x, y) of a computed row, or mapped afresh left of the box
  // (the left neighbour stands in for the right one on the last column).
  auto plate_at = [&](const std::vector<PlatePoint>& row, int x, int y) {
    if (x >= px0) return row[x - px0];
    const cv::Vec2f m = map.at<cv::Vec2f>(y, x);
    PlatePoint p;
    p.ok = board_point(m[0], m[1], &p.local, &p.back);
    return p;
  };
  constexpr int kSub = 5;  // 5x5 samples on pixels that straddle an edge
  for (int y = py0; y <= py1; ++y) {
    const int yn = y + 1 < cam.height ? y + 1 : y - 1;
    const std::vector<PlatePoint>& here = plate_row(y);
    const std::vector<PlatePoint>& below = plate_row(yn);
    for (int x = px0; x <= px1; ++x) {
      const cv::Vec2f m = map.at<cv::Vec2f>(y, x);
      if (!std::isfinite(m[0])) continue;
      // Footprint of the pixel on the plate, from the neighbours' centres.
      const int xn = x + 1 < cam.width ? x + 1 : x - 1;
      const PlatePoint& p = here[x - px0];
      const PlatePoint px = plate_at(here, xn, y), py = plate_at(below, x, yn);
      if (!p.ok || !px.ok || !py.ok) continue;
      const Vector2d& c = p.local;
      const bool back = p.back;
      const Vector2d reach =
          0.75 * ((px.local - c).cwiseAbs() + (py.local - c).cwiseAbs());
      double value = 0;
      double weight = 0;
      if (!crosses_edge(c - reach, c + reach)) {
        value = board_radiance(c, back);
        if (value < 0) continue;
        weight = 1.0;
      } else {
        // Plate coordinates are affine in the sub-pixel offset over one pixel
        // (lens and perspective bend them on a scale of hundreds of pixels;
        // the error is ~1e-3 px), so the neighbours' centres give them.
        const Vector2d dx = (xn > x ? 1.0 : -1.0) * (px.local - c);
        const Vector2d dy = (yn > y ? 1.0 : -1.0) * (py.local - c);
        int hits = 0;
        for (int sy = 0; sy < kSub; ++sy) {
          const Vector2d row = c + ((sy + 0.5) / kSub - 0.5) * dy;
          for (int sx = 0; sx < kSub; ++sx) {
            const double r = board_radiance(row + ((sx + 0.5) / kSub - 0.5) * dx, back);
            if (r < 0) continue;
            value += r;
            ++hits;
          }
        }
        if (hits == 0) continue;
        value /= hits;
        weight = double(hits) / (kSub * kSub);
      }
      cv::Vec3f& out = radiance.at<cv::Vec3f>(y, x);
      out = out * float(1 - weight) + cv::Vec3f::all(float(weight * value));
    }
  }
  return Finish(camera, radiance, cv::Vec3f::all(float(gain)), noise_key);
}

FrameImages SyntheticStudio::RenderFrame(int frame) const {
  S4D_CHECK(frame >= 0, "frame must be >= 0");
  FrameImages out;
  const Actor actor = ActorAt(frame);
  out.mesh = actor.BuildMesh();
  const Eigen::AlignedBox3d bounds = actor.Bounds();

  // Soft floor shadows, one map per light: the actor's silhouette seen from
  // the light by a pinhole camera looking down, blurred for the penumbra of
  // an area light. A floor point is shadowed by the blurred coverage at its
  // projection.
  struct ShadowMap {
    core::Camera camera;
    cv::Mat coverage;  // CV_32F in [0, 1]
  };
  std::vector<ShadowMap> shadows;
  for (const Light& light : Lights()) {
    ShadowMap map;
    core::Camera& c = map.camera;
    c.name = "light";
    c.width = c.height = 256;
    const Vector3d target(bounds.center().x(), bounds.center().y(), 0.0);
    c.R = core::LookAtRotation(light.position, target, Vector3d::UnitY());
    c.t = -c.R * light.position;
    // Focal length so that the actor's bounding box fits with a margin.
    double extent = 1e-3;
    for (int k = 0; k < 8; ++k) {
      const Vector3d p_cam =
          c.R * bounds.corner(Eigen::AlignedBox3d::CornerType(k)) + c.t;
      extent = std::max(
          {extent, std::abs(p_cam.x() / p_cam.z()), std::abs(p_cam.y() / p_cam.z())});
    }
    const double f = 0.45 * c.width / extent;
    c.K << f, 0, (c.width - 1) / 2.0, 0, f, (c.height - 1) / 2.0, 0, 0, 1;
    const render::Rasterizer rasterizer(c);
    render::RenderOptions options;
    options.shade = false;
    options.parallel = false;
    cv::Mat mask;
    rasterizer.Render(out.mesh, options).Mask().convertTo(mask, CV_32F, 1.0 / 255.0);
    // Penumbra: an area light of ~15 cm radius 3 m up, an actor ~1 m up:
    // a few centimetres on the floor, a few pixels of this map.
    cv::GaussianBlur(mask, map.coverage, cv::Size(0, 0), 2.5);
    shadows.push_back(std::move(map));
  }
  const double strength = options_.shadow_strength;
  // The shadows' footprint on the floor (world XY), to skip far pixels.
  const Eigen::AlignedBox2d footprint(bounds.min().head<2>() - Vector2d(2.5, 2.5),
                                      bounds.max().head<2>() + Vector2d(2.5, 2.5));

  const double flicker =
      options_.flicker *
      (std::sin(2 * kPi * frame * 0.37) + 0.5 * std::sin(2 * kPi * frame * 1.13 + 1.0));
  const double gain = options_.take_gain * (1.0 + flicker);
  out.images.resize(num_cameras());
  out.masks.resize(num_cameras());
  for (int cam = 0; cam < num_cameras(); ++cam) {
    const CameraCache& cache = *cache_[cam];
    cv::Mat radiance = cache.background.clone();
    // Shadows on the floor pixels.
    for (int y = 0; y < radiance.rows; ++y) {
      const cv::Vec2f* xy = cache.floor_xy.ptr<cv::Vec2f>(y);
      cv::Vec3f* r = radiance.ptr<cv::Vec3f>(y);
      for (int x = 0; x < radiance.cols; ++x) {
        if (!std::isfinite(xy[x][0])) continue;
        const Vector2d floor_point(xy[x][0], xy[x][1]);
        if (!footprint.contains(floor_point)) continue;
        const Vector3d p(floor_point.x(), floor_point.y(), 0.0);
        double lost = 0;
        for (size_t l = 0; l < shadows.size(); ++l) {
          Vector2d pixel;
          if (!shadows[l].camera.Project(p, &pixel)) continue;
          const int sx = int(std::lround(pixel.x())), sy = int(std::lround(pixel.y()));
          if (sx < 0 || sy < 0 || sx >= 256 || sy >= 256) continue;
          const float coverage = shadows[l].coverage.at<float>(sy, sx);
          if (coverage <= 0) continue;
          lost += coverage * LightTerm(Lights()[l], p, Vector3d::UnitZ());
        }
        if (lost <= 0) continue;
        const double e = Irradiance(p, Vector3d::UnitZ());
        r[x] *= float(1.0 - strength * lost / e);
      }
    }
    // The actor: rasterized ids, then our own shading from the truth albedo.
    render::RenderOptions options;
    options.shade = false;
    options.parallel = false;
    const render::RenderResult rendered = cache.rasterizer.Render(out.mesh, options);
    for (int y = 0; y < radiance.rows; ++y) {
      const int32_t* ids = rendered.triangle_id.ptr<int32_t>(y);
      cv::Vec3f* r = radiance.ptr<cv::Vec3f>(y);
      for (int x = 0; x < radiance.cols; ++x) {
        const int id = ids[x];
        if (id < 0) continue;
        const Eigen::Vector3i& tri = out.mesh.triangles[id];
        const Eigen::Vector3f b = cache.rasterizer.Barycentrics(out.mesh, id, x, y);
        const Vector3f albedo = b[0] * out.mesh.colors[tri[0]] +
                                b[1] * out.mesh.colors[tri[1]] +
                                b[2] * out.mesh.colors[tri[2]];
        const Vector3f n =
            (b[0] * out.mesh.normals[tri[0]] + b[1] * out.mesh.normals[tri[1]] +
             b[2] * out.mesh.normals[tri[2]])
                .normalized();
        const Vector3f p = b[0] * out.mesh.positions[tri[0]] +
                           b[1] * out.mesh.positions[tri[1]] +
                           b[2] * out.mesh.positions[tri[2]];
        const double e = Irradiance(p.cast<double>(), n.cast<double>());
        r[x] = ToBgr(albedo.cast<double>() * e);
      }
    }
    out.masks[cam] = rendered.Mask();
    cv::Vec3f gains = cv::Vec3f::all(float(gain));
    if (options_.auto_exposure) {
      // Steps, not drifts: what a camera's exposure control does when the
      // scene's brightness changes (an actor walking in), out of phase
      // across cameras so that every frame has all three levels somewhere.
      constexpr double kExposureSteps[3] = {1.0, 1.2, 0.8};
      const double exposure = kExposureSteps[(frame / 2 + cam) % 3];
      const double balance = 0.06 * ((frame / 2 + 2 * cam) % 3 - 1);  // -6%, 0, +6%
      gains = cv::Vec3f(float(gain * exposure * (1 - balance)), float(gain * exposure),
                        float(gain * exposure * (1 + balance)));
    }
    out.images[cam] =
        Finish(cam, radiance, gains, Key(options_.seed, 0x6672, cam, frame));
  }
  return out;
}

void CheckCaptureOutput(const fs::path& out_dir) {
  if (fs::exists(out_dir)) {
    if (!fs::is_directory(out_dir) || !fs::exists(out_dir / "capture.json")) {
      ThrowInputError(
          "{}: exists and is not a capture folder; choose a new --out or remove it",
          out_dir.string());
    }
  }
}

void SyntheticStudio::WriteCapture(const fs::path& out_dir) const {
  CheckCaptureOutput(out_dir);
  const fs::path parent =
      out_dir.has_parent_path() ? out_dir.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(parent, ec);
  const fs::path temporary =
      parent / fmt::format(".{}.partial-{}", out_dir.filename().string(), getpid());
  fs::remove_all(temporary, ec);
  try {
    std::vector<std::string> names;
    for (const auto& c : rig_.cameras) names.push_back(c.name);
    const bool bayer = options_.format == ImageFormat::kBayerPng;
    const char* ext = options_.format == ImageFormat::kJpeg ? ".jpg" : ".png";
    // Noisy camera images have no long repeats for LZ77 to find: Huffman
    // coding alone is both faster (~25%) and smaller (~17%) than zlib level 1
    // on them (measured on studio-preset frames). Masks are the opposite.
    const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 1,
                                         cv::IMWRITE_PNG_STRATEGY,
                                         cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY};
    const std::vector<int> mask_params = {cv::IMWRITE_PNG_COMPRESSION, 1};
    auto write_image = [&](const fs::path& path, const cv::Mat& bgr) {
      const cv::Mat stored = bayer ? capture::MosaicRggb(bgr) : bgr;
      std::vector<int> params = png_params;
      if (options_.format == ImageFormat::kJpeg) params = {cv::IMWRITE_JPEG_QUALITY, 92};
      std::vector<uint8_t> bytes;
      if (!cv::imencode(ext, stored, bytes, params)) {
        ThrowInputError("{}: cannot encode image", path.string());
      }
      core::WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()));
    };
    // The capture volume: the walking circle (0.8 m) plus an arm's reach,
    // floor to raised hands.
    const capture::CaptureVolume volume{{-1.5, -1.5, 0.0}, {1.5, 1.5, 2.3}};
    capture::WriteCaptureJson(temporary, names, fps(), options_.board,
                              bayer ? capture::Bayer::kRGGB : capture::Bayer::kNone,
                              volume);
    core::WriteCalibJson(rig_, temporary / "truth" / "calib.json");
    nlohmann::json boards = nlohmann::json::array();
    for (size_t i = 0; i < board_poses_.size(); ++i) {
      const BoardPose& p = board_poses_[i];
      nlohmann::json r = nlohmann::json::array();
      for (int row = 0; row < 3; ++row)
        r.push_back({p.R(row, 0), p.R(row, 1), p.R(row, 2)});
      boards.push_back({{"index", i},
                        {"R_world_from_board", r},
                        {"t_world_from_board", {p.t.x(), p.t.y(), p.t.z()}},
                        {"on_floor", p.on_floor}});
    }
    core::WriteFileAtomic(temporary / "truth" / "boards.json",
                          nlohmann::json({{"board",
                                           {{"cols", options_.board.cols},
                                            {"rows", options_.board.rows},
                                            {"square", options_.board.square}}},
                                          {"poses", boards}})
                                  .dump(2) +
                              "\n");
    const int total =
        options_.background_frames + int(board_poses_.size()) + options_.frames;
    core::Progress progress("synth", total, "frames");
    tbb::parallel_for(0, options_.background_frames, [&](int b) {
      for (int c = 0; c < num_cameras(); ++c) {
        write_image(temporary / "background" / names[c] / fmt::format("{:06d}{}", b, ext),
                    RenderBackground(c, b));
      }
      progress.Tick();
    });
    tbb::parallel_for(0, int(board_poses_.size()), [&](int i) {
      for (int c = 0; c < num_cameras(); ++c) {
        write_image(
            temporary / "calibration" / names[c] / fmt::format("{:06d}{}", i, ext),
            RenderCalibration(c, i));
      }
      progress.Tick();
    });
    tbb::parallel_for(0, options_.frames, [&](int f) {
      const FrameImages images = RenderFrame(f);
      for (int c = 0; c < num_cameras(); ++c) {
        write_image(temporary / "frames" / names[c] / fmt::format("{:06d}{}", f, ext),
                    images.images[c]);
        std::vector<uint8_t> bytes;
        cv::imencode(".png", images.masks[c], bytes, mask_params);
        core::WriteFileAtomic(
            temporary / "truth" / "masks" / names[c] / fmt::format("{:06d}.png", f),
            std::string(bytes.begin(), bytes.end()));
      }
      mesh::WritePly(temporary / "truth" / "meshes" / fmt::format("{:06d}.ply", f),
                     images.mesh);
      progress.Tick();
    });
    if (options_.format == ImageFormat::kMp4) {
      // One video per camera from the PNGs just written, which then go.
      for (int c = 0; c < num_cameras(); ++c) {
        const fs::path folder = temporary / "frames" / names[c];
        std::vector<fs::path> images;
        for (int f = 0; f < options_.frames; ++f)
          images.push_back(folder / fmt::format("{:06d}.png", f));
        capture::WriteVideo(temporary / "frames" / (names[c] + ".mp4"), images, fps());
        fs::remove_all(folder);
      }
    }
    progress.Finish();
    if (fs::exists(out_dir)) fs::remove_all(out_dir);
    fs::rename(temporary, out_dir);
  } catch (...) {
    fs::remove_all(temporary, ec);
    throw;
  }
}

}  // namespace studio4d::synth
