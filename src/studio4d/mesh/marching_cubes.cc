// Marching cubes: case-table generation from the face rule (see the header)
// and the dense-volume extractor.
#include "studio4d/mesh/marching_cubes.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include <Eigen/Geometry>

#include "studio4d/core/error.h"

namespace studio4d::mesh {
namespace {

Eigen::Vector3d CornerPosition(int c) {
  return Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1);
}

Eigen::Vector3d EdgeMidpoint(int e) {
  return 0.5 *
         (CornerPosition(kMcEdgeCorners[e][0]) + CornerPosition(kMcEdgeCorners[e][1]));
}

int EdgeOf(int c0, int c1) {
  for (int e = 0; e < 12; ++e) {
    if ((kMcEdgeCorners[e][0] == c0 && kMcEdgeCorners[e][1] == c1) ||
        (kMcEdgeCorners[e][0] == c1 && kMcEdgeCorners[e][1] == c0)) {
      return e;
    }
  }
  return -1;
}

struct Face {
  std::array<int, 4> corners;  // cyclic order
  std::array<int, 4> edges;    // edges[i] joins corners[i] and corners[i + 1]
  Eigen::Vector3d normal;      // pointing out of the cube
};

std::array<Face, 6> MakeFaces() {
  std::array<Face, 6> faces;
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, w = (a + 2) % 3;
    for (int s = 0; s < 2; ++s) {
      Face& f = faces[2 * a + s];
      const int bits[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int i = 0; i < 4; ++i)
        f.corners[i] = (s << a) | (bits[i][0] << u) | (bits[i][1] << w);
      for (int i = 0; i < 4; ++i)
        f.edges[i] = EdgeOf(f.corners[i], f.corners[(i + 1) % 4]);
      f.normal = Eigen::Vector3d::Zero();
      f.normal[a] = s ? 1.0 : -1.0;
    }
  }
  return faces;
}

McCase BuildCase(int index, const std::array<Face, 6>& faces,
                 const std::array<int, 12>& edge_faces) {
  const auto inside = [index](int c) { return ((index >> c) & 1) != 0; };
  std::array<int, 12> next;
  next.fill(-1);
  std::array<int, 12> incoming{};
  // Adds the oriented segment between crossed edges e1 and e2 of `face`, with
  // `inside_corner` on the side it cuts off.
  const auto add_segment = [&](const Face& face, int e1, int e2, int inside_corner) {
    const Eigen::Vector3d p = EdgeMidpoint(e1), q = EdgeMidpoint(e2);
    const Eigen::Vector3d d = face.normal.cross(q - p);
    if (d.dot(CornerPosition(inside_corner) - p) > 0) std::swap(e1, e2);
    S4D_CHECK(next[e1] < 0, "marching cubes case {}: edge {} has two successors", index,
              e1);
    next[e1] = e2;
    ++incoming[e2];
  };
  for (const Face& face : faces) {
    std::array<int, 4> crossed;
    int num_crossed = 0;
    for (int i = 0; i < 4; ++i) {
      if (inside(face.corners[i]) != inside(face.corners[(i + 1) % 4])) {
        crossed[num_crossed++] = i;
      }
    }
    if (num_crossed == 2) {
      int inside_corner = -1;
      for (int c : face.corners) {
        if (inside(c)) inside_corner = c;
      }
      add_segment(face, face.edges[crossed[0]], face.edges[crossed[1]], inside_corner);
    } else if (num_crossed == 4) {
      // Ambiguous face: cut each inside corner off on its own.
      for (int i = 0; i < 4; ++i) {
        if (!inside(face.corners[i])) continue;
        add_segment(face, face.edges[(i + 3) % 4], face.edges[i], face.corners[i]);
      }
    } else {
      S4D_CHECK(num_crossed == 0, "marching cubes case {}: {} crossings on a face", index,
                num_crossed);
    }
  }
  McCase result;
  std::array<bool, 12> visited{};
  for (int start = 0; start < 12; ++start) {
    if (next[start] < 0 || visited[start]) continue;
    std::vector<uint8_t> cycle;
    for (int e = start; !visited[e]; e = next[e]) {
      S4D_CHECK(next[e] >= 0 && incoming[e] == 1, "marching cubes case {}: open chain",
                index);
      visited[e] = true;
      cycle.push_back(static_cast<uint8_t>(e));
    }
    S4D_CHECK(cycle.size() >= 3, "marching cubes case {}: cycle of {}", index,
              cycle.size());
    result.cycles.push_back(cycle);
  }
  for (size_t p = 0; p < result.cycles.size(); ++p) {
    const auto& cycle = result.cycles[p];
    const int k = static_cast<int>(cycle.size());
    int apex = -1;
    for (int s = 0; s < k && apex < 0; ++s) {
      bool safe = true;
      for (int j = 2; j < k - 1; ++j) {
        if (edge_faces[cycle[s]] & edge_faces[cycle[(s + j) % k]]) safe = false;
      }
      if (safe) apex = s;
    }
    result.cycle_uses_centroid.push_back(apex < 0);
    if (apex >= 0) {
      for (int j = 1; j + 1 < k; ++j) {
        result.triangles.push_back(
            {cycle[apex], cycle[(apex + j) % k], cycle[(apex + j + 1) % k]});
      }
    } else {
      result.uses_centroids = true;
      const auto centre = static_cast<uint8_t>(12 + p);
      for (int j = 0; j < k; ++j)
        result.triangles.push_back({centre, cycle[j], cycle[(j + 1) % k]});
    }
  }
  return result;
}

std::array<McCase, 256> BuildTable() {
  const std::array<Face, 6> faces = MakeFaces();
  std::array<int, 12> edge_faces{};
  for (int f = 0; f < 6; ++f) {
    for (int e : faces[f].edges) edge_faces[e] |= 1 << f;
  }
  std::array<McCase, 256> table;
  for (int i = 0; i < 256; ++i) table[i] = BuildCase(i, faces, edge_faces);
  return table;
}

}  // namespace

const std::array<McCase, 256>& McCaseTable() {
  static const std::array<McCase, 256> table = BuildTable();
  return table;
}

void MarchingCubesOptions::Check() const {
  S4D_CHECK(std::isfinite(iso), "MarchingCubesOptions::iso must be finite");
  S4D_CHECK(min_edge_fraction >= 0 && min_edge_fraction < 0.5f,
            "MarchingCubesOptions::min_edge_fraction must be in [0, 0.5), got {}",
            min_edge_fraction);
}

void ScalarVolume::Check() const {
  S4D_CHECK(dims.minCoeff() >= 1, "ScalarVolume::dims must be >= 1, got {}x{}x{}",
            dims.x(), dims.y(), dims.z());
  S4D_CHECK(voxel > 0, "ScalarVolume::voxel must be > 0, got {}", voxel);
  S4D_CHECK(values.size() == static_cast<size_t>(dims.x()) * dims.y() * dims.z(),
            "ScalarVolume::values has {} entries for {}x{}x{}", values.size(), dims.x(),
            dims.y(), dims.z());
}

Mesh MarchingCubes(const ScalarVolume& volume, const MarchingCubesOptions& options) {
  volume.Check();
  options.Check();
  const auto& table = McCaseTable();
  // Work on the grid padded by one outside corner on every side. A cell reads
  // two z-slices of corners, so only two padded slices of values and of
  // vertex ids are held (a ring indexed by k & 1), loaded as the sweep moves
  // up: memory follows a slice, not the volume. Whole-volume tables (16 bytes
  // a corner) were fresh pages on every call, 1.2 s instead of 0.1 s for the
  // 17 M corners of a 5 mm actor volume (docs/BENCHMARKS.md "Peers side by side").
  const int px = volume.dims.x() + 2, py = volume.dims.y() + 2, pz = volume.dims.z() + 2;
  const size_t slice = static_cast<size_t>(px) * py;
  const auto padded_index = [&](int i, int j, int k) {
    return (static_cast<size_t>(k & 1) * py + j) * px + i;
  };
  constexpr float kOutside = std::numeric_limits<float>::infinity();
  std::vector<float> values(2 * slice, kOutside);
  std::vector<int> vertex_of_edge(values.size() * 3, -1);
  // Per padded row, the span of its corners that lie inside ([first, last];
  // empty when first > last). A cell's case is 0 unless one of its columns
  // holds an inside corner, so a row of cells visits only the union of its
  // four corner rows' spans: rows that hold no surface are skipped whole
  // (82% at 5 mm around a body), and the others are trimmed to the body, as
  // flying edges trims its rows.
  struct Span {  // empty by default, and neutral in a union
    int first = std::numeric_limits<int>::max(), last = -1;
  };
  std::vector<Span> row_span(2 * static_cast<size_t>(py));
  // Rows of vertex ids written since their slice was loaded: only those are
  // reset when the ring reuses the slice (a full reset was 12 bytes per
  // corner of every slice).
  std::vector<uint8_t> ids_dirty(2 * static_cast<size_t>(py), 0);
  // Padded slice k holds the volume's slice k - 1; slices 0 and pz - 1 are outside.
  const auto load_slice = [&](int k) {
    float* slice_values = &values[(k & 1) * slice];
    Span* spans = &row_span[(k & 1) * py];
    uint8_t* dirty = &ids_dirty[(k & 1) * py];
    for (int j = 0; j < py; ++j) {
      spans[j] = Span{};
      if (dirty[j]) {
        std::fill_n(&vertex_of_edge[3 * padded_index(0, j, k)], 3 * px, -1);
        dirty[j] = 0;
      }
    }
    if (k < 1 || k > volume.dims.z()) {
      std::fill_n(slice_values, slice, kOutside);
      return;
    }
    // The first and last padded rows, and each row's first and last corner,
    // are outside; the rest is the volume's row.
    std::fill_n(slice_values, px, kOutside);
    std::fill_n(slice_values + slice - px, px, kOutside);
    for (int j = 0; j < volume.dims.y(); ++j) {
      const float* row =
          &volume.values[(static_cast<size_t>(k - 1) * volume.dims.y() + j) *
                         volume.dims.x()];
      float* padded = &values[padded_index(0, j + 1, k)];
      padded[0] = kOutside;
      padded[px - 1] = kOutside;
      std::copy_n(row, volume.dims.x(), padded + 1);
      int inside = 0;  // a count, not a flag, so that the loop vectorises
      for (int i = 0; i < volume.dims.x(); ++i) inside += row[i] < options.iso;
      if (inside == 0) continue;
      int first = 0, last = volume.dims.x() - 1;
      while (!(row[first] < options.iso)) ++first;
      while (!(row[last] < options.iso)) --last;
      spans[j + 1] = Span{first + 1, last + 1};
    }
  };
  Mesh mesh;
  const Eigen::Vector3d origin = volume.origin - Eigen::Vector3d::Constant(volume.voxel);
  const float lo = options.min_edge_fraction, hi = 1.0f - options.min_edge_fraction;
  const auto vertex = [&](int i, int j, int k, int edge) {
    const int c0 = kMcEdgeCorners[edge][0], axis = kMcEdgeAxis[edge];
    const int i0 = i + (c0 & 1), j0 = j + ((c0 >> 1) & 1), k0 = k + ((c0 >> 2) & 1);
    const size_t corner = padded_index(i0, j0, k0);
    int& id = vertex_of_edge[3 * corner + axis];
    if (id >= 0) return id;
    const float v0 = values[corner];
    const float v1 =
        values[padded_index(i0 + (axis == 0), j0 + (axis == 1), k0 + (axis == 2))];
    float t;
    if (!std::isfinite(v1)) {
      t = lo;
    } else if (!std::isfinite(v0)) {
      t = hi;
    } else {
      t = std::clamp((options.iso - v0) / (v1 - v0), lo, hi);
    }
    Eigen::Vector3d p(i0, j0, k0);
    p[axis] += t;
    id = mesh.num_vertices();
    mesh.positions.push_back((origin + volume.voxel * p).cast<float>());
    return id;
  };
  const float iso = options.iso;
  load_slice(0);
  for (int k = 0; k + 1 < pz; ++k) {
    load_slice(k + 1);
    const float* lower = &values[padded_index(0, 0, k)];
    const float* upper = &values[padded_index(0, 0, k + 1)];
    const Span* lower_spans = &row_span[(k & 1) * py];
    const Span* upper_spans = &row_span[((k + 1) & 1) * py];
    uint8_t* lower_dirty = &ids_dirty[(k & 1) * py];
    uint8_t* upper_dirty = &ids_dirty[((k + 1) & 1) * py];
    for (int j = 0; j + 1 < py; ++j) {
      const Span& a = lower_spans[j];
      const Span& b = lower_spans[j + 1];
      const Span& c = upper_spans[j];
      const Span& d = upper_spans[j + 1];
      const int first = std::min(std::min(a.first, b.first), std::min(c.first, d.first));
      const int last = std::max(std::max(a.last, b.last), std::max(c.last, d.last));
      if (first > last) continue;
      // Cells begin at first - 1 (its right column may be inside) and end at
      // last (its left one may be); the padding keeps both within the grid.
      const int begin = first - 1, end = std::min(last, px - 2);
      lower_dirty[j] = lower_dirty[j + 1] = upper_dirty[j] = upper_dirty[j + 1] = 1;
      const float* r0 = lower + static_cast<size_t>(j) * px;
      const float* r1 = r0 + px;
      const float* r2 = upper + static_cast<size_t>(j) * px;
      const float* r3 = r2 + px;
      // Inside bits of the four corners at x, in the places of corners 0, 2,
      // 4, 6; the cell's case is a column and the next one shifted by one, so
      // each column is classified once, not by both its cells.
      const auto column = [&](int x) {
        return static_cast<int>(r0[x] < iso) | (static_cast<int>(r1[x] < iso) << 2) |
               (static_cast<int>(r2[x] < iso) << 4) |
               (static_cast<int>(r3[x] < iso) << 6);
      };
      int left = column(begin);
      for (int i = begin; i <= end; ++i) {
        const int right = column(i + 1);
        const int index = left | (right << 1);
        left = right;
        if (index == 0 || index == 255) continue;
        const McCase& cell = table[index];
        std::array<int, 16> slot;
        for (const auto& cycle : cell.cycles) {
          for (uint8_t e : cycle) slot[e] = vertex(i, j, k, e);
        }
        for (size_t p = 0; p < cell.cycles.size() && cell.uses_centroids; ++p) {
          if (!cell.cycle_uses_centroid[p]) continue;
          Eigen::Vector3f centre = Eigen::Vector3f::Zero();
          for (uint8_t e : cell.cycles[p]) centre += mesh.positions[slot[e]];
          slot[12 + p] = mesh.num_vertices();
          mesh.positions.push_back(centre / static_cast<float>(cell.cycles[p].size()));
        }
        for (const auto& t : cell.triangles) {
          mesh.triangles.emplace_back(slot[t[0]], slot[t[1]], slot[t[2]]);
        }
      }
    }
  }
  if (options.compute_normals) mesh.ComputeNormals();
  return mesh;
}

}  // namespace studio4d::mesh
