// GoogleTest comparisons of meshes for the mesh module's tests (test use
// only); the shapes themselves are in test_meshes.h.
#pragma once

#include <vector>

#include <gtest/gtest.h>

#include "studio4d/mesh/mesh.h"
#include "studio4d/mesh/test_meshes.h"

namespace studio4d::mesh::testing {

inline void ExpectVectorsNear(const std::vector<Eigen::Vector3f>& a,
                              const std::vector<Eigen::Vector3f>& b, float tolerance,
                              const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_LE((a[i] - b[i]).cwiseAbs().maxCoeff(), tolerance)
        << what << " " << i << ": " << a[i].transpose() << " vs " << b[i].transpose();
  }
}

// Same vertices (in order), triangles, and optional arrays within tolerance.
inline void ExpectMeshesNear(const Mesh& expected, const Mesh& actual, float position_tol,
                             float normal_tol, float color_tol) {
  ExpectVectorsNear(expected.positions, actual.positions, position_tol, "position");
  ASSERT_EQ(expected.triangles, actual.triangles);
  ExpectVectorsNear(expected.normals, actual.normals, normal_tol, "normal");
  ExpectVectorsNear(expected.colors, actual.colors, color_tol, "color");
}

inline void ExpectUvsNear(const std::vector<Eigen::Vector2f>& a,
                          const std::vector<Eigen::Vector2f>& b, float tolerance) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_LE((a[i] - b[i]).cwiseAbs().maxCoeff(), tolerance)
        << "corner uv " << i << ": " << a[i].transpose() << " vs " << b[i].transpose();
  }
}

// Exactly the same pixels.
inline void ExpectSameImage(const cv::Mat& expected, const cv::Mat& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  ASSERT_EQ(expected.type(), actual.type());
  EXPECT_EQ(cv::norm(expected, actual, cv::NORM_INF), 0.0);
}

}  // namespace studio4d::mesh::testing
