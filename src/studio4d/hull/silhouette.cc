// Camera silhouettes: float projection, point and cell tests, packed mask bits.
#include "studio4d/hull/silhouette.h"

#include <algorithm>
#include <bit>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "studio4d/core/error.h"
#include "studio4d/core/vector_clones.h"

namespace studio4d::hull {
namespace {

// Points closer than this to the camera plane (metres) count as behind it.
constexpr float kNearZ = 1e-4f;
// Slack for float rounding between the lattice and the point projections (px).
constexpr float kRoundingSlackPx = 1e-3f;

}  // namespace

CameraSilhouette::CameraSilhouette(const core::Camera& camera) : camera_(camera) {
  camera_.Check();
  for (int i = 0; i < 9; ++i) r_[i] = static_cast<float>(camera.R(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) t_[i] = static_cast<float>(camera.t[i]);
  fx_ = static_cast<float>(camera.fx());
  fy_ = static_cast<float>(camera.fy());
  cx_ = static_cast<float>(camera.cx());
  cy_ = static_cast<float>(camera.cy());
  skew_ = static_cast<float>(camera.skew());
  k1_ = static_cast<float>(camera.dist[0]);
  k2_ = static_cast<float>(camera.dist[1]);
  p1_ = static_cast<float>(camera.dist[2]);
  p2_ = static_cast<float>(camera.dist[3]);
  k3_ = static_cast<float>(camera.dist[4]);
  distorted_ = camera.HasDistortion();
  pixel_scale_ = std::max(fx_ + std::abs(skew_), fy_);
  width_f_ = static_cast<float>(camera.width);
  height_f_ = static_cast<float>(camera.height);

  // Undistorted image: sample the border densely (the undistortion of the
  // rectangle is bounded by that of its border), then pad for the gaps
  // between samples.
  double box[4] = {1e30, 1e30, -1e30, -1e30};
  const double w = camera.width - 0.5, h = camera.height - 0.5;
  constexpr int kSamples = 128;
  for (int s = 0; s <= kSamples; ++s) {
    const double a = double(s) / kSamples;
    const Eigen::Vector2d border[4] = {{-0.5 + a * (w + 0.5), -0.5},
                                       {-0.5 + a * (w + 0.5), h},
                                       {-0.5, -0.5 + a * (h + 0.5)},
                                       {w, -0.5 + a * (h + 0.5)}};
    for (const auto& pixel : border) {
      const auto u = camera.PixelToUndistorted(pixel);
      if (!u) {
        ThrowInputError(
            "camera '{}': the lens model cannot undistort its image border (pixel "
            "{:.1f},{:.1f}); "
            "check the distortion coefficients in the calibration",
            camera.name, pixel.x(), pixel.y());
      }
      box[0] = std::min(box[0], u->x());
      box[1] = std::min(box[1], u->y());
      box[2] = std::max(box[2], u->x());
      box[3] = std::max(box[3], u->y());
    }
  }
  const double pad_x = 0.01 * (box[2] - box[0]), pad_y = 0.01 * (box[3] - box[1]);
  image_box_[0] = static_cast<float>(box[0] - pad_x);
  image_box_[1] = static_cast<float>(box[1] - pad_y);
  image_box_[2] = static_cast<float>(box[2] + pad_x);
  image_box_[3] = static_cast<float>(box[3] + pad_y);

  // The trusted region: 10% beyond the image where the polynomial is still
  // one-to-one (positive Jacobian), else just the image. Beyond it a barrel
  // polynomial folds back and would map far-away points into the image.
  const auto grid_ok = [&](const double* b, double* curvature) {
    constexpr int kGrid = 48;
    constexpr double kH = 1e-4;
    double worst = 0;
    for (int iy = 0; iy <= kGrid; ++iy) {
      for (int ix = 0; ix <= kGrid; ++ix) {
        const Eigen::Vector2d p(b[0] + (b[2] - b[0]) * ix / kGrid,
                                b[1] + (b[3] - b[1]) * iy / kGrid);
        const Eigen::Vector2d d0 = camera.Distort(p);
        const Eigen::Vector2d dxp = camera.Distort(p + Eigen::Vector2d(kH, 0));
        const Eigen::Vector2d dxm = camera.Distort(p - Eigen::Vector2d(kH, 0));
        const Eigen::Vector2d dyp = camera.Distort(p + Eigen::Vector2d(0, kH));
        const Eigen::Vector2d dym = camera.Distort(p - Eigen::Vector2d(0, kH));
        const Eigen::Vector2d dpp = camera.Distort(p + Eigen::Vector2d(kH, kH));
        const Eigen::Vector2d dmm = camera.Distort(p - Eigen::Vector2d(kH, kH));
        const Eigen::Vector2d dpm = camera.Distort(p + Eigen::Vector2d(kH, -kH));
        const Eigen::Vector2d dmp = camera.Distort(p + Eigen::Vector2d(-kH, kH));
        Eigen::Matrix2d jac;
        jac.col(0) = (dxp - dxm) / (2 * kH);
        jac.col(1) = (dyp - dym) / (2 * kH);
        if (!(jac.determinant() > 0) || p.dot(jac * p) < 0) return false;
        const Eigen::Vector2d dxx = (dxp - 2 * d0 + dxm) / (kH * kH);
        const Eigen::Vector2d dyy = (dyp - 2 * d0 + dym) / (kH * kH);
        const Eigen::Vector2d dxy = (dpp - dpm - dmp + dmm) / (4 * kH * kH);
        for (int c = 0; c < 2; ++c) {
          worst =
              std::max(worst, std::abs(dxx[c]) + 2 * std::abs(dxy[c]) + std::abs(dyy[c]));
        }
      }
    }
    *curvature = worst;
    return true;
  };
  double wide[4] = {box[0] - 0.1 * (box[2] - box[0]), box[1] - 0.1 * (box[3] - box[1]),
                    box[2] + 0.1 * (box[2] - box[0]), box[3] + 0.1 * (box[3] - box[1])};
  double curvature = 0;
  if (!distorted_) {
    curvature = 0;
  } else if (!grid_ok(wide, &curvature)) {
    for (int i = 0; i < 4; ++i) wide[i] = image_box_[i];
    if (!grid_ok(wide, &curvature)) {
      ThrowInputError(
          "camera '{}': the lens distortion folds over inside the image; check the "
          "distortion coefficients in the calibration",
          camera.name);
    }
  }
  for (int i = 0; i < 4; ++i) region_[i] = static_cast<float>(wide[i]);
  // Samples every 1/48 of the region: pad the sampled maximum.
  curvature_ = static_cast<float>(1.25 * curvature + (distorted_ ? 1e-6 : 0.0));
}

void CameraSilhouette::SetMask(const cv::Mat& mask, const cv::Rect& within_in) {
  S4D_CHECK(
      mask.type() == CV_8UC1 && mask.cols == camera_.width && mask.rows == camera_.height,
      "camera '{}': mask must be CV_8U {}x{}", camera_.name, camera_.width,
      camera_.height);
  // One pass over the 8-bit mask (2 MB a camera, the part that is bound by
  // memory bandwidth): every row is packed to bits in a scratch buffer that
  // stays in cache, and the foreground box is read off the packed words; then
  // the box's words are copied out. The box starts at a word boundary so the
  // copy needs no shifting (the extra columns hold zero bits: background).
  const int cols = mask.cols, rows = mask.rows;
  const int full_words = (cols + 63) / 64;
  thread_local std::vector<uint64_t> scratch;
  scratch.resize(static_cast<size_t>(full_words) * rows);
  // The rows and words that may hold foreground: the box's rows, in each the
  // words it overlaps, all of them written (only those are read below: the
  // foreground box found lies within them).
  const cv::Rect within = within_in.empty() ? cv::Rect(0, 0, cols, rows)
                                            : within_in & cv::Rect(0, 0, cols, rows);
  const int scan_w0 = within.x >> 6,
            scan_w1 = within.empty() ? -1 : (within.br().x - 1) >> 6;
  int first_x = cols, last_x = -1;
  box_y0_ = rows;
  box_y1_ = -1;
  for (int y = within.y; y < within.br().y; ++y) {
    const uint8_t* row = mask.ptr<uint8_t>(y);
    uint64_t* out = scratch.data() + static_cast<size_t>(y) * full_words;
    uint64_t any = 0;
    for (int w = scan_w0; w <= scan_w1; ++w) {
      const int n = std::min(64, cols - 64 * w);
      const uint8_t* src = row + 64 * w;
      uint64_t word = 0;
      int b = 0;
#if defined(__SSE2__)
      // The high bit of each byte is the foreground bit: movemask packs 16.
      for (; b + 16 <= n; b += 16) {
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + b));
        word |=
            static_cast<uint64_t>(static_cast<uint32_t>(_mm_movemask_epi8(v)) & 0xffffu)
            << b;
      }
#endif
      for (; b < n; ++b) word |= static_cast<uint64_t>(src[b] >> 7) << b;
      out[w] = word;
      any |= word;
    }
    if (!any) continue;
    box_y0_ = std::min(box_y0_, y);
    box_y1_ = y;
    int w0 = scan_w0, w1 = scan_w1;
    while (!out[w0]) ++w0;
    while (!out[w1]) --w1;
    first_x = std::min(first_x, 64 * w0 + std::countr_zero(out[w0]));
    last_x = std::max(last_x, 64 * w1 + 63 - std::countl_zero(out[w1]));
  }
  foreground_pixels_ = 0;
  bits_.clear();
  if (box_y1_ < 0) {
    box_x0_ = box_y0_ = 0;
    box_x1_ = box_y1_ = -1;
    words_per_row_ = 0;
    bits_.assign(1, 0);  // the zero word
    tiles_x_ = tiles_y_ = 0;
    tile_sums_.clear();
    return;
  }
  box_x0_ = first_x & ~63;
  box_x1_ = last_x;
  const int word0 = box_x0_ >> 6;
  words_per_row_ = (box_x1_ >> 6) - word0 + 1;
  const int height = box_y1_ - box_y0_ + 1;
  bits_.assign(static_cast<size_t>(words_per_row_) * height + 1, 0);  // + the zero word
  for (int y = 0; y < height; ++y) {
    const uint64_t* in =
        scratch.data() + static_cast<size_t>(box_y0_ + y) * full_words + word0;
    uint64_t* out = bits_.data() + static_cast<size_t>(y) * words_per_row_;
    for (int w = 0; w < words_per_row_; ++w) {
      out[w] = in[w];
      foreground_pixels_ += std::popcount(in[w]);
    }
  }
  BuildTiles();
}

void CameraSilhouette::BuildTiles() {
  // Tile (tx, ty) is byte tx % 8 of word tx / 8 over the 8 rows 8 ty..: an AND
  // and an OR of the 8 row words give all 8 tiles of a word at once. Rows
  // beyond the box are background, so a tile that reaches them is not all
  // foreground.
  const int height = box_y1_ - box_y0_ + 1;
  tiles_x_ = 8 * words_per_row_;
  tiles_y_ = (height + kTile - 1) / kTile;
  const int stride = tiles_x_ + 1;
  tile_sums_.assign(static_cast<size_t>(stride) * (tiles_y_ + 1), TileSum{});
  for (int ty = 0; ty < tiles_y_; ++ty) {
    const int y0 = ty * kTile, y1 = std::min(height, y0 + kTile);
    TileSum* above = tile_sums_.data() + static_cast<size_t>(ty) * stride;
    TileSum* sums = above + stride;
    uint16_t row_fg = 0, row_bg = 0;
    for (int w = 0; w < words_per_row_; ++w) {
      uint64_t all = y1 - y0 == kTile ? ~uint64_t{0} : 0, any = 0;
      for (int y = y0; y < y1; ++y) {
        const uint64_t word = bits_[static_cast<size_t>(y) * words_per_row_ + w];
        all &= word;
        any |= word;
      }
      for (int b = 0; b < 8; ++b) {
        row_fg += ((all >> (8 * b)) & 0xff) == 0xff;
        row_bg += ((any >> (8 * b)) & 0xff) == 0;
        const int tx = 8 * w + b;
        sums[tx + 1].fg = static_cast<uint16_t>(above[tx + 1].fg + row_fg);
        sums[tx + 1].bg = static_cast<uint16_t>(above[tx + 1].bg + row_bg);
      }
    }
  }
}

S4D_VECTOR_CLONES
void CameraSilhouette::ScanRect(int x0, int y0, int x1, int y1, bool* any_foreground,
                                bool* any_background) const {
  // Pixels outside the foreground box are background.
  bool fg = false;
  bool bg = x0 < box_x0_ || y0 < box_y0_ || x1 > box_x1_ || y1 > box_y1_;
  x0 = std::max(x0, box_x0_) - box_x0_;
  y0 = std::max(y0, box_y0_) - box_y0_;
  x1 = std::min(x1, box_x1_) - box_x0_;
  y1 = std::min(y1, box_y1_) - box_y0_;
  if (x0 <= x1 && y0 <= y1 && y1 - y0 >= kTile &&
      ((x1 >> kTileShift) - (x0 >> kTileShift) + 1) *
              ((y1 >> kTileShift) - (y0 >> kTileShift) + 1) <=
          0xffff) {
    // Tall rectangles (the coarse cells, whose rows would be scanned one by
    // one) first ask the tiles they overlap: an all-foreground or an
    // all-background tile proves that kind of pixel is in the rectangle, and
    // tiles that are all of one kind prove the other kind absent.
    const int tx0 = x0 >> kTileShift, tx1 = x1 >> kTileShift;
    const int ty0 = y0 >> kTileShift, ty1 = y1 >> kTileShift;
    const int stride = tiles_x_ + 1;
    const TileSum& a = tile_sums_[static_cast<size_t>(ty0) * stride + tx0];
    const TileSum& b = tile_sums_[static_cast<size_t>(ty0) * stride + tx1 + 1];
    const TileSum& c = tile_sums_[static_cast<size_t>(ty1 + 1) * stride + tx0];
    const TileSum& d = tile_sums_[static_cast<size_t>(ty1 + 1) * stride + tx1 + 1];
    // The sums wrap modulo 2^16 on large images, but the counts of a
    // rectangle of at most 2^16 - 1 tiles come out exact.
    const int fg_tiles = static_cast<uint16_t>(d.fg - b.fg - c.fg + a.fg);
    const int bg_tiles = static_cast<uint16_t>(d.bg - b.bg - c.bg + a.bg);
    const int tiles = (tx1 - tx0 + 1) * (ty1 - ty0 + 1);
    fg |= fg_tiles > 0;
    bg |= bg_tiles > 0;
    if ((fg && bg) || fg_tiles == tiles || bg_tiles == tiles) {
      *any_foreground = fg;
      *any_background = bg;
      return;
    }
  }
  if (x0 <= x1 && y0 <= y1) {
    const int w0 = x0 >> 6, w1 = x1 >> 6;
    const uint64_t first = ~uint64_t{0} << (x0 & 63);
    const uint64_t last = ~uint64_t{0} >> (63 - (x1 & 63));
    for (int y = y0; y <= y1 && !(fg && bg); ++y) {
      const uint64_t* row = bits_.data() + static_cast<size_t>(y) * words_per_row_;
      for (int w = w0; w <= w1; ++w) {
        uint64_t m = ~uint64_t{0};
        if (w == w0) m &= first;
        if (w == w1) m &= last;
        const uint64_t v = row[w] & m;
        fg |= v != 0;
        bg |= v != m;
      }
    }
  }
  *any_foreground = fg;
  *any_background = bg;
}

namespace {

// Lattice offsets (i, j, k) of the 2^3, 3^3 and 5^3 lattices, i fastest.
struct LatticeOffsets {
  float i[Lattice::kMax], j[Lattice::kMax], k[Lattice::kMax];
  explicit LatticeOffsets(int n) {
    int p = 0;
    for (int c = 0; c <= n; ++c) {
      for (int b = 0; b <= n; ++b) {
        for (int a = 0; a <= n; ++a, ++p) {
          i[p] = static_cast<float>(a);
          j[p] = static_cast<float>(b);
          k[p] = static_cast<float>(c);
        }
      }
    }
    for (; p < Lattice::kMax; ++p) i[p] = j[p] = k[p] = 0;
  }
};
const LatticeOffsets kOffsets2(1);
const LatticeOffsets kOffsets3(2);
const LatticeOffsets kOffsets5(4);

}  // namespace

// The camera model as the lattice projection needs it (distortion zero when
// the camera has none, so that the loop has no branch).
struct ProjectionModel {
  float bx, by, bz;          // camera-frame position of the origin
  float d[9];                // camera-frame offsets per step along x, y, z
  float rx0, ry0, rx1, ry1;  // trusted region
  float k1, k2, k3, p1, p2;
  float fx, fy, cx, cy, skew;
  // For the pixel codes (ProjectCorners): the image size, the packed box's
  // first pixel and size in pixels (whole words), and the zero bit.
  float width, height;
  int32_t box_x0, box_y0, box_cols, box_rows, zero_bit;
};

namespace {

// The nearest pixel of the distorted position (u, v), as ViewOfPixel() finds
// it: floor(u + 0.5), which is the truncation where it is in the image.
// `seen`: in_region and inside the image; `bit`: the pixel's bit in the
// mask's box, or the zero word's outside it. Branch-free, for the vectorised
// loops of both models (ProjectionModel, PointModel: the same image and box
// fields); the clamps keep the conversion defined (and the lane harmless)
// where the point is not seen.
struct PixelBit {
  int32_t seen, bit;
};
template <typename Model>
[[gnu::always_inline]] inline PixelBit NearestPixelBit(const Model& c, float u, float v,
                                                       int32_t in_region) {
  const float px = u + 0.5f, py = v + 0.5f;
  const int32_t in_image =
      in_region & static_cast<int32_t>(px >= 0.0f) & static_cast<int32_t>(py >= 0.0f) &
      static_cast<int32_t>(px < c.width) & static_cast<int32_t>(py < c.height);
  const int32_t lx =
      static_cast<int32_t>(std::min(std::max(0.0f, px), c.width)) - c.box_x0;
  const int32_t ly =
      static_cast<int32_t>(std::min(std::max(0.0f, py), c.height)) - c.box_y0;
  const int32_t in_box =
      in_image & static_cast<int32_t>(lx >= 0) & static_cast<int32_t>(lx < c.box_cols) &
      static_cast<int32_t>(ly >= 0) & static_cast<int32_t>(ly < c.box_rows);
  return {in_image, in_box ? ly * c.box_cols + lx : c.zero_bit};
}

// Projects `kCount` lattice points. Branch-free so that it vectorises: points
// behind the camera are projected from the near plane and masked by `front`.
// The stores go through restrict pointers: they alias neither the model nor
// the offsets (with seven output streams GCC would not version the loop for
// run-time alias checks). A fixed count lets the loop be unrolled into whole
// vectors.
template <int kCount, bool kPixels = false>
[[gnu::always_inline]] inline void ProjectPoints(const ProjectionModel& m,
                                                 const LatticeOffsets& o,
                                                 Lattice* __restrict out) {
  float* __restrict ou = out->u;
  float* __restrict ov = out->v;
  float* __restrict oxn = out->xn;
  float* __restrict oyn = out->yn;
  float* __restrict oz = out->z;
  int32_t* __restrict ofront = out->front;
  int32_t* __restrict oregion = out->region;
  int32_t* __restrict oseen = out->seen;
  int32_t* __restrict obit = out->bit;
  const float* __restrict oi = o.i;
  const float* __restrict oj = o.j;
  const float* __restrict ok = o.k;
  const ProjectionModel c = m;
  for (int p = 0; p < kCount; ++p) {
    const float x = c.bx + oi[p] * c.d[0] + oj[p] * c.d[3] + ok[p] * c.d[6];
    const float y = c.by + oi[p] * c.d[1] + oj[p] * c.d[4] + ok[p] * c.d[7];
    const float z = c.bz + oi[p] * c.d[2] + oj[p] * c.d[5] + ok[p] * c.d[8];
    const int32_t front = z > kNearZ;
    const float inv = 1.0f / std::max(z, kNearZ);
    const float xn = x * inv, yn = y * inv;
    const int32_t region =
        front & static_cast<int32_t>(xn >= c.rx0) & static_cast<int32_t>(xn <= c.rx1) &
        static_cast<int32_t>(yn >= c.ry0) & static_cast<int32_t>(yn <= c.ry1);
    const float r2 = xn * xn + yn * yn;
    const float radial = 1.0f + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
    const float xd = xn * radial + 2.0f * c.p1 * xn * yn + c.p2 * (r2 + 2.0f * xn * xn);
    const float yd = yn * radial + c.p1 * (r2 + 2.0f * yn * yn) + 2.0f * c.p2 * xn * yn;
    oxn[p] = xn;
    oz[p] = std::max(z, kNearZ);
    oyn[p] = yn;
    const float u = c.fx * xd + c.skew * yd + c.cx;
    const float v = c.fy * yd + c.cy;
    ou[p] = u;
    ov[p] = v;
    ofront[p] = front;
    oregion[p] = region;
    if constexpr (kPixels) {
      const PixelBit pixel = NearestPixelBit(c, u, v, region);
      oseen[p] = pixel.seen;
      obit[p] = pixel.bit;
    }
  }
}

// The projection is most of the cost of the corner and cell tests; compiled
// for baseline x86-64 and for AVX2 (twice the lanes), the loader picks one.
// "avx2" does not enable FMA, so both clones round identically.
S4D_VECTOR_CLONES void ProjectLattice2(const ProjectionModel& m, Lattice* out) {
  ProjectPoints<8>(m, kOffsets2, out);
}
// 28 and 128 points: the padding repeats the origin, harmless and cheaper
// than a remainder loop.
S4D_VECTOR_CLONES void ProjectLattice3(const ProjectionModel& m, Lattice* out) {
  ProjectPoints<28>(m, kOffsets3, out);
}
S4D_VECTOR_CLONES void ProjectLattice3Pixels(const ProjectionModel& m, Lattice* out) {
  ProjectPoints<28, true>(m, kOffsets3, out);
}
S4D_WIDE_CLONES void ProjectLattice5Pixels(const ProjectionModel& m, Lattice* out) {
  ProjectPoints<Lattice::kMax, true>(m, kOffsets5, out);
}

}  // namespace

ProjectionModel CameraSilhouette::Model(const Eigen::Vector3f& origin, float step) const {
  ProjectionModel m;
  m.bx = r_[0] * origin.x() + r_[1] * origin.y() + r_[2] * origin.z() + t_[0];
  m.by = r_[3] * origin.x() + r_[4] * origin.y() + r_[5] * origin.z() + t_[1];
  m.bz = r_[6] * origin.x() + r_[7] * origin.y() + r_[8] * origin.z() + t_[2];
  // Columns of R scaled by the step: the camera-frame offsets along x, y, z.
  for (int axis = 0; axis < 3; ++axis) {
    for (int row = 0; row < 3; ++row) m.d[3 * axis + row] = r_[3 * row + axis] * step;
  }
  m.rx0 = region_[0];
  m.ry0 = region_[1];
  m.rx1 = region_[2];
  m.ry1 = region_[3];
  m.k1 = distorted_ ? k1_ : 0;
  m.k2 = distorted_ ? k2_ : 0;
  m.k3 = distorted_ ? k3_ : 0;
  m.p1 = distorted_ ? p1_ : 0;
  m.p2 = distorted_ ? p2_ : 0;
  m.fx = fx_;
  m.fy = fy_;
  m.cx = cx_;
  m.cy = cy_;
  m.skew = skew_;
  m.width = width_f_;
  m.height = height_f_;
  m.box_x0 = box_x0_;
  m.box_y0 = box_y0_;
  m.box_cols = 64 * words_per_row_;
  m.box_rows = box_y1_ - box_y0_ + 1;
  m.zero_bit = static_cast<int32_t>(64 * (bits_.size() - 1));
  return m;
}

void CameraSilhouette::ProjectLattice(const Eigen::Vector3f& origin, float step, int n,
                                      Lattice* __restrict out) const {
  S4D_CHECK(n == 1 || n == 2, "ProjectLattice supports n = 1 or 2, got {}", n);
  const ProjectionModel m = Model(origin, step);
  if (n == 1) {
    ProjectLattice2(m, out);
  } else {
    ProjectLattice3(m, out);
  }
}

void CameraSilhouette::ProjectCorners(const Eigen::Vector3f& origin, float step, int n,
                                      Lattice* __restrict out) const {
  S4D_CHECK(n == 2 || n == 4, "ProjectCorners supports n = 2 or 4, got {}", n);
  S4D_CHECK(!bits_.empty(), "ProjectCorners needs a mask (SetMask)");
  if (n == 2) {
    ProjectLattice3Pixels(Model(origin, step), out);
  } else {
    ProjectLattice5Pixels(Model(origin, step), out);
  }
}

namespace {

// A 32-bit view of the packed mask words, for gathers (the words are
// little-endian, so bit b of the rows is bit b % 32 of 32-bit word b / 32).
using AliasedWord32 = uint32_t __attribute__((may_alias));

template <int kCount>
[[gnu::always_inline]] inline void AddVotesN(const AliasedWord32* __restrict words,
                                             const Lattice& l, uint64_t camera_bit,
                                             int32_t* __restrict views,
                                             int32_t* __restrict background,
                                             uint64_t* __restrict carvers) {
  for (int p = 0; p < kCount; ++p) {
    const int32_t b = l.bit[p];
    const int32_t fg = static_cast<int32_t>(words[b >> 5] >> (b & 31)) & 1;
    const int32_t bg = l.seen[p] & (fg ^ 1);
    views[p] += l.seen[p];
    background[p] += bg;
    carvers[p] |= camera_bit & (uint64_t{0} - static_cast<uint64_t>(bg));
  }
}

S4D_WIDE_CLONES void AddVotes27(const AliasedWord32* words, const Lattice& l,
                                uint64_t camera_bit, int32_t* views, int32_t* background,
                                uint64_t* carvers) {
  AddVotesN<28>(words, l, camera_bit, views, background, carvers);
}
S4D_WIDE_CLONES void AddVotes125(const AliasedWord32* words, const Lattice& l,
                                 uint64_t camera_bit, int32_t* views, int32_t* background,
                                 uint64_t* carvers) {
  AddVotesN<Lattice::kMax>(words, l, camera_bit, views, background, carvers);
}

}  // namespace

void CameraSilhouette::AddVotes(const Lattice& lattice, int count, int camera,
                                int32_t* views, int32_t* background,
                                uint64_t* carvers) const {
  S4D_CHECK(count <= Lattice::kMax && camera >= 0 && camera < 64,
            "AddVotes: bad count {} or camera {}", count, camera);
  const auto* words = reinterpret_cast<const AliasedWord32*>(bits_.data());
  const uint64_t camera_bit = uint64_t{1} << camera;
  if (count <= 28) {
    AddVotes27(words, lattice, camera_bit, views, background, carvers);
  } else {
    AddVotes125(words, lattice, camera_bit, views, background, carvers);
  }
}

bool CameraSilhouette::ProjectPoint(const Eigen::Vector3f& p, float* u, float* v,
                                    float* depth) const {
  const float x = r_[0] * p.x() + r_[1] * p.y() + r_[2] * p.z() + t_[0];
  const float y = r_[3] * p.x() + r_[4] * p.y() + r_[5] * p.z() + t_[1];
  const float z = r_[6] * p.x() + r_[7] * p.y() + r_[8] * p.z() + t_[2];
  if (!(z > kNearZ)) return false;
  const float inv = 1.0f / z;
  const float xn = x * inv, yn = y * inv;
  if (!InRegion(xn, yn)) return false;
  float xd = xn, yd = yn;
  if (distorted_) {
    const float r2 = xn * xn + yn * yn;
    const float radial = 1.0f + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
    xd = xn * radial + 2.0f * p1_ * xn * yn + p2_ * (r2 + 2.0f * xn * xn);
    yd = yn * radial + p1_ * (r2 + 2.0f * yn * yn) + 2.0f * p2_ * xn * yn;
  }
  *u = fx_ * xd + skew_ * yd + cx_;
  *v = fy_ * yd + cy_;
  *depth = z;
  return true;
}

bool CameraSilhouette::FirstBackground(const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                       float* t) const {
  float ua, va, za, ub, vb, zb;
  if (!ProjectPoint(a, &ua, &va, &za) || !ProjectPoint(b, &ub, &vb, &zb)) return false;
  *t = FirstBackground(ua, va, za, ub, vb, zb);
  return true;
}

float CameraSilhouette::FirstBackground(float ua, float va, float za, float ub, float vb,
                                        float zb) const {
  // Pixel cells are [i - 0.5, i + 0.5): shift by half a pixel so cell i is [i, i + 1).
  const float x0 = ua + 0.5f, y0 = va + 0.5f;
  const float dx = ub - ua, dy = vb - va;
  // The ends are in the trusted region (finite, far inside int range), where
  // this equals static_cast<int>(std::floor(x)) without the floor call (a
  // long sequence without SSE4.1, four of them per walk).
  const auto floor_int = [](float x) {
    const int i = static_cast<int>(x);
    return i - (x < static_cast<float>(i));
  };
  int ix = floor_int(x0), iy = floor_int(y0);
  const int ex = floor_int(ub + 0.5f);
  const int ey = floor_int(vb + 0.5f);
  const int step_x = dx > 0 ? 1 : -1, step_y = dy > 0 ? 1 : -1;
  constexpr float kInf = 1e30f;
  const float delta_x = dx != 0 ? 1.0f / std::abs(dx) : kInf;
  const float delta_y = dy != 0 ? 1.0f / std::abs(dy) : kInf;
  float next_x = dx > 0 ? (ix + 1 - x0) * delta_x : dx < 0 ? (x0 - ix) * delta_x : kInf;
  float next_y = dy > 0 ? (iy + 1 - y0) * delta_y : dy < 0 ? (y0 - iy) * delta_y : kInf;
  float s = 0;  // along the image of the segment
  const int cells = std::abs(ex - ix) + std::abs(ey - iy) + 1;
  bool found = false;
  for (int i = 0; i < cells; ++i) {
    const bool in_image = ix >= 0 && iy >= 0 && ix < camera_.width && iy < camera_.height;
    if (in_image && !Foreground(ix, iy)) {
      found = true;
      break;
    }
    if (next_x < next_y) {
      s = next_x;
      next_x += delta_x;
      ix += step_x;
    } else {
      s = next_y;
      next_y += delta_y;
      iy += step_y;
    }
  }
  if (!found) return 1.0f;
  s = std::clamp(s, 0.0f, 1.0f);
  // The image parameter s of a point at depth z(t) = za + t (zb - za) is
  // s = t zb / z(t); inverted:
  return s * za / (s * za + (1.0f - s) * zb);
}

// A camera and its mask as the vectorised point tests read them.
struct PointModel {
  float r[9], t[3];
  float fx, fy, cx, cy, skew, k1, k2, p1, p2, k3;
  float region[4];
  // For the votes (PointVotesBody): the image and the mask's box, as the
  // ProjectionModel has them.
  float width, height;
  int32_t box_x0, box_y0, box_cols, box_rows, zero_bit;
};

namespace {

// TestPoint's projection for a run of points, as plain loops for the AVX2
// clone: pixel (u, v) of every point, and whether it is in front and in
// the trusted region (`region`: xmin, ymin, xmax, ymax). The arithmetic is
// TestPoint's, operation for operation (this library is built without
// contraction into fused multiply-adds).
template <bool kDistorted>
[[gnu::always_inline]] inline void ProjectPointsBody(const PointModel& m,
                                                     const float* __restrict points,
                                                     int n, float* __restrict u,
                                                     float* __restrict v,
                                                     int32_t* __restrict ok) {
  for (int i = 0; i < n; ++i) {
    const float px = points[3 * i], py = points[3 * i + 1], pz = points[3 * i + 2];
    const float x = m.r[0] * px + m.r[1] * py + m.r[2] * pz + m.t[0];
    const float y = m.r[3] * px + m.r[4] * py + m.r[5] * pz + m.t[1];
    const float z = m.r[6] * px + m.r[7] * py + m.r[8] * pz + m.t[2];
    const float inv = 1.0f / z;
    const float xn = x * inv, yn = y * inv;
    ok[i] = (z > kNearZ) & (xn >= m.region[0]) & (xn <= m.region[2]) &
            (yn >= m.region[1]) & (yn <= m.region[3]);
    float xd = xn, yd = yn;
    if (kDistorted) {
      const float r2 = xn * xn + yn * yn;
      const float radial = 1.0f + r2 * (m.k1 + r2 * (m.k2 + r2 * m.k3));
      xd = xn * radial + 2.0f * m.p1 * xn * yn + m.p2 * (r2 + 2.0f * xn * xn);
      yd = yn * radial + m.p1 * (r2 + 2.0f * yn * yn) + 2.0f * m.p2 * xn * yn;
    }
    u[i] = m.fx * xd + m.skew * yd + m.cx;
    v[i] = m.fy * yd + m.cy;
  }
}

// The votes of one camera on n <= 512 points: TestPoint's projection and
// ViewOfPixel's nearest pixel as branch-free lanes (the bit of a pixel
// outside the mask's box is the zero word's, as in ProjectPoints), then the
// mask bits gathered 32 at a time, as AddVotesN does. The same verdicts as
// TestPoint, without a branch per point and camera.
template <bool kDistorted>
[[gnu::always_inline]] inline void PointVotesBody(const PointModel& model,
                                                  const AliasedWord32* __restrict words,
                                                  const float* __restrict points, int n,
                                                  int32_t* __restrict seen_count,
                                                  int32_t* __restrict background_count) {
  // A local copy: stores to the int32 lanes could otherwise alias the
  // model's int32 fields, and GCC did not vectorise the pixel loop.
  const PointModel m = model;
  alignas(64) float u[512], v[512];
  alignas(64) int32_t ok[512], seen[512], bit[512];
  // Three loops, each of which GCC vectorises (fused, it did not).
  ProjectPointsBody<kDistorted>(m, points, n, u, v, ok);
  for (int i = 0; i < n; ++i) {
    const PixelBit pixel = NearestPixelBit(m, u[i], v[i], ok[i]);
    seen[i] = pixel.seen;
    bit[i] = pixel.bit;
  }
  for (int i = 0; i < n; ++i) {
    const int32_t b = bit[i];
    const int32_t fg = static_cast<int32_t>(words[b >> 5] >> (b & 31)) & 1;
    seen_count[i] += seen[i];
    background_count[i] += seen[i] & (fg ^ 1);
  }
}

S4D_WIDE_CLONES void PointVotesDistorted(const PointModel& m, const AliasedWord32* words,
                                         const float* points, int n, int32_t* seen,
                                         int32_t* background) {
  PointVotesBody<true>(m, words, points, n, seen, background);
}
S4D_WIDE_CLONES void PointVotesPinhole(const PointModel& m, const AliasedWord32* words,
                                       const float* points, int n, int32_t* seen,
                                       int32_t* background) {
  PointVotesBody<false>(m, words, points, n, seen, background);
}

}  // namespace

PointModel CameraSilhouette::PointModelOf() const {
  PointModel m;
  std::copy(r_, r_ + 9, m.r);
  std::copy(t_, t_ + 3, m.t);
  m.fx = fx_;
  m.fy = fy_;
  m.cx = cx_;
  m.cy = cy_;
  m.skew = skew_;
  m.k1 = k1_;
  m.k2 = k2_;
  m.p1 = p1_;
  m.p2 = p2_;
  m.k3 = k3_;
  std::copy(region_, region_ + 4, m.region);
  m.width = width_f_;
  m.height = height_f_;
  m.box_x0 = box_x0_;
  m.box_y0 = box_y0_;
  m.box_cols = 64 * words_per_row_;
  m.box_rows = box_y1_ - box_y0_ + 1;
  m.zero_bit = static_cast<int32_t>(64 * (bits_.size() - 1));
  return m;
}

void CameraSilhouette::AddPointVotes(const float* points, int count, int32_t* seen,
                                     int32_t* background) const {
  const PointModel m = PointModelOf();
  const auto* words = reinterpret_cast<const AliasedWord32*>(bits_.data());
  constexpr int kChunk = 512;
  for (int begin = 0; begin < count; begin += kChunk) {
    const int n = std::min(kChunk, count - begin);
    (distorted_ ? PointVotesDistorted : PointVotesPinhole)(
        m, words, points + 3 * begin, n, seen + begin, background + begin);
  }
}

PointView CameraSilhouette::TestPoint(const Eigen::Vector3f& p) const {
  const float x = r_[0] * p.x() + r_[1] * p.y() + r_[2] * p.z() + t_[0];
  const float y = r_[3] * p.x() + r_[4] * p.y() + r_[5] * p.z() + t_[1];
  const float z = r_[6] * p.x() + r_[7] * p.y() + r_[8] * p.z() + t_[2];
  if (!(z > kNearZ)) return PointView::kUnseen;
  const float inv = 1.0f / z;
  const float xn = x * inv, yn = y * inv;
  if (!InRegion(xn, yn)) return PointView::kUnseen;
  float xd = xn, yd = yn;
  if (distorted_) {
    const float r2 = xn * xn + yn * yn;
    const float radial = 1.0f + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
    xd = xn * radial + 2.0f * p1_ * xn * yn + p2_ * (r2 + 2.0f * xn * xn);
    yd = yn * radial + p1_ * (r2 + 2.0f * yn * yn) + 2.0f * p2_ * xn * yn;
  }
  return ViewOfPixel(fx_ * xd + skew_ * yd + cx_, fy_ * yd + cy_);
}

// Half the carve: the AVX2 clone has SSE4.1 min/max and blends for the
// footprint and cheaper bit tests (the results are identical).
S4D_VECTOR_CLONES
CellView CameraSilhouette::TestCell(const Lattice& l, const int corners[8]) const {
  int front = 0, in_region = 0;
  for (int c = 0; c < 8; ++c) {
    front += l.front[corners[c]];
    in_region += l.region[corners[c]];
  }
  if (front == 0) return CellView::kUnseen;
  if (front < 8) return CellView::kMixed;
  float bx0 = l.xn[corners[0]], bx1 = bx0, by0 = l.yn[corners[0]], by1 = by0;
  for (int c = 1; c < 8; ++c) {
    bx0 = std::min(bx0, l.xn[corners[c]]);
    bx1 = std::max(bx1, l.xn[corners[c]]);
    by0 = std::min(by0, l.yn[corners[c]]);
    by1 = std::max(by1, l.yn[corners[c]]);
  }
  // The pinhole image of a convex cell in front is the hull of its corners.
  if (bx1 < image_box_[0] || bx0 > image_box_[2] || by1 < image_box_[1] ||
      by0 > image_box_[3]) {
    return CellView::kUnseen;
  }
  if (in_region < 8) return CellView::kMixed;
  float u0 = l.u[corners[0]], u1 = u0, v0 = l.v[corners[0]], v1 = v0;
  for (int c = 1; c < 8; ++c) {
    u0 = std::min(u0, l.u[corners[c]]);
    u1 = std::max(u1, l.u[corners[c]]);
    v0 = std::min(v0, l.v[corners[c]]);
    v1 = std::max(v1, l.v[corners[c]]);
  }
  const float diam2 = (bx1 - bx0) * (bx1 - bx0) + (by1 - by0) * (by1 - by0);
  const float margin = 0.5f * curvature_ * diam2 * pixel_scale_ + kRoundingSlackPx;
  // Nearest-pixel indices covered by the widened footprint are floor() of
  // these; the comparisons with the image bounds are made on the floats
  // (floor(a) >= 0 iff a >= 0, floor(a) < w iff a < w) and truncation is the
  // floor where the result is used, so no floor call is needed.
  const float a0 = u0 - margin + 0.5f, a1 = u1 + margin + 0.5f;
  const float b0 = v0 - margin + 0.5f, b1 = v1 + margin + 0.5f;
  const int w = camera_.width, h = camera_.height;
  if (!(a1 >= 0.0f && b1 >= 0.0f && a0 < width_f_ && b0 < height_f_)) {
    return CellView::kUnseen;
  }
  const bool whole = a0 >= 0.0f && b0 >= 0.0f && a1 < width_f_ && b1 < height_f_;
  const int cx0 = a0 >= 0.0f ? static_cast<int>(a0) : 0;
  const int cy0 = b0 >= 0.0f ? static_cast<int>(b0) : 0;
  const int cx1 = a1 < width_f_ ? static_cast<int>(a1) : w - 1;
  const int cy1 = b1 < height_f_ ? static_cast<int>(b1) : h - 1;
  // Most cells tested are on a silhouette's rim: two pixels that differ
  // settle it without a scan.
  const bool corner = Foreground(cx0, cy0);
  if (Foreground(cx1, cy1) != corner ||
      Foreground((cx0 + cx1) >> 1, (cy0 + cy1) >> 1) != corner) {
    return CellView::kMixed;
  }
  bool fg, bg;
  ScanRect(cx0, cy0, cx1, cy1, &fg, &bg);
  if (!fg) return whole ? CellView::kCarve : CellView::kCarvePartial;
  if (!bg) return whole ? CellView::kKeepSeen : CellView::kKeepPartial;
  return CellView::kMixed;
}

}  // namespace studio4d::hull
