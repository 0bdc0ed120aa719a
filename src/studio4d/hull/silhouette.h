// One camera's silhouette as the visual hull sees it: a fast float projection
// with the lens model, the exact point test (a point is foreground, background
// or not seen at all), and the conservative footprint test that lets the
// octree decide whole cells at once.
//
// The footprint of a cell is bounded by the rectangle around its projected
// corners, widened by a bound on how far the lens distortion can bend the
// projection of the cell away from that rectangle: for a twice differentiable
// map D with |second directional derivative| <= H, any convex combination x
// of corners c_i satisfies |D(x) - sum l_i D(c_i)| <= H/2 * diam^2 (Taylor with
// remainder about x). The rectangle is then tested with an integral image of
// the mask (Crow, "Summed-area tables for texture mapping", SIGGRAPH 1984), so
// a cell costs eight projections and four look-ups per camera, whatever its
// size.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/core/camera.h"

namespace studio4d::hull {

// What one camera says about one point.
enum class PointView : uint8_t {
  kUnseen = 0,      // behind the camera or outside its image: no vote
  kForeground = 1,  // projects onto a mask pixel > 127
  kBackground = 2,  // projects onto a mask pixel <= 127: carves the point
};

// What one camera says about every point of a closed cell.
enum class CellView : uint8_t {
  kCarve = 0,         // every point seen, every point background
  kKeepSeen = 1,      // every point seen, every point foreground
  kUnseen = 2,        // no point seen
  kKeepPartial = 3,   // no point background; some points may be unseen
  kMixed = 4,         // undecided at this size: refine
  kCarvePartial = 5,  // no point foreground; some points may be unseen
};

// A projected point, as the cell test needs it.
struct ProjectedPoint {
  float u = 0, v = 0;    // distorted pixel coordinates (valid when in_region)
  float xn = 0, yn = 0;  // undistorted normalised coordinates (valid when in_front)
  bool in_front = false;
  bool in_region =
      false;  // in front and inside the region where the lens model is trusted
};

class CameraSilhouette {
 public:
  // Precomputes what depends on the camera only (once per rig).
  explicit CameraSilhouette(const core::Camera& camera);

  // Per frame: the mask (CV_8U, the camera's size; the caller checks). Keeps a
  // shallow reference to it and builds the integral image over the bounding
  // rectangle of its foreground.
  void SetMask(const cv::Mat& mask);

  const core::Camera& camera() const { return camera_; }
  // Foreground pixels of the current mask.
  int64_t foreground_pixels() const { return foreground_pixels_; }

  void Project(const Eigen::Vector3f& point, ProjectedPoint* out) const;
  // Projects the (n+1)^3 lattice origin + step * (i, j, k), i fastest.
  void ProjectLattice(const Eigen::Vector3f& origin, float step, int n,
                      ProjectedPoint* out) const;

  PointView TestPoint(const Eigen::Vector3f& point) const;
  // The verdict on the closed cell whose eight corners projected to `corners`.
  CellView TestCell(const ProjectedPoint* const corners[8]) const;

 private:
  bool InRegion(float xn, float yn) const {
    return xn >= region_[0] && xn <= region_[2] && yn >= region_[1] && yn <= region_[3];
  }
  void Finish(float xn, float yn, ProjectedPoint* out) const;
  // Foreground pixels in the inclusive rectangle (already clipped to the image).
  int64_t CountForeground(int x0, int y0, int x1, int y1) const;

  core::Camera camera_;
  // Float copies of the model for the hot loops.
  float r_[9], t_[3];
  float fx_, fy_, cx_, cy_, skew_;
  float k1_, k2_, p1_, p2_, k3_;
  bool distorted_;
  // Bounding box of the undistorted image (xmin, ymin, xmax, ymax) and the
  // larger region in which the distortion polynomial is monotonic and trusted.
  float image_box_[4];
  float region_[4];
  // Bound on the second directional derivative of the distortion over the
  // region, in normalised units, and the largest pixel scale of K.
  float curvature_;
  float pixel_scale_;

  cv::Mat mask_;
  // Integral image of (mask > 127) over [box_x0_, box_x1_] x [box_y0_, box_y1_].
  int box_x0_ = 0, box_y0_ = 0, box_x1_ = -1, box_y1_ = -1;
  int integral_stride_ = 0;
  std::vector<int32_t> integral_;
  int64_t foreground_pixels_ = 0;
};

}  // namespace studio4d::hull
