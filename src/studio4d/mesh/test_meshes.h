// Meshes with known shape for the mesh module's tests and benchmarks
// (header-only): a cube, a UV sphere (optionally coloured and textured, its
// UV seam forcing per-corner UVs to differ at shared vertices) and volume.
// No test framework here: the benchmarks use it too.
#pragma once

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh::testing {

// Unit cube [0, 1]^3: 8 vertices, 12 outward-facing triangles, normals.
inline Mesh MakeCube() {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.emplace_back(static_cast<float>(i & 1), static_cast<float>((i >> 1) & 1),
                             static_cast<float>((i >> 2) & 1));
  }
  // Quads (counter-clockwise seen from outside), two triangles each.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  m.ComputeNormals();
  return m;
}

// A coloured test pattern (BGR): gradients plus a checkerboard, so that a
// flipped, shifted or channel-swapped texture shows.
inline cv::Mat MakeTestTexture(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const bool check = ((x / 8) + (y / 8)) % 2 == 0;
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(255 * x / width),
                                            static_cast<uchar>(255 * y / height),
                                            static_cast<uchar>(check ? 220 : 30));
    }
  }
  return image;
}

struct SphereOptions {
  int rings = 8;
  int segments = 16;
  float radius = 1.0f;
  Eigen::Vector3f center = Eigen::Vector3f::Zero();
  // A colour per vertex that varies smoothly with the direction.
  bool colors = false;
  // Equirectangular per-corner UVs and a test texture. Corners on the seam
  // (u = 1 against u = 0) and at the poles get different UVs at the same
  // vertex, as a texture atlas does.
  bool texture = false;
};

// Sphere with two poles and rings - 1 latitude rings of `segments` vertices;
// outward triangles and exact normals.
inline Mesh MakeUvSphere(const SphereOptions& o) {
  Mesh m;
  const double pi = std::numbers::pi;
  auto add = [&](const Eigen::Vector3f& n) {
    m.positions.push_back(o.center + o.radius * n);
    m.normals.push_back(n);
    if (o.colors) m.colors.push_back(0.5f * (n + Eigen::Vector3f::Ones()));
  };
  add(Eigen::Vector3f(0, 0, 1));
  for (int i = 1; i < o.rings; ++i) {
    const double theta = pi * i / o.rings;
    for (int j = 0; j < o.segments; ++j) {
      const double phi = 2 * pi * j / o.segments;
      add(Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                          std::sin(theta) * std::sin(phi), std::cos(theta))
              .cast<float>());
    }
  }
  add(Eigen::Vector3f(0, 0, -1));
  const int south = m.num_vertices() - 1;
  // Corners given as (ring i, segment j) with j in [0, segments]: j =
  // segments is vertex j = 0 again but with u = 1. Poles are rings 0 and
  // `rings`; their u is the middle of the triangle's segment (`j_mid`).
  auto corner = [&](int i, int j, double j_mid) {
    const int index = i == 0         ? 0
                      : i == o.rings ? south
                                     : 1 + (i - 1) * o.segments + j % o.segments;
    if (o.texture) {
      const double u = (i == 0 || i == o.rings) ? j_mid : j;
      m.corner_uvs.emplace_back(static_cast<float>(u / o.segments),
                                static_cast<float>(static_cast<double>(i) / o.rings));
    }
    return index;
  };
  for (int i = 0; i < o.rings; ++i) {
    for (int j = 0; j < o.segments; ++j) {
      const double mid = j + 0.5;
      if (i == 0) {
        const int a = corner(0, j, mid), b = corner(1, j, mid), c = corner(1, j + 1, mid);
        m.triangles.emplace_back(a, b, c);
      } else if (i + 1 == o.rings) {
        const int a = corner(o.rings, j, mid), b = corner(i, j + 1, mid),
                  c = corner(i, j, mid);
        m.triangles.emplace_back(a, b, c);
      } else {
        int a = corner(i, j, mid), c = corner(i + 1, j, mid),
            d = corner(i + 1, j + 1, mid);
        m.triangles.emplace_back(a, c, d);
        a = corner(i, j, mid), d = corner(i + 1, j + 1, mid);
        const int b = corner(i, j + 1, mid);
        m.triangles.emplace_back(a, d, b);
      }
    }
  }
  if (o.texture) m.texture = MakeTestTexture(64, 32);
  return m;
}

// Shorthand for the common cases (designated initialisers that skip fields
// trip -Wmissing-field-initializers).
inline Mesh MakeUvSphere(int rings, int segments, bool colors = false,
                         bool texture = false) {
  SphereOptions o;
  o.rings = rings;
  o.segments = segments;
  o.colors = colors;
  o.texture = texture;
  return MakeUvSphere(o);
}

// Signed volume enclosed by a closed, outward-oriented mesh.
inline double Volume(const Mesh& m) {
  double volume = 0;
  for (const Eigen::Vector3i& t : m.triangles) {
    volume += m.positions[t[0]].cast<double>().dot(m.positions[t[1]].cast<double>().cross(
                  m.positions[t[2]].cast<double>())) /
              6.0;
  }
  return volume;
}

}  // namespace studio4d::mesh::testing
