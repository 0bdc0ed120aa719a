// GoogleTest comparisons of meshes for the mesh module's tests (test use
// only); the shapes themselves are in test_meshes.h.
#pragma once

#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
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

// Feeds `read` `trials` damaged copies of `valid` (a few bytes overwritten,
// or the file cut short) written to `path`: each must either read (and
// give a mesh that passes Mesh::Check) or throw InputError naming the file;
// anything else (a crash, another exception, a bad_alloc from a size taken
// on trust) fails.
inline void ExpectDamageIsInputError(const std::string& valid,
                                     const std::filesystem::path& path,
                                     const std::function<Mesh()>& read, int trials,
                                     unsigned seed) {
  std::mt19937 rng(seed);
  int errors = 0;
  for (int trial = 0; trial < trials; ++trial) {
    std::string bytes = valid;
    if (trial % 4 == 3) {
      bytes.resize(rng() % bytes.size());
    } else {
      const int damaged = 1 + static_cast<int>(rng() % 8);
      for (int i = 0; i < damaged; ++i)
        bytes[rng() % bytes.size()] = static_cast<char>(rng());
    }
    core::WriteFileAtomic(path, bytes);
    try {
      read().Check();
    } catch (const InputError& e) {
      ++errors;
      ASSERT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      FAIL() << "trial " << trial << ": not an InputError: " << e.what();
    }
  }
  // Most damage must be noticed (some hits land in numbers and go unseen).
  EXPECT_GT(errors, trials / 10);
}

}  // namespace studio4d::mesh::testing
