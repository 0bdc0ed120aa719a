// Topology report: half-edges grouped by undirected key, union-find for
// components and for the fans around each vertex.
#include "studio4d/mesh/topology.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <vector>

#include <fmt/format.h>
#include <Eigen/Geometry>

namespace studio4d::mesh {
namespace {

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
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

struct HalfEdge {
  uint64_t key;  // undirected: lo * n + hi
  int triangle;
  int8_t slot_from;  // corner slot (0..2) of the edge's first vertex
  int8_t slot_to;
  bool forward;  // from == lo
};

}  // namespace

std::string TopologyReport::ToString() const {
  return fmt::format(
      "V={} E={} F={} chi={} components={} genus={} boundary_edges={} "
      "non_manifold_edges={} non_manifold_vertices={} inconsistent_edges={} "
      "degenerate={} duplicate={} unreferenced_vertices={}",
      num_vertices, num_edges, num_triangles, euler_characteristic, components, genus,
      boundary_edges, non_manifold_edges, non_manifold_vertices, inconsistent_edges,
      degenerate_triangles, duplicate_triangles, num_unreferenced_vertices);
}

TopologyReport AnalyzeTopology(const Mesh& mesh, std::vector<int>* defect_vertices) {
  mesh.Check();
  TopologyReport r;
  if (defect_vertices != nullptr) defect_vertices->clear();
  const int nv = mesh.num_vertices();
  const int nt = mesh.num_triangles();
  r.num_triangles = nt;

  std::vector<char> referenced(nv, 0);
  UnionFind vertex_sets(nv);
  // Half-edges and triangles are grouped by their smallest vertex (counting
  // sort), then each short group is sorted: the order a full sort by key
  // gives, for a fraction of its cost (the sorts were most of this report on
  // a 250k-triangle hull).
  std::vector<int> edge_start(nv + 1, 0), triangle_start(nv + 1, 0);
  for (int t = 0; t < nt; ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = tri[k], b = tri[(k + 1) % 3];
      if (a != b) ++edge_start[std::min(a, b) + 1];
    }
    ++triangle_start[tri.minCoeff() + 1];
  }
  std::partial_sum(edge_start.begin(), edge_start.end(), edge_start.begin());
  std::partial_sum(triangle_start.begin(), triangle_start.end(), triangle_start.begin());
  std::vector<HalfEdge> half_edges(edge_start[nv]);
  std::vector<std::array<int, 3>> sorted_triangles(nt);
  {
    std::vector<int> edge_fill(edge_start.begin(), edge_start.end() - 1);
    std::vector<int> triangle_fill(triangle_start.begin(), triangle_start.end() - 1);
    for (int t = 0; t < nt; ++t) {
      const Eigen::Vector3i& tri = mesh.triangles[t];
      if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
        ++r.degenerate_triangles;
      std::array<int, 3> s = {tri[0], tri[1], tri[2]};
      std::sort(s.begin(), s.end());
      sorted_triangles[triangle_fill[s[0]]++] = s;
      for (int k = 0; k < 3; ++k) {
        referenced[tri[k]] = 1;
        vertex_sets.Union(tri[k], tri[(k + 1) % 3]);
        const int a = tri[k], b = tri[(k + 1) % 3];
        if (a == b) continue;
        const int lo = std::min(a, b), hi = std::max(a, b);
        half_edges[edge_fill[lo]++] = {
            static_cast<uint64_t>(lo) * static_cast<uint64_t>(nv) + hi, t,
            static_cast<int8_t>(k), static_cast<int8_t>((k + 1) % 3), a == lo};
      }
    }
  }
  for (int v = 0; v < nv; ++v) {
    std::sort(sorted_triangles.begin() + triangle_start[v],
              sorted_triangles.begin() + triangle_start[v + 1]);
    std::sort(half_edges.begin() + edge_start[v], half_edges.begin() + edge_start[v + 1],
              [](const HalfEdge& a, const HalfEdge& b) { return a.key < b.key; });
  }
  for (size_t i = 1; i < sorted_triangles.size(); ++i) {
    if (sorted_triangles[i] == sorted_triangles[i - 1]) ++r.duplicate_triangles;
  }

  // Corners (triangle, slot) around a vertex are joined when their triangles
  // share a manifold edge through that vertex; more than one set = many fans.
  UnionFind corners(3 * nt);
  for (size_t i = 0; i < half_edges.size();) {
    size_t j = i;
    while (j < half_edges.size() && half_edges[j].key == half_edges[i].key) ++j;
    const size_t count = j - i;
    ++r.num_edges;
    // Both ends of a boundary or inconsistent edge are defects.
    const auto flag_ends = [&] {
      if (defect_vertices == nullptr) return;
      const HalfEdge& e = half_edges[i];
      defect_vertices->push_back(mesh.triangles[e.triangle][e.slot_from]);
      defect_vertices->push_back(mesh.triangles[e.triangle][e.slot_to]);
    };
    if (count == 1) {
      ++r.boundary_edges;
      flag_ends();
    } else if (count > 2) {
      ++r.non_manifold_edges;
    } else {
      const HalfEdge& a = half_edges[i];
      const HalfEdge& b = half_edges[i + 1];
      if (a.forward == b.forward) {
        ++r.inconsistent_edges;
        flag_ends();
      }
      // The same vertex sits at a.slot_from in a's triangle and, depending on
      // the direction, at b.slot_from or b.slot_to in b's.
      const int b_same_as_a_from = a.forward == b.forward ? b.slot_from : b.slot_to;
      const int b_same_as_a_to = a.forward == b.forward ? b.slot_to : b.slot_from;
      corners.Union(3 * a.triangle + a.slot_from, 3 * b.triangle + b_same_as_a_from);
      corners.Union(3 * a.triangle + a.slot_to, 3 * b.triangle + b_same_as_a_to);
    }
    i = j;
  }

  // Fans per vertex: count distinct corner roots.
  std::vector<int> first_root(nv, -1);
  std::vector<char> flagged(nv, 0);
  for (int t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k];
      const int root = corners.Find(3 * t + k);
      if (first_root[v] < 0) {
        first_root[v] = root;
      } else if (first_root[v] != root && !flagged[v]) {
        flagged[v] = 1;
        ++r.non_manifold_vertices;
        if (defect_vertices != nullptr) defect_vertices->push_back(v);
      }
    }
  }

  // Components and Euler characteristic per component.
  std::vector<int> component_of_root(nv, -1);
  std::vector<long long> chi;
  for (int v = 0; v < nv; ++v) {
    if (!referenced[v]) {
      ++r.num_unreferenced_vertices;
      continue;
    }
    ++r.num_vertices;
    const int root = vertex_sets.Find(v);
    if (component_of_root[root] < 0) {
      component_of_root[root] = r.components++;
      chi.push_back(0);
    }
    chi[component_of_root[root]] += 1;
  }
  for (size_t i = 0; i < half_edges.size();) {
    size_t j = i;
    while (j < half_edges.size() && half_edges[j].key == half_edges[i].key) ++j;
    const int v = mesh.triangles[half_edges[i].triangle][half_edges[i].slot_from];
    chi[component_of_root[vertex_sets.Find(v)]] -= 1;
    i = j;
  }
  for (int t = 0; t < nt; ++t) {
    chi[component_of_root[vertex_sets.Find(mesh.triangles[t][0])]] += 1;
  }
  r.euler_characteristic = r.num_vertices - r.num_edges + r.num_triangles;
  for (long long c : chi) r.genus += static_cast<int>((2 - c) / 2);
  if (defect_vertices != nullptr) {
    std::sort(defect_vertices->begin(), defect_vertices->end());
    defect_vertices->erase(std::unique(defect_vertices->begin(), defect_vertices->end()),
                           defect_vertices->end());
  }
  return r;
}

double SignedVolume(const Mesh& mesh) {
  double volume = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.positions[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions[t[2]].cast<double>();
    volume += a.dot(b.cross(c));
  }
  return volume / 6.0;
}

}  // namespace studio4d::mesh
