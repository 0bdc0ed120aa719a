// Visual hull: octree carving to border blocks, then corner labels, edge
// bisection and marching cubes over the blocks (see visual_hull.h).
#include "studio4d/hull/visual_hull.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "studio4d/core/error.h"
#include "studio4d/core/memory.h"
#include "studio4d/hull/silhouette.h"
#include "studio4d/mesh/marching_cubes.h"

namespace studio4d::hull {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// An octree cell: its lowest corner on the fine grid and what the cameras
// decided about its parent (decided cameras stay decided for the children).
struct CellRec {
  int32_t x, y, z;
  uint64_t undecided;  // cameras still to test (kMixed or kKeepPartial so far)
  uint8_t carve;       // decided cameras that carve every point
  uint8_t seen;        // decided cameras that see every point
};

// Grid corners are stored in bricks of 8^3 owned corners: a dense table of
// bricks over the grid, allocated only where blocks are tested.
constexpr int kBrickShift = 3;
constexpr int kBrickSize = 1 << kBrickShift;
constexpr int kBrickCorners = kBrickSize * kBrickSize * kBrickSize;
struct Brick {
  // Bits 0-1: 0 unknown, 1 inside, 2 outside; bit 2 + axis: vertex[axis] set.
  uint8_t state[kBrickCorners];
  int32_t vertex[3 * kBrickCorners];
  // For outside corners: the undecided cameras that see the corner as
  // background, the only ones that can end the hull along its edges.
  uint64_t background[kBrickCorners];
};
constexpr uint8_t kInside = 1, kOutside = 2, kLabelMask = 3;
// Corners per edge of the largest block's lattice.
constexpr int kMaxSide = 5;
constexpr int kMaxCorners = kMaxSide * kMaxSide * kMaxSide;
static_assert(kMaxCorners <= Lattice::kMax);

}  // namespace

void HullOptions::Check() const {
  S4D_CHECK(voxel_size > 0 && std::isfinite(voxel_size),
            "HullOptions::voxel_size must be > 0, got {}", voxel_size);
  S4D_CHECK(auto_voxel_size > 0 && std::isfinite(auto_voxel_size),
            "HullOptions::auto_voxel_size must be > 0, got {}", auto_voxel_size);
  S4D_CHECK(!bbox || bbox->valid(),
            "HullOptions::bbox must have min < max on every axis");
  S4D_CHECK(!auto_search_box || auto_search_box->valid(),
            "HullOptions::auto_search_box must have min < max on every axis");
  S4D_CHECK(max_missing >= 0, "HullOptions::max_missing must be >= 0, got {}",
            max_missing);
  S4D_CHECK(min_views >= 1, "HullOptions::min_views must be >= 1, got {}", min_views);
  S4D_CHECK(refine_steps >= 0 && refine_steps <= 24,
            "HullOptions::refine_steps must be in [0, 24], got {}", refine_steps);
  S4D_CHECK(block_size == 2 || block_size == 4,
            "HullOptions::block_size must be 2 or 4, got {}", block_size);
  S4D_CHECK(top_cell_size > 0, "HullOptions::top_cell_size must be > 0, got {}",
            top_cell_size);
  S4D_CHECK(min_edge_fraction >= 0 && min_edge_fraction < 0.5f,
            "HullOptions::min_edge_fraction must be in [0, 0.5), got {}",
            min_edge_fraction);
}

std::string HullSummary::ToString() const {
  std::string levels_text;
  for (const auto& l : levels) {
    levels_text += fmt::format(" {:.3g}m:{}/{}", l.cell_size, l.border, l.visited);
  }
  return fmt::format(
      "grid {}x{}x{} @ {:.4g} m, border/visited per level{}, {} blocks, {} point tests, "
      "{} surface cells, {} vertices, {} triangles{}{}, {:.1f} ms (prepare {:.1f}, carve "
      "{:.1f}, "
      "surface {:.1f})",
      grid.x(), grid.y(), grid.z(), voxel_size, levels_text, border_blocks, point_tests,
      surface_cells, vertices, triangles, empty ? ", EMPTY" : "",
      touches_bbox ? ", cut by the box" : "", total_ms, prepare_ms, carve_ms, surface_ms);
}

struct VisualHull::Impl {
  core::Rig rig;
  HullOptions options;
  std::vector<CameraSilhouette> cameras;
  int num_cameras = 0;
  bool masks_set = false;
  // The automatic box: a camera that does not see a cell carves it, so the
  // box bounds the intersection of the silhouette cones themselves.
  bool strict = false;
  // The camera that carved the last cell: tried first on the next one.
  int last_carver = 0;

  // Per run.
  Eigen::Vector3f origin;
  float voxel = 0;
  Eigen::Vector3i n;  // voxels per axis; corners 0..n
  HullSummary* summary = nullptr;
  std::vector<Lattice> projected;  // per camera
  // The current block's lattice in each camera that tested its corners
  // (block_lattice_ready), reused by the crossings.
  std::vector<Lattice> block_lattice;
  uint64_t block_lattice_ready = 0;
  // Bricks.
  Eigen::Vector3i brick_dims;
  std::vector<int32_t> brick_table;
  std::vector<int32_t> used_table_slots;
  std::vector<std::unique_ptr<Brick>> brick_pool;
  int bricks_used = 0;

  Eigen::Vector3f Corner(int i, int j, int k) const {
    return origin + voxel * Eigen::Vector3f(static_cast<float>(i), static_cast<float>(j),
                                            static_cast<float>(k));
  }

  bool PointInside(const Eigen::Vector3f& p, uint64_t undecided, int carve,
                   int seen) const {
    int background = carve, views = seen;
    for (uint64_t m = undecided; m; m &= m - 1) {
      const PointView v = cameras[std::countr_zero(m)].TestPoint(p);
      if (v == PointView::kUnseen) continue;
      ++views;
      if (v == PointView::kBackground && ++background > options.max_missing) return false;
    }
    return views >= options.min_views;
  }

  // Bisection predicate on an edge whose outside end is carved by `carvers`:
  // the hull ends where those cameras start to carve.
  bool InsideAgainst(const Eigen::Vector3f& p, uint64_t carvers, int carve) const {
    int background = carve;
    for (uint64_t m = carvers; m; m &= m - 1) {
      if (cameras[std::countr_zero(m)].TestPoint(p) == PointView::kBackground &&
          ++background > options.max_missing) {
        return false;
      }
    }
    return true;
  }

  void ResetBricks() {
    for (int32_t slot : used_table_slots) brick_table[slot] = -1;
    used_table_slots.clear();
    bricks_used = 0;
    brick_dims = (n.array() + kBrickSize) / kBrickSize;  // corners 0..n
    const size_t cells =
        static_cast<size_t>(brick_dims.x()) * brick_dims.y() * brick_dims.z();
    if (brick_table.size() != cells) brick_table.assign(cells, -1);
  }

  // The brick owning corner (i, j, k), created on first use.
  Brick* GetBrick(int i, int j, int k) {
    const size_t slot =
        (static_cast<size_t>(k >> kBrickShift) * brick_dims.y() + (j >> kBrickShift)) *
            brick_dims.x() +
        (i >> kBrickShift);
    int32_t& id = brick_table[slot];
    if (id < 0) {
      if (bricks_used == static_cast<int>(brick_pool.size())) {
        brick_pool.push_back(std::make_unique<Brick>());
      }
      id = bricks_used++;
      std::fill(std::begin(brick_pool[id]->state), std::end(brick_pool[id]->state), 0);
      used_table_slots.push_back(static_cast<int32_t>(slot));
    }
    return brick_pool[id].get();
  }
  static int Local(int i, int j, int k) {
    return ((k & (kBrickSize - 1)) * kBrickSize + (j & (kBrickSize - 1))) * kBrickSize +
           (i & (kBrickSize - 1));
  }

  // Splits `parent` (edge `size` voxels) into sub^3 children of edge size/sub
  // and classifies each; sub = 1 classifies the cell itself.
  template <typename Emit>
  void Classify(const CellRec& parent, int size, int sub, HullLevel* level, Emit&& emit) {
    const int child = size / sub;
    const int lattice = sub + 1;
    const Eigen::Vector3f base = Corner(parent.x, parent.y, parent.z);
    // Cameras in test order: the one that carved last first, since a cell
    // that one camera carves needs no other (early exit below); lattices are
    // projected on first use.
    int order[64];
    int num_order = 0;
    const uint64_t rotate_hi = parent.undecided & (~uint64_t{0} << last_carver);
    for (uint64_t m = rotate_hi; m; m &= m - 1) order[num_order++] = std::countr_zero(m);
    for (uint64_t m = parent.undecided & ~rotate_hi; m; m &= m - 1) {
      order[num_order++] = std::countr_zero(m);
    }
    uint64_t projected_mask = 0;
    for (int cz = 0; cz < sub; ++cz) {
      for (int cy = 0; cy < sub; ++cy) {
        for (int cx = 0; cx < sub; ++cx) {
          CellRec rec{parent.x + cx * child, parent.y + cy * child,
                      parent.z + cz * child, 0,
                      parent.carve,          parent.seen};
          if (rec.x >= n.x() || rec.y >= n.y() || rec.z >= n.z())
            continue;  // beyond the grid
          ++level->visited;
          int mixed = 0;
          for (int o = 0; o < num_order && rec.carve <= options.max_missing; ++o) {
            const int c = order[o];
            if (!(projected_mask >> c & 1)) {
              cameras[c].ProjectLattice(base, voxel * child, sub, &projected[c]);
              projected_mask |= uint64_t{1} << c;
            }
            int corners[8];
            for (int k = 0; k < 8; ++k) {
              corners[k] = +((cz + (k >> 2)) * lattice + cy + ((k >> 1) & 1)) * lattice +
                           cx + (k & 1);
            }
            ++summary->cell_tests;
            switch (cameras[c].TestCell(projected[c], corners)) {
              case CellView::kCarve:
                ++rec.carve;
                ++rec.seen;
                last_carver = c;
                break;
              case CellView::kKeepSeen:
                ++rec.seen;
                break;
              case CellView::kUnseen:
                if (strict) {
                  ++rec.carve;
                  ++rec.seen;
                }
                break;
              case CellView::kKeepPartial:
                rec.undecided |= uint64_t{1} << c;
                mixed += strict;
                break;
              case CellView::kCarvePartial:
                if (strict) {
                  ++rec.carve;
                  ++rec.seen;
                  break;
                }
                [[fallthrough]];
              case CellView::kMixed:
                rec.undecided |= uint64_t{1} << c;
                ++mixed;
                break;
            }
          }
          const int possible_views = rec.seen + std::popcount(rec.undecided);
          if (rec.carve > options.max_missing || possible_views < options.min_views) {
            ++level->outside;
            continue;
          }
          const bool on_grid_border = rec.x == 0 || rec.y == 0 || rec.z == 0 ||
                                      rec.x + child >= n.x() || rec.y + child >= n.y() ||
                                      rec.z + child >= n.z();
          if (rec.carve + mixed <= options.max_missing && rec.seen >= options.min_views &&
              !on_grid_border) {
            ++level->inside;
            emit(rec, child, true);
            continue;
          }
          ++level->border;
          emit(rec, child, false);
        }
      }
    }
  }

  // Octree from the top cells down to border blocks of 2 voxels. Calls
  // on_inside(rec, size) for decided inside cells; returns the border blocks.
  template <typename OnInside>
  std::vector<CellRec> Carve(const Box& box, double voxel_size, OnInside&& on_inside) {
    voxel = static_cast<float>(voxel_size);
    const Eigen::Vector3d extent = box.size() / voxel_size;
    for (int a = 0; a < 3; ++a) {
      // Whole voxels inside the box, centred in it: the mesh never leaves the box.
      const double cells = std::floor(extent[a] + 1e-6);
      if (cells > (1 << 20)) {
        ThrowInputError(
            "visual hull: {:.3g} m voxels make {} cells along axis {} of the box; use a "
            "larger "
            "voxel or a smaller box",
            voxel_size, cells, a);
      }
      n[a] = std::max(2, static_cast<int>(cells));
    }
    // The brick table is dense over the box (4 bytes per 8^3 corners).
    const double bricks = std::ceil((n.x() + 1) / 8.0) * std::ceil((n.y() + 1) / 8.0) *
                          std::ceil((n.z() + 1) / 8.0);
    if (bricks > double{1 << 26}) {
      ThrowInputError(
          "visual hull: {:.3g} m voxels over a {:.2f} x {:.2f} x {:.2f} m box make "
          "{:.3g} "
          "voxels; use a larger voxel or a smaller box",
          voxel_size, box.size().x(), box.size().y(), box.size().z(),
          static_cast<double>(n.x()) * n.y() * n.z());
    }
    origin = (box.min + 0.5 * (box.size() - voxel_size * n.cast<double>())).cast<float>();
    summary->bbox =
        Box{origin.cast<double>(), origin.cast<double>() + voxel_size * n.cast<double>()};
    summary->grid = n;
    summary->voxel_size = voxel_size;
    // Levels from the top cells (at most top_cell_size) down to the blocks.
    const int block = options.block_size;
    int levels =
        std::max(1, static_cast<int>(std::floor(
                        std::log2(options.top_cell_size / (voxel_size * block)) + 1e-9)) +
                        1);
    while (levels > 1 && (block << (levels - 2)) >= n.maxCoeff()) --levels;
    const int top = block << (levels - 1);
    projected.resize(num_cameras);

    std::vector<CellRec> current, next;
    const uint64_t all =
        num_cameras == 64 ? ~uint64_t{0} : (uint64_t{1} << num_cameras) - 1;
    uint64_t seeing = 0;
    summary->levels.assign(levels, HullLevel{});
    for (int l = 0; l < levels; ++l)
      summary->levels[l].cell_size = voxel_size * (top >> l);
    // Top level: every camera against every top cell.
    for (int z = 0; z < n.z(); z += top) {
      for (int y = 0; y < n.y(); y += top) {
        for (int x = 0; x < n.x(); x += top) {
          const CellRec root{x, y, z, all, 0, 0};
          // Cameras that see any of the cell: any verdict but kUnseen.
          for (int c = 0; c < num_cameras; ++c) {
            if (seeing >> c & 1) continue;
            cameras[c].ProjectLattice(Corner(x, y, z), voxel * top, 1, &projected[c]);
            constexpr int kCorners[8] = {0, 1, 2, 3, 4, 5, 6, 7};
            if (cameras[c].TestCell(projected[c], kCorners) != CellView::kUnseen)
              seeing |= uint64_t{1} << c;
          }
          Classify(root, top, 1, &summary->levels[0],
                   [&](const CellRec& r, int size, bool in) {
                     if (in) {
                       on_inside(r, size);
                     } else {
                       current.push_back(r);
                     }
                   });
        }
      }
    }
    if (seeing != all && !options.allow_blind_cameras) {
      std::string blind;
      for (int c = 0; c < num_cameras; ++c) {
        if (!(seeing >> c & 1))
          blind += (blind.empty() ? "" : ", ") + cameras[c].camera().name;
      }
      ThrowInputError(
          "visual hull: camera(s) {} see none of the box "
          "[{:.3f},{:.3f},{:.3f}]..[{:.3f},{:.3f},"
          "{:.3f}]; check the calibration or the box",
          blind, box.min.x(), box.min.y(), box.min.z(), box.max.x(), box.max.y(),
          box.max.z());
    }
    for (int l = 1; l < levels; ++l) {
      next.clear();
      const int size = top >> (l - 1);
      for (const CellRec& cell : current) {
        Classify(cell, size, 2, &summary->levels[l],
                 [&](const CellRec& r, int s, bool in) {
                   if (in) {
                     on_inside(r, s);
                   } else {
                     next.push_back(r);
                   }
                 });
      }
      std::swap(current, next);
    }
    return current;  // border cells of block_size voxels
  }

  // One border block's lattice corners (L^3, L = block_size + 1): their
  // labels, and where each corner's state lives in the bricks.
  struct BlockCorners {
    uint8_t label[kMaxCorners];
    Brick* brick[kMaxCorners];
    int local[kMaxCorners];
    int unknown[kMaxCorners];  // corners without a label yet
    int num_unknown = 0;
  };

  // Surface extraction over the border blocks the octree left: each block's
  // corners are labelled (from the bricks, else by point tests), then
  // marching cubes runs over its voxels with every crossing edge's vertex
  // placed where the hull ends along it (CrossingAlong).
  void Surface(const std::vector<CellRec>& blocks, mesh::Mesh* mesh) {
    ResetBricks();
    summary->border_blocks = static_cast<int64_t>(blocks.size());
    block_lattice.resize(num_cameras);
    // A border block of 2^3 voxels makes about 3 vertices and 6 triangles,
    // one of 4^3 voxels about 11 and 22 (measured on the studio presets):
    // reserve so the arrays are not copied as they grow.
    const size_t per_block = options.block_size == 2 ? 4 : 12;
    mesh->positions.reserve(mesh->positions.size() + per_block * blocks.size());
    mesh->triangles.reserve(mesh->triangles.size() + 2 * per_block * blocks.size());
    BlockCorners corners;
    for (const CellRec& block : blocks) {
      block_lattice_ready = 0;
      LabelFromBricks(block, &corners);
      if (corners.num_unknown > 0) TestUnknownCorners(block, &corners);
      MarchBlock(block, &corners, mesh);
    }
  }

  // The labels the bricks already hold (corners shared with blocks done
  // before); the others go to corners->unknown. Corners on or beyond the
  // box's faces are outside: the faces close the mesh.
  void LabelFromBricks(const CellRec& block, BlockCorners* corners) {
    const int L = options.block_size + 1;
    corners->num_unknown = 0;
    // The block's corners lie in at most 2 x 2 x 2 bricks (usually one):
    // look each up once instead of once per corner.
    Brick* block_bricks[8] = {};
    const int bx0 = block.x >> kBrickShift, by0 = block.y >> kBrickShift,
              bz0 = block.z >> kBrickShift;
    const auto brick_of = [&](int gi, int gj, int gk) {
      Brick*& b =
          block_bricks[((gk >> kBrickShift) - bz0) * 4 + ((gj >> kBrickShift) - by0) * 2 +
                       ((gi >> kBrickShift) - bx0)];
      if (b == nullptr) b = GetBrick(gi, gj, gk);
      return b;
    };
    for (int k = 0; k < L; ++k) {
      for (int j = 0; j < L; ++j) {
        for (int i = 0; i < L; ++i) {
          const int gi = block.x + i, gj = block.y + j, gk = block.z + k;
          const int li = (k * L + j) * L + i;
          if (gi <= 0 || gj <= 0 || gk <= 0 || gi >= n.x() || gj >= n.y() ||
              gk >= n.z()) {
            // Corners beyond index n never end a crossing edge (both ends
            // are outside), so need no brick.
            corners->label[li] = kOutside;
            corners->brick[li] = nullptr;
            corners->local[li] = 0;
            if (gi <= n.x() && gj <= n.y() && gk <= n.z()) {
              corners->brick[li] = brick_of(gi, gj, gk);
              corners->local[li] = Local(gi, gj, gk);
              // No camera ends the hull there: the face does.
              corners->brick[li]->background[corners->local[li]] = 0;
            }
            continue;
          }
          corners->brick[li] = brick_of(gi, gj, gk);
          corners->local[li] = Local(gi, gj, gk);
          corners->label[li] = corners->brick[li]->state[corners->local[li]] & kLabelMask;
          if (corners->label[li] == 0) {
            corners->unknown[corners->num_unknown++] = li;
            // Written once the cameras are tested, which takes long enough
            // for the line to arrive: the bricks are several MB a frame,
            // and these stores missed the cache.
            __builtin_prefetch(&corners->brick[li]->background[corners->local[li]], 1);
          }
        }
      }
    }
  }

  // Point tests of the unknown corners, camera by camera over the block's
  // lattice (projection and votes vectorise over all points; only the
  // unknown ones are read). The projections stay in block_lattice for the
  // crossings.
  void TestUnknownCorners(const CellRec& block, BlockCorners* corners) {
    const int B = options.block_size, L = B + 1;
    alignas(64) int32_t background[Lattice::kMax], views[Lattice::kMax];
    alignas(64) uint64_t carvers[Lattice::kMax];
    std::fill_n(background, Lattice::kMax, block.carve);
    std::fill_n(views, Lattice::kMax, block.seen);
    std::fill_n(carvers, Lattice::kMax, uint64_t{0});
    const Eigen::Vector3f base = Corner(block.x, block.y, block.z);
    for (uint64_t m = block.undecided; m; m &= m - 1) {
      const int c = std::countr_zero(m);
      cameras[c].ProjectCorners(base, voxel, B, &block_lattice[c]);
      cameras[c].AddVotes(block_lattice[c], L * L * L, c, views, background, carvers);
      block_lattice_ready |= uint64_t{1} << c;
    }
    summary->point_tests += corners->num_unknown * std::popcount(block.undecided);
    summary->corner_labels += corners->num_unknown;
    for (int u = 0; u < corners->num_unknown; ++u) {
      const int li = corners->unknown[u];
      const bool inside =
          background[li] <= options.max_missing && views[li] >= options.min_views;
      corners->label[li] = inside ? kInside : kOutside;
      corners->brick[li]->state[corners->local[li]] |= corners->label[li];
      corners->brick[li]->background[corners->local[li]] = carvers[li];
    }
  }

  // Marching cubes over the block's B^3 voxels; a crossing edge's vertex is
  // made once, by the first cell that needs it, and found in its brick after.
  void MarchBlock(const CellRec& block, BlockCorners* corners, mesh::Mesh* mesh) {
    const auto& table = mesh::McCaseTable();
    const int B = options.block_size, L = B + 1;
    // Each lattice row's inside corners as bits along x: a cell's case is
    // then two bits from each of its four rows (corner c is at x + (c & 1),
    // y + (c >> 1 & 1), z + (c >> 2)), not eight label reads.
    uint32_t row_bits[kMaxSide * kMaxSide];
    for (int r = 0; r < L * L; ++r) {
      uint32_t bits = 0;
      for (int i = 0; i < L; ++i)
        bits |= uint32_t{corners->label[r * L + i] == kInside} << i;
      row_bits[r] = bits;
    }
    for (int sz = 0; sz < B; ++sz) {
      for (int sy = 0; sy < B; ++sy) {
        const uint32_t r00 = row_bits[sz * L + sy], r10 = row_bits[sz * L + sy + 1],
                       r01 = row_bits[(sz + 1) * L + sy],
                       r11 = row_bits[(sz + 1) * L + sy + 1];
        for (int sx = 0; sx < B; ++sx) {
          const int index =
              static_cast<int>(((r00 >> sx) & 3) | ((r10 >> sx) & 3) << 2 |
                               ((r01 >> sx) & 3) << 4 | ((r11 >> sx) & 3) << 6);
          if (index == 0 || index == 255) continue;
          ++summary->surface_cells;
          const mesh::McCase& cell = table[index];
          int slot[16];
          for (const auto& cycle : cell.cycles) {
            for (uint8_t e : cycle) {
              const int c0 = mesh::kMcEdgeCorners[e][0], axis = mesh::kMcEdgeAxis[e];
              const int li =
                  ((sz + (c0 >> 2)) * L + sy + ((c0 >> 1) & 1)) * L + sx + (c0 & 1);
              Brick* b = corners->brick[li];
              S4D_CHECK(b != nullptr, "visual hull: crossing edge outside the grid");
              uint8_t& state = b->state[corners->local[li]];
              int32_t& vid = b->vertex[3 * corners->local[li] + axis];
              if (!(state >> (2 + axis) & 1)) {
                const int gi = block.x + sx + (c0 & 1),
                          gj = block.y + sy + ((c0 >> 1) & 1),
                          gk = block.z + sz + (c0 >> 2);
                Eigen::Vector3f p = Corner(gi, gj, gk);
                p[axis] += CrossingAlong(block, *corners, li, axis, p) * voxel;
                vid = mesh->num_vertices();
                mesh->positions.push_back(p);
                state |= static_cast<uint8_t>(1 << (2 + axis));
                ++summary->crossing_edges;
              }
              slot[e] = vid;
            }
          }
          if (cell.uses_centroids) {
            for (size_t p = 0; p < cell.cycles.size(); ++p) {
              if (!cell.cycle_uses_centroid[p]) continue;
              Eigen::Vector3f centre = Eigen::Vector3f::Zero();
              for (uint8_t e : cell.cycles[p]) centre += mesh->positions[slot[e]];
              slot[12 + p] = mesh->num_vertices();
              mesh->positions.push_back(centre /
                                        static_cast<float>(cell.cycles[p].size()));
            }
          }
          for (const auto& t : cell.triangles) {
            mesh->triangles.emplace_back(slot[t[0]], slot[t[1]], slot[t[2]]);
          }
        }
      }
    }
  }

  // Where the hull ends along the edge from lattice corner `li` (at `p0`) one
  // voxel along `axis`, as a fraction of the edge from `li` (clamped to
  // [min_edge_fraction, 1 - min_edge_fraction]). Searched from the inside
  // end towards the outside one, against the cameras that carve the outside
  // end (all undecided ones when it is outside for lack of views or on the
  // box's faces): each carving camera's pixels are walked where the block's
  // projections allow, else the edge is bisected.
  float CrossingAlong(const CellRec& block, const BlockCorners& corners, int li, int axis,
                      const Eigen::Vector3f& p0) {
    const int L = options.block_size + 1;
    const int axis_step[3] = {1, L, L * L};
    Eigen::Vector3f p1 = p0;
    p1[axis] += voxel;
    const bool lower_inside = corners.label[li] == kInside;
    const int out_li = lower_inside ? li + axis_step[axis] : li;
    const Brick* out_brick = corners.brick[out_li];
    const uint64_t carvers =
        out_brick ? out_brick->background[corners.local[out_li]] : uint64_t{0};
    const bool by_carvers = block.carve + std::popcount(carvers) > options.max_missing;
    const Eigen::Vector3f a = lower_inside ? p0 : p1, d = (lower_inside ? p1 : p0) - a;
    float t = -1;
    if (by_carvers && options.refine_steps > 0) {
      // The hull ends where the (max_missing + 1 - carve)-th carving camera
      // starts to carve.
      float first[64];
      int count = 0;
      const int a_li = lower_inside ? li : li + axis_step[axis];
      const int b_li = lower_inside ? li + axis_step[axis] : li;
      for (uint64_t m = carvers; m; m &= m - 1) {
        const int c = std::countr_zero(m);
        const Lattice& l = block_lattice[c];
        if ((block_lattice_ready >> c & 1) && l.region[a_li] && l.region[b_li]) {
          first[count++] = cameras[c].FirstBackground(l.u[a_li], l.v[a_li], l.z[a_li],
                                                      l.u[b_li], l.v[b_li], l.z[b_li]);
          continue;
        }
        if (!cameras[c].FirstBackground(a, a + d, &first[count])) {
          count = -1;
          break;
        }
        ++count;
      }
      if (count > 0) {
        summary->point_tests += 2 * count;
        const int k = options.max_missing + 1 - block.carve;
        std::nth_element(first, first + (k - 1), first + count);
        t = first[k - 1];
      }
    }
    float in_t = 0, out_t = 1;
    for (int s = 0; s < options.refine_steps && t < 0; ++s) {
      const float mid = 0.5f * (in_t + out_t);
      const Eigen::Vector3f q = a + mid * d;
      bool inside;
      if (by_carvers) {
        summary->point_tests += std::popcount(carvers);
        inside = InsideAgainst(q, carvers, block.carve);
      } else {
        summary->point_tests += std::popcount(block.undecided);
        inside = PointInside(q, block.undecided, block.carve, block.seen);
      }
      if (inside) {
        in_t = mid;
      } else {
        out_t = mid;
      }
    }
    if (t < 0) t = 0.5f * (in_t + out_t);
    if (!lower_inside) t = 1.0f - t;
    const float lo = options.min_edge_fraction, hi = 1.0f - options.min_edge_fraction;
    return std::clamp(t, lo, hi);
  }

  void SetMasks(const std::vector<cv::Mat>& masks,
                const std::vector<cv::Rect>& foreground_boxes = {}) {
    if (static_cast<int>(masks.size()) != num_cameras) {
      ThrowInputError("visual hull: {} masks for {} cameras; give one mask per camera",
                      masks.size(), num_cameras);
    }
    S4D_CHECK(foreground_boxes.empty() ||
                  static_cast<int>(foreground_boxes.size()) == num_cameras,
              "visual hull: {} foreground boxes for {} cameras", foreground_boxes.size(),
              num_cameras);
    for (int c = 0; c < num_cameras; ++c) {
      const core::Camera& cam = cameras[c].camera();
      const cv::Mat& mask = masks[c];
      if (mask.empty()) ThrowInputError("visual hull: camera '{}' has no mask", cam.name);
      if (mask.type() != CV_8UC1) {
        ThrowInputError(
            "visual hull: the mask of camera '{}' must be 8-bit single-channel, got {} "
            "channel(s) of depth {}",
            cam.name, mask.channels(), mask.depth());
      }
      if (mask.cols != cam.width || mask.rows != cam.height) {
        ThrowInputError(
            "visual hull: the mask of camera '{}' is {}x{} but the camera is {}x{}; "
            "masks must "
            "have the calibrated image size",
            cam.name, mask.cols, mask.rows, cam.width, cam.height);
      }
      cameras[c].SetMask(mask,
                         foreground_boxes.empty() ? cv::Rect() : foreground_boxes[c]);
    }
    masks_set = true;
  }

  Box InitialBox() const {
    Eigen::Vector3d lo =
        Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (const auto& c : cameras) {
      lo = lo.cwiseMin(c.camera().CentreInWorld());
      hi = hi.cwiseMax(c.camera().CentreInWorld());
    }
    const double pad = std::max(0.5 * (hi - lo).maxCoeff(), 1.0);
    return Box{lo - Eigen::Vector3d::Constant(pad), hi + Eigen::Vector3d::Constant(pad)};
  }

  Box AutoBox(HullSummary* s) {
    summary = s;
    Eigen::Vector3i lo = Eigen::Vector3i::Constant(std::numeric_limits<int>::max());
    Eigen::Vector3i hi = Eigen::Vector3i::Constant(std::numeric_limits<int>::min());
    const auto grow = [&](const CellRec& r, int size) {
      lo = lo.cwiseMin(Eigen::Vector3i(r.x, r.y, r.z));
      hi = hi.cwiseMax(Eigen::Vector3i(r.x + size, r.y + size, r.z + size));
    };
    const Box initial = options.auto_search_box ? *options.auto_search_box : InitialBox();
    strict = true;
    std::vector<CellRec> blocks;
    try {
      blocks = Carve(initial, options.auto_voxel_size, grow);
    } catch (...) {
      strict = false;
      throw;
    }
    strict = false;
    for (const CellRec& b : blocks) grow(b, options.block_size);
    if (lo.x() > hi.x()) return Box{};
    const float v = voxel;
    Box box{(origin + v * (lo.cast<float>().array() - 1).matrix()).cast<double>(),
            (origin + v * (hi.cast<float>().array() + 1).matrix()).cast<double>()};
    box.min = box.min.cwiseMax(initial.min);
    box.max = box.max.cwiseMin(initial.max);
    return box;
  }
};

void CheckViewCounts(const HullOptions& options, int num_cameras) {
  if (options.min_views > num_cameras) {
    ThrowInputError(
        "visual hull: --min-views {} is more than the {} cameras, so no voxel can be "
        "inside; use at most {}",
        options.min_views, num_cameras, num_cameras);
  }
  if (options.max_missing >= num_cameras) {
    ThrowInputError(
        "visual hull: --max-missing {} with {} cameras lets every voxel survive (the "
        "hull would be the box itself); use at most {}",
        options.max_missing, num_cameras, std::max(0, num_cameras - 1));
  }
}

VisualHull::VisualHull(const core::Rig& rig, const HullOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (rig.size() > 0) CheckViewCounts(options, rig.size());
  try {
    rig.Check();
  } catch (const InputError&) {
    throw;
  } catch (const CheckError& e) {
    ThrowInputError("visual hull: bad rig: {}", e.message());
  }
  if (rig.size() == 0) ThrowInputError("visual hull: the rig has no cameras");
  if (rig.size() > 64) {
    ThrowInputError("visual hull: {} cameras; at most 64 are supported", rig.size());
  }
  impl_->rig = rig;
  impl_->options = options;
  impl_->num_cameras = rig.size();
  impl_->cameras.reserve(rig.size());
  for (const auto& camera : rig.cameras) impl_->cameras.emplace_back(camera);
}

VisualHull::~VisualHull() = default;

Box VisualHull::AutoBoundingBox(const std::vector<cv::Mat>& masks) {
  impl_->SetMasks(masks);
  HullSummary scratch;
  return impl_->AutoBox(&scratch);
}

const core::Rig& VisualHull::rig() const { return impl_->rig; }

double PixelFootprint(const core::Rig& rig, const Eigen::Vector3d& point_in_world) {
  std::vector<double> sizes;
  for (const core::Camera& camera : rig.cameras) {
    const double z = camera.CamFromWorld(point_in_world).z();
    if (z > 0) sizes.push_back(z / std::max(camera.fx(), camera.fy()));
  }
  if (sizes.empty()) return 0;
  std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 2, sizes.end());
  return sizes[sizes.size() / 2];
}

bool VisualHull::IsInside(const Eigen::Vector3f& point) const {
  S4D_CHECK(impl_->masks_set, "VisualHull::IsInside needs masks (call Compute first)");
  const uint64_t all =
      impl_->num_cameras == 64 ? ~uint64_t{0} : (uint64_t{1} << impl_->num_cameras) - 1;
  return impl_->PointInside(point, all, 0, 0);
}

void VisualHull::AreInside(const Eigen::Vector3f* points, int count,
                           uint8_t* inside) const {
  S4D_CHECK(impl_->masks_set, "VisualHull::AreInside needs masks (call Compute first)");
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
  // PointInside with every camera undecided, the votes counted in full
  // (its early exit changes no verdict).
  constexpr int kChunk = 512;
  int32_t seen[kChunk], background[kChunk];
  for (int begin = 0; begin < count; begin += kChunk) {
    const int n = std::min(kChunk, count - begin);
    std::fill_n(seen, n, 0);
    std::fill_n(background, n, 0);
    for (int c = 0; c < impl_->num_cameras; ++c)
      impl_->cameras[c].AddPointVotes(points[begin].data(), n, seen, background);
    for (int i = 0; i < n; ++i) {
      inside[begin + i] = background[i] <= impl_->options.max_missing &&
                          seen[i] >= impl_->options.min_views;
    }
  }
}

HullResult VisualHull::Compute(const std::vector<cv::Mat>& masks,
                               const std::vector<cv::Rect>& foreground_boxes) {
  const auto start = Clock::now();
  HullResult result;
  HullSummary& s = result.summary;
  impl_->SetMasks(masks, foreground_boxes);
  s.prepare_ms = MsSince(start);
  const auto carve_start = Clock::now();
  Box box;
  if (impl_->options.bbox) {
    box = *impl_->options.bbox;
  } else {
    HullSummary scratch;
    box = impl_->AutoBox(&scratch);
  }
  if (!box.valid()) {
    s.empty = true;
    s.total_ms = MsSince(start);
    return result;
  }
  impl_->summary = &s;
  const std::vector<CellRec> blocks =
      impl_->Carve(box, impl_->options.voxel_size, [](const CellRec&, int) {});
  s.carve_ms = MsSince(carve_start);
  {
    // The surface's memory grows with the border blocks: about 8 kB each for
    // 4^3 blocks (the mesh, its bricks and cleanup; measured peak RSS on the
    // synthetic studio at 4 and 2 mm), a third of that for 2^3. Refuse a
    // frame that cannot fit rather than fail inside the allocator.
    const double per_block = impl_->options.block_size == 2 ? 2.5e3 : 8e3;
    const double need = per_block * static_cast<double>(blocks.size());
    const int64_t available = core::AvailableMemoryBytes();
    if (available > 0 && need > static_cast<double>(available)) {
      ThrowInputError(
          "visual hull: the surface at {:.3g} m voxels needs about {} ({} border blocks) "
          "but only {} is available; use a larger voxel (about {:.2g} m fits) or a "
          "smaller box",
          impl_->options.voxel_size, core::FormatBytes(need), blocks.size(),
          core::FormatBytes(static_cast<double>(available)),
          impl_->options.voxel_size * std::sqrt(need / static_cast<double>(available)) *
              1.2);
    }
  }
  const auto surface_start = Clock::now();
  impl_->Surface(blocks, &result.mesh);
  if (impl_->options.compute_normals) result.mesh.ComputeNormals();
  s.surface_ms = MsSince(surface_start);
  s.vertices = result.mesh.num_vertices();
  s.triangles = result.mesh.num_triangles();
  s.empty = s.triangles == 0;
  // A vertex within the last bisection step of the grid's faces means the
  // hull was cut there.
  const float tol =
      impl_->voxel *
      static_cast<float>(std::ldexp(1.0, -impl_->options.refine_steps) + 1e-3);
  const Eigen::Vector3f lo = impl_->origin;
  const Eigen::Vector3f hi = impl_->origin + impl_->voxel * impl_->n.cast<float>();
  for (const auto& p : result.mesh.positions) {
    for (int a = 0; a < 3; ++a) {
      if (p[a] - lo[a] < tol) s.touched_faces |= 1 << (2 * a);
      if (hi[a] - p[a] < tol) s.touched_faces |= 1 << (2 * a + 1);
    }
  }
  s.touches_bbox = s.touched_faces != 0;
  s.total_ms = MsSince(start);
  return result;
}

HullResult ComputeVisualHull(const core::Rig& rig, const std::vector<cv::Mat>& masks,
                             const HullOptions& options) {
  return VisualHull(rig, options).Compute(masks);
}

Box ParseBox(const std::string& text) {
  std::stringstream in(text);
  std::vector<double> v;
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      ThrowInputError("--bbox must be x0,y0,z0,x1,y1,z1 in metres, got '{}'", text);
    }
  }
  if (v.size() != 6)
    ThrowInputError("--bbox must be x0,y0,z0,x1,y1,z1 in metres, got '{}'", text);
  Box box{Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector3d(v[3], v[4], v[5])};
  if (!box.valid())
    ThrowInputError("--bbox needs x0 < x1, y0 < y1 and z0 < z1, got '{}'", text);
  return box;
}

}  // namespace studio4d::hull
