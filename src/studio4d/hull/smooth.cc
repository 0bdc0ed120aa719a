// Taubin smoothing held inside the visual hull (see smooth.h).
#include "studio4d/hull/smooth.h"

#include <atomic>
#include <chrono>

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
    ThrowInputError("smoothing tolerance must be in [0, 1] voxels, got {}",
                    tolerance_voxels);
  }
  if (check_every < 1)
    ThrowInputError("smoothing check_every must be >= 1, got {}", check_every);
  if (bisection_steps < 0 || bisection_steps > 30) {
    ThrowInputError("smoothing bisection steps must be in [0, 30], got {}",
                    bisection_steps);
  }
}

std::string HullSmoothingStats::ToString() const {
  return fmt::format(
      "smoothed {} vertices inside the hull ({} moves held back, {:.0f} ms)", vertices,
      held_back, ms);
}

HullSmoothingStats SmoothInsideHull(const VisualHull& hull, double voxel_size,
                                    const HullSmoothingOptions& options,
                                    mesh::Mesh* mesh) {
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
  const double tolerance = options.tolerance_voxels * voxel_size;
  auto inside = [&](const Eigen::Vector3d& p, int v) {
    return hull.IsInside((p - tolerance * normals[v].cast<double>()).cast<float>());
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
      int64_t local = 0;
      for (int v = range.begin(); v < range.end(); ++v) {
        Eigen::Vector3d& p = (*after)[v];
        if (inside(p, v)) continue;
        // The last point inside along before -> after (before itself when
        // none is found).
        const Eigen::Vector3d from = before[v], move = p - from;
        double lo = 0, hi = 1;
        for (int s = 0; s < options.bisection_steps; ++s) {
          const double mid = 0.5 * (lo + hi);
          (inside(from + mid * move, v) ? lo : hi) = mid;
        }
        p = from + lo * move;
        ++local;
      }
      held += local;
    });
  };
  mesh::TaubinSmooth(mesh, taubin);
  stats.held_back = held.load();
  stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
          .count();
  return stats;
}

}  // namespace studio4d::hull
