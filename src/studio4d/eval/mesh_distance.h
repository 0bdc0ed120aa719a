// Distances between surfaces for quality figures: point-to-mesh distance over
// a bucket grid, area-uniform surface samples, and the symmetric Chamfer
// report that `studio4d demo`, the benchmarks and the tests quote.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "studio4d/mesh/mesh.h"

namespace studio4d::eval {

// Distance from a point to triangle abc (closest point by Voronoi regions,
// after Ericson, "Real-Time Collision Detection", 5.1.5).
double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c);

// Exact distance from points to a mesh up to `reach` metres; farther points
// report `reach`. Triangles are bucketed in cells of size `reach`, so a query
// looks at 27 cells. The mesh must outlive the object.
class MeshDistance {
 public:
  MeshDistance(const mesh::Mesh& mesh, double reach);
  double operator()(const Eigen::Vector3d& point) const;
  double reach() const { return cell_; }

 private:
  Eigen::Vector3i Key(const Eigen::Vector3d& p) const;
  static int64_t Hash(const Eigen::Vector3i& key);
  const mesh::Mesh& mesh_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> buckets_;
};

// `count` points uniformly distributed over the surface area (seeded).
std::vector<Eigen::Vector3d> SampleSurface(const mesh::Mesh& mesh, int count,
                                           uint64_t seed);

struct ChamferOptions {
  // Samples drawn on each surface. Default 20000.
  int samples = 20000;
  // Distances are exact up to this (m); larger ones count as this. Default 0.1.
  double reach_m = 0.1;
  uint64_t seed = 1;
  void Check() const;
};

struct ChamferReport {
  double a_to_b_mean = 0, b_to_a_mean = 0;  // metres
  double a_to_b_p95 = 0, b_to_a_p95 = 0;
  double a_to_b_max = 0, b_to_a_max = 0;
  double mean() const { return 0.5 * (a_to_b_mean + b_to_a_mean); }
  std::string ToString() const;  // in millimetres
};

// Both directions between two non-empty meshes.
ChamferReport Chamfer(const mesh::Mesh& a, const mesh::Mesh& b,
                      const ChamferOptions& options = {});

}  // namespace studio4d::eval
