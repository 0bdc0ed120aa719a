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

Vector3d ClosestPointOnTriangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                                const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;  // vertex region a
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;  // vertex region b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;  // edge ab
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;  // vertex region c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;  // edge ac
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {  // edge bc
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double inv = 1.0 / (va + vb + vc);  // inside the face
  return a + ab * (vb * inv) + ac * (vc * inv);
}

double PointTriangleDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                             const Vector3d& c) {
  return (p - ClosestPointOnTriangle(p, a, b, c)).norm();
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
  int triangle;
  return Nearest(p, &triangle);
}

double MeshDistance::Nearest(const Vector3d& p, int* triangle) const {
  // Any triangle within `reach` of p overlaps one of the 27 cells around it.
  double best = cell_;
  *triangle = -1;
  const Eigen::Vector3i key = Key(p);
  for (int z = key.z() - 1; z <= key.z() + 1; ++z) {
    for (int y = key.y() - 1; y <= key.y() + 1; ++y) {
      for (int x = key.x() - 1; x <= key.x() + 1; ++x) {
        const auto it = buckets_.find(Hash({x, y, z}));
        if (it == buckets_.end()) continue;
        for (int t : it->second) {
          const Eigen::Vector3i& tri = mesh_.triangles[t];
          const double d =
              PointTriangleDistance(p, mesh_.positions[tri[0]].cast<double>(),
                                    mesh_.positions[tri[1]].cast<double>(),
                                    mesh_.positions[tri[2]].cast<double>());
          if (d < best) {
            best = d;
            *triangle = t;
          }
        }
      }
    }
  }
  return best;
}

std::vector<Vector3d> SampleSurface(const mesh::Mesh& mesh, int count, uint64_t seed,
                                    std::vector<int>* triangles) {
  if (triangles != nullptr) triangles->clear();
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
    if (triangles != nullptr) triangles->push_back(static_cast<int>(t));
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

void NormalErrorOptions::Check() const {
  S4D_CHECK(samples > 0, "NormalErrorOptions::samples must be > 0");
  S4D_CHECK(reach_m > 0, "NormalErrorOptions::reach_m must be > 0");
}

namespace {

Vector3d FaceNormal(const mesh::Mesh& mesh, int t) {
  const auto& tri = mesh.triangles[t];
  const Vector3d a = mesh.positions[tri[0]].cast<double>();
  return (mesh.positions[tri[1]].cast<double>() - a)
      .cross(mesh.positions[tri[2]].cast<double>() - a)
      .normalized();
}

}  // namespace

NormalErrorReport NormalError(const mesh::Mesh& surface, const mesh::Mesh& truth,
                              const NormalErrorOptions& options) {
  options.Check();
  S4D_CHECK(surface.num_triangles() > 0 && truth.num_triangles() > 0,
            "NormalError: empty mesh");
  std::vector<int> on;
  const std::vector<Vector3d> samples =
      SampleSurface(surface, options.samples, options.seed, &on);
  const MeshDistance distance(truth, options.reach_m);
  std::vector<double> angle(samples.size(), -1.0);
  tbb::parallel_for(size_t(0), samples.size(), [&](size_t i) {
    int nearest = -1;
    distance.Nearest(samples[i], &nearest);
    if (nearest < 0) return;
    // The truth's own normal at the nearest point: its vertex normals
    // interpolated there (the surface it samples is smooth), else its face's.
    Vector3d truth_normal = FaceNormal(truth, nearest);
    if (truth.has_normals()) {
      const auto& tri = truth.triangles[nearest];
      const Vector3d a = truth.positions[tri[0]].cast<double>();
      const Vector3d b = truth.positions[tri[1]].cast<double>();
      const Vector3d c = truth.positions[tri[2]].cast<double>();
      const Vector3d q = ClosestPointOnTriangle(samples[i], a, b, c);
      const Vector3d n = (b - a).cross(c - a);
      const double area = n.squaredNorm();
      if (area > 0) {
        const double wa = n.dot((b - q).cross(c - q)) / area;
        const double wb = n.dot((c - q).cross(a - q)) / area;
        const Vector3d interpolated =
            wa * truth.normals[tri[0]].cast<double>() +
            wb * truth.normals[tri[1]].cast<double>() +
            (1 - wa - wb) * truth.normals[tri[2]].cast<double>();
        if (interpolated.norm() > 1e-9) truth_normal = interpolated.normalized();
      }
    }
    const double cosine = FaceNormal(surface, on[i]).dot(truth_normal);
    if (!std::isfinite(cosine)) return;  // a degenerate triangle
    angle[i] = std::acos(std::clamp(cosine, -1.0, 1.0)) * 180.0 / M_PI;
  });
  angle.erase(std::remove(angle.begin(), angle.end(), -1.0), angle.end());
  NormalErrorReport report;
  report.samples = static_cast<int>(angle.size());
  if (angle.empty()) return report;
  double sum = 0;
  for (double a : angle) sum += a;
  report.mean_deg = sum / angle.size();
  std::sort(angle.begin(), angle.end());
  report.median_deg = angle[angle.size() / 2];
  report.p90_deg = angle[size_t(0.9 * (angle.size() - 1))];
  return report;
}

std::string NormalErrorReport::ToString() const {
  return fmt::format(
      "normals off by median {:.1f} deg (mean {:.1f}, p90 {:.1f}; {} samples)",
      median_deg, mean_deg, p90_deg, samples);
}

}  // namespace studio4d::eval
