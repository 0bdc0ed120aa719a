// Measuring helpers for the hull tests (header-only, test use only):
// area-weighted surface samples with normals, and samples
// of the exact visual hull's boundary found by bisection with the point test.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "studio4d/eval/mesh_distance.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::hull::testing {

// Point-to-mesh distances are the library's (eval/mesh_distance.h).
using eval::MeshDistance;

struct SurfaceSample {
  Eigen::Vector3d point;
  Eigen::Vector3d normal;  // of the triangle
};

// Area-weighted random points on the triangles.
inline std::vector<SurfaceSample> SampleSurface(const mesh::Mesh& mesh, int count,
                                                uint32_t seed) {
  std::vector<double> cumulative;
  double total = 0;
  for (const auto& t : mesh.triangles) {
    total += (mesh.positions[t[1]] - mesh.positions[t[0]])
                 .cross(mesh.positions[t[2]] - mesh.positions[t[0]])
                 .cast<double>()
                 .norm();
    cumulative.push_back(total);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<SurfaceSample> samples;
  for (int i = 0; i < count && total > 0; ++i) {
    const size_t t =
        std::lower_bound(cumulative.begin(), cumulative.end(), unit(rng) * total) -
        cumulative.begin();
    const auto& tri = mesh.triangles[std::min(t, cumulative.size() - 1)];
    double u = unit(rng), v = unit(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Eigen::Vector3d a = mesh.positions[tri[0]].cast<double>();
    const Eigen::Vector3d b = mesh.positions[tri[1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions[tri[2]].cast<double>();
    samples.push_back({a + u * (b - a) + v * (c - a), (b - a).cross(c - a).normalized()});
  }
  return samples;
}

// Distance from p to the exact hull boundary along the line p + s n, |s| <=
// range: the nearest change of the point test, bisected to `precision`. An
// upper bound of the Euclidean distance; `range` when none is found.
inline double DistanceToHullAlongLine(const VisualHull& hull, const Eigen::Vector3d& p,
                                      const Eigen::Vector3d& n, double range,
                                      double precision) {
  const auto inside = [&](double s) { return hull.IsInside((p + s * n).cast<float>()); };
  const bool at_p = inside(0);
  const double step = precision * 8;
  for (double s = step; s <= range + step; s += step) {
    for (double sign : {1.0, -1.0}) {
      if (inside(sign * s) == at_p) continue;
      double a = sign * (s - step), b = sign * s;  // a on p's side, b across
      while (std::abs(b - a) > precision) {
        const double m = 0.5 * (a + b);
        (inside(m) == at_p ? a : b) = m;
      }
      return std::abs(0.5 * (a + b));
    }
  }
  return range;
}

// Points on the exact hull boundary: every change of the point test along
// random axis-aligned lines through `box`, scanned at `step` and bisected to
// `precision`.
inline std::vector<Eigen::Vector3d> SampleHullBoundary(const VisualHull& hull,
                                                       const Box& box, int lines,
                                                       double step, double precision,
                                                       uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Eigen::Vector3d> points;
  for (int l = 0; l < lines; ++l) {
    const int axis = l % 3;
    Eigen::Vector3d p;
    for (int a = 0; a < 3; ++a) p[a] = box.min[a] + unit(rng) * (box.max[a] - box.min[a]);
    p[axis] = box.min[axis];
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[axis] = 1;
    const double length = box.max[axis] - box.min[axis];
    bool previous = hull.IsInside(p.cast<float>());
    for (double s = step; s <= length; s += step) {
      const bool now = hull.IsInside((p + s * d).cast<float>());
      if (now == previous) continue;
      double a = s - step, b = s;
      while (b - a > precision) {
        const double m = 0.5 * (a + b);
        (hull.IsInside((p + m * d).cast<float>()) == previous ? a : b) = m;
      }
      points.push_back(p + 0.5 * (a + b) * d);
      previous = now;
    }
  }
  return points;
}

}  // namespace studio4d::hull::testing
