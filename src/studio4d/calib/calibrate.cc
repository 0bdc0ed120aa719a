// Rig calibration: detection, per-camera intrinsics, camera graph, world
// frame, bundle adjustment (see calibrate.h).
#include "studio4d/calib/calibrate.h"

#include <glob.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/logging.h"

namespace studio4d::calib {

void WorldFrameOptions::Check() const {
  S4D_CHECK(floor_view >= -1, "WorldFrameOptions::floor_view must be >= -1, got {}",
            floor_view);
  S4D_CHECK(std::isfinite(board_height_m),
            "WorldFrameOptions::board_height_m must be finite, got {}", board_height_m);
  S4D_CHECK(kind != Kind::kCamera || !camera.empty(),
            "WorldFrameOptions::camera must name a camera when kind is kCamera");
}

void CalibrateOptions::Check() const {
  detector.Check();
  intrinsics.Check();
  bundle.Check();
  world.Check();
  S4D_CHECK(min_shared_views >= 1,
            "CalibrateOptions::min_shared_views must be >= 1, got {}", min_shared_views);
  S4D_CHECK(outlier_factor > 1, "CalibrateOptions::outlier_factor must be > 1, got {}",
            outlier_factor);
  S4D_CHECK(outlier_floor_px > 0,
            "CalibrateOptions::outlier_floor_px must be > 0, got {}", outlier_floor_px);
  S4D_CHECK(num_threads >= 0, "CalibrateOptions::num_threads must be >= 0, got {}",
            num_threads);
}

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

int ThreadCount(int requested) {
  return requested > 0 ? requested : tbb::this_task_arena::max_concurrency();
}

// Runs f inside an arena of the requested width, so that --threads holds.
template <typename F>
void InArena(int threads, F&& f) {
  tbb::task_arena arena(ThreadCount(threads));
  arena.execute(std::forward<F>(f));
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Mean of rotations: the rotation nearest to their sum (chordal L2 mean).
Eigen::Matrix3d MeanRotation(const std::vector<Eigen::Matrix3d>& rs) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& r : rs) sum += r;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = -1;
    r = svd.matrixU() * d * svd.matrixV().transpose();
  }
  return r;
}

// Robust mean of pose estimates: the medoid, then the mean of those near it,
// so that one view with a flipped or blurred board cannot bend the rig.
Pose RobustMeanPose(const std::vector<Pose>& poses, double scale_m) {
  S4D_CHECK(!poses.empty(), "no poses to average");
  const size_t n = poses.size();
  auto distance = [&](const Pose& a, const Pose& b) {
    return core::RotationAngleDeg(a.R, b.R) + (a.t - b.t).norm() / scale_m;
  };
  size_t best = 0;
  double best_sum = 1e300;
  for (size_t i = 0; i < n; ++i) {
    double sum = 0;
    for (size_t j = 0; j < n; ++j) sum += distance(poses[i], poses[j]);
    if (sum < best_sum) best_sum = sum, best = i;
  }
  std::vector<double> d(n);
  for (size_t i = 0; i < n; ++i) d[i] = distance(poses[i], poses[best]);
  const double threshold = std::max(3.0 * Median(d), 0.5);
  std::vector<Eigen::Matrix3d> rs;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (d[i] > threshold) continue;
    rs.push_back(poses[i].R);
    t += poses[i].t;
  }
  return {MeanRotation(rs), t / static_cast<double>(rs.size())};
}

}  // namespace

CalibrationImages ImagesFromCapture(const capture::CaptureInfo& capture) {
  CalibrationImages out;
  out.board = Board{capture.board.cols, capture.board.rows, capture.board.square};
  if (capture.calibration_indices.empty()) {
    ThrowInputError("{}: no calibration images (calibration/<camera>/NNNNNN.png)",
                    capture.root.string());
  }
  for (int index : capture.calibration_indices)
    out.view_names.push_back(fmt::format("{:06d}", index));
  for (int c = 0; c < capture.num_cameras(); ++c) {
    CameraImages camera{capture.cameras[c], {}};
    for (int index : capture.calibration_indices) {
      camera.images.push_back(capture.CalibrationPath(c, index));
    }
    out.cameras.push_back(std::move(camera));
  }
  if (capture.bayer == capture::Bayer::kRGGB) {
    out.read = [capture](int camera, int view) {
      return core::ReadGrayImage(
          capture.CalibrationPath(camera, capture.calibration_indices.at(view)));
    };
    out.read_gives_rggb_mosaics = true;
  }
  return out;
}

CalibrationImages ImagesFromGlobs(
    const Board& board, const std::vector<std::pair<std::string, std::string>>& globs) {
  CalibrationImages out;
  out.board = board;
  for (const auto& [name, pattern] : globs) {
    glob_t g{};
    const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
    CameraImages camera{name, {}};
    if (rc == 0) {
      for (size_t i = 0; i < g.gl_pathc; ++i) camera.images.emplace_back(g.gl_pathv[i]);
    }
    globfree(&g);
    if (camera.images.empty()) {
      ThrowInputError("camera {}: no image matches '{}'", name, pattern);
    }
    std::sort(camera.images.begin(), camera.images.end());
    out.cameras.push_back(std::move(camera));
  }
  for (const auto& c : out.cameras) {
    if (c.images.size() != out.cameras[0].images.size()) {
      ThrowInputError(
          "camera {} has {} images but camera {} has {}; images with the same rank are "
          "taken "
          "at the same instant, so every camera needs the same count",
          c.name, c.images.size(), out.cameras[0].name, out.cameras[0].images.size());
    }
  }
  for (size_t v = 0; v < out.cameras[0].images.size(); ++v) {
    out.view_names.push_back(out.cameras.size() == 1
                                 ? out.cameras[0].images[v].stem().string()
                                 : fmt::format("{:06d}", v));
  }
  return out;
}

RigDetections DetectRig(const CalibrationImages& images, const DetectorOptions& options,
                        int num_threads) {
  images.board.Check();
  options.Check();
  const int nc = static_cast<int>(images.cameras.size());
  const int nv = static_cast<int>(images.view_names.size());
  RigDetections out;
  out.board = images.board;
  out.view_names = images.view_names;
  out.cameras.resize(nc);
  std::vector<cv::Size> sizes(static_cast<size_t>(nc) * nv);
  for (int c = 0; c < nc; ++c) {
    S4D_CHECK(static_cast<int>(images.cameras[c].images.size()) == nv,
              "camera '{}': {} images for {} views", images.cameras[c].name,
              images.cameras[c].images.size(), nv);
    out.cameras[c].name = images.cameras[c].name;
    out.cameras[c].views.assign(nv, {});
    out.cameras[c].rejections.assign(nv, "no image");
  }
  core::Progress progress("detect", nc * nv, "images");
  auto detect = [&](int job, const DetectorOptions& detector) {
    const int c = job / nv, v = job % nv;
    const auto& path = images.cameras[c].images[v];
    if (path.empty()) return;
    cv::Mat gray;
    try {
      if (images.read) {
        // The capture's own decoding (raw mosaics where capture.json says so).
        const cv::Mat image = images.read(c, v);
        if (image.empty()) {
          ThrowInputError("cannot read image {} (missing, not an image, or truncated)",
                          path.string());
        }
        if (image.channels() == 3) {
          cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
        } else {
          gray = image;
        }
      } else {
        gray = core::ReadImageAsGray(path);
      }
    } catch (const InputError& e) {
      ThrowInputError("camera {}: {}", images.cameras[c].name, e.what());
    }
    sizes[job] = gray.size();
    Detection d = images.read_gives_rggb_mosaics
                      ? DetectChessboardInMosaic(gray, images.board, detector)
                      : DetectChessboard(gray, images.board, detector);
    out.cameras[c].rejections[v] = d.found ? "" : d.reason;
    out.cameras[c].views[v] = std::move(d.corners);
  };
  InArena(num_threads, [&] {
    tbb::parallel_for(0, nc * nv, [&](int job) {
      detect(job, options);
      progress.Tick();
    });
  });
  progress.Finish();
  // Views few cameras found: search the misses again at full resolution.
  std::vector<int> retry;
  for (int v = 0; v < nv; ++v) {
    int found = 0;
    for (int c = 0; c < nc; ++c) found += !out.cameras[c].views[v].empty();
    if (found >= options.full_resolution_retry_below && nc > 1) continue;
    for (int c = 0; c < nc; ++c) {
      if (out.cameras[c].views[v].empty() && !images.cameras[c].images[v].empty()) {
        retry.push_back(c * nv + v);
      }
    }
  }
  if (!retry.empty()) {
    DetectorOptions full = options;
    full.search_max_side_px = std::numeric_limits<int>::max();
    full.search_min_side_px =
        std::max(full.search_min_side_px, options.retry_min_side_px);
    core::Progress again("detect (full resolution)", static_cast<int>(retry.size()),
                         "images");
    InArena(num_threads, [&] {
      tbb::parallel_for(0, static_cast<int>(retry.size()), [&](int i) {
        detect(retry[i], full);
        again.Tick();
      });
    });
  }
  for (int c = 0; c < nc; ++c) {
    int first = -1;
    for (int v = 0; v < nv; ++v) {
      const cv::Size s = sizes[static_cast<size_t>(c) * nv + v];
      if (s.width == 0) continue;
      if (first < 0) {
        first = v;
        out.cameras[c].width = s.width;
        out.cameras[c].height = s.height;
      } else if (s.width != out.cameras[c].width || s.height != out.cameras[c].height) {
        ThrowInputError(
            "camera {}: images of different sizes: {} is {}x{} but {} is {}x{}; one "
            "camera "
            "has one image size",
            out.cameras[c].name, images.cameras[c].images[first].string(),
            out.cameras[c].width, out.cameras[c].height,
            images.cameras[c].images[v].string(), s.width, s.height);
      }
    }
    if (first < 0)
      ThrowInputError("camera {}: no calibration images", out.cameras[c].name);
  }
  return out;
}

std::vector<int> FoldedCameras(const std::vector<core::Camera>& cameras) {
  std::vector<int> folded;
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    const core::Camera& cam = cameras[c];
    const double w = cam.width - 0.5, h = cam.height - 0.5;
    const int steps = std::max(cam.width, cam.height) / 8 + 1;
    bool ok = true;
    for (int i = 0; i <= steps && ok; ++i) {
      const double f = double(i) / steps;
      for (const Eigen::Vector2d& p : {Eigen::Vector2d(-0.5 + f * (w + 0.5), -0.5),
                                       Eigen::Vector2d(-0.5 + f * (w + 0.5), h),
                                       Eigen::Vector2d(-0.5, -0.5 + f * (h + 0.5)),
                                       Eigen::Vector2d(w, -0.5 + f * (h + 0.5))}) {
        if (!cam.PixelToUndistorted(p)) {
          ok = false;
          break;
        }
      }
    }
    if (!ok) folded.push_back(c);
  }
  return folded;
}

namespace {

// What the steps of CalibrateRig hand each other: the detections and options,
// the per-camera solutions, and the rig as it takes shape in the frame of
// the root camera (the graph's best-connected one, or the world camera).
struct RigState {
  RigState(const RigDetections& d, const CalibrateOptions& o)
      : detections(d),
        options(o),
        nc(static_cast<int>(d.cameras.size())),
        nv(static_cast<int>(d.view_names.size())) {}
  const RigDetections& detections;
  const CalibrateOptions& options;
  int nc = 0, nv = 0;
  int world_camera = -1;  // WorldFrameOptions::Kind::kCamera's index
  std::vector<IntrinsicsResult> intr;
  int root = -1;
  std::vector<Pose> cam_from_root;
  std::vector<Pose> root_from_board;
  std::vector<int> seen_by;  // cameras whose pose estimate of each view counted
  Pose root_from_world;
  int floor_view = -1;  // the view whose board fixes the world frame, if any
  CalibrationSummary summary;

  const std::string& camera(int c) const { return detections.cameras[c].name; }
  // The scale that makes a pose's translation comparable with degrees.
  double pose_scale() const {
    const Board& b = detections.board;
    return b.square * std::max(b.cols, b.rows);
  }
};

// Refusals before any work: a board whose corner order is ambiguous to a
// rig, a world camera or floor view that does not exist.
void CheckRigInput(RigState& st) {
  const Board& board = st.detections.board;
  board.Check();
  S4D_CHECK(st.nc > 0, "no cameras to calibrate");
  if (st.nc > 1 && !board.Unambiguous()) {
    ThrowInputError(
        "a {}x{} board looks the same turned by 180 degrees, so cameras cannot agree on "
        "its corner order; use a board with one odd and one even count of inner corners "
        "(e.g. 9x6)",
        board.cols, board.rows);
  }
  const WorldFrameOptions& world = st.options.world;
  if (world.kind == WorldFrameOptions::Kind::kCamera) {
    for (int c = 0; c < st.nc; ++c) {
      if (st.camera(c) == world.camera) st.world_camera = c;
    }
    if (st.world_camera < 0) {
      ThrowInputError("world frame camera '{}' is not one of the cameras", world.camera);
    }
  }
  if (world.floor_view >= st.nv) {
    ThrowInputError("floor view {} does not exist ({} views)", world.floor_view, st.nv);
  }
}

// 1. Intrinsics of each camera on its own (Zhang 2000), in parallel.
void CalibrateEachCamera(RigState& st) {
  const auto t0 = Clock::now();
  st.intr.resize(st.nc);
  InArena(st.options.num_threads, [&] {
    tbb::parallel_for(0, st.nc, [&](int c) {
      const CameraDetections& d = st.detections.cameras[c];
      IntrinsicsInput input{d.name, d.width, d.height, st.detections.view_names, d.views};
      st.intr[c] = CalibrateIntrinsics(st.detections.board, input, st.options.intrinsics);
    });
  });
  st.summary.intrinsics_seconds = Seconds(t0);
  for (int c = 0; c < st.nc; ++c) {
    spdlog::debug("{}", st.intr[c].report);
    CameraSummary& s = st.summary.cameras[c];
    s.name = st.camera(c);
    s.views_detected = st.intr[c].views_detected;
    s.intrinsics_rms_px = st.intr[c].rms_px;
    s.dropped = st.intr[c].dropped;
  }
}

// 2. Camera graph: maximum spanning tree over shared views (Prim), so that
// each camera is reached through its strongest link; a camera that shares
// nothing with the root (the top camera and some of the ring) is reached
// through others. Gives every camera's pose in the root's frame.
void LinkCameras(RigState& st) {
  const int nc = st.nc, nv = st.nv;
  std::vector<std::vector<int>> shared(nc, std::vector<int>(nc, 0));
  for (int a = 0; a < nc; ++a) {
    for (int b = a + 1; b < nc; ++b) {
      for (int v = 0; v < nv; ++v)
        shared[a][b] += st.intr[a].used[v] && st.intr[b].used[v];
      shared[b][a] = shared[a][b];
    }
  }
  st.root = st.world_camera;
  if (st.root < 0) {
    int best = -1;
    for (int c = 0; c < nc; ++c) {
      const int total = std::accumulate(shared[c].begin(), shared[c].end(), 0);
      if (total > best) best = total, st.root = c;
    }
  }
  std::vector<char> in_tree(nc, 0);
  in_tree[st.root] = 1;
  st.cam_from_root.assign(nc, Pose{});
  for (int added = 1; added < nc; ++added) {
    int best_a = -1, best_b = -1, best_w = st.options.min_shared_views - 1;
    for (int a = 0; a < nc; ++a) {
      if (!in_tree[a]) continue;
      for (int b = 0; b < nc; ++b) {
        if (!in_tree[b] && shared[a][b] > best_w)
          best_w = shared[a][b], best_a = a, best_b = b;
      }
    }
    if (best_b < 0) {
      std::vector<std::string> missing;
      for (int c = 0; c < nc; ++c) {
        if (!in_tree[c]) missing.push_back(st.camera(c));
      }
      ThrowInputError(
          "camera {} is not connected to the others: it shares no board view (at least "
          "{}) with camera {} or any camera linked to it; show the board to it together "
          "with at least one other camera",
          fmt::join(missing, ", "), st.options.min_shared_views, st.camera(st.root));
    }
    std::vector<Pose> estimates;
    for (int v = 0; v < nv; ++v) {
      if (st.intr[best_a].used[v] && st.intr[best_b].used[v]) {
        estimates.push_back(st.intr[best_b].cam_from_board[v] *
                            st.intr[best_a].cam_from_board[v].Inverse());
      }
    }
    st.cam_from_root[best_b] =
        RobustMeanPose(estimates, st.pose_scale()) * st.cam_from_root[best_a];
    in_tree[best_b] = 1;
    st.summary.cameras[best_b].parent = st.camera(best_a);
    st.summary.cameras[best_b].shared_with_parent = best_w;
  }
}

// 3. Board poses in the root frame: robust mean over the cameras that saw it.
void PlaceBoards(RigState& st) {
  st.root_from_board.assign(st.nv, Pose{});
  st.seen_by.assign(st.nv, 0);
  for (int v = 0; v < st.nv; ++v) {
    std::vector<Pose> estimates;
    for (int c = 0; c < st.nc; ++c) {
      if (st.intr[c].used[v])
        estimates.push_back(st.cam_from_root[c].Inverse() * st.intr[c].cam_from_board[v]);
    }
    st.seen_by[v] = static_cast<int>(estimates.size());
    if (!estimates.empty())
      st.root_from_board[v] = RobustMeanPose(estimates, st.pose_scale());
  }
}

// Cameras and other boards in front of view v's board (on the side its
// printed face looks at), by more than half a square.
struct InFront {
  int cameras = 0, boards = 0, other_boards = 0;
};
InFront InFrontOfBoard(const RigState& st, int v) {
  const Board& board = st.detections.board;
  const Eigen::Vector3d n = st.root_from_board[v].R.col(2);  // into the board
  const Eigen::Vector3d p0 = st.root_from_board[v] * board.Centre();
  InFront in_front;
  for (int c = 0; c < st.nc; ++c) {
    in_front.cameras += -n.dot(st.cam_from_root[c].Inverse().t - p0) > 0.5 * board.square;
  }
  for (int w = 0; w < st.nv; ++w) {
    if (w == v || st.seen_by[w] == 0) continue;
    ++in_front.other_boards;
    in_front.boards +=
        -n.dot(st.root_from_board[w] * board.Centre() - p0) > 0.5 * board.square;
  }
  return in_front;
}

// The view of the board lying on the floor: every camera and (nearly) every
// other board above it. Anything else means the floor view is missing, and
// guessing would give a silently wrong world frame: an InputError.
int FindFloorView(const RigState& st) {
  int floor_view = -1, best_score = -1;
  for (int v = 0; v < st.nv; ++v) {
    if (st.seen_by[v] == 0) continue;
    const InFront in_front = InFrontOfBoard(st, v);
    spdlog::debug("floor candidate {}: {} cameras and boards in front, seen by {}",
                  st.detections.view_names[v], in_front.cameras + in_front.boards,
                  st.seen_by[v]);
    const int score = (in_front.cameras + in_front.boards) * (st.nc + 1) + st.seen_by[v];
    if (score >= best_score) best_score = score, floor_view = v;
  }
  if (floor_view >= 0) {
    const InFront in_front = InFrontOfBoard(st, floor_view);
    if (in_front.cameras < st.nc || in_front.boards < 0.8 * in_front.other_boards) {
      ThrowInputError(
          "no view shows the board lying on the floor (the best candidate, view {}, has "
          "{} of {} cameras and {} of {} other boards above it); take one view with the "
          "board flat on the floor at the centre, seen by several cameras, or give "
          "--floor-view or --world-camera",
          st.detections.view_names[floor_view], in_front.cameras, st.nc, in_front.boards,
          in_front.other_boards);
    }
  }
  return floor_view;
}

// 4. World frame: the floor board's (Z up, origin at its centre), or a
// camera's.
void FixWorldFrame(RigState& st) {
  const WorldFrameOptions& world = st.options.world;
  if (world.kind == WorldFrameOptions::Kind::kFloorBoard &&
      (st.nc > 1 || world.floor_view >= 0)) {
    st.floor_view = world.floor_view >= 0 ? world.floor_view : FindFloorView(st);
    if (st.floor_view < 0 || st.seen_by[st.floor_view] == 0) {
      ThrowInputError(
          "the world-frame board (view {}) was not detected by any camera; lay the board "
          "flat on the floor at the centre and take one view that several cameras see",
          st.floor_view < 0 ? std::string("none")
                            : st.detections.view_names[st.floor_view]);
    }
    // Board frame (Z into the board, down) to world (Z up): X kept, Y and Z
    // negated, origin at the grid centre.
    const Board& board = st.detections.board;
    Pose world_from_board;
    world_from_board.R = Eigen::Vector3d(1, -1, -1).asDiagonal();
    world_from_board.t = -(world_from_board.R * board.Centre()) +
                         Eigen::Vector3d(0, 0, world.board_height_m);
    st.root_from_world = st.root_from_board[st.floor_view] * world_from_board.Inverse();
    st.summary.world_frame = fmt::format(
        "board on the floor in view {} (seen by {} cameras): origin at its centre, X "
        "along its columns, Z up",
        st.detections.view_names[st.floor_view], st.seen_by[st.floor_view]);
  } else {
    // The root is the world camera when there is one.
    st.root_from_world = Pose{};
    st.summary.world_frame =
        fmt::format("frame of camera {}",
                    st.camera(st.world_camera >= 0 ? st.world_camera : st.root));
  }
}

// The rig and boards in the world frame, as the adjustment starts from; the
// gauge is held by the floor board, or by the world (root) camera.
BundleProblem InitialProblem(const RigState& st) {
  BundleProblem problem;
  problem.board = st.detections.board;
  problem.cameras.resize(st.nc);
  for (int c = 0; c < st.nc; ++c) {
    core::Camera cam = st.intr[c].camera;
    const Pose cw = st.cam_from_root[c] * st.root_from_world;
    cam.R = cw.R;
    cam.t = cw.t;
    problem.cameras[c] = cam;
  }
  problem.boards.resize(st.nv);
  for (int v = 0; v < st.nv; ++v)
    problem.boards[v] = st.root_from_world.Inverse() * st.root_from_board[v];
  problem.camera_pose_fixed.assign(st.nc, 0);
  problem.board_fixed.assign(st.nv, 0);
  if (st.floor_view >= 0) {
    problem.board_fixed[st.floor_view] = 1;
  } else {
    problem.camera_pose_fixed[st.world_camera >= 0 ? st.world_camera : st.root] = 1;
  }
  return problem;
}

BundleOptions RigBundleOptions(const CalibrateOptions& options) {
  BundleOptions bundle_options = options.bundle;
  // One thread: with more, Ceres adds residuals and Schur blocks in the order
  // its threads finish, and every run gives another rig in the last digits
  // (so another mesh downstream, and no byte-identical resume). The
  // adjustment is a small share of a calibration (0.2 s of 39 s on the tiny
  // studio, detection being the rest).
  bundle_options.num_threads = 1;
  return bundle_options;
}

// 5. Bundle adjustment of everything; an observation (one camera, one view)
// far above the median is dropped and the rig adjusted again, up to three
// rounds. The floor view holds the gauge and is never dropped.
BundleSummary AdjustRig(RigState& st, BundleProblem* problem) {
  const BundleOptions bundle_options = RigBundleOptions(st.options);
  std::vector<std::vector<char>> active(st.nc, std::vector<char>(st.nv, 0));
  for (int c = 0; c < st.nc; ++c) {
    for (int v = 0; v < st.nv; ++v) active[c][v] = st.intr[c].used[v];
  }
  BundleSummary bundle;
  for (int round = 0; round < 3; ++round) {
    problem->observations.clear();
    for (int c = 0; c < st.nc; ++c) {
      for (int v = 0; v < st.nv; ++v) {
        if (active[c][v])
          problem->observations.push_back({c, v, st.detections.cameras[c].views[v]});
      }
    }
    bundle = SolveBundle(bundle_options, problem);
    if (round == 0) st.summary.bundle_initial_rms_px = bundle.initial_rms_px;
    st.summary.bundle_iterations += bundle.iterations;
    const std::vector<double> rms = ObservationRms(*problem);
    const double threshold =
        std::max(st.options.outlier_factor * Median(rms), st.options.outlier_floor_px);
    std::map<int, std::vector<std::string>> dropped;
    for (size_t i = 0; i < rms.size(); ++i) {
      const auto& o = problem->observations[i];
      if (rms[i] <= threshold || o.view == st.floor_view) continue;
      active[o.camera][o.view] = 0;
      dropped[o.camera].push_back(
          fmt::format("{} ({:.2f} px)", st.detections.view_names[o.view], rms[i]));
      st.summary.cameras[o.camera].dropped.push_back(st.detections.view_names[o.view]);
    }
    if (dropped.empty()) break;
    for (const auto& [c, names] : dropped) {
      spdlog::warn(
          "camera {}: dropped outlier views {} after the rig adjustment (threshold "
          "{:.2f} px)",
          st.camera(c), fmt::join(names, ", "), threshold);
    }
  }
  return bundle;
}

// A distortion polynomial is only checked by the board corners it saw; k3
// in particular extrapolates wildly towards image corners no board reached,
// and can fold the lens model inside the image (no undistortion exists
// there, which breaks every later stage). Such cameras get k3 = 0 and the
// rig is adjusted once more with k3 held; a fold that remains is an error.
void RefitFoldedCameras(RigState& st, BundleProblem* problem, BundleSummary* bundle) {
  std::vector<int> folded = FoldedCameras(problem->cameras);
  if (folded.empty()) return;
  std::vector<std::string> names;
  for (int c : folded) {
    names.push_back(problem->cameras[c].name);
    problem->cameras[c].dist[4] = 0.0;
  }
  spdlog::warn(
      "camera(s) {}: the fitted k3 folds the lens model inside the image (the board "
      "never reached the image corners); refitting the rig with k3 = 0 for them",
      fmt::join(names, ", "));
  problem->fix_k3 = true;
  *bundle = SolveBundle(RigBundleOptions(st.options), problem);
  st.summary.bundle_iterations += bundle->iterations;
  folded = FoldedCameras(problem->cameras);
  if (!folded.empty()) {
    ThrowInputError(
        "camera {}: the calibrated lens model folds inside the image even with k3 = 0; "
        "show the board near the image corners of this camera in more views",
        problem->cameras[folded[0]].name);
  }
}

// 6. The rig and its figures: RMS overall and per camera over the views the
// adjustment kept.
CalibrationResult Results(RigState& st, const BundleProblem& problem,
                          const BundleSummary& bundle) {
  CalibrationResult result;
  CalibrationSummary& summary = st.summary;
  summary.bundle_report = bundle.report;
  summary.converged = bundle.converged;
  const std::vector<double> rms = ObservationRms(problem);
  std::vector<double> sum_sq(st.nc, 0.0);
  double total_sq = 0;
  for (size_t i = 0; i < rms.size(); ++i) {
    const int c = problem.observations[i].camera;
    sum_sq[c] += rms[i] * rms[i];
    ++summary.cameras[c].views_used;
    total_sq += rms[i] * rms[i];
  }
  summary.rms_px = rms.empty() ? 0.0 : std::sqrt(total_sq / rms.size());
  result.rig.rms_px = summary.rms_px;
  if (!summary.converged) {
    spdlog::warn(
        "the rig adjustment stopped before converging ({} iterations, RMS {:.3f} px); "
        "the calibration is used as it is",
        bundle.iterations, summary.rms_px);
  }
  for (int c = 0; c < st.nc; ++c) {
    CameraSummary& s = summary.cameras[c];
    core::Camera cam = problem.cameras[c];
    if (s.views_used == 0) {
      ThrowInputError("camera {}: no view left after dropping outliers", s.name);
    }
    s.rms_px = std::sqrt(sum_sq[c] / s.views_used);
    s.fx = cam.fx();
    s.fy = cam.fy();
    s.k1 = cam.dist[0];
    cam.rms_px = s.rms_px;
    result.rig.cameras.push_back(cam);
  }
  try {
    result.rig.Check();
  } catch (const InputError&) {
    throw;
  } catch (const CheckError& e) {
    ThrowInputError("the calibration produced an invalid rig: {}", e.message());
  }
  result.summary = std::move(summary);
  return result;
}

}  // namespace

CalibrationResult CalibrateRig(const RigDetections& detections,
                               const CalibrateOptions& options) {
  options.Check();
  RigState st(detections, options);
  CheckRigInput(st);
  st.summary.num_views = st.nv;
  st.summary.cameras.resize(st.nc);
  CalibrateEachCamera(st);
  LinkCameras(st);
  PlaceBoards(st);
  FixWorldFrame(st);
  BundleProblem problem = InitialProblem(st);
  const auto t0 = Clock::now();
  BundleSummary bundle = AdjustRig(st, &problem);
  RefitFoldedCameras(st, &problem, &bundle);
  st.summary.bundle_seconds = Seconds(t0);
  return Results(st, problem, bundle);
}

CalibrationResult Calibrate(const CalibrationImages& images,
                            const CalibrateOptions& options) {
  options.Check();
  const auto t0 = Clock::now();
  const RigDetections detections =
      DetectRig(images, options.detector, options.num_threads);
  const double detect_seconds = Seconds(t0);
  for (const auto& c : detections.cameras) {
    const int found = static_cast<int>(std::count_if(
        c.views.begin(), c.views.end(), [](const auto& v) { return !v.empty(); }));
    spdlog::info("camera {}: board found in {} of {} images", c.name, found,
                 c.views.size());
  }
  CalibrationResult result = CalibrateRig(detections, options);
  result.summary.detect_seconds = detect_seconds;
  return result;
}

std::string CalibrationSummary::Table() const {
  std::string out = fmt::format("{:<12} {:>11} {:>9} {:>10} {:>10} {:>9}\n", "camera",
                                "views used", "RMS px", "fx", "fy", "k1");
  for (const auto& c : cameras) {
    out +=
        fmt::format("{:<12} {:>5} / {:<3} {:>9.4f} {:>10.2f} {:>10.2f} {:>9.5f}\n",
                    c.name, c.views_used, c.views_detected, c.rms_px, c.fx, c.fy, c.k1);
  }
  out += fmt::format("{:<12} {:>11} {:>9.4f}\n", "all", "", rms_px);
  return out;
}

std::string CalibrationSummary::FullReport() const {
  std::string out = Table();
  out += fmt::format("\nviews: {}\nworld frame: {}\ncamera graph:\n", num_views,
                     world_frame);
  for (const auto& c : cameras) {
    if (c.parent.empty()) {
      out += fmt::format("  {} (root)\n", c.name);
    } else {
      out += fmt::format("  {} <- {} ({} shared views)\n", c.name, c.parent,
                         c.shared_with_parent);
    }
  }
  for (const auto& c : cameras) {
    if (!c.dropped.empty()) {
      out += fmt::format("dropped views of {}: {}\n", c.name, fmt::join(c.dropped, " "));
    }
    out += fmt::format("{}: RMS alone {:.4f} px, in the rig {:.4f} px\n", c.name,
                       c.intrinsics_rms_px, c.rms_px);
  }
  out += fmt::format(
      "bundle adjustment: RMS {:.4f} -> {:.4f} px in {} iterations{}\ntimes: detection "
      "{:.2f} s, "
      "intrinsics {:.2f} s, bundle adjustment {:.2f} s\n\n{}",
      bundle_initial_rms_px, rms_px, bundle_iterations,
      converged ? "" : " (stopped before converging)", detect_seconds, intrinsics_seconds,
      bundle_seconds, bundle_report);
  return out;
}

}  // namespace studio4d::calib
