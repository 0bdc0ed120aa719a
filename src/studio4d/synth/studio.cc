// The synthetic studio: rig presets, room and lights, shadows, chessboard,
// sensor model, and the streaming capture writer.
#include "studio4d/synth/studio.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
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

// Preset geometry.
struct PresetSpec {
  int width, height;
  double focal;
  int ring_cameras;
  bool top_camera;
  double mesh_voxel;
};
PresetSpec Spec(Preset preset) {
  switch (preset) {
    case Preset::kTiny:
      return {320, 240, 1000.0 * 320 / 1624, 4, true, 0.02};
    case Preset::kSmall:
      return {406, 309, 1000.0 * 406 / 1624, 12, true, 0.012};
    case Preset::kStudio:
      return {1624, 1236, 1000.0, 12, true, 0.008};
  }
  return {406, 309, 250.0, 12, true, 0.012};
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
  ThrowInputError("unknown image format '{}'; use png, jpg or bayer", name);
}

void SynthOptions::Check() const {
  S4D_CHECK(frames >= 1, "SynthOptions::frames must be >= 1, got {}", frames);
  S4D_CHECK(calibration_frames >= 0, "SynthOptions::calibration_frames must be >= 0");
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
  S4D_CHECK(board.cols >= 3 && board.rows >= 3 && board.square > 0,
            "SynthOptions::board needs cols, rows >= 3 and square > 0");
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
  // Calibration poses: the operator walks the board around the volume and
  // shows it to each pair of neighbouring ring cameras in turn (1.05-1.35 m
  // in front of them), and twice per round to the top camera together with
  // one ring camera (under the top camera, tipped towards the ring camera).
  // Tilts are random up to ~23 degrees (~9 for the top camera's) about two
  // axes. Pairs share the view, so the
  // camera graph is connected; other cameras see the board obliquely, its
  // back, or nothing. Last, the board lies on the floor at the origin.
  std::mt19937_64 rng(Key(options_.seed, 0x626f));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int ring = rig_.size() - 1;  // the last camera is the top one
  for (int i = 0; i + 1 < options_.calibration_frames; ++i) {
    const int slot = i % (ring + 2);
    BoardPose pose;
    Vector3d facing0;
    if (slot < ring) {
      const Vector3d eye = 0.5 * (rig_.cameras[slot].CentreInWorld() +
                                  rig_.cameras[(slot + 1) % ring].CentreInWorld());
      const Vector3d inward = (Vector3d(0, 0, 1.1) - eye).normalized();
      pose.t = eye + (1.2 + 0.15 * u(rng)) * inward +
               Vector3d(0.15 * u(rng), 0.15 * u(rng), 0.15 * u(rng));
      pose.t.z() = std::clamp(pose.t.z(), 0.5, 2.3);
      facing0 = (eye - pose.t).normalized();
    } else {
      // Under the top camera, tipped ~35 degrees towards a ring camera: the
      // top camera sees it ~35 degrees off axis, the ring camera ~40.
      const Vector3d partner = rig_.cameras[(5 * i + 3) % ring].CentreInWorld();
      const Vector3d towards = Vector3d(partner.x(), partner.y(), 0.0).normalized();
      pose.t = 0.2 * towards + Vector3d(0.1 * u(rng), 0.1 * u(rng), 1.45 + 0.1 * u(rng));
      facing0 =
          (std::cos(0.61) * Vector3d::UnitZ() + std::sin(0.61) * towards).normalized();
    }
    // The printed face looks back at the cameras, tilted about two axes.
    const Vector3d side = facing0.cross(Vector3d::UnitZ()).norm() > 0.1
                              ? facing0.cross(Vector3d::UnitZ()).normalized()
                              : Vector3d::UnitX();
    const double tilt = slot < ring ? 0.4 : 0.15;
    const Vector3d facing = (Eigen::AngleAxisd(tilt * u(rng), Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(tilt * u(rng), side) * facing0)
                                .normalized();
    const Vector3d reference =
        std::abs(facing.z()) > 0.9 ? Vector3d::UnitY() : Vector3d::UnitZ();
    const Vector3d x_axis = reference.cross(facing).normalized();
    const Vector3d y_axis = facing.cross(x_axis);
    Eigen::Matrix3d R;
    R.col(0) = x_axis;
    R.col(1) = y_axis;
    R.col(2) = facing;
    pose.R = R * Eigen::AngleAxisd(0.4 * u(rng), Vector3d::UnitZ()).toRotationMatrix();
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

cv::Mat SyntheticStudio::Finish(int camera, const cv::Mat& radiance, double gain,
                                uint64_t noise_key) const {
  (void)camera;
  // A slight optical blur (real lenses are not perfectly sharp; it also mixes
  // colours across the silhouette like a real sensor's pixel footprint).
  cv::Mat blurred;
  cv::GaussianBlur(radiance, blurred, cv::Size(3, 3), 0.55);
  cv::Mat out(radiance.size(), CV_8UC3);
  const std::vector<float>& gauss = GaussianTable();
  uint64_t state = noise_key | 1;
  const float scale = float(kExposure * gain), sigma = float(options_.noise_sigma);
  for (int y = 0; y < out.rows; ++y) {
    const cv::Vec3f* in = blurred.ptr<cv::Vec3f>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < out.cols; ++x) {
      for (int k = 0; k < 3; ++k) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        const float v = in[x][k] * scale + sigma * gauss[state & 0xffff];
        o[x][k] = cv::saturate_cast<uint8_t>(v);
      }
    }
  }
  return out;
}

cv::Mat SyntheticStudio::RenderBackground(int camera, int index) const {
  S4D_CHECK(camera >= 0 && camera < num_cameras(), "camera {} out of range", camera);
  return Finish(camera, cache_[camera]->background, 1.0,
                Key(options_.seed, 0x6267, camera, index));
}

cv::Mat SyntheticStudio::RenderCalibration(int camera, int index) const {
  S4D_CHECK(index >= 0 && index < static_cast<int>(board_poses_.size()),
            "board pose {} out of range", index);
  const core::Camera& cam = rig_.cameras[camera];
  const CameraCache& cache = *cache_[camera];
  const BoardPose& pose = board_poses_[index];
  const capture::BoardSpec& board = options_.board;
  cv::Mat radiance = cache.background.clone();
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
  if (!any)
    return Finish(camera, radiance, gain, Key(options_.seed, 0x6362, camera, index));
  const int px0 = std::max(0, int(std::floor(x0)) - 2),
            py0 = std::max(0, int(std::floor(y0)) - 2);
  const int px1 = std::min(cam.width - 1, int(std::ceil(x1)) + 2);
  const int py1 = std::min(cam.height - 1, int(std::ceil(y1)) + 2);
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
  constexpr int kSub = 5;  // 5x5 samples on pixels that straddle an edge
  for (int y = py0; y <= py1; ++y) {
    for (int x = px0; x <= px1; ++x) {
      const cv::Vec2f m = map.at<cv::Vec2f>(y, x);
      if (!std::isfinite(m[0])) continue;
      // Footprint of the pixel on the plate, from the neighbours' centres.
      const int xn = x + 1 < cam.width ? x + 1 : x - 1,
                yn = y + 1 < cam.height ? y + 1 : y - 1;
      const cv::Vec2f mx = map.at<cv::Vec2f>(y, xn), my = map.at<cv::Vec2f>(yn, x);
      Vector2d c, cx, cy;
      bool back = false, back_x = false, back_y = false;
      if (!board_point(m[0], m[1], &c, &back) ||
          !board_point(mx[0], mx[1], &cx, &back_x) ||
          !board_point(my[0], my[1], &cy, &back_y)) {
        continue;
      }
      const Vector2d reach = 0.75 * ((cx - c).cwiseAbs() + (cy - c).cwiseAbs());
      double value = 0;
      double weight = 0;
      if (!crosses_edge(c - reach, c + reach)) {
        value = board_radiance(c, back);
        if (value < 0) continue;
        weight = 1.0;
      } else {
        int hits = 0;
        for (int sy = 0; sy < kSub; ++sy) {
          for (int sx = 0; sx < kSub; ++sx) {
            // Sub-pixel position; undistorted coordinates bilinear from the
            // map (it is smooth: the interpolation error is ~1e-4 px).
            const double fx = x + (sx + 0.5) / kSub - 0.5,
                         fy = y + (sy + 0.5) / kSub - 0.5;
            const int ix = std::clamp(int(std::floor(fx)), 0, cam.width - 2);
            const int iy = std::clamp(int(std::floor(fy)), 0, cam.height - 2);
            const double ax = fx - ix, ay = fy - iy;
            const cv::Vec2f m00 = map.at<cv::Vec2f>(iy, ix),
                            m01 = map.at<cv::Vec2f>(iy, ix + 1);
            const cv::Vec2f m10 = map.at<cv::Vec2f>(iy + 1, ix);
            const cv::Vec2f m11 = map.at<cv::Vec2f>(iy + 1, ix + 1);
            const double un = (1 - ay) * ((1 - ax) * m00[0] + ax * m01[0]) +
                              ay * ((1 - ax) * m10[0] + ax * m11[0]);
            const double vn = (1 - ay) * ((1 - ax) * m00[1] + ax * m01[1]) +
                              ay * ((1 - ax) * m10[1] + ax * m11[1]);
            Vector2d local;
            bool sample_back = false;
            if (!board_point(un, vn, &local, &sample_back)) continue;
            const double r = board_radiance(local, sample_back);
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
  return Finish(camera, radiance, gain, Key(options_.seed, 0x6362, camera, index));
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
    out.images[cam] = Finish(cam, radiance, gain, Key(options_.seed, 0x6672, cam, frame));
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
    progress.Finish();
    if (fs::exists(out_dir)) fs::remove_all(out_dir);
    fs::rename(temporary, out_dir);
  } catch (...) {
    fs::remove_all(temporary, ec);
    throw;
  }
}

}  // namespace studio4d::synth
