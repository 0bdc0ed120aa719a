// Camera silhouettes: float projection, point and cell tests, integral image.
#include "studio4d/hull/silhouette.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"

namespace studio4d::hull {
namespace {

// Points closer than this to the camera plane (metres) count as behind it.
constexpr float kNearZ = 1e-4f;
// Slack for float rounding between the lattice and the point projections (px).
constexpr float kRoundingSlackPx = 1e-3f;

}  // namespace

CameraSilhouette::CameraSilhouette(const core::Camera& camera) : camera_(camera) {
  camera_.Check();
  for (int i = 0; i < 9; ++i) r_[i] = static_cast<float>(camera.R(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) t_[i] = static_cast<float>(camera.t[i]);
  fx_ = static_cast<float>(camera.fx());
  fy_ = static_cast<float>(camera.fy());
  cx_ = static_cast<float>(camera.cx());
  cy_ = static_cast<float>(camera.cy());
  skew_ = static_cast<float>(camera.skew());
  k1_ = static_cast<float>(camera.dist[0]);
  k2_ = static_cast<float>(camera.dist[1]);
  p1_ = static_cast<float>(camera.dist[2]);
  p2_ = static_cast<float>(camera.dist[3]);
  k3_ = static_cast<float>(camera.dist[4]);
  distorted_ = camera.HasDistortion();
  pixel_scale_ = std::max(fx_ + std::abs(skew_), fy_);

  // Undistorted image: sample the border densely (the undistortion of the
  // rectangle is bounded by that of its border), then pad for the gaps
  // between samples.
  double box[4] = {1e30, 1e30, -1e30, -1e30};
  const double w = camera.width - 0.5, h = camera.height - 0.5;
  constexpr int kSamples = 128;
  for (int s = 0; s <= kSamples; ++s) {
    const double a = double(s) / kSamples;
    const Eigen::Vector2d border[4] = {{-0.5 + a * (w + 0.5), -0.5},
                                       {-0.5 + a * (w + 0.5), h},
                                       {-0.5, -0.5 + a * (h + 0.5)},
                                       {w, -0.5 + a * (h + 0.5)}};
    for (const auto& pixel : border) {
      const auto u = camera.PixelToUndistorted(pixel);
      if (!u) {
        ThrowInputError(
            "camera '{}': the lens model cannot undistort its image border (pixel "
            "{:.1f},{:.1f}); "
            "check the distortion coefficients in the calibration",
            camera.name, pixel.x(), pixel.y());
      }
      box[0] = std::min(box[0], u->x());
      box[1] = std::min(box[1], u->y());
      box[2] = std::max(box[2], u->x());
      box[3] = std::max(box[3], u->y());
    }
  }
  const double pad_x = 0.01 * (box[2] - box[0]), pad_y = 0.01 * (box[3] - box[1]);
  image_box_[0] = static_cast<float>(box[0] - pad_x);
  image_box_[1] = static_cast<float>(box[1] - pad_y);
  image_box_[2] = static_cast<float>(box[2] + pad_x);
  image_box_[3] = static_cast<float>(box[3] + pad_y);

  // The trusted region: 10% beyond the image where the polynomial is still
  // one-to-one (positive Jacobian), else just the image. Beyond it a barrel
  // polynomial folds back and would map far-away points into the image.
  const auto grid_ok = [&](const double* b, double* curvature) {
    constexpr int kGrid = 48;
    constexpr double kH = 1e-4;
    double worst = 0;
    for (int iy = 0; iy <= kGrid; ++iy) {
      for (int ix = 0; ix <= kGrid; ++ix) {
        const Eigen::Vector2d p(b[0] + (b[2] - b[0]) * ix / kGrid,
                                b[1] + (b[3] - b[1]) * iy / kGrid);
        const Eigen::Vector2d d0 = camera.Distort(p);
        const Eigen::Vector2d dxp = camera.Distort(p + Eigen::Vector2d(kH, 0));
        const Eigen::Vector2d dxm = camera.Distort(p - Eigen::Vector2d(kH, 0));
        const Eigen::Vector2d dyp = camera.Distort(p + Eigen::Vector2d(0, kH));
        const Eigen::Vector2d dym = camera.Distort(p - Eigen::Vector2d(0, kH));
        const Eigen::Vector2d dpp = camera.Distort(p + Eigen::Vector2d(kH, kH));
        const Eigen::Vector2d dmm = camera.Distort(p - Eigen::Vector2d(kH, kH));
        const Eigen::Vector2d dpm = camera.Distort(p + Eigen::Vector2d(kH, -kH));
        const Eigen::Vector2d dmp = camera.Distort(p + Eigen::Vector2d(-kH, kH));
        Eigen::Matrix2d jac;
        jac.col(0) = (dxp - dxm) / (2 * kH);
        jac.col(1) = (dyp - dym) / (2 * kH);
        if (!(jac.determinant() > 0) || p.dot(jac * p) < 0) return false;
        const Eigen::Vector2d dxx = (dxp - 2 * d0 + dxm) / (kH * kH);
        const Eigen::Vector2d dyy = (dyp - 2 * d0 + dym) / (kH * kH);
        const Eigen::Vector2d dxy = (dpp - dpm - dmp + dmm) / (4 * kH * kH);
        for (int c = 0; c < 2; ++c) {
          worst =
              std::max(worst, std::abs(dxx[c]) + 2 * std::abs(dxy[c]) + std::abs(dyy[c]));
        }
      }
    }
    *curvature = worst;
    return true;
  };
  double wide[4] = {box[0] - 0.1 * (box[2] - box[0]), box[1] - 0.1 * (box[3] - box[1]),
                    box[2] + 0.1 * (box[2] - box[0]), box[3] + 0.1 * (box[3] - box[1])};
  double curvature = 0;
  if (!distorted_) {
    curvature = 0;
  } else if (!grid_ok(wide, &curvature)) {
    for (int i = 0; i < 4; ++i) wide[i] = image_box_[i];
    if (!grid_ok(wide, &curvature)) {
      ThrowInputError(
          "camera '{}': the lens distortion folds over inside the image; check the "
          "distortion coefficients in the calibration",
          camera.name);
    }
  }
  for (int i = 0; i < 4; ++i) region_[i] = static_cast<float>(wide[i]);
  // Samples every 1/48 of the region: pad the sampled maximum.
  curvature_ = static_cast<float>(1.25 * curvature + (distorted_ ? 1e-6 : 0.0));
}

void CameraSilhouette::SetMask(const cv::Mat& mask) {
  S4D_CHECK(
      mask.type() == CV_8UC1 && mask.cols == camera_.width && mask.rows == camera_.height,
      "camera '{}': mask must be CV_8U {}x{}", camera_.name, camera_.width,
      camera_.height);
  mask_ = mask;
  const cv::Rect box = cv::boundingRect(mask);
  foreground_pixels_ = 0;
  if (box.area() == 0) {
    box_x0_ = box_y0_ = 0;
    box_x1_ = box_y1_ = -1;
    integral_.clear();
    return;
  }
  box_x0_ = box.x;
  box_y0_ = box.y;
  box_x1_ = box.x + box.width - 1;
  box_y1_ = box.y + box.height - 1;
  integral_stride_ = box.width + 1;
  integral_.assign(static_cast<size_t>(integral_stride_) * (box.height + 1), 0);
  for (int y = 0; y < box.height; ++y) {
    const uint8_t* row = mask.ptr<uint8_t>(box.y + y) + box.x;
    const int32_t* above = integral_.data() + static_cast<size_t>(y) * integral_stride_;
    int32_t* out = integral_.data() + static_cast<size_t>(y + 1) * integral_stride_;
    int32_t sum = 0;
    for (int x = 0; x < box.width; ++x) {
      sum += row[x] > 127 ? 1 : 0;
      out[x + 1] = above[x + 1] + sum;
    }
  }
  foreground_pixels_ = integral_.back();
}

int64_t CameraSilhouette::CountForeground(int x0, int y0, int x1, int y1) const {
  x0 = std::max(x0, box_x0_);
  y0 = std::max(y0, box_y0_);
  x1 = std::min(x1, box_x1_);
  y1 = std::min(y1, box_y1_);
  if (x0 > x1 || y0 > y1) return 0;
  x0 -= box_x0_;
  x1 -= box_x0_ - 1;
  y0 -= box_y0_;
  y1 -= box_y0_ - 1;
  const int32_t* I = integral_.data();
  const size_t s = integral_stride_;
  return static_cast<int64_t>(I[y1 * s + x1]) - I[y0 * s + x1] - I[y1 * s + x0] +
         I[y0 * s + x0];
}

void CameraSilhouette::Finish(float xn, float yn, ProjectedPoint* out) const {
  out->xn = xn;
  out->yn = yn;
  out->in_region = InRegion(xn, yn);
  if (!out->in_region) return;
  float xd = xn, yd = yn;
  if (distorted_) {
    const float r2 = xn * xn + yn * yn;
    const float radial = 1.0f + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
    xd = xn * radial + 2.0f * p1_ * xn * yn + p2_ * (r2 + 2.0f * xn * xn);
    yd = yn * radial + p1_ * (r2 + 2.0f * yn * yn) + 2.0f * p2_ * xn * yn;
  }
  out->u = fx_ * xd + skew_ * yd + cx_;
  out->v = fy_ * yd + cy_;
}

void CameraSilhouette::Project(const Eigen::Vector3f& p, ProjectedPoint* out) const {
  const float x = r_[0] * p.x() + r_[1] * p.y() + r_[2] * p.z() + t_[0];
  const float y = r_[3] * p.x() + r_[4] * p.y() + r_[5] * p.z() + t_[1];
  const float z = r_[6] * p.x() + r_[7] * p.y() + r_[8] * p.z() + t_[2];
  out->in_front = z > kNearZ;
  out->in_region = false;
  if (!out->in_front) return;
  const float inv = 1.0f / z;
  Finish(x * inv, y * inv, out);
}

void CameraSilhouette::ProjectLattice(const Eigen::Vector3f& origin, float step, int n,
                                      ProjectedPoint* out) const {
  const float base[3] = {
      r_[0] * origin.x() + r_[1] * origin.y() + r_[2] * origin.z() + t_[0],
      r_[3] * origin.x() + r_[4] * origin.y() + r_[5] * origin.z() + t_[1],
      r_[6] * origin.x() + r_[7] * origin.y() + r_[8] * origin.z() + t_[2]};
  // Columns of R scaled by the step: the camera-frame offsets along x, y, z.
  const float dx[3] = {r_[0] * step, r_[3] * step, r_[6] * step};
  const float dy[3] = {r_[1] * step, r_[4] * step, r_[7] * step};
  const float dz[3] = {r_[2] * step, r_[5] * step, r_[8] * step};
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i, ++out) {
        const float x = base[0] + i * dx[0] + j * dy[0] + k * dz[0];
        const float y = base[1] + i * dx[1] + j * dy[1] + k * dz[1];
        const float z = base[2] + i * dx[2] + j * dy[2] + k * dz[2];
        out->in_front = z > kNearZ;
        out->in_region = false;
        if (!out->in_front) continue;
        const float inv = 1.0f / z;
        Finish(x * inv, y * inv, out);
      }
    }
  }
}

PointView CameraSilhouette::TestPoint(const Eigen::Vector3f& point) const {
  ProjectedPoint p;
  Project(point, &p);
  if (!p.in_region) return PointView::kUnseen;
  const int px = static_cast<int>(std::floor(p.u + 0.5f));
  const int py = static_cast<int>(std::floor(p.v + 0.5f));
  if (px < 0 || py < 0 || px >= camera_.width || py >= camera_.height)
    return PointView::kUnseen;
  return mask_.ptr<uint8_t>(py)[px] > 127 ? PointView::kForeground
                                          : PointView::kBackground;
}

CellView CameraSilhouette::TestCell(const ProjectedPoint* const corners[8]) const {
  int front = 0, in_region = 0;
  for (int c = 0; c < 8; ++c) {
    front += corners[c]->in_front;
    in_region += corners[c]->in_region;
  }
  if (front == 0) return CellView::kUnseen;
  if (front < 8) return CellView::kMixed;
  float bx0 = corners[0]->xn, bx1 = bx0, by0 = corners[0]->yn, by1 = by0;
  for (int c = 1; c < 8; ++c) {
    bx0 = std::min(bx0, corners[c]->xn);
    bx1 = std::max(bx1, corners[c]->xn);
    by0 = std::min(by0, corners[c]->yn);
    by1 = std::max(by1, corners[c]->yn);
  }
  // The pinhole image of a convex cell in front is the hull of its corners.
  if (bx1 < image_box_[0] || bx0 > image_box_[2] || by1 < image_box_[1] ||
      by0 > image_box_[3]) {
    return CellView::kUnseen;
  }
  if (in_region < 8) return CellView::kMixed;
  float u0 = corners[0]->u, u1 = u0, v0 = corners[0]->v, v1 = v0;
  for (int c = 1; c < 8; ++c) {
    u0 = std::min(u0, corners[c]->u);
    u1 = std::max(u1, corners[c]->u);
    v0 = std::min(v0, corners[c]->v);
    v1 = std::max(v1, corners[c]->v);
  }
  const float diam2 = (bx1 - bx0) * (bx1 - bx0) + (by1 - by0) * (by1 - by0);
  const float margin = 0.5f * curvature_ * diam2 * pixel_scale_ + kRoundingSlackPx;
  // Nearest-pixel indices covered by the widened footprint.
  const int x0 = static_cast<int>(std::floor(u0 - margin + 0.5f));
  const int x1 = static_cast<int>(std::floor(u1 + margin + 0.5f));
  const int y0 = static_cast<int>(std::floor(v0 - margin + 0.5f));
  const int y1 = static_cast<int>(std::floor(v1 + margin + 0.5f));
  const int w = camera_.width, h = camera_.height;
  if (x1 < 0 || y1 < 0 || x0 >= w || y0 >= h) return CellView::kUnseen;
  const bool whole = x0 >= 0 && y0 >= 0 && x1 < w && y1 < h;
  const int cx0 = std::max(x0, 0), cy0 = std::max(y0, 0);
  const int cx1 = std::min(x1, w - 1), cy1 = std::min(y1, h - 1);
  const int64_t area = static_cast<int64_t>(cx1 - cx0 + 1) * (cy1 - cy0 + 1);
  const int64_t count = CountForeground(cx0, cy0, cx1, cy1);
  if (count == 0) return whole ? CellView::kCarve : CellView::kCarvePartial;
  if (count == area) return whole ? CellView::kKeepSeen : CellView::kKeepPartial;
  return CellView::kMixed;
}

}  // namespace studio4d::hull
