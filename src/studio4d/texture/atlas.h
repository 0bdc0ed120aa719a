// The pieces of a texture atlas: shelf packing of chart rectangles, a texel
// rasterizer for triangles in atlas space, and the padding fill that keeps
// bilinear filtering and mip-maps from bleeding across chart borders.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace studio4d::texture {

// Packs rectangles into shelves of a strip `width` wide, tallest first.
// Returns each rectangle's top-left corner (input order) and the height
// used in *height. Every size must be at most `width` wide.
std::vector<cv::Point> PackShelves(const std::vector<cv::Size>& sizes, int width,
                                   int* height);

// Calls fn(x, y, barycentrics) for every texel of a width x height grid that
// the triangle (corners in texel units, texel (x, y) spans [x, x+1) x [y, y+1))
// covers: those whose centre is inside, and those that hold a corner, so that
// triangles smaller than a texel still own one. Barycentrics are clamped to
// the triangle for the corner texels.
template <typename Fn>
void ForEachTexel(const Eigen::Vector2f corner[3], int width, int height, Fn&& fn);

// Fills the texels of `rect` where covered == 0 from their covered
// neighbours (the mean of the 8-neighbourhood), `iterations` rings deep, and
// marks them covered; the rest of the rect gets the mean colour of its
// covered texels. atlas: CV_8UC3, covered: CV_8U, same size.
void FillPadding(cv::Mat* atlas, cv::Mat* covered, const cv::Rect& rect, int iterations);

// --- implementation --------------------------------------------------------

template <typename Fn>
void ForEachTexel(const Eigen::Vector2f corner[3], int width, int height, Fn&& fn) {
  const Eigen::Vector2f& a = corner[0];
  const Eigen::Vector2f& b = corner[1];
  const Eigen::Vector2f& c = corner[2];
  const float area = (b - a).x() * (c - a).y() - (c - a).x() * (b - a).y();
  const int x0 =
      std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int y0 =
      std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int x1 =
      std::min(width - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
  const int y1 =
      std::min(height - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
  if (std::abs(area) > 1e-12f) {
    const float inv = 1.0f / area;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2f p(x + 0.5f, y + 0.5f);
        const float l1 = ((p - a).x() * (c - a).y() - (c - a).x() * (p - a).y()) * inv;
        const float l2 = ((b - a).x() * (p - a).y() - (p - a).x() * (b - a).y()) * inv;
        const float l0 = 1.0f - l1 - l2;
        if (l0 >= 0 && l1 >= 0 && l2 >= 0) fn(x, y, Eigen::Vector3f(l0, l1, l2));
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    const int x = static_cast<int>(std::floor(corner[k].x()));
    const int y = static_cast<int>(std::floor(corner[k].y()));
    if (x < 0 || y < 0 || x >= width || y >= height) continue;
    Eigen::Vector3f bary = Eigen::Vector3f::Zero();
    bary[k] = 1.0f;
    fn(x, y, bary);
  }
}

}  // namespace studio4d::texture
