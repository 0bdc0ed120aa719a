// Seam levelling by sparse least squares (see seam_leveling.h).
#include "studio4d/texture/seam_leveling.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>

#include "studio4d/core/error.h"

namespace studio4d::texture {

void SeamLevelingOptions::Check() const {
  S4D_CHECK(smoothness >= 0, "SeamLevelingOptions::smoothness must be >= 0");
  S4D_CHECK(regularization > 0, "SeamLevelingOptions::regularization must be > 0");
  S4D_CHECK(max_iterations >= 1, "SeamLevelingOptions::max_iterations must be >= 1");
  S4D_CHECK(tolerance > 0, "SeamLevelingOptions::tolerance must be > 0");
}

Eigen::Vector3f SampleBgr(const cv::Mat& image, float x, float y) {
  x = std::clamp(x, 0.0f, static_cast<float>(image.cols - 1));
  y = std::clamp(y, 0.0f, static_cast<float>(image.rows - 1));
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = x - x0, fy = y - y0;
  const cv::Vec3b* r0 = image.ptr<cv::Vec3b>(y0);
  const cv::Vec3b* r1 = image.ptr<cv::Vec3b>(y1);
  Eigen::Vector3f out;
  for (int k = 0; k < 3; ++k) {
    const float top = r0[x0][k] + fx * (r0[x1][k] - r0[x0][k]);
    const float bottom = r1[x0][k] + fx * (r1[x1][k] - r1[x0][k]);
    out[k] = top + fy * (bottom - top);
  }
  return out;
}

Eigen::Vector3f SampleBgr3x3(const cv::Mat& image, float x, float y) {
  // Four bilinear samples half a pixel off centre weigh the 3x3 pixels
  // around (x, y) like a tent filter, at a fraction of nine samples' cost.
  return 0.25f *
         (SampleBgr(image, x - 0.5f, y - 0.5f) + SampleBgr(image, x + 0.5f, y - 0.5f) +
          SampleBgr(image, x - 0.5f, y + 0.5f) + SampleBgr(image, x + 0.5f, y + 0.5f));
}

std::vector<Eigen::Vector3f> LevelSeams(
    const mesh::Mesh& mesh, const std::vector<int>& labels,
    const std::vector<std::vector<Eigen::Vector2f>>& vertex_pixels,
    const std::vector<cv::Mat>& images, const SeamLevelingOptions& options,
    SeamLevelingSummary* summary) {
  options.Check();
  const int nv = mesh.num_vertices(), nt = mesh.num_triangles();
  S4D_CHECK(labels.size() == static_cast<size_t>(nt),
            "LevelSeams: {} labels for {} triangles", labels.size(), nt);
  *summary = SeamLevelingSummary();
  std::vector<Eigen::Vector3f> corner_offsets(3 * static_cast<size_t>(nt),
                                              Eigen::Vector3f::Zero());

  // Unknowns: one per (vertex, camera) pair used by a triangle's corner.
  // Vertices have few cameras around them; a short list per vertex is enough.
  struct Slot {
    int camera;
    int unknown;
  };
  std::vector<std::vector<Slot>> slots(nv);
  std::vector<int> corner_unknown(3 * static_cast<size_t>(nt), -1);
  int unknowns = 0;
  std::vector<Eigen::Vector3f> f;  // vertex colour per unknown
  for (int t = 0; t < nt; ++t) {
    const int c = labels[t];
    if (c < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k];
      int id = -1;
      for (const Slot& s : slots[v]) {
        if (s.camera == c) id = s.unknown;
      }
      if (id < 0) {
        id = unknowns++;
        slots[v].push_back({c, id});
        const Eigen::Vector2f& px = vertex_pixels[c][v];
        f.push_back(SampleBgr3x3(images[c], px.x(), px.y()));
      }
      corner_unknown[3 * t + k] = id;
    }
  }
  summary->unknowns = unknowns;
  if (unknowns == 0) return corner_offsets;

  // Reserved up front: growing a vector of a million triplets copied them
  // over and over (half of the levelling's time in a profile).
  int64_t seam_pairs_total = 0;
  for (int v = 0; v < nv; ++v) {
    const int64_t k = static_cast<int64_t>(slots[v].size());
    seam_pairs_total += k * (k - 1) / 2;
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(4 * (seam_pairs_total + 3 * static_cast<int64_t>(nt)) + unknowns);
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(unknowns, 3);
  // Adds w * (g_i - g_j - r)^2 to the normal equations.
  auto add_difference = [&](int i, int j, double w, const Eigen::Vector3d& r) {
    triplets.emplace_back(i, i, w);
    triplets.emplace_back(j, j, w);
    triplets.emplace_back(i, j, -w);
    triplets.emplace_back(j, i, -w);
    rhs.row(i) += w * r.transpose();
    rhs.row(j) -= w * r.transpose();
  };
  double before = 0;
  int seam_pairs = 0;
  for (int v = 0; v < nv; ++v) {
    const auto& s = slots[v];
    if (s.size() < 2) continue;
    ++summary->seam_vertices;
    for (size_t a = 0; a < s.size(); ++a) {
      for (size_t b = a + 1; b < s.size(); ++b) {
        // Wanted: g_a - g_b = f_b - f_a.
        const Eigen::Vector3d r = (f[s[b].unknown] - f[s[a].unknown]).cast<double>();
        add_difference(s[a].unknown, s[b].unknown, 1.0, r);
        before += r.squaredNorm();
        ++seam_pairs;
      }
    }
  }
  const double w_smooth = options.smoothness * options.smoothness;
  for (int t = 0; t < nt; ++t) {
    if (labels[t] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      add_difference(corner_unknown[3 * t + k], corner_unknown[3 * t + (k + 1) % 3],
                     w_smooth, Eigen::Vector3d::Zero());
    }
  }
  const double w_reg = options.regularization * options.regularization;
  for (int i = 0; i < unknowns; ++i) triplets.emplace_back(i, i, w_reg);
  Eigen::SparseMatrix<double> normal(unknowns, unknowns);
  normal.setFromTriplets(triplets.begin(), triplets.end());

  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
  cg.setMaxIterations(options.max_iterations);
  cg.setTolerance(options.tolerance);
  cg.compute(normal);
  Eigen::MatrixX3d g(unknowns, 3);
  int iterations[3] = {0, 0, 0};
  // The channels are independent systems with one matrix: solved side by
  // side (solve() only reads the solver).
  tbb::parallel_for(0, 3, [&](int ch) {
    const Eigen::VectorXd x = cg.solve(rhs.col(ch));
    g.col(ch) = x;
    iterations[ch] = static_cast<int>(cg.iterations());
  });
  summary->iterations = std::max({iterations[0], iterations[1], iterations[2]});

  double after = 0;
  for (int v = 0; v < nv; ++v) {
    const auto& s = slots[v];
    for (size_t a = 0; a < s.size(); ++a) {
      for (size_t b = a + 1; b < s.size(); ++b) {
        const Eigen::Vector3d ca =
            f[s[a].unknown].cast<double>() + g.row(s[a].unknown).transpose();
        const Eigen::Vector3d cb =
            f[s[b].unknown].cast<double>() + g.row(s[b].unknown).transpose();
        after += (ca - cb).squaredNorm();
      }
    }
  }
  if (seam_pairs > 0) {
    summary->seam_rms_before = std::sqrt(before / (3.0 * seam_pairs));
    summary->seam_rms_after = std::sqrt(after / (3.0 * seam_pairs));
  }
  for (size_t corner = 0; corner < corner_unknown.size(); ++corner) {
    const int id = corner_unknown[corner];
    if (id >= 0) corner_offsets[corner] = g.row(id).transpose().cast<float>();
  }
  return corner_offsets;
}

}  // namespace studio4d::texture
