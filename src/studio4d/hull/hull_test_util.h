// Measuring helpers for the hull tests (header-only, test use only): point to
// mesh distance over a bucket grid, area-weighted surface samples, and samples
// of the exact visual hull's boundary found by bisection with the point test.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::hull::testing {

// Closest point on triangle abc to p (Ericson, "Real-Time Collision
// Detection", 5.1.5), returned as the distance.
inline double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  }
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

// Distance from points to a mesh, exact within `reach` (larger distances are
// reported as `reach`).
class MeshDistance {
 public:
  MeshDistance(const mesh::Mesh& mesh, double reach) : mesh_(mesh), cell_(reach) {
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
      for (int k = 0; k < 3; ++k) {
        lo = lo.cwiseMin(mesh.positions[mesh.triangles[t][k]].cast<double>());
        hi = hi.cwiseMax(mesh.positions[mesh.triangles[t][k]].cast<double>());
      }
      const Eigen::Vector3i a = Key(lo), b = Key(hi);
      for (int z = a.z(); z <= b.z(); ++z) {
        for (int y = a.y(); y <= b.y(); ++y) {
          for (int x = a.x(); x <= b.x(); ++x) buckets_[Hash({x, y, z})].push_back(t);
        }
      }
    }
  }
  double operator()(const Eigen::Vector3d& p) const {
    double best = cell_;
    const Eigen::Vector3i k = Key(p);
    for (int z = k.z() - 1; z <= k.z() + 1; ++z) {
      for (int y = k.y() - 1; y <= k.y() + 1; ++y) {
        for (int x = k.x() - 1; x <= k.x() + 1; ++x) {
          const auto it = buckets_.find(Hash({x, y, z}));
          if (it == buckets_.end()) continue;
          for (int t : it->second) {
            const auto& tri = mesh_.triangles[t];
            best = std::min(
                best, PointTriangleDistance(p, mesh_.positions[tri[0]].cast<double>(),
                                            mesh_.positions[tri[1]].cast<double>(),
                                            mesh_.positions[tri[2]].cast<double>()));
          }
        }
      }
    }
    return best;
  }

 private:
  Eigen::Vector3i Key(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static int64_t Hash(const Eigen::Vector3i& k) {
    return (static_cast<int64_t>(k.x() + (1 << 20)) << 42) |
           (static_cast<int64_t>(k.y() + (1 << 20)) << 21) | (k.z() + (1 << 20));
  }
  const mesh::Mesh& mesh_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> buckets_;
};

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
