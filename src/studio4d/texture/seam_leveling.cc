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

  // The normal equations are a weighted graph Laplacian plus a diagonal:
  // collected as edges, then laid out in compressed columns directly (a
  // triplet list twice the size, grown and sorted, was most of the
  // levelling's time in a profile).
  struct Edge {
    int i, j;
    double w;
  };
  std::vector<Edge> edges;
  edges.reserve(3 * static_cast<size_t>(nt) + static_cast<size_t>(unknowns));
  std::vector<double> diagonal(unknowns, options.regularization * options.regularization);
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(unknowns, 3);
  // Adds w * (g_i - g_j - r)^2 to the normal equations.
  auto add_difference = [&](int i, int j, double w, const Eigen::Vector3d& r) {
    edges.push_back({i, j, w});
    diagonal[i] += w;
    diagonal[j] += w;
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
  // Rows: the diagonal, then each edge's -w in both rows; duplicates (an
  // edge shared by two triangles of a chart) merged after sorting a row.
  std::vector<int> starts(unknowns + 1, 0);
  for (const Edge& e : edges) {
    ++starts[e.i + 1];
    ++starts[e.j + 1];
  }
  for (int i = 0; i < unknowns; ++i) starts[i + 1] += starts[i] + 1;  // + the diagonal
  std::vector<std::pair<int, double>> entries(starts[unknowns]);
  {
    std::vector<int> fill(starts.begin(), starts.end() - 1);
    for (int i = 0; i < unknowns; ++i) entries[fill[i]++] = {i, diagonal[i]};
    for (const Edge& e : edges) {
      entries[fill[e.i]++] = {e.j, -e.w};
      entries[fill[e.j]++] = {e.i, -e.w};
    }
  }
  std::vector<int> outer(unknowns + 1, 0), inner;
  std::vector<double> values;
  inner.reserve(entries.size());
  values.reserve(entries.size());
  for (int i = 0; i < unknowns; ++i) {
    auto first = entries.begin() + starts[i], last = entries.begin() + starts[i + 1];
    std::sort(first, last,
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (auto it = first; it != last; ++it) {
      if (!inner.empty() && static_cast<int>(inner.size()) > outer[i] &&
          inner.back() == it->first) {
        values.back() += it->second;
      } else {
        inner.push_back(it->first);
        values.push_back(it->second);
      }
    }
    outer[i + 1] = static_cast<int>(inner.size());
  }
  // Symmetric: the rows are also the columns Eigen stores.
  Eigen::SparseMatrix<double> normal(unknowns, unknowns);
  normal.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), normal.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), normal.innerIndexPtr());
  std::copy(values.begin(), values.end(), normal.valuePtr());

  Eigen::MatrixX3d g(unknowns, 3);
  int iterations[3] = {0, 0, 0};
  // The channels are independent systems with one matrix: solved side by
  // side, one solver each (a solver records its iteration count).
  tbb::parallel_for(0, 3, [&](int ch) {
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
    cg.setMaxIterations(options.max_iterations);
    cg.setTolerance(options.tolerance);
    cg.compute(normal);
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
