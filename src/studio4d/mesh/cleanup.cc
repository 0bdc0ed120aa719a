// Component filtering, Taubin smoothing, decimation (meshoptimizer), welding.
#include "studio4d/mesh/cleanup.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <vector>

#include <meshoptimizer.h>
#include <Eigen/Geometry>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "studio4d/core/error.h"
#include "studio4d/core/vector_clones.h"
#include "studio4d/mesh/topology.h"

namespace studio4d::mesh {

void ComponentFilterOptions::Check() const {
  S4D_CHECK(min_triangles >= 0,
            "ComponentFilterOptions::min_triangles must be >= 0, got {}", min_triangles);
  S4D_CHECK(min_area_fraction >= 0 && min_area_fraction <= 1,
            "ComponentFilterOptions::min_area_fraction must be in [0, 1], got {}",
            min_area_fraction);
}

void TaubinOptions::Check() const {
  S4D_CHECK(iterations >= 0, "TaubinOptions::iterations must be >= 0, got {}",
            iterations);
  S4D_CHECK(lambda > 0 && lambda < 1, "TaubinOptions::lambda must be in (0, 1), got {}",
            lambda);
  S4D_CHECK(mu > -1 && mu < -lambda,
            "TaubinOptions::mu must be in (-1, -lambda) = (-1, {}), got {}", -lambda, mu);
}

void DecimateOptions::Check() const {
  S4D_CHECK(target_triangles > 0, "DecimateOptions::target_triangles must be > 0, got {}",
            target_triangles);
  S4D_CHECK(max_relative_error > 0 && max_relative_error <= 1,
            "DecimateOptions::max_relative_error must be in (0, 1], got {}",
            max_relative_error);
}

namespace {

// Keeps the triangles (and their corner UVs) where keep[t] is true.
void KeepTriangles(Mesh* mesh, const std::vector<bool>& keep) {
  const bool uvs = !mesh->corner_uvs.empty();
  size_t out = 0;
  for (size_t t = 0; t < mesh->triangles.size(); ++t) {
    if (!keep[t]) continue;
    mesh->triangles[out] = mesh->triangles[t];
    if (uvs) {
      for (int k = 0; k < 3; ++k)
        mesh->corner_uvs[3 * out + k] = mesh->corner_uvs[3 * t + k];
    }
    ++out;
  }
  mesh->triangles.resize(out);
  if (uvs) mesh->corner_uvs.resize(3 * out);
}

// Keeps vertex v where new_index[v] >= 0, moving it to new_index[v] (which
// must preserve order), and renumbers the triangles.
void RemapVertices(Mesh* mesh, const std::vector<int>& new_index, int count) {
  auto compact = [&](std::vector<Eigen::Vector3f>& values) {
    if (values.empty()) return;
    for (size_t v = 0; v < new_index.size(); ++v) {
      if (new_index[v] >= 0) values[new_index[v]] = values[v];
    }
    values.resize(count);
  };
  compact(mesh->positions);
  compact(mesh->normals);
  compact(mesh->colors);
  for (Eigen::Vector3i& t : mesh->triangles) {
    for (int k = 0; k < 3; ++k) t[k] = new_index[t[k]];
  }
}

class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(n) {
    std::iota(parent_.begin(), parent_.end(), 0);
  }
  int Find(int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];  // path halving
      x = parent_[x];
    }
    return x;
  }
  void Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<int> parent_;
};

double TriangleArea(const Mesh& mesh, const Eigen::Vector3i& t) {
  const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>();
  return 0.5 * (mesh.positions[t[1]].cast<double>() - a)
                   .cross(mesh.positions[t[2]].cast<double>() - a)
                   .norm();
}

// Components connected through shared vertices, over the vertices that
// triangles use (TopologyReport::components, for a fraction of its cost).
int CountComponents(const Mesh& mesh) {
  DisjointSets sets(mesh.num_vertices());
  std::vector<char> used(mesh.num_vertices(), 0);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    sets.Union(t[0], t[1]);
    sets.Union(t[1], t[2]);
    used[t[0]] = used[t[1]] = used[t[2]] = 1;
  }
  int count = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) count += used[v] && sets.Find(v) == v;
  return count;
}

}  // namespace

int RemoveUnreferencedVertices(Mesh* mesh) {
  S4D_CHECK(mesh != nullptr, "mesh is null");
  std::vector<int> new_index(mesh->positions.size(), -1);
  for (const Eigen::Vector3i& t : mesh->triangles) {
    for (int k = 0; k < 3; ++k) new_index[t[k]] = 0;
  }
  int count = 0;
  for (int& index : new_index) {
    if (index == 0) index = count++;
  }
  const int removed = mesh->num_vertices() - count;
  if (removed > 0) RemapVertices(mesh, new_index, count);
  return removed;
}

ComponentFilterStats RemoveSmallComponents(Mesh* mesh,
                                           const ComponentFilterOptions& options) {
  options.Check();
  S4D_CHECK(mesh != nullptr, "mesh is null");
  mesh->Check();
  ComponentFilterStats stats;
  if (mesh->triangles.empty()) return stats;

  DisjointSets sets(mesh->num_vertices());
  for (const Eigen::Vector3i& t : mesh->triangles) {
    sets.Union(t[0], t[1]);
    sets.Union(t[0], t[2]);
  }
  // Per component, indexed by its root vertex: triangles and area. Dense
  // arrays: a hash map's lookup per triangle was a fifth of this filter's
  // time on a live frame's 60k triangles.
  const int nv = mesh->num_vertices();
  std::vector<int> root_of_triangle(mesh->triangles.size());
  std::vector<int> count(nv, 0);
  std::vector<double> component_area(nv, 0.0);
  double total_area = 0;
  for (size_t t = 0; t < mesh->triangles.size(); ++t) {
    const int root = sets.Find(mesh->triangles[t][0]);
    root_of_triangle[t] = root;
    const double area = TriangleArea(*mesh, mesh->triangles[t]);
    ++count[root];
    component_area[root] += area;
    total_area += area;
  }
  // Roots in ascending order, so ties go to the lower root.
  int largest = -1;
  double largest_area = -1;
  for (int root = 0; root < nv; ++root) {
    if (count[root] == 0) continue;
    ++stats.components;
    if (component_area[root] > largest_area) {
      largest = root;
      largest_area = component_area[root];
    }
  }
  std::vector<uint8_t> keep_component(nv, 0);
  for (int root = 0; root < nv; ++root) {
    if (count[root] == 0) continue;
    bool keep = count[root] >= options.min_triangles &&
                component_area[root] >= options.min_area_fraction * total_area;
    if (options.keep_largest_only) keep = keep && root == largest;
    keep_component[root] = keep;
    if (!keep) {
      ++stats.components_removed;
      stats.triangles_removed += count[root];
    }
  }
  if (stats.components_removed == 0) return stats;
  std::vector<bool> keep(mesh->triangles.size());
  for (size_t t = 0; t < keep.size(); ++t) keep[t] = keep_component[root_of_triangle[t]];
  KeepTriangles(mesh, keep);
  stats.vertices_removed = RemoveUnreferencedVertices(mesh);
  return stats;
}

namespace {

// Neighbour slots of a vertex's fixed-width row: most rows, then the wider
// ones (a marching-cubes vertex has 3 to 12 neighbours; about 1.5% of a
// 5 mm hull's have more than 8).
constexpr int kUmbrellaSlots = 8;
constexpr int kWideUmbrellaSlots = 16;

// Four doubles in one register where the target has them (GCC's vector
// extension: 256-bit in the AVX2 clone, two SSE2 halves in the baseline).
typedef double Double4 __attribute__((vector_size(32)));

// One umbrella step for vertex v: next = p + factor (mean of the neighbours
// - p), positions as 4 doubles a vertex, its neighbours in kSlots slots of
// `row` padded with the zero vertex. Summed slot by slot and divided, as a
// Vector3d loop would, so that every clone gives the same bits (no FMA in
// either target). Loads through memcpy: the positions are 8-byte aligned
// only, and a function returning a 256-bit vector would change the
// baseline's ABI.
template <int kSlots>
[[gnu::always_inline]] inline void UmbrellaVertex(const double* p, const int* row, int v,
                                                  double count, double factor,
                                                  double* next) {
  Double4 mean = {0, 0, 0, 0}, q, x;
  for (int i = 0; i < kSlots; ++i) {
    std::memcpy(&q, p + 4 * static_cast<size_t>(row[i]), sizeof q);
    mean += q;
  }
  std::memcpy(&x, p + 4 * static_cast<size_t>(v), sizeof x);
  const Double4 y = x + factor * (mean / count - x);
  std::memcpy(next + 4 * static_cast<size_t>(v), &y, sizeof y);
}

// Vertices [begin, end), row v at slots + kUmbrellaSlots v.
S4D_VECTOR_CLONES void UmbrellaStep(const double* p, const int* slots,
                                    const double* count, int begin, int end,
                                    double factor, double* next) {
  for (int v = begin; v < end; ++v) {
    UmbrellaVertex<kUmbrellaSlots>(p, slots + static_cast<size_t>(v) * kUmbrellaSlots, v,
                                   count[v], factor, next);
  }
}

// The m vertices of `wide`, row j at slots + kWideUmbrellaSlots j.
S4D_VECTOR_CLONES void WideUmbrellaStep(const double* p, const int* wide,
                                        const int* slots, const double* count, int m,
                                        double factor, double* next) {
  for (int j = 0; j < m; ++j) {
    UmbrellaVertex<kWideUmbrellaSlots>(
        p, slots + static_cast<size_t>(j) * kWideUmbrellaSlots, wide[j], count[wide[j]],
        factor, next);
  }
}

}  // namespace

void TaubinSmooth(Mesh* mesh, const TaubinOptions& options) {
  options.Check();
  S4D_CHECK(mesh != nullptr, "mesh is null");
  mesh->Check();
  const int n = mesh->num_vertices();
  if (n == 0 || options.iterations == 0) return;

  // Edge neighbours in compressed rows, each row ascending with each edge
  // once, even where two triangles share it: bucketed by vertex, then each
  // short row sorted (a sort of all the edges was a sixth of the smoothing
  // of a 250k-triangle hull).
  std::vector<int> row(n + 1, 0);
  for (const Eigen::Vector3i& t : mesh->triangles) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      if (a == b) continue;
      ++row[a + 1];
      ++row[b + 1];
    }
  }
  std::partial_sum(row.begin(), row.end(), row.begin());
  std::vector<int> neighbours(row[n]);
  {
    std::vector<int> fill(row.begin(), row.end() - 1);
    for (const Eigen::Vector3i& t : mesh->triangles) {
      for (int k = 0; k < 3; ++k) {
        const int a = t[k], b = t[(k + 1) % 3];
        if (a == b) continue;
        neighbours[fill[a]++] = b;
        neighbours[fill[b]++] = a;
      }
    }
  }
  // Sorted and made unique row by row, compacted in place.
  int kept = 0;
  for (int v = 0; v < n; ++v) {
    const auto first = neighbours.begin() + row[v],
               last = neighbours.begin() + row[v + 1];
    std::sort(first, last);
    const auto end = std::unique(first, last);
    row[v] = kept;
    for (auto it = first; it != end; ++it) neighbours[kept++] = *it;  // kept <= it
  }
  row[n] = kept;
  neighbours.resize(kept);

  // Double precision: the two steps nearly cancel, and float round-off over
  // many iterations would drift the volume. Four doubles a vertex (x, y, z,
  // 0), so that a neighbour is one 256-bit load in the AVX2 clone of the
  // step; index n is a zero vertex, the padding of the fixed-width rows.
  std::vector<double> p(4 * static_cast<size_t>(n + 1), 0.0), next(p.size(), 0.0);
  for (int v = 0; v < n; ++v) {
    for (int k = 0; k < 3; ++k) p[4 * v + k] = mesh->positions[v][k];
  }
  // Each row padded to kUmbrellaSlots neighbours with index n, the zero
  // vertex: a loop of fixed length has no exit to mispredict, and adding
  // zeros after a row's own sum leaves it as it was. The longer rows are
  // redone afterwards in kWideUmbrellaSlots, and those longer still, or
  // empty (an isolated vertex stays), from their full rows.
  std::vector<int> slots(static_cast<size_t>(n) * kUmbrellaSlots, n);
  std::vector<double> count(n);
  std::vector<int> wide, wide_slots, irregular;
  for (int v = 0; v < n; ++v) {
    const int c = row[v + 1] - row[v];
    // Rows redone later get a count that does not trap: any.
    count[v] = c == 0 ? 1 : c;
    std::vector<int>::iterator out;
    if (c == 0 || c > kWideUmbrellaSlots) {
      irregular.push_back(v);
      continue;
    } else if (c > kUmbrellaSlots) {
      wide.push_back(v);
      wide_slots.resize(wide_slots.size() + kWideUmbrellaSlots, n);
      out = wide_slots.end() - kWideUmbrellaSlots;
    } else {
      out = slots.begin() + static_cast<size_t>(v) * kUmbrellaSlots;
    }
    std::copy(neighbours.begin() + row[v], neighbours.begin() + row[v + 1], out);
  }
  auto step = [&](double factor) {
    // Each vertex reads the previous positions only: vertices in parallel.
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 4096), [&](const auto& range) {
      UmbrellaStep(p.data(), slots.data(), count.data(), range.begin(), range.end(),
                   factor, next.data());
    });
    WideUmbrellaStep(p.data(), wide.data(), wide_slots.data(), count.data(),
                     static_cast<int>(wide.size()), factor, next.data());
    for (int v : irregular) {
      double mean[3] = {0, 0, 0};
      for (int i = row[v]; i < row[v + 1]; ++i) {
        for (int k = 0; k < 3; ++k) mean[k] += p[4 * neighbours[i] + k];
      }
      const int c = row[v + 1] - row[v];
      for (int k = 0; k < 3; ++k) {
        const double x = p[4 * v + k];
        next[4 * v + k] = c == 0 ? x : x + factor * (mean[k] / c - x);
      }
    }
    p.swap(next);
  };
  // The constraint's view of the positions, copied out and back only when
  // it runs (every few pairs).
  auto unpack = [&](std::vector<Eigen::Vector3d>* out) {
    out->resize(n);
    for (int v = 0; v < n; ++v)
      (*out)[v] = Eigen::Vector3d(p[4 * v], p[4 * v + 1], p[4 * v + 2]);
  };
  std::vector<Eigen::Vector3d> before, after;
  const int every = std::max(1, options.constrain_every);
  for (int i = 0; i < options.iterations; ++i) {
    if (options.constrain && i % every == 0) unpack(&before);
    step(options.lambda);
    step(options.mu);
    if (options.constrain && ((i + 1) % every == 0 || i + 1 == options.iterations)) {
      unpack(&after);
      options.constrain(before, &after);
      S4D_CHECK(static_cast<int>(after.size()) == n,
                "the constraint resized the positions");
      for (int v = 0; v < n; ++v) {
        for (int k = 0; k < 3; ++k) p[4 * v + k] = after[v][k];
      }
    }
  }
  for (int v = 0; v < n; ++v) {
    mesh->positions[v] =
        Eigen::Vector3d(p[4 * v], p[4 * v + 1], p[4 * v + 2]).cast<float>();
  }
  if (options.update_normals && mesh->has_normals()) mesh->ComputeNormals();
}

namespace {

// One meshoptimizer pass towards `target` triangles; returns the index list.
// With `lock_border` the vertices on open edges of `indices` stay.
std::vector<unsigned int> Simplify(const std::vector<Eigen::Vector3f>& positions,
                                   const std::vector<unsigned int>& indices, int target,
                                   const DecimateOptions& options, bool lock_border,
                                   float* relative_error) {
  std::vector<unsigned int> simplified(indices.size());
  const size_t count = meshopt_simplify(
      simplified.data(), indices.data(), indices.size(), positions[0].data(),
      positions.size(), sizeof(Eigen::Vector3f), 3 * static_cast<size_t>(target),
      static_cast<float>(options.max_relative_error),
      lock_border ? meshopt_SimplifyLockBorder : 0, relative_error);
  simplified.resize(count);
  return simplified;
}

// The mesh with these triangles (and only the vertices they use, in their
// order). The simplifier can fold a thin region into a flap: two triangles
// on the same three vertices, back to back, hanging on a non-manifold edge.
// A flap encloses nothing, so both go (of n copies, n % 2 stay: the first).
// Copies are found by sorting the triangles' vertex sets, not by hashing, and
// only the vertices kept are copied: a hash map and a copy of the whole
// mesh made this a fifth of a decimation.
Mesh WithTriangles(const Mesh& mesh, const std::vector<unsigned int>& indices) {
  const size_t n = indices.size() / 3;
  // The sorted vertex set, then the triangle's index.
  std::vector<std::array<uint32_t, 4>> keys(n);
  for (size_t t = 0; t < n; ++t) {
    std::array<uint32_t, 4>& key = keys[t];
    key = {indices[3 * t], indices[3 * t + 1], indices[3 * t + 2],
           static_cast<uint32_t>(t)};
    std::sort(key.begin(), key.begin() + 3);
  }
  std::sort(keys.begin(), keys.end());
  const auto same_vertices = [](const std::array<uint32_t, 4>& a,
                                const std::array<uint32_t, 4>& b) {
    return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
  };
  std::vector<char> keep(n, 0);
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    while (j < n && same_vertices(keys[j], keys[i])) ++j;
    if ((j - i) % 2 == 1) keep[keys[i][3]] = 1;  // the lowest index of the copies
    i = j;
  }
  std::vector<int> new_index(mesh.positions.size(), -1);
  for (size_t t = 0; t < n; ++t) {
    if (!keep[t]) continue;
    for (int k = 0; k < 3; ++k) new_index[indices[3 * t + k]] = 0;
  }
  int count = 0;
  for (int& index : new_index) {
    if (index == 0) index = count++;
  }
  Mesh out;
  const auto gather = [&](const std::vector<Eigen::Vector3f>& from,
                          std::vector<Eigen::Vector3f>* to) {
    if (from.empty()) return;
    to->resize(count);
    for (size_t v = 0; v < from.size(); ++v) {
      if (new_index[v] >= 0) (*to)[new_index[v]] = from[v];
    }
  };
  gather(mesh.positions, &out.positions);
  gather(mesh.normals, &out.normals);
  gather(mesh.colors, &out.colors);
  out.texture = mesh.texture;
  out.triangles.reserve(n);
  for (size_t t = 0; t < n; ++t) {
    if (!keep[t]) continue;
    out.triangles.emplace_back(new_index[indices[3 * t]], new_index[indices[3 * t + 1]],
                               new_index[indices[3 * t + 2]]);
  }
  return out;
}

}  // namespace

DecimateStats Decimate(Mesh* mesh, const DecimateOptions& options,
                       const std::vector<Eigen::Vector3f>* collapse_positions) {
  options.Check();
  S4D_CHECK(mesh != nullptr, "mesh is null");
  mesh->Check();
  S4D_CHECK(collapse_positions == nullptr ||
                collapse_positions->size() == mesh->positions.size(),
            "Decimate: collapse_positions must hold one position per vertex");
  const std::vector<Eigen::Vector3f>& positions =
      collapse_positions != nullptr ? *collapse_positions : mesh->positions;
  S4D_CHECK(mesh->corner_uvs.empty(),
            "Decimate needs a mesh without corner UVs: decimate before texturing");
  DecimateStats stats;
  stats.triangles_before = stats.triangles_after = mesh->num_triangles();
  stats.vertices_before = stats.vertices_after = mesh->num_vertices();
  if (mesh->num_triangles() <= options.target_triangles) return stats;

  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "positions must be packed");
  std::vector<unsigned int> indices(3 * mesh->triangles.size());
  for (size_t t = 0; t < mesh->triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k)
      indices[3 * t + k] = static_cast<unsigned int>(mesh->triangles[t][k]);
  }
  // The output's report is needed anyway (the caller can take it); the
  // input's full report, a third of the cost of a pass at 250k triangles,
  // only when an output fails, to tell whether the input was closed.
  const int components_before = CountComponents(*mesh);
  std::optional<TopologyReport> input_report;
  std::vector<int> defects;  // of the last trial that failed, its vertex indices
  const auto keeps = [&](const Mesh& m, TopologyReport* report) {
    *report = AnalyzeTopology(m, &defects);
    if (report->IsClosedManifold() && report->components == components_before)
      return true;
    if (!input_report) input_report = AnalyzeTopology(*mesh);
    return !input_report->IsClosedManifold();  // an input not closed has nothing to keep
  };
  float relative_error = 0;
  Mesh best =
      WithTriangles(*mesh, Simplify(positions, indices, options.target_triangles, options,
                                    options.lock_border, &relative_error));
  bool kept = keeps(best, &stats.topology);
  stats.topology_checked = true;
  // A collapse across a thin gap (an arm close to the body) joins the two
  // sides at an edge or a vertex, which then has two fans. Where a pass did
  // that, the next one leaves the original triangles within a ball around
  // it alone (cut out, their rim a locked border) and simplifies the rest;
  // a ball that was not enough grows. A few passes, each the cost of one.
  struct Ball {
    Eigen::Vector3f centre;
    float radius;
  };
  std::vector<Ball> balls;
  constexpr int kMaxGuardedPasses = 3;
  for (int pass = 0; !kept && pass < kMaxGuardedPasses; ++pass) {
    for (Ball& ball : balls) ball.radius *= 1.5f;
    // Each defect's ball reaches twice its longest edge in the failed trial:
    // the span of the collapses that made it.
    std::vector<float> reach(best.num_vertices(), -1.0f);
    for (int v : defects) reach[v] = 0;
    for (const Eigen::Vector3i& t : best.triangles) {
      for (int k = 0; k < 3; ++k) {
        if (reach[t[k]] < 0) continue;
        const float a = (best.positions[t[k]] - best.positions[t[(k + 1) % 3]]).norm();
        const float b = (best.positions[t[k]] - best.positions[t[(k + 2) % 3]]).norm();
        reach[t[k]] = std::max({reach[t[k]], a, b});
      }
    }
    for (int v : defects) balls.push_back({best.positions[v], 2 * reach[v]});
    std::vector<char> guarded(mesh->num_vertices(), 0);
    for (int v = 0; v < mesh->num_vertices(); ++v) {
      for (const Ball& ball : balls) {
        if ((mesh->positions[v] - ball.centre).squaredNorm() <=
            ball.radius * ball.radius) {
          guarded[v] = 1;
          break;
        }
      }
    }
    std::vector<unsigned int> rest, kept_as_is;
    for (size_t t = 0; t < mesh->triangles.size(); ++t) {
      const Eigen::Vector3i& tri = mesh->triangles[t];
      std::vector<unsigned int>& to =
          guarded[tri[0]] || guarded[tri[1]] || guarded[tri[2]] ? kept_as_is : rest;
      to.insert(to.end(), {indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]});
    }
    const int kept_triangles = static_cast<int>(kept_as_is.size() / 3);
    // Balls that hold a large share of the mesh would keep it near its size.
    if (kept_triangles > options.target_triangles / 4) break;
    std::vector<unsigned int> trial_indices =
        Simplify(positions, rest, options.target_triangles - kept_triangles, options,
                 /*lock_border=*/true, &relative_error);
    trial_indices.insert(trial_indices.end(), kept_as_is.begin(), kept_as_is.end());
    Mesh trial = WithTriangles(*mesh, trial_indices);
    stats.guarded_passes = pass + 1;
    stats.guarded_triangles = kept_triangles;
    kept = keeps(trial, &stats.topology);
    best = std::move(trial);
  }
  if (!kept) {
    // Collapses that pinch the surface come late, at low counts: search for
    // the smallest target that keeps it closed, between the one that failed
    // and the mesh as it is (which keeps it, trivially). A dozen passes.
    int bad = options.target_triangles, good = mesh->num_triangles();
    best = *mesh;
    stats.topology = *input_report;  // computed when the first output failed
    float best_error = 0;
    while (good - bad > std::max(16, good / 64)) {
      const int mid = bad + (good - bad) / 2;
      float error = 0;
      Mesh trial = WithTriangles(
          *mesh, Simplify(positions, indices, mid, options, options.lock_border, &error));
      TopologyReport report;
      if (keeps(trial, &report)) {
        good = mid;
        best = std::move(trial);
        best_error = error;
        stats.topology = report;
      } else {
        bad = mid;
      }
    }
    relative_error = best_error;
    stats.stopped_for_topology = true;
  }
  stats.error =
      relative_error * meshopt_simplifyScale(positions[0].data(), positions.size(),
                                             sizeof(Eigen::Vector3f));
  *mesh = std::move(best);
  stats.triangles_after = mesh->num_triangles();
  stats.vertices_after = mesh->num_vertices();
  return stats;
}

WeldStats WeldVertices(Mesh* mesh) {
  S4D_CHECK(mesh != nullptr, "mesh is null");
  mesh->Check();
  WeldStats stats;
  const int n = mesh->num_vertices();
  struct KeyHash {
    size_t operator()(const std::array<uint32_t, 3>& k) const {
      uint64_t h = k[0];
      h = h * 0x9E3779B97F4A7C15ull ^ k[1];
      h = h * 0x9E3779B97F4A7C15ull ^ k[2];
      return static_cast<size_t>(h ^ (h >> 29));
    }
  };
  std::unordered_map<std::array<uint32_t, 3>, int, KeyHash> first_with;
  first_with.reserve(n);
  std::vector<int> target(n);
  int count = 0;
  std::vector<int> new_index(n, -1);
  for (int v = 0; v < n; ++v) {
    std::array<uint32_t, 3> key;
    for (int k = 0; k < 3; ++k) {
      const float c = mesh->positions[v][k] + 0.0f;  // -0.0 + 0.0 is +0.0
      std::memcpy(&key[k], &c, 4);
    }
    const auto [it, inserted] = first_with.emplace(key, v);
    target[v] = it->second;
    if (inserted) new_index[v] = count++;
  }
  stats.vertices_merged = n - count;
  if (stats.vertices_merged == 0) return stats;

  // Accumulate attributes into the surviving vertex.
  if (mesh->has_normals()) {
    std::vector<Eigen::Vector3f> sum(n, Eigen::Vector3f::Zero());
    for (int v = 0; v < n; ++v) sum[target[v]] += mesh->normals[v];
    for (int v = 0; v < n; ++v) {
      if (target[v] != v) continue;
      const float length = sum[v].norm();
      if (length > 0) mesh->normals[v] = sum[v] / length;  // else: opposite normals, keep
    }
  }
  if (mesh->has_colors()) {
    std::vector<Eigen::Vector3f> sum(n, Eigen::Vector3f::Zero());
    std::vector<int> members(n, 0);
    for (int v = 0; v < n; ++v) {
      sum[target[v]] += mesh->colors[v];
      ++members[target[v]];
    }
    for (int v = 0; v < n; ++v) {
      if (target[v] == v) mesh->colors[v] = sum[v] / static_cast<float>(members[v]);
    }
  }
  for (Eigen::Vector3i& t : mesh->triangles) {
    for (int k = 0; k < 3; ++k) t[k] = target[t[k]];
  }
  std::vector<bool> keep(mesh->triangles.size());
  for (size_t t = 0; t < keep.size(); ++t) {
    const Eigen::Vector3i& tri = mesh->triangles[t];
    keep[t] = tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2];
    stats.triangles_removed += !keep[t];
  }
  if (stats.triangles_removed > 0) KeepTriangles(mesh, keep);
  RemapVertices(mesh, new_index, count);
  return stats;
}

CleanMeshStats CleanMesh(Mesh* mesh, const CleanMeshOptions& options) {
  CleanMeshStats stats;
  if (options.min_component_area_fraction > 0 && mesh->num_triangles() > 0) {
    ComponentFilterOptions filter;
    filter.min_area_fraction = options.min_component_area_fraction;
    stats.components = RemoveSmallComponents(mesh, filter);
  }
  if (options.smooth_iterations > 0 && mesh->num_triangles() > 0) {
    TaubinOptions taubin;
    taubin.iterations = options.smooth_iterations;
    TaubinSmooth(mesh, taubin);
  }
  if (options.target_triangles > 0 && mesh->num_triangles() > options.target_triangles) {
    DecimateOptions decimate;
    decimate.target_triangles = options.target_triangles;
    stats.decimate = Decimate(mesh, decimate);
    if (mesh->has_normals()) mesh->ComputeNormals();
  }
  stats.triangles_after = mesh->num_triangles();
  return stats;
}

}  // namespace studio4d::mesh
