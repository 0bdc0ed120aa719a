// Seam levelling by sparse least squares (see seam_leveling.h).
#include "studio4d/texture/seam_leveling.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

namespace {

using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Rows in fixed blocks, each block's share of a dot product summed apart
// and the shares added in block order: the same sums, and so the same
// solution, whatever the number of threads.
constexpr int kBlockRows = 4096;

// Jacobi-preconditioned conjugate gradients from x = 0 on A x = b (A
// symmetric, in compressed rows), each of b's three columns its own system
// (own step lengths and stopping test, ||r|| <= tolerance ||b||), sharing
// each iteration's pass over the matrix. An iteration is three passes over
// the rows: q = A p with p.q; the updates of x and r with r.z and r.r;
// then p. z = D^-1 r is recomputed where it is needed rather than stored:
// the passes are bound by memory, and the same product gives the same bits.
// (Eigen's whole-matrix expressions made ten, and their column sums of these
// row-major arrays read with a stride: more time than the product.)
// Returns the iterations of the slowest column.
int SolveChannels(const std::vector<int>& outer, const std::vector<int>& inner,
                  const std::vector<double>& values, const std::vector<double>& diagonal,
                  const RowMatrixX3d& b, int max_iterations, double tolerance,
                  RowMatrixX3d* x_out) {
  const int n = static_cast<int>(b.rows());
  RowMatrixX3d& x = *x_out;
  x.setZero(n, 3);
  RowMatrixX3d r = b, p(n, 3), q(n, 3);
  std::vector<double> inverse_diagonal(n);
  const int blocks = (n + kBlockRows - 1) / kBlockRows;
  std::vector<Eigen::RowVector3d> share_a(blocks), share_b(blocks);
  const auto for_blocks = [&](const auto& body) {
    tbb::parallel_for(0, blocks, [&](int k) {
      body(k, k * kBlockRows, std::min(n, (k + 1) * kBlockRows));
    });
  };
  const auto total = [](const std::vector<Eigen::RowVector3d>& shares) {
    Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
    for (const Eigen::RowVector3d& share : shares) sum += share;
    return sum;
  };

  for_blocks([&](int k, int begin, int end) {
    Eigen::RowVector3d rz = Eigen::RowVector3d::Zero(), bb = Eigen::RowVector3d::Zero();
    for (int i = begin; i < end; ++i) {
      inverse_diagonal[i] = 1.0 / diagonal[i];
      const Eigen::RowVector3d z = inverse_diagonal[i] * r.row(i);
      p.row(i) = z;
      rz += r.row(i).cwiseProduct(z);
      bb += r.row(i).cwiseAbs2();
    }
    share_a[k] = rz;
    share_b[k] = bb;
  });
  Eigen::RowVector3d rz = total(share_a);
  const Eigen::RowVector3d b_squared = total(share_b);
  const Eigen::RowVector3d threshold =
      (tolerance * tolerance) * b_squared.cwiseMax(1e-300);
  bool active[3];
  for (int c = 0; c < 3; ++c) active[c] = b_squared[c] > threshold[c];
  int iterations = 0;
  while (iterations < max_iterations && (active[0] || active[1] || active[2])) {
    for_blocks([&](int k, int begin, int end) {
      Eigen::RowVector3d pq = Eigen::RowVector3d::Zero();
      for (int i = begin; i < end; ++i) {
        Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
        for (int e = outer[i]; e < outer[i + 1]; ++e) sum += values[e] * p.row(inner[e]);
        q.row(i) = sum;
        pq += p.row(i).cwiseProduct(sum);
      }
      share_a[k] = pq;
    });
    const Eigen::RowVector3d pq = total(share_a);
    Eigen::RowVector3d alpha = Eigen::RowVector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      if (active[c] && pq[c] > 0) alpha[c] = rz[c] / pq[c];
    }
    for_blocks([&](int k, int begin, int end) {
      Eigen::RowVector3d rz_next = Eigen::RowVector3d::Zero(),
                         residual = Eigen::RowVector3d::Zero();
      for (int i = begin; i < end; ++i) {
        x.row(i) += p.row(i).cwiseProduct(alpha);
        r.row(i) -= q.row(i).cwiseProduct(alpha);
        const Eigen::RowVector3d z = inverse_diagonal[i] * r.row(i);
        rz_next += r.row(i).cwiseProduct(z);
        residual += r.row(i).cwiseAbs2();
      }
      share_a[k] = rz_next;
      share_b[k] = residual;
    });
    const Eigen::RowVector3d rz_next = total(share_a), residual = total(share_b);
    Eigen::RowVector3d beta = Eigen::RowVector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      if (!active[c]) continue;
      if (!(alpha[c] > 0) || residual[c] <= threshold[c]) {
        active[c] = false;
        continue;
      }
      beta[c] = rz_next[c] / rz[c];
    }
    for_blocks([&](int, int begin, int end) {
      for (int i = begin; i < end; ++i) {
        const Eigen::RowVector3d z = inverse_diagonal[i] * r.row(i);
        p.row(i) = z + p.row(i).cwiseProduct(beta);
      }
    });
    rz = rz_next;
    ++iterations;
  }
  return iterations;
}

}  // namespace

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

  // Unknowns: one per (vertex, camera) pair used by a triangle's corner,
  // chained per vertex in flat arrays (a vertex has few cameras around it;
  // a list per vertex would be one allocation per vertex).
  std::vector<int> first_unknown(nv, -1), next_unknown, unknown_camera, unknown_vertex;
  next_unknown.reserve(nv + nv / 4);
  unknown_camera.reserve(nv + nv / 4);
  unknown_vertex.reserve(nv + nv / 4);
  std::vector<int> corner_unknown(3 * static_cast<size_t>(nt), -1);
  for (int t = 0; t < nt; ++t) {
    const int c = labels[t];
    if (c < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k];
      int id = first_unknown[v];
      while (id >= 0 && unknown_camera[id] != c) id = next_unknown[id];
      if (id < 0) {
        id = static_cast<int>(unknown_camera.size());
        unknown_camera.push_back(c);
        unknown_vertex.push_back(v);
        next_unknown.push_back(first_unknown[v]);
        first_unknown[v] = id;
      }
      corner_unknown[3 * t + k] = id;
    }
  }
  const int unknowns = static_cast<int>(unknown_camera.size());
  summary->unknowns = unknowns;
  if (unknowns == 0) return corner_offsets;
  std::vector<Eigen::Vector3f> f(unknowns);  // vertex colour per unknown
  tbb::parallel_for(tbb::blocked_range<int>(0, unknowns, 2048), [&](const auto& range) {
    for (int id = range.begin(); id < range.end(); ++id) {
      const Eigen::Vector2f& px = vertex_pixels[unknown_camera[id]][unknown_vertex[id]];
      f[id] = SampleBgr3x3(images[unknown_camera[id]], px.x(), px.y());
    }
  });

  // The normal equations are a weighted graph Laplacian plus a diagonal,
  // laid out row by row from the mesh: row (v, c) couples to the other
  // corners of v's triangles labelled c (smoothness; an edge inside a chart
  // borders two such triangles, so it counts twice) and to v's unknowns of
  // other cameras (the seam, weight 1). Rows are independent, so they are
  // built in parallel, counted first and then filled in place (an edge list
  // sorted into rows was most of the levelling's time in a profile).
  std::vector<int> incident_offsets(nv + 1, 0);
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++incident_offsets[tri[k] + 1];
  }
  for (int v = 0; v < nv; ++v) incident_offsets[v + 1] += incident_offsets[v];
  std::vector<int> incident(incident_offsets[nv]);
  {
    std::vector<int> fill(incident_offsets.begin(), incident_offsets.end() - 1);
    for (int t = 0; t < nt; ++t) {
      for (int k = 0; k < 3; ++k) incident[fill[mesh.triangles[t][k]]++] = t;
    }
  }
  const double w_smooth = options.smoothness * options.smoothness;
  const double w_regular = options.regularization * options.regularization;
  // Row i's off-diagonal entries (column, weight), merged and sorted.
  auto row_entries = [&](int i, std::vector<std::pair<int, double>>* out) {
    out->clear();
    const int v = unknown_vertex[i], c = unknown_camera[i];
    if (w_smooth > 0) {
      for (int k = incident_offsets[v]; k < incident_offsets[v + 1]; ++k) {
        const int t = incident[k];
        if (labels[t] != c) continue;
        for (int corner = 0; corner < 3; ++corner) {
          const int j = corner_unknown[3 * t + corner];
          if (j != i) out->emplace_back(j, w_smooth);
        }
      }
    }
    for (int j = first_unknown[v]; j >= 0; j = next_unknown[j]) {
      if (j != i) out->emplace_back(j, 1.0);
    }
    std::sort(out->begin(), out->end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    size_t merged = 0;
    for (size_t e = 0; e < out->size(); ++e) {
      if (merged > 0 && (*out)[merged - 1].first == (*out)[e].first) {
        (*out)[merged - 1].second += (*out)[e].second;
      } else {
        (*out)[merged++] = (*out)[e];
      }
    }
    out->resize(merged);
  };
  // Each row is built once: block by block into the block's own buffers,
  // then laid end to end (a pass counting the rows before one filling them
  // sorted every row twice, a third of the levelling).
  struct RowBlock {
    std::vector<int> lengths, columns;
    std::vector<double> weights;
  };
  const int row_blocks = (unknowns + kBlockRows - 1) / kBlockRows;
  std::vector<RowBlock> built(row_blocks);
  tbb::parallel_for(0, row_blocks, [&](int k) {
    RowBlock& block = built[k];
    const int begin = k * kBlockRows, end = std::min(unknowns, begin + kBlockRows);
    block.lengths.reserve(end - begin);
    std::vector<std::pair<int, double>> entries;
    for (int i = begin; i < end; ++i) {
      row_entries(i, &entries);
      block.lengths.push_back(static_cast<int>(entries.size()));
      for (const auto& [j, w] : entries) {
        block.columns.push_back(j);
        block.weights.push_back(w);
      }
    }
  });
  std::vector<int> outer(unknowns + 1, 0);
  for (int k = 0; k < row_blocks; ++k) {
    for (size_t r = 0; r < built[k].lengths.size(); ++r) {
      const int i = k * kBlockRows + static_cast<int>(r);
      outer[i + 1] = outer[i] + built[k].lengths[r] + 1;  // + the diagonal
    }
  }
  std::vector<int> inner(outer[unknowns]);
  std::vector<double> values(outer[unknowns]), diagonal(unknowns);
  RowMatrixX3d rhs(unknowns, 3);
  tbb::parallel_for(0, row_blocks, [&](int k) {
    const RowBlock& block = built[k];
    size_t entry = 0;
    for (size_t r = 0; r < block.lengths.size(); ++r) {
      const int i = k * kBlockRows + static_cast<int>(r);
      double sum = w_regular;
      int out = outer[i];
      bool placed = false;  // the diagonal, in column order
      for (int e = 0; e < block.lengths[r]; ++e, ++entry) {
        const int j = block.columns[entry];
        const double w = block.weights[entry];
        if (!placed && j > i) {
          inner[out++] = i;
          placed = true;
        }
        inner[out] = j;
        values[out++] = -w;
        sum += w;
      }
      if (!placed) inner[out++] = i;
      for (int e = outer[i]; e < outer[i + 1]; ++e) {
        if (inner[e] == i) values[e] = sum;
      }
      diagonal[i] = sum;
      // Seam equations g_i - g_j = f_j - f_i, summed over i's partners.
      Eigen::RowVector3d b = Eigen::RowVector3d::Zero();
      for (int j = first_unknown[unknown_vertex[i]]; j >= 0; j = next_unknown[j]) {
        if (j != i) b += (f[j] - f[i]).cast<double>().transpose();
      }
      rhs.row(i) = b;
    }
  });
  built.clear();
  double before = 0;
  int seam_pairs = 0;
  for (int v = 0; v < nv; ++v) {
    if (first_unknown[v] < 0 || next_unknown[first_unknown[v]] < 0) continue;
    ++summary->seam_vertices;
    for (int a = first_unknown[v]; a >= 0; a = next_unknown[a]) {
      for (int b = next_unknown[a]; b >= 0; b = next_unknown[b]) {
        before += (f[b] - f[a]).cast<double>().squaredNorm();
        ++seam_pairs;
      }
    }
  }

  RowMatrixX3d g;
  summary->iterations = SolveChannels(outer, inner, values, diagonal, rhs,
                                      options.max_iterations, options.tolerance, &g);

  double after = 0;
  for (int v = 0; v < nv; ++v) {
    for (int a = first_unknown[v]; a >= 0; a = next_unknown[a]) {
      for (int b = next_unknown[a]; b >= 0; b = next_unknown[b]) {
        const Eigen::RowVector3d ca = f[a].cast<double>().transpose() + g.row(a);
        const Eigen::RowVector3d cb = f[b].cast<double>().transpose() + g.row(b);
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
