// Zhang 2000 closed form plus nonlinear refinement for one camera (see
// intrinsics.h).
#include "studio4d/calib/intrinsics.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <Eigen/Dense>

#include "studio4d/core/error.h"

namespace studio4d::calib {

void IntrinsicsOptions::Check() const {
  S4D_CHECK(min_views >= 2, "IntrinsicsOptions::min_views must be >= 2, got {}",
            min_views);
  S4D_CHECK(outlier_factor > 1, "IntrinsicsOptions::outlier_factor must be > 1, got {}",
            outlier_factor);
  S4D_CHECK(outlier_floor_px > 0,
            "IntrinsicsOptions::outlier_floor_px must be > 0, got {}", outlier_floor_px);
  S4D_CHECK(min_tilt_deg >= 0 && min_tilt_deg < 90,
            "IntrinsicsOptions::min_tilt_deg must be in [0, 90), got {}", min_tilt_deg);
  S4D_CHECK(min_tilted_views >= 0,
            "IntrinsicsOptions::min_tilted_views must be >= 0, got {}", min_tilted_views);
  refine.Check();
}

Eigen::Matrix3d BoardHomography(const Board& board,
                                const std::vector<Eigen::Vector2d>& corners) {
  const int n = board.num_corners();
  S4D_CHECK(static_cast<int>(corners.size()) == n, "expected {} corners", n);
  // Hartley normalisation of both point sets for a well-conditioned DLT.
  auto normaliser = [](const std::vector<Eigen::Vector2d>& p) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& x : p) mean += x;
    mean /= p.size();
    double spread = 0;
    for (const auto& x : p) spread += (x - mean).norm();
    spread /= p.size();
    const double s = std::sqrt(2.0) / std::max(spread, 1e-12);
    Eigen::Matrix3d T;
    T << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
    return T;
  };
  std::vector<Eigen::Vector2d> plane(n);
  for (int k = 0; k < n; ++k) plane[k] = board.Corner(k).head<2>();
  const Eigen::Matrix3d Tp = normaliser(plane), Ti = normaliser(corners);
  Eigen::MatrixXd A(2 * n, 9);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d X = Tp * plane[k].homogeneous();
    const Eigen::Vector3d x = Ti * corners[k].homogeneous();
    A.row(2 * k) << X.transpose(), 0, 0, 0, -x.x() * X.transpose();
    A.row(2 * k + 1) << 0, 0, 0, X.transpose(), -x.y() * X.transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d H = Ti.inverse() * Hn * Tp;
  return H / H(2, 2);
}

namespace {

// Zhang's v_ij: h_i^T B h_j = v_ij^T b with b = (B11 B12 B22 B13 B23 B33).
Eigen::Matrix<double, 6, 1> V(const Eigen::Matrix3d& H, int i, int j) {
  const Eigen::Vector3d a = H.col(i), c = H.col(j);
  Eigen::Matrix<double, 6, 1> v;
  v << a(0) * c(0), a(0) * c(1) + a(1) * c(0), a(1) * c(1), a(2) * c(0) + a(0) * c(2),
      a(2) * c(1) + a(1) * c(2), a(2) * c(2);
  return v;
}

// Pixel normalisation: image coordinates scaled to ~[-1, 1] so that the six
// entries of b are of similar size (otherwise the SVD is dominated by B33).
Eigen::Matrix3d PixelScaling(const std::vector<Eigen::Matrix3d>& hs) {
  double scale = 0;
  for (const auto& H : hs) scale = std::max(scale, std::abs(H(0, 2)) + std::abs(H(1, 2)));
  scale = std::max(scale, 1.0);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S(0, 0) = S(1, 1) = 1.0 / scale;
  return S;
}

}  // namespace

bool ZhangClosedForm(const std::vector<Eigen::Matrix3d>& homographies,
                     Eigen::Matrix3d* K) {
  if (homographies.size() < 2) return false;
  const Eigen::Matrix3d S = PixelScaling(homographies);
  const int n = static_cast<int>(homographies.size());
  Eigen::MatrixXd A(2 * n + 1, 6);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix3d H = S * homographies[i];
    H /= H.col(0).norm();
    A.row(2 * i) = V(H, 0, 1).transpose();
    A.row(2 * i + 1) = (V(H, 0, 0) - V(H, 1, 1)).transpose();
  }
  // Zero skew <=> B12 = 0, imposed as one more (strongly weighted) equation.
  A.row(2 * n) << 0, 10.0 * n, 0, 0, 0, 0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd b = svd.matrixV().col(5);
  const double B11 = b(0), B12 = b(1), B22 = b(2), B13 = b(3), B23 = b(4), B33 = b(5);
  const double den = B11 * B22 - B12 * B12;
  if (den == 0 || B11 == 0) return false;
  const double v0 = (B12 * B13 - B11 * B23) / den;
  const double lambda = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
  const double a2 = lambda / B11, b2 = lambda * B11 / den;
  if (!(a2 > 0) || !(b2 > 0)) return false;
  const double alpha = std::sqrt(a2), beta = std::sqrt(b2);
  const double gamma = -B12 * alpha * alpha * beta / lambda;
  const double u0 = gamma * v0 / beta - B13 * alpha * alpha / lambda;
  Eigen::Matrix3d Kn;
  Kn << alpha, 0, u0, 0, beta, v0, 0, 0, 1;  // skew dropped: zero by construction
  *K = S.inverse() * Kn;
  return K->allFinite();
}

bool FocalWithPrincipalPoint(const std::vector<Eigen::Matrix3d>& homographies, double cx,
                             double cy, Eigen::Matrix3d* K) {
  // With the principal point known, h_i^T B h_j constraints are linear in
  // (1/fx^2, 1/fy^2) after moving the principal point to the origin.
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = -cx;
  T(1, 2) = -cy;
  Eigen::MatrixXd A(2 * homographies.size(), 2);
  Eigen::VectorXd rhs(2 * homographies.size());
  for (size_t i = 0; i < homographies.size(); ++i) {
    Eigen::Matrix3d H = T * homographies[i];
    H /= H.col(0).norm();
    const Eigen::Vector3d h1 = H.col(0), h2 = H.col(1);
    // h1^T diag(a, b, 1) h2 = 0 and h1^T D h1 = h2^T D h2.
    A(2 * i, 0) = h1(0) * h2(0);
    A(2 * i, 1) = h1(1) * h2(1);
    rhs(2 * i) = -h1(2) * h2(2);
    A(2 * i + 1, 0) = h1(0) * h1(0) - h2(0) * h2(0);
    A(2 * i + 1, 1) = h1(1) * h1(1) - h2(1) * h2(1);
    rhs(2 * i + 1) = -(h1(2) * h1(2) - h2(2) * h2(2));
  }
  const Eigen::Vector2d ab = A.colPivHouseholderQr().solve(rhs);
  if (!(ab(0) > 0) || !(ab(1) > 0)) return false;
  *K << 1.0 / std::sqrt(ab(0)), 0, cx, 0, 1.0 / std::sqrt(ab(1)), cy, 0, 0, 1;
  return K->allFinite();
}

Pose PoseFromHomography(const Eigen::Matrix3d& K, const Eigen::Matrix3d& H) {
  const Eigen::Matrix3d M = K.inverse() * H;
  double lambda = 1.0 / M.col(0).norm();
  if (M(2, 2) * lambda < 0) lambda = -lambda;  // board in front: t_z > 0
  Eigen::Matrix3d R;
  R.col(0) = lambda * M.col(0);
  R.col(1) = lambda * M.col(1);
  R.col(2) = R.col(0).cross(R.col(1));
  // Nearest rotation (Zhang 2000, appendix C).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Pose pose;
  pose.R = svd.matrixU() * svd.matrixV().transpose();
  if (pose.R.determinant() < 0) pose.R = -pose.R;
  pose.t = lambda * M.col(2);
  return pose;
}

namespace {

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double TiltDeg(const Pose& cam_from_board) {
  return std::acos(std::min(1.0, std::abs(cam_from_board.R(2, 2)))) * 180.0 / M_PI;
}

}  // namespace

IntrinsicsResult CalibrateIntrinsics(const Board& board, const IntrinsicsInput& input,
                                     const IntrinsicsOptions& options) {
  board.Check();
  options.Check();
  const int nv = static_cast<int>(input.views.size());
  S4D_CHECK(input.width > 0 && input.height > 0, "camera '{}': image size must be set",
            input.camera);
  S4D_CHECK(input.view_names.empty() || static_cast<int>(input.view_names.size()) == nv,
            "view_names must be empty or one per view");
  auto view_name = [&](int v) {
    return input.view_names.empty() ? fmt::format("#{}", v) : input.view_names[v];
  };
  IntrinsicsResult result;
  result.used.assign(nv, 0);
  result.cam_from_board.assign(nv, Pose{});
  result.view_rms_px.assign(nv, 0.0);
  std::vector<int> views;
  for (int v = 0; v < nv; ++v) {
    if (input.views[v].empty()) continue;
    S4D_CHECK(static_cast<int>(input.views[v].size()) == board.num_corners(),
              "camera '{}' view {}: {} corners for a {}x{} board", input.camera, v,
              input.views[v].size(), board.cols, board.rows);
    views.push_back(v);
  }
  result.views_detected = static_cast<int>(views.size());
  if (result.views_detected < options.min_views) {
    ThrowInputError(
        "camera {}: the {}x{} board was found in {} of {} images; at least {} are needed "
        "(show the whole board to this camera, tilted, in more images)",
        input.camera, board.cols, board.rows, result.views_detected, nv,
        options.min_views);
  }

  std::vector<Eigen::Matrix3d> homographies;
  for (int v : views) homographies.push_back(BoardHomography(board, input.views[v]));
  Eigen::Matrix3d K;
  const double cx0 = 0.5 * (input.width - 1), cy0 = 0.5 * (input.height - 1);
  const bool zhang_ok = ZhangClosedForm(homographies, &K) && K(0, 2) > 0 && K(1, 2) > 0 &&
                        K(0, 2) < input.width && K(1, 2) < input.height &&
                        K(0, 0) / K(1, 1) > 0.5 && K(0, 0) / K(1, 1) < 2.0;
  if (!zhang_ok) {
    result.principal_point_fallback = true;
    if (!FocalWithPrincipalPoint(homographies, cx0, cy0, &K)) {
      ThrowInputError(
          "camera {}: degenerate views: no focal length fits the {} board views (the "
          "board "
          "must be tilted by 20-45 degrees against the image plane in several views)",
          input.camera, views.size());
    }
  }

  BundleProblem problem;
  problem.board = board;
  core::Camera camera;
  camera.name = input.camera;
  camera.width = input.width;
  camera.height = input.height;
  camera.K = K;
  problem.cameras = {camera};
  problem.camera_pose_fixed = {1};
  problem.boards.resize(nv);
  for (size_t i = 0; i < views.size(); ++i) {
    problem.boards[views[i]] = PoseFromHomography(K, homographies[i]);
  }
  std::vector<char> active(nv, 0);
  for (int v : views) active[v] = 1;
  BundleSummary summary;
  for (int round = 0; round < 3; ++round) {
    problem.observations.clear();
    for (int v : views) {
      if (active[v]) problem.observations.push_back({0, v, input.views[v]});
    }
    summary = SolveBundle(options.refine, &problem);
    const std::vector<double> rms = ObservationRms(problem);
    const double threshold =
        std::max(options.outlier_factor * Median(rms), options.outlier_floor_px);
    std::vector<std::string> dropped_now;
    for (size_t i = 0; i < problem.observations.size(); ++i) {
      if (rms[i] > threshold) {
        const int v = problem.observations[i].view;
        active[v] = 0;
        dropped_now.push_back(fmt::format("{} ({:.2f} px)", view_name(v), rms[i]));
        result.dropped.push_back(view_name(v));
      }
    }
    if (dropped_now.empty()) break;
    spdlog::warn("camera {}: dropped outlier views {} (threshold {:.2f} px)",
                 input.camera, fmt::join(dropped_now, ", "), threshold);
    const int left = static_cast<int>(std::count(active.begin(), active.end(), 1));
    if (left < options.min_views) {
      ThrowInputError(
          "camera {}: only {} consistent board views after dropping outliers; at least "
          "{} are "
          "needed",
          input.camera, left, options.min_views);
    }
  }
  const std::vector<double> rms = ObservationRms(problem);
  int tilted = 0;
  double max_tilt = 0;
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const int v = problem.observations[i].view;
    result.used[v] = 1;
    result.cam_from_board[v] = problem.boards[v];
    result.view_rms_px[v] = rms[i];
    const double tilt = TiltDeg(problem.boards[v]);
    max_tilt = std::max(max_tilt, tilt);
    if (tilt >= options.min_tilt_deg) ++tilted;
  }
  if (tilted < options.min_tilted_views) {
    ThrowInputError(
        "camera {}: degenerate views: the board is tilted by at most {:.1f} degrees "
        "against "
        "the image plane; at least {} views tilted by {} degrees or more are needed to "
        "observe the focal length",
        input.camera, max_tilt, options.min_tilted_views, options.min_tilt_deg);
  }
  result.camera = problem.cameras[0];
  const core::Camera& c = result.camera;
  if (!(c.fx() > 0) || !(c.fy() > 0) || !std::isfinite(c.cx()) || c.cx() < 0 ||
      c.cx() > c.width || c.cy() < 0 || c.cy() > c.height) {
    ThrowInputError(
        "camera {}: the calibration did not converge (fx={:.1f} fy={:.1f} cx={:.1f} "
        "cy={:.1f}); "
        "check the board size and square given",
        input.camera, c.fx(), c.fy(), c.cx(), c.cy());
  }
  result.views_used = static_cast<int>(problem.observations.size());
  result.rms_px = OverallRms(problem);
  result.camera.rms_px = result.rms_px;
  result.report = fmt::format(
      "camera {}: {} of {} views used ({} detected), RMS {:.4f} px, fx {:.2f} fy {:.2f} "
      "cx "
      "{:.2f} cy {:.2f}, dist [{:.5f} {:.5f} {:.5f} {:.5f} {:.5f}], {} iterations{}",
      input.camera, result.views_used, nv, result.views_detected, result.rms_px, c.fx(),
      c.fy(), c.cx(), c.cy(), c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4],
      summary.iterations,
      result.principal_point_fallback
          ? " (initialised with the principal point at the centre)"
          : "");
  return result;
}

}  // namespace studio4d::calib
