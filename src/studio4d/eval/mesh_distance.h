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
// The point of triangle abc nearest to p (the same regions).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c);

// Exact distance from points to a mesh up to `reach` metres; farther points
// report `reach`. Triangles are bucketed in cells of size `reach`, so a query
// looks at 27 cells. The mesh must outlive the object.
class MeshDistance {
 public:
  MeshDistance(const mesh::Mesh& mesh, double reach);
  double operator()(const Eigen::Vector3d& point) const;
  // The same, and the nearest triangle in *triangle (-1 beyond `reach`).
  double Nearest(const Eigen::Vector3d& point, int* triangle) const;
  double reach() const { return cell_; }

 private:
  Eigen::Vector3i Key(const Eigen::Vector3d& p) const;
  static int64_t Hash(const Eigen::Vector3i& key);
  const mesh::Mesh& mesh_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> buckets_;
};

// `count` points uniformly distributed over the surface area (seeded); with
// `triangles`, the triangle each lies on.
std::vector<Eigen::Vector3d> SampleSurface(const mesh::Mesh& mesh, int count,
                                           uint64_t seed,
                                           std::vector<int>* triangles = nullptr);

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

struct NormalErrorOptions {
  // Samples drawn on the surface. Default 20000.
  int samples = 20000;
  // Samples farther than this from the truth (m) are left out. Default 0.02.
  double reach_m = 0.02;
  uint64_t seed = 1;
  void Check() const;
};

// How far a surface's orientation is from the truth's: at area-uniform
// samples, the angle between the surface's face normal there and the
// truth's normal at the nearest truth point (its vertex normals
// interpolated, when it has them: the surface it stands for is smooth).
// The surface's face normals, not interpolated ones: this measures the
// geometry's faceting (a visual hull's creases and cut voxels), which
// shading normals would hide.
struct NormalErrorReport {
  double median_deg = 0, mean_deg = 0, p90_deg = 0;
  int samples = 0;  // compared (within reach of the truth)
  std::string ToString() const;
};

NormalErrorReport NormalError(const mesh::Mesh& surface, const mesh::Mesh& truth,
                              const NormalErrorOptions& options = {});

}  // namespace studio4d::eval
