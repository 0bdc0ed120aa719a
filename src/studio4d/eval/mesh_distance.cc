// Point-to-mesh distances, surface sampling and Chamfer reports.
#include "studio4d/eval/mesh_distance.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <Eigen/Geometry>

#include "studio4d/core/error.h"

namespace studio4d::eval {

using Eigen::Vector3d;

double PointTriangleDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                             const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.norm();  // vertex region a
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.norm();  // vertex region b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0)
    return (p - (a + d1 / (d1 - d3) * ab)).norm();  // edge ab
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.norm();  // vertex region c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0)
    return (p - (a + d2 / (d2 - d6) * ac)).norm();  // edge ac
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {  // edge bc
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  }
  const double inv = 1.0 / (va + vb + vc);  // inside the face
  return (p - (a + ab * (vb * inv) + ac * (vc * inv))).norm();
}

MeshDistance::MeshDistance(const mesh::Mesh& mesh, double reach)
    : mesh_(mesh), cell_(reach) {
  S4D_CHECK(reach > 0, "MeshDistance: reach must be > 0");
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    Vector3d lo = Vector3d::Constant(1e30), hi = -lo;
    for (int k = 0; k < 3; ++k) {
      const Vector3d p = mesh.positions[mesh.triangles[t][k]].cast<double>();
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3i a = Key(lo), b = Key(hi);
    for (int z = a.z(); z <= b.z(); ++z) {
      for (int y = a.y(); y <= b.y(); ++y) {
        for (int x = a.x(); x <= b.x(); ++x) buckets_[Hash({x, y, z})].push_back(t);
      }
    }
  }
}

Eigen::Vector3i MeshDistance::Key(const Vector3d& p) const {
  return (p / cell_).array().floor().cast<int>();
}

int64_t MeshDistance::Hash(const Eigen::Vector3i& k) {
  constexpr int64_t kOffset = int64_t(1) << 20;
  return ((k.x() + kOffset) << 42) | ((k.y() + kOffset) << 21) | (k.z() + kOffset);
}

double MeshDistance::operator()(const Vector3d& p) const {
  // Any triangle within `reach` of p overlaps one of the 27 cells around it.
  double best = cell_;
  const Eigen::Vector3i key = Key(p);
  for (int z = key.z() - 1; z <= key.z() + 1; ++z) {
    for (int y = key.y() - 1; y <= key.y() + 1; ++y) {
      for (int x = key.x() - 1; x <= key.x() + 1; ++x) {
        const auto it = buckets_.find(Hash({x, y, z}));
        if (it == buckets_.end()) continue;
        for (int t : it->second) {
          const Eigen::Vector3i& tri = mesh_.triangles[t];
          best = std::min(best,
                          PointTriangleDistance(p, mesh_.positions[tri[0]].cast<double>(),
                                                mesh_.positions[tri[1]].cast<double>(),
                                                mesh_.positions[tri[2]].cast<double>()));
        }
      }
    }
  }
  return best;
}

std::vector<Vector3d> SampleSurface(const mesh::Mesh& mesh, int count, uint64_t seed) {
  S4D_CHECK(mesh.num_triangles() > 0, "SampleSurface: empty mesh");
  std::vector<double> cumulative(mesh.triangles.size());
  double total = 0;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    total += 0.5 * (mesh.positions[tri[1]] - mesh.positions[tri[0]])
                       .cross(mesh.positions[tri[2]] - mesh.positions[tri[0]])
                       .cast<double>()
                       .norm();
    cumulative[t] = total;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vector3d> points;
  points.reserve(count);
  for (int i = 0; i < count; ++i) {
    const size_t t = std::min(
        cumulative.size() - 1,
        size_t(std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * total) -
               cumulative.begin()));
    double r1 = u(rng), r2 = u(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;  // fold into the triangle
    const auto& tri = mesh.triangles[t];
    const Vector3d a = mesh.positions[tri[0]].cast<double>();
    points.push_back(a + r1 * (mesh.positions[tri[1]].cast<double>() - a) +
                     r2 * (mesh.positions[tri[2]].cast<double>() - a));
  }
  return points;
}

void ChamferOptions::Check() const {
  S4D_CHECK(samples > 0, "ChamferOptions::samples must be > 0");
  S4D_CHECK(reach_m > 0, "ChamferOptions::reach_m must be > 0");
}

namespace {

void OneWay(const mesh::Mesh& from, const mesh::Mesh& to, const ChamferOptions& options,
            double* mean, double* p95, double* max) {
  const std::vector<Vector3d> samples =
      SampleSurface(from, options.samples, options.seed);
  const MeshDistance distance(to, options.reach_m);
  std::vector<double> d(samples.size());
  tbb::parallel_for(size_t(0), samples.size(),
                    [&](size_t i) { d[i] = distance(samples[i]); });
  double sum = 0;
  for (double x : d) sum += x;
  *mean = sum / d.size();
  std::sort(d.begin(), d.end());
  *p95 = d[size_t(0.95 * (d.size() - 1))];
  *max = d.back();
}

}  // namespace

ChamferReport Chamfer(const mesh::Mesh& a, const mesh::Mesh& b,
                      const ChamferOptions& options) {
  options.Check();
  S4D_CHECK(a.num_triangles() > 0 && b.num_triangles() > 0, "Chamfer: empty mesh");
  ChamferReport r;
  OneWay(a, b, options, &r.a_to_b_mean, &r.a_to_b_p95, &r.a_to_b_max);
  OneWay(b, a, options, &r.b_to_a_mean, &r.b_to_a_p95, &r.b_to_a_max);
  return r;
}

std::string ChamferReport::ToString() const {
  return fmt::format(
      "a->b mean {:.2f} mm (p95 {:.2f}, max {:.2f}); b->a mean {:.2f} mm (p95 "
      "{:.2f}, max {:.2f})",
      1e3 * a_to_b_mean, 1e3 * a_to_b_p95, 1e3 * a_to_b_max, 1e3 * b_to_a_mean,
      1e3 * b_to_a_p95, 1e3 * b_to_a_max);
}

}  // namespace studio4d::eval
