// Taubin smoothing and normal-guided vertex fitting, held inside the visual
// hull (see smooth.h).
#include "studio4d/hull/smooth.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <vector>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "studio4d/core/error.h"
#include "studio4d/mesh/cleanup.h"

namespace studio4d::hull {

void HullSmoothingOptions::Check() const {
  if (iterations < 0 || iterations > 1000) {
    ThrowInputError("smoothing iterations must be in [0, 1000], got {}", iterations);
  }
  if (!(lambda > 0 && lambda < 1)) {
    ThrowInputError("smoothing lambda must be in (0, 1), got {}", lambda);
  }
  if (!(mu < -lambda && mu > -1)) {
    ThrowInputError("smoothing mu must be in (-1, -lambda), got {}", mu);
  }
  if (!(tolerance_voxels >= 0 && tolerance_voxels <= 1)) {
    ThrowInputError("smoothing tolerance_voxels must be in [0, 1], got {}",
                    tolerance_voxels);
  }
  if (!(tolerance_px >= 0 && tolerance_px <= 10)) {
    ThrowInputError("smoothing tolerance_px must be in [0, 10], got {}", tolerance_px);
  }
  if (check_every < 1)
    ThrowInputError("smoothing check_every must be >= 1, got {}", check_every);
  if (normal_rounds < 0 || normal_rounds > 100) {
    ThrowInputError("smoothing normal_rounds must be in [0, 100], got {}", normal_rounds);
  }
  if (normal_passes < 1 || normal_passes > 100) {
    ThrowInputError("smoothing normal_passes must be in [1, 100], got {}", normal_passes);
  }
  if (vertex_updates < 1 || vertex_updates > 100) {
    ThrowInputError("smoothing vertex_updates must be in [1, 100], got {}",
                    vertex_updates);
  }
  if (bisection_steps < 0 || bisection_steps > 30) {
    ThrowInputError("smoothing bisection steps must be in [0, 30], got {}",
                    bisection_steps);
  }
}

std::string HullSmoothingStats::ToString() const {
  return fmt::format(
      "smoothed {} vertices inside the hull ({:.2f} mm tolerance, {} moves held back, "
      "{:.0f} ms)",
      vertices, 1e3 * tolerance_m, held_back, ms);
}

namespace {

// Bisection steps of the projection back onto the hull: to 1/512 of a voxel,
// which is how far inside it may land. With 5 steps (1/32 voxel, 0.3 mm at
// 1 cm) the vertices sat that much too deep and the face normals ended 0.1
// degrees further from the truth (docs/BENCHMARKS.md).
constexpr int kProjectionSteps = 9;

// The faces around each vertex, compressed rows.
struct VertexFaces {
  std::vector<int> start;  // num_vertices + 1
  std::vector<int> faces;
  explicit VertexFaces(const mesh::Mesh& mesh) : start(mesh.num_vertices() + 1, 0) {
    for (const Eigen::Vector3i& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) ++start[t[k] + 1];
    }
    for (size_t v = 1; v < start.size(); ++v) start[v] += start[v - 1];
    faces.resize(start.back());
    std::vector<int> next(start.begin(), start.end() - 1);
    for (int f = 0; f < mesh.num_triangles(); ++f) {
      for (int k = 0; k < 3; ++k) faces[next[mesh.triangles[f][k]]++] = f;
    }
  }
};

// The normal-guided rounds of HullSmoothingOptions; `constrain` holds the
// moved vertices inside the hull.
void FitToSmoothedNormals(
    const HullSmoothingOptions& options,
    const std::function<void(const std::vector<Eigen::Vector3d>&,
                             std::vector<Eigen::Vector3d>*)>& constrain,
    mesh::Mesh* mesh) {
  const int nv = mesh->num_vertices(), nt = mesh->num_triangles();
  const VertexFaces around(*mesh);
  std::vector<Eigen::Vector3d> position(nv);
  for (int v = 0; v < nv; ++v) position[v] = mesh->positions[v].cast<double>();
  std::vector<Eigen::Vector3d> normal(nt), centroid(nt), averaged(nt), next(nt),
      around_vertex(nv), moved(nv);
  std::vector<double> area(nt);
  const auto centroids = [&] {
    tbb::parallel_for(0, nt, [&](int f) {
      const Eigen::Vector3i& t = mesh->triangles[f];
      centroid[f] = (position[t[0]] + position[t[1]] + position[t[2]]) / 3.0;
    });
  };
  const auto measure_faces = [&] {
    tbb::parallel_for(0, nt, [&](int f) {
      const Eigen::Vector3i& t = mesh->triangles[f];
      const Eigen::Vector3d cross =
          (position[t[1]] - position[t[0]]).cross(position[t[2]] - position[t[0]]);
      const double twice = cross.norm();
      area[f] = 0.5 * twice;
      normal[f] = twice > 0 ? Eigen::Vector3d(cross / twice) : Eigen::Vector3d::Zero();
    });
  };
  measure_faces();
  for (int round = 0; round < options.normal_rounds; ++round) {
    averaged = normal;
    for (int pass = 0; pass < options.normal_passes; ++pass) {
      // A face's new normal sums the area-weighted normals of the faces
      // around each of its corners: the sum around each vertex once, then
      // three per face (summed face by face it read 18 or so normals a face).
      tbb::parallel_for(0, nv, [&](int v) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (int i = around.start[v]; i < around.start[v + 1]; ++i) {
          const int g = around.faces[i];
          sum += area[g] * averaged[g];
        }
        around_vertex[v] = sum;
      });
      tbb::parallel_for(0, nt, [&](int f) {
        const Eigen::Vector3i& t = mesh->triangles[f];
        const Eigen::Vector3d sum =
            around_vertex[t[0]] + around_vertex[t[1]] + around_vertex[t[2]];
        const double length = sum.norm();
        next[f] = length > 0 ? Eigen::Vector3d(sum / length) : averaged[f];
      });
      averaged.swap(next);
    }
    const std::vector<Eigen::Vector3d> before = position;
    for (int update = 0; update < options.vertex_updates; ++update) {
      centroids();
      tbb::parallel_for(0, nv, [&](int v) {
        const int begin = around.start[v], end = around.start[v + 1];
        Eigen::Vector3d step = Eigen::Vector3d::Zero();
        for (int i = begin; i < end; ++i) {
          const int f = around.faces[i];
          step += averaged[f] * averaged[f].dot(centroid[f] - position[v]);
        }
        moved[v] = end > begin ? Eigen::Vector3d(position[v] + step / (end - begin))
                               : position[v];
      });
      position.swap(moved);
    }
    std::vector<Eigen::Vector3d> held = position;
    constrain(before, &held);
    position.swap(held);
    if (round + 1 < options.normal_rounds) measure_faces();
  }
  for (int v = 0; v < nv; ++v) mesh->positions[v] = position[v].cast<float>();
}

}  // namespace

HullSmoothingStats SmoothInsideHull(const VisualHull& hull, double voxel_size,
                                    const HullSmoothingOptions& options, mesh::Mesh* mesh,
                                    std::vector<Eigen::Vector3f>* after_pairs) {
  options.Check();
  S4D_CHECK(mesh != nullptr, "mesh is null");
  S4D_CHECK(voxel_size > 0, "voxel_size must be > 0");
  const auto start = std::chrono::steady_clock::now();
  HullSmoothingStats stats;
  stats.vertices = mesh->num_vertices();
  if (options.iterations == 0 || mesh->num_triangles() == 0) return stats;

  // The inward direction of each vertex, from the hull's own surface.
  mesh::Mesh oriented;
  oriented.positions = mesh->positions;
  oriented.triangles = mesh->triangles;
  oriented.ComputeNormals();
  const std::vector<Eigen::Vector3f>& normals = oriented.normals;
  const auto [box_min, box_max] = mesh->Bounds();
  const double pixel =
      PixelFootprint(hull.rig(), (0.5f * (box_min + box_max)).cast<double>());
  const double tolerance =
      std::min(options.tolerance_voxels * voxel_size,
               pixel > 0 ? options.tolerance_px * pixel : voxel_size);
  stats.tolerance_m = tolerance;
  // The point tested for vertex v at p: the tolerance inwards, along the
  // hull's own normal.
  auto tested = [&](const Eigen::Vector3d& p, int v) {
    return (p - tolerance * normals[v].cast<double>()).cast<float>().eval();
  };
  auto inside = [&](const Eigen::Vector3d& p, int v) {
    return hull.IsInside(tested(p, v));
  };

  std::atomic<int64_t> held{0};
  mesh::TaubinOptions taubin;
  taubin.iterations = options.iterations;
  taubin.lambda = options.lambda;
  taubin.mu = options.mu;
  taubin.constrain_every = options.check_every;
  taubin.constrain = [&](const std::vector<Eigen::Vector3d>& before,
                         std::vector<Eigen::Vector3d>* after) {
    const int n = static_cast<int>(before.size());
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 1024), [&](const auto& range) {
      // Most vertices stay inside: their points are tested together
      // (VisualHull::AreInside, the projections vectorised). Those that left
      // are projected back together too, one batch per bisection step.
      const int count = range.end() - range.begin();
      std::vector<Eigen::Vector3f> points(count);
      std::vector<uint8_t> verdict(count);
      for (int v = range.begin(); v < range.end(); ++v)
        points[v - range.begin()] = tested((*after)[v], v);
      hull.AreInside(points.data(), count, verdict.data());
      std::vector<int> left;
      for (int i = 0; i < count; ++i) {
        if (!verdict[i]) left.push_back(range.begin() + i);
      }
      held += static_cast<int64_t>(left.size());
      if (left.empty()) return;
      // Projected back onto the hull along its normal, up to a voxel in: the
      // move's slide along the surface, which flattens the facets, is kept.
      const auto inward = [&](int v) { return voxel_size * normals[v].cast<double>(); };
      const auto test = [&](const std::vector<int>& vertices, const auto& point_of) {
        for (size_t k = 0; k < vertices.size(); ++k)
          points[k] = tested(point_of(k, vertices[k]), vertices[k]);
        hull.AreInside(points.data(), static_cast<int>(vertices.size()), verdict.data());
      };
      test(left, [&](size_t, int v) { return ((*after)[v] - inward(v)).eval(); });
      std::vector<int> projected, pulled;
      for (size_t k = 0; k < left.size(); ++k)
        (verdict[k] ? projected : pulled).push_back(left[k]);
      std::vector<double> out(projected.size(), 0), in(projected.size(), 1);  // of inward
      for (int s = 0; s < kProjectionSteps; ++s) {
        test(projected, [&](size_t k, int v) {
          return ((*after)[v] - 0.5 * (out[k] + in[k]) * inward(v)).eval();
        });
        for (size_t k = 0; k < projected.size(); ++k)
          (verdict[k] ? in[k] : out[k]) = 0.5 * (out[k] + in[k]);
      }
      for (size_t k = 0; k < projected.size(); ++k)
        (*after)[projected[k]] -= in[k] * inward(projected[k]);
      // The rest: the last point inside along before -> after (before itself
      // when none is found), point by point (few).
      for (int v : pulled) {
        Eigen::Vector3d& p = (*after)[v];
        const Eigen::Vector3d from = before[v], move = p - from;
        double lo = 0, hi = 1;
        for (int s = 0; s < options.bisection_steps; ++s) {
          const double mid = 0.5 * (lo + hi);
          (inside(from + mid * move, v) ? lo : hi) = mid;
        }
        p = from + lo * move;
      }
    });
  };
  mesh::TaubinSmooth(mesh, taubin);
  if (after_pairs != nullptr) *after_pairs = mesh->positions;
  if (options.normal_rounds > 0) {
    FitToSmoothedNormals(options, taubin.constrain, mesh);
    if (mesh->has_normals()) mesh->ComputeNormals();
  }
  stats.held_back = held.load();
  stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
          .count();
  return stats;
}

}  // namespace studio4d::hull
