// Mesh invariants, normals, bounds.
#include "studio4d/mesh/mesh.h"

#include <Eigen/Geometry>

#include "studio4d/core/error.h"

namespace studio4d::mesh {

void Mesh::Check() const {
  const int n = num_vertices();
  // One pass that vectorises (an index is in range when it is below n as an
  // unsigned number), then the search for the first bad triangle only when
  // there is one: a check per triangle was 0.7% of a live frame, which
  // checks each mesh at several stages.
  const auto bad = [n](int vertex) {
    return static_cast<unsigned>(vertex) >= static_cast<unsigned>(n);
  };
  static_assert(sizeof(Eigen::Vector3i) == 3 * sizeof(int));
  const int* index = triangles.empty() ? nullptr : triangles.data()->data();
  unsigned any_bad = 0;  // an unsigned OR, which vectorises where a bool does not
  for (size_t i = 0; i < 3 * triangles.size(); ++i) any_bad |= bad(index[i]);
  for (size_t i = 0; any_bad && i < triangles.size(); ++i) {
    const Eigen::Vector3i& t = triangles[i];
    S4D_CHECK(!(bad(t[0]) || bad(t[1]) || bad(t[2])),
              "triangle {} has vertex index out of range [0, {})", i, n);
  }
  S4D_CHECK(normals.empty() || normals.size() == positions.size(),
            "normals has {} entries for {} vertices", normals.size(), positions.size());
  S4D_CHECK(colors.empty() || colors.size() == positions.size(),
            "colors has {} entries for {} vertices", colors.size(), positions.size());
  S4D_CHECK(corner_uvs.empty() || corner_uvs.size() == 3 * triangles.size(),
            "corner_uvs has {} entries for {} triangles (need 3 per triangle)",
            corner_uvs.size(), triangles.size());
  S4D_CHECK(texture.empty() || texture.type() == CV_8UC3, "texture must be 8-bit BGR");
}

void Mesh::ComputeNormals() {
  normals.assign(positions.size(), Eigen::Vector3f::Zero());
  for (const auto& t : triangles) {
    // The cross product's length is twice the area: area weighting for free.
    const Eigen::Vector3f n =
        (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]]);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  for (auto& n : normals) {
    const float length = n.norm();
    n = length > 0 ? Eigen::Vector3f(n / length) : Eigen::Vector3f(0, 0, 1);
  }
}

std::pair<Eigen::Vector3f, Eigen::Vector3f> Mesh::Bounds() const {
  if (positions.empty()) return {Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
  Eigen::Vector3f lo = positions[0], hi = positions[0];
  for (const auto& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

double Mesh::SurfaceArea() const {
  double area = 0;
  for (const auto& t : triangles) {
    area += 0.5 * (positions[t[1]] - positions[t[0]])
                      .cross(positions[t[2]] - positions[t[0]])
                      .cast<double>()
                      .norm();
  }
  return area;
}

}  // namespace studio4d::mesh
