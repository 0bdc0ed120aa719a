// Global colour adjustment of a labelled mesh (Lempitsky and Ivanov,
// "Seamless mosaicing of image-based texture maps", CVPR 2007, as applied by
// Waechter et al. 2014): every vertex gets one additive colour offset g_(v,l)
// per camera l used by the triangles around it, chosen by sparse linear least
// squares so that
//   - on a seam vertex, where triangles of cameras l1 != l2 meet, the two
//     corrected colours agree:  (f_(v,l1) + g_(v,l1)) - (f_(v,l2) + g_(v,l2)) = 0,
//   - along every edge inside a chart the offsets change slowly:
//     smoothness * (g_(v,l) - g_(w,l)) = 0,
//   - and, so that the solution is unique, regularization * g = 0,
// where f_(v,l) is vertex v's colour in camera l (a tent-weighted mean of
// the 3x3 pixels at its projection). The normal equations are solved by
// Jacobi-preconditioned conjugate gradients, the three colour channels side
// by side over one matrix.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/mesh/mesh.h"

namespace studio4d::texture {

struct SeamLevelingOptions {
  // Weight of the within-chart smoothness equations relative to the seam
  // equations (default 1: a seam's correction fades over a few triangles).
  double smoothness = 1.0;
  // Weight pulling every offset towards zero (default 0.05: small enough
  // that seams close, large enough that each chart keeps its mean level).
  double regularization = 0.05;
  int max_iterations = 500;
  // Conjugate gradients' relative residual (default 5e-3: offsets of ~10
  // levels to a tenth of a level or better).
  double tolerance = 5e-3;
  void Check() const;
};

struct SeamLevelingSummary {
  int seam_vertices = 0;
  int unknowns = 0;
  int iterations = 0;
  // RMS colour difference across the seams (8-bit levels, over channels),
  // before and after the adjustment.
  double seam_rms_before = 0;
  double seam_rms_after = 0;
};

// `labels`: camera per triangle (-1 unseen). `vertex_pixels[c]`: the pixel of
// every vertex in camera c (only used where camera c is some triangle's
// label). Returns three offsets per triangle (one per corner, BGR levels;
// zero for unseen triangles).
std::vector<Eigen::Vector3f> LevelSeams(
    const mesh::Mesh& mesh, const std::vector<int>& labels,
    const std::vector<std::vector<Eigen::Vector2f>>& vertex_pixels,
    const std::vector<cv::Mat>& images, const SeamLevelingOptions& options,
    SeamLevelingSummary* summary);

// Mean BGR around (x, y) (pixel centres at integers), the 3x3 pixels
// weighted as by a tent filter, clamped at the border.
Eigen::Vector3f SampleBgr3x3(const cv::Mat& image, float x, float y);
// Bilinear BGR at (x, y).
Eigen::Vector3f SampleBgr(const cv::Mat& image, float x, float y);

}  // namespace studio4d::texture
