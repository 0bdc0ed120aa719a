// Ceres bundle adjustment of chessboard corners (see bundle.h). Rotations are
// angle-axis vectors, so no manifold is needed; the reduced camera system is
// small (15 parameters per camera) and dense, the boards are eliminated by the
// Schur complement.
#include "studio4d/calib/bundle.h"

#include <cmath>
#include <memory>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "studio4d/core/error.h"

namespace studio4d::calib {

void BundleOptions::Check() const {
  S4D_CHECK(robust_loss_px >= 0, "BundleOptions::robust_loss_px must be >= 0, got {}",
            robust_loss_px);
  S4D_CHECK(max_iterations > 0, "BundleOptions::max_iterations must be > 0, got {}",
            max_iterations);
  S4D_CHECK(function_tolerance > 0,
            "BundleOptions::function_tolerance must be > 0, got {}", function_tolerance);
  S4D_CHECK(parameter_tolerance > 0,
            "BundleOptions::parameter_tolerance must be > 0, got {}",
            parameter_tolerance);
  S4D_CHECK(num_threads >= 1, "BundleOptions::num_threads must be >= 1, got {}",
            num_threads);
}

namespace {

// Intrinsics block: fx fy cx cy k1 k2 p1 p2 k3 (the camera.h model, zero skew).
constexpr int kIntrinsics = 9;

struct CornerResidual {
  CornerResidual(const Eigen::Vector2d& observed, const Eigen::Vector3d& corner)
      : u(observed.x()), v(observed.y()), X(corner.x()), Y(corner.y()) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* camera, const T* board,
                  T* residual) const {
    const T p_board[3] = {T(X), T(Y), T(0)};
    T p_world[3];
    ceres::AngleAxisRotatePoint(board, p_board, p_world);
    for (int i = 0; i < 3; ++i) p_world[i] += board[3 + i];
    T p[3];
    ceres::AngleAxisRotatePoint(camera, p_world, p);
    for (int i = 0; i < 3; ++i) p[i] += camera[3 + i];
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T& k1 = intrinsics[4];
    const T& k2 = intrinsics[5];
    const T& p1 = intrinsics[6];
    const T& p2 = intrinsics[7];
    const T& k3 = intrinsics[8];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
    const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
    residual[0] = intrinsics[0] * xd + intrinsics[2] - T(u);
    residual[1] = intrinsics[1] * yd + intrinsics[3] - T(v);
    return true;
  }

  double u, v, X, Y;
};

std::array<double, 6> PoseToParams(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const Eigen::Vector3d aa = core::AngleAxisFromRotation(R);
  return {aa.x(), aa.y(), aa.z(), t.x(), t.y(), t.z()};
}

void ParamsToPose(const std::array<double, 6>& p, Eigen::Matrix3d* R,
                  Eigen::Vector3d* t) {
  *R = core::RotationFromAngleAxis(Eigen::Vector3d(p[0], p[1], p[2]));
  *t = Eigen::Vector3d(p[3], p[4], p[5]);
}

void CheckProblem(const BundleProblem& problem) {
  problem.board.Check();
  const int nc = static_cast<int>(problem.cameras.size());
  const int nb = static_cast<int>(problem.boards.size());
  S4D_CHECK(problem.camera_pose_fixed.empty() ||
                static_cast<int>(problem.camera_pose_fixed.size()) == nc,
            "camera_pose_fixed must be empty or one per camera");
  S4D_CHECK(
      problem.board_fixed.empty() || static_cast<int>(problem.board_fixed.size()) == nb,
      "board_fixed must be empty or one per board");
  for (const auto& o : problem.observations) {
    S4D_CHECK(o.camera >= 0 && o.camera < nc, "observation camera {} out of range",
              o.camera);
    S4D_CHECK(o.view >= 0 && o.view < nb, "observation view {} out of range", o.view);
    S4D_CHECK(static_cast<int>(o.corners.size()) == problem.board.num_corners(),
              "observation has {} corners, board has {}", o.corners.size(),
              problem.board.num_corners());
  }
}

}  // namespace

std::vector<double> ObservationRms(const BundleProblem& problem) {
  CheckProblem(problem);
  std::vector<double> out;
  out.reserve(problem.observations.size());
  for (const auto& o : problem.observations) {
    const core::Camera& camera = problem.cameras[o.camera];
    const Pose& board = problem.boards[o.view];
    double sum = 0;
    for (int k = 0; k < problem.board.num_corners(); ++k) {
      Eigen::Vector2d px;
      if (!camera.Project(board * problem.board.Corner(k), &px)) {
        sum += 1e12;  // behind the camera: as bad as it gets
        continue;
      }
      sum += (px - o.corners[k]).squaredNorm();
    }
    out.push_back(std::sqrt(sum / problem.board.num_corners()));
  }
  return out;
}

double OverallRms(const BundleProblem& problem) {
  const std::vector<double> per = ObservationRms(problem);
  if (per.empty()) return 0.0;
  double sum = 0;
  for (double r : per) sum += r * r;
  return std::sqrt(sum / per.size());
}

BundleSummary SolveBundle(const BundleOptions& options, BundleProblem* problem) {
  options.Check();
  CheckProblem(*problem);
  const int nc = static_cast<int>(problem->cameras.size());
  const int nb = static_cast<int>(problem->boards.size());
  std::vector<std::array<double, kIntrinsics>> intrinsics(nc);
  std::vector<std::array<double, 6>> cameras(nc), boards(nb);
  for (int c = 0; c < nc; ++c) {
    const core::Camera& cam = problem->cameras[c];
    S4D_CHECK(cam.skew() == 0, "camera '{}': the bundle adjustment models zero skew",
              cam.name);
    intrinsics[c] = {cam.fx(),    cam.fy(),    cam.cx(),    cam.cy(),   cam.dist[0],
                     cam.dist[1], cam.dist[2], cam.dist[3], cam.dist[4]};
    cameras[c] = PoseToParams(cam.R, cam.t);
  }
  for (int b = 0; b < nb; ++b)
    boards[b] = PoseToParams(problem->boards[b].R, problem->boards[b].t);

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  std::unique_ptr<ceres::LossFunction> loss;
  if (options.robust_loss_px > 0)
    loss = std::make_unique<ceres::HuberLoss>(options.robust_loss_px);
  std::vector<char> camera_used(nc, 0), board_used(nb, 0);
  for (const auto& o : problem->observations) {
    camera_used[o.camera] = board_used[o.view] = 1;
    for (int k = 0; k < problem->board.num_corners(); ++k) {
      auto* cost = new ceres::AutoDiffCostFunction<CornerResidual, 2, kIntrinsics, 6, 6>(
          new CornerResidual(o.corners[k], problem->board.Corner(k)));
      ceres_problem.AddResidualBlock(cost, loss.get(), intrinsics[o.camera].data(),
                                     cameras[o.camera].data(), boards[o.view].data());
    }
  }
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (int c = 0; c < nc; ++c) {
    if (!camera_used[c]) continue;
    if (problem->intrinsics_fixed) {
      ceres_problem.SetParameterBlockConstant(intrinsics[c].data());
    } else if (problem->fix_k3) {
      ceres_problem.SetManifold(intrinsics[c].data(),
                                new ceres::SubsetManifold(kIntrinsics, {8}));
    }
    if (!problem->camera_pose_fixed.empty() && problem->camera_pose_fixed[c]) {
      ceres_problem.SetParameterBlockConstant(cameras[c].data());
    }
    ordering->AddElementToGroup(intrinsics[c].data(), 1);
    ordering->AddElementToGroup(cameras[c].data(), 1);
  }
  for (int b = 0; b < nb; ++b) {
    if (!board_used[b]) continue;
    if (!problem->board_fixed.empty() && problem->board_fixed[b]) {
      ceres_problem.SetParameterBlockConstant(boards[b].data());
    }
    ordering->AddElementToGroup(boards[b].data(), 0);
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.linear_solver_ordering.reset(ordering);
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;

  BundleSummary summary;
  summary.initial_rms_px = OverallRms(*problem);
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &ceres_problem, &ceres_summary);
  summary.report = ceres_summary.FullReport();
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  summary.converged = ceres_summary.termination_type == ceres::CONVERGENCE;

  for (int c = 0; c < nc; ++c) {
    core::Camera& cam = problem->cameras[c];
    const auto& in = intrinsics[c];
    cam.K << in[0], 0, in[2], 0, in[1], in[3], 0, 0, 1;
    cam.dist = {in[4], in[5], in[6], in[7], in[8]};
    ParamsToPose(cameras[c], &cam.R, &cam.t);
  }
  for (int b = 0; b < nb; ++b)
    ParamsToPose(boards[b], &problem->boards[b].R, &problem->boards[b].t);
  summary.final_rms_px = OverallRms(*problem);
  return summary;
}

}  // namespace studio4d::calib
