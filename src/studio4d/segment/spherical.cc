// Fast, exact form of the paper's spherical-colour segmentation kernel
// (PAPER.md 3.2, equation (1)); see spherical.h for the definition.
//
// Why it is fast: with 8-bit inputs every coordinate is a function of small
// integer keys, so no trigonometry runs per pixel, and every shortcut is
// backed by an exact test, so the levels equal the double formula's:
//  - theta depends on (R, G) only: a 64 Ki-entry table;
//  - rho depends on n = R^2 + G^2 + B^2: a float sqrt gives the level within
//    +-1, and the first n of each level (a 4 KiB table) settles it;
//  - phi = asin(sqrt(s2 / n)), s2 = R^2 + G^2, is monotone in s2 / n. The
//    correctly rounded float quotient picks one of 2^17 cells; most cells
//    hold a single level, in the ~1% that a level boundary may cross the
//    pixel compares s2 with n * sin^2(boundary) in double.
// The arithmetic runs in one vectorised loop per row, the table reads in a
// second; the working set (~400 KiB) stays in L2. The two medians come from a
// 65536-bin histogram of the integer difference image, exact by construction.
#include "studio4d/segment/spherical.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/prefetch.h"
#include "studio4d/core/vector_clones.h"

namespace studio4d::segment {

namespace {

constexpr int kPhiCells = 1 << 18;
constexpr double kHalfPi = std::numbers::pi / 2;
const double kRhoScale = kSphericalLevels / (255.0 * std::sqrt(3.0));
// A phi cell entry: the level (11 bits) and the number of level boundaries
// (5 bits) that may lie among the cell's pixels.
constexpr int kLevelBits = 11;

int QuantiseAngle(double angle) {
  return static_cast<int>(std::floor(angle * (kSphericalLevels / kHalfPi) + 0.5));
}

int RhoLevel(int n) {
  return static_cast<int>(
      std::floor(std::sqrt(static_cast<double>(n)) * kRhoScale + 0.5));
}

// phi level of a ratio s2 / n in [0, 1].
int PhiLevelOfRatio(double ratio) { return QuantiseAngle(std::asin(std::sqrt(ratio))); }

struct Tables {
  std::vector<uint16_t> theta;  // index (R << 8) | G
  // rho: the smallest n = R^2 + G^2 + B^2 of each level, plus a sentinel,
  // for the pixels whose float level is too close to a rounding edge.
  std::vector<int32_t> rho_start;
  // phi: index 0 for s2 == 0, 1 + floor(ratio * 2^18) for 0 < ratio < 1,
  // kPhiCells + 1 for ratio == 1 (B == 0).
  std::vector<uint16_t> phi_cell;
  // sin^2 of the phi level boundaries: level >= j  <=>  s2 >= n * phi_bound[j].
  std::vector<double> phi_bound;

  Tables()
      : theta(1 << 16),
        rho_start(kSphericalLevels + 2),
        phi_cell(kPhiCells + 2),
        phi_bound(kSphericalLevels + 2) {
    for (int r = 0; r < 256; ++r) {
      for (int g = 0; g < 256; ++g) {
        theta[(r << 8) | g] = static_cast<uint16_t>(
            (r == 0 && g == 0) ? 0
                               : QuantiseAngle(std::atan2(static_cast<double>(g), r)));
      }
    }
    const int max_n = 3 * 255 * 255;
    int level = -1;
    for (int n = 0; n <= max_n; ++n) {
      for (const int l = RhoLevel(n); level < l;) rho_start[++level] = n;
    }
    for (++level; level <= kSphericalLevels + 1; ++level) rho_start[level] = max_n + 1;
    for (int j = 0; j <= kSphericalLevels + 1; ++j) {
      const double b = std::sin((j - 0.5) * kHalfPi / kSphericalLevels);
      phi_bound[j] = j == 0 ? -1.0 : b * b;
    }
    // Cell c >= 1 holds float ratios in [(c-1)/2^18, c/2^18). The quotient
    // is correctly rounded (relative error <= 2^-24), the formula's error is
    // ~1e-16, so its pixels' true ratios lie within 1e-6 (relative) of that
    // range. Levels at both ends bound them.
    phi_cell[0] = 0;
    phi_cell[kPhiCells + 1] = kSphericalLevels;
    for (int c = 1; c <= kPhiCells; ++c) {
      const int lo = PhiLevelOfRatio((c - 1.0) / kPhiCells * (1 - 1e-6));
      const int hi =
          PhiLevelOfRatio(std::min(1.0, c / static_cast<double>(kPhiCells) * (1 + 1e-6)));
      S4D_CHECK(hi - lo < 32, "phi cell {} spans {} levels", c, hi - lo);
      phi_cell[c] = static_cast<uint16_t>(lo | ((hi - lo) << kLevelBits));
    }
  }
};

const Tables& GetTables() {
  static const Tables tables;
  return tables;
}

// The exact rho level of n from a float level within +-1 of it.
inline uint16_t RhoFromCandidate(const Tables& t, int n, int candidate) {
  return static_cast<uint16_t>(candidate - (n < t.rho_start[candidate]) +
                               (n >= t.rho_start[candidate + 1]));
}

// The float level (sqrt, scale, +0.5) is within 2e-4 of the exact value;
// unless its fraction is within kRhoMargin of a rounding edge its floor is
// the level. The margin also covers a compiler that fuses the multiply-add.
constexpr float kRhoMargin = 1e-3f;

inline int RhoCandidate(int n, float scale, bool* ambiguous) {
  const float x = std::sqrt(static_cast<float>(n)) * scale + 0.5f;
  const int level = static_cast<int>(x);
  const float fraction = x - static_cast<float>(level);
  *ambiguous = fraction < kRhoMargin || fraction > 1.0f - kRhoMargin;
  return level;
}

inline uint16_t PhiFromEntry(const Tables& t, int s2, int n, uint16_t entry) {
  if ((entry >> kLevelBits) == 0) [[likely]]
    return entry;
  // ~0.5% of pixels, in cells a level boundary may cross: s2 / n against
  // sin^2 of each boundary, in double.
  const int base = entry & ((1 << kLevelBits) - 1);
  const int uncertain = entry >> kLevelBits;
  const double ds2 = s2, dn = n;
  int level = base;
  for (int j = 1; j <= uncertain; ++j) level += ds2 >= dn * t.phi_bound[base + j];
  return static_cast<uint16_t>(level);
}

inline int PhiCellOf(int s2, int n) {
  const float ratio = static_cast<float>(s2) / static_cast<float>(n | (n == 0));
  return static_cast<int>(ratio * static_cast<float>(kPhiCells)) +
         static_cast<int>(s2 > 0);
}

}  // namespace

void SphericalOptions::Check() const {
  S4D_CHECK(rho_weight >= 0 && rho_weight <= 2, "rho_weight must be in [0, 2], got {}",
            rho_weight);
  S4D_CHECK(theta_weight >= 0 && theta_weight <= 2,
            "theta_weight must be in [0, 2], got {}", theta_weight);
  S4D_CHECK(phi_weight >= 0 && phi_weight <= 2, "phi_weight must be in [0, 2], got {}",
            phi_weight);
  S4D_CHECK(rho_weight + theta_weight + phi_weight > 0, "the three weights are all zero");
  S4D_CHECK(dark_rho >= 0 && dark_rho <= 1, "dark_rho must be in [0, 1], got {}",
            dark_rho);
  S4D_CHECK(k > 0 && k <= 1000, "k must be in (0, 1000], got {}", k);
  S4D_CHECK(min_noise_scale >= 0 && min_noise_scale <= 1000,
            "min_noise_scale must be in [0, 1000] levels, got {}", min_noise_scale);
  S4D_CHECK(max_background_median > 0 && max_background_median <= 4000,
            "max_background_median must be in (0, 4000] levels, got {}",
            max_background_median);
}

SphericalLevels ToSphericalLevels(uint8_t r, uint8_t g, uint8_t b) {
  const Tables& t = GetTables();
  const int s2 = r * r + g * g;
  const int n = s2 + b * b;
  bool ambiguous;
  int rho = RhoCandidate(n, static_cast<float>(kRhoScale), &ambiguous);
  if (ambiguous) rho = RhoFromCandidate(t, n, rho);
  return {static_cast<uint16_t>(rho), t.theta[(r << 8) | g],
          PhiFromEntry(t, s2, n, t.phi_cell[PhiCellOf(s2, n)])};
}

IntegerWeights ToIntegerWeights(const SphericalOptions& options, int median_rho) {
  auto w = [](double v) { return static_cast<int>(std::lround(v * kWeightScale)); };
  // A black background (median_rho < 32 levels, ~ a grey of 8) would blow
  // the rho weight up; it is capped there.
  const double rho_scale =
      options.rho_relative_to_background
          ? static_cast<double>(kSphericalLevels) / std::max(median_rho, 32)
          : 1.0;
  return {w(options.rho_weight * rho_scale), w(options.theta_weight),
          w(options.phi_weight)};
}

SphericalBackground MakeSphericalBackground(const cv::Mat& background_bgr) {
  SphericalBackground b;
  ToSpherical(background_bgr, &b.planes);
  std::vector<int64_t> histogram(kSphericalLevels + 1, 0);
  for (int y = 0; y < b.planes.rho.rows; ++y) {
    const uint16_t* r = b.planes.rho.ptr<uint16_t>(y);
    for (int x = 0; x < b.planes.rho.cols; ++x) ++histogram[r[x]];
  }
  const int64_t rank =
      (static_cast<int64_t>(b.planes.rho.total()) - 1) / 2;  // lower median
  int64_t cumulative = 0;
  for (int v = 0; v <= kSphericalLevels; ++v) {
    cumulative += histogram[v];
    if (cumulative > rank) {
      b.median_rho = v;
      break;
    }
  }
  return b;
}

namespace {

struct DarkRamp {
  int levels;  // dark_rho in levels; 0: no ramp
  int factor;  // ceil(65536 / levels): the ramp reaches 256 at m = levels
};

DarkRamp MakeDarkRamp(const SphericalOptions& options) {
  const int levels = static_cast<int>(std::lround(options.dark_rho * kSphericalLevels));
  return {levels, levels > 0 ? (65536 + levels - 1) / levels : 0};
}

// Quadratic: an angle's noise grows like 1 / rho, so a linear ramp would leave
// dark pixels as noisy as those at dark_rho; the square fades them. Fixed
// point with every product <= 2^24, so that the row kernel below computes it
// exactly in float (which SSE2 multiplies 4-wide) and equals this.
inline int Confidence(int m, const DarkRamp& ramp) {
  if (ramp.levels == 0) return 256;
  const int ramp_value = std::min((std::min(m, ramp.levels) * ramp.factor) >> 8, 256);
  return (ramp_value * ramp_value) >> 8;
}

}  // namespace

int DarkConfidence(int min_rho_level, const SphericalOptions& options) {
  return Confidence(min_rho_level, MakeDarkRamp(options));
}

namespace {

// The S4D_VECTOR_CLONES loops (core/vector_clones.h) give identical results
// in every clone: the arithmetic is exact integer or exactly representable
// float arithmetic.

// Arithmetic of the conversion (no tables, no branches; separate loops
// because GCC 12 vectorises none of them when they are one). These are the
// expressions of PhiCellOf and RhoCandidate, written out; n | (n == 0) is
// max(n, 1) (n == 0 implies s2 == 0). rho is exact except within kRhoMargin
// of a rounding edge: those get bit 15 and are settled from the table.
// The channels are read interleaved (GCC's AVX2 clone deinterleaves in
// registers): split into row buffers first, each buffer's 32-byte loads
// straddle the split's narrower stores still in flight, which cannot be
// forwarded, and on the short rows of a tracked region that stall was half
// of the conversion.
S4D_VECTOR_CLONES
void ArithmeticRow(const uint8_t* __restrict bgr, int cols, int32_t* __restrict n,
                   int32_t* __restrict cell, int32_t* __restrict key,
                   uint16_t* __restrict rho) {
  for (int x = 0; x < cols; ++x) {
    const int B = bgr[3 * x], G = bgr[3 * x + 1], R = bgr[3 * x + 2];
    const int s2 = R * R + G * G;
    const int nn = s2 + B * B;
    n[x] = nn;
    const float ratio = static_cast<float>(s2) / static_cast<float>(nn | (nn == 0));
    cell[x] = static_cast<int>(ratio * static_cast<float>(kPhiCells)) +
              static_cast<int>(s2 > 0);
  }
  for (int x = 0; x < cols; ++x) key[x] = (bgr[3 * x + 2] << 8) | bgr[3 * x + 1];
  const float scale = static_cast<float>(kRhoScale);
  for (int x = 0; x < cols; ++x) {
    const float v = std::sqrt(static_cast<float>(n[x])) * scale + 0.5f;
    const int level = static_cast<int>(v);
    const float fraction = v - static_cast<float>(level);
    const int ambiguous = (fraction < kRhoMargin) | (fraction > 1.0f - kRhoMargin);
    rho[x] = static_cast<uint16_t>(level | (ambiguous << 15));
  }
}

// Row buffers of the conversion: integer keys.
class RowConverter {
 public:
  explicit RowConverter(int cols)
      : cols_(cols), n_(cols), cell_(cols), key_(cols), uncertain_(cols) {}

  void Convert(const uint8_t* bgr, uint16_t* rho, uint16_t* theta, uint16_t* phi) {
    const Tables& t = GetTables();
    const int cols = cols_;  // a local: the stores below could alias a member
    int32_t* n = n_.data();
    int32_t* cell = cell_.data();
    int32_t* key = key_.data();
    ArithmeticRow(bgr, cols, n, cell, key, rho);
    // Table reads (128 KiB and 512 KiB: they stay in L2). A phi entry with
    // bits above the level marks a cell that a level boundary may cross.
    for (int x = 0; x < cols; ++x) {
      theta[x] = t.theta[key[x]];
      phi[x] = t.phi_cell[cell[x]];
    }
    // The rare exact fix-ups, found four pixels at a time.
    FixUp(rho, 0x8000,
          [&](int x) { rho[x] = RhoFromCandidate(t, n[x], rho[x] & 0x7fff); });
    FixUp(phi, 0xffff & ~((1 << kLevelBits) - 1), [&](int x) {
      const int b = bgr[3 * x];
      phi[x] = PhiFromEntry(t, n[x] - b * b, n[x], phi[x]);
    });
  }

 private:
  // Calls fix(x) for every x whose value has a bit of `flags` set.
  template <typename Fix>
  void FixUp(const uint16_t* values, uint16_t flags, Fix fix) {
    const uint64_t mask = 0x0001000100010001ull * flags;
    int x = 0;
    for (; x + 4 <= cols_; x += 4) {
      uint64_t word;
      std::memcpy(&word, values + x, 8);
      if ((word & mask) == 0) [[likely]]
        continue;
      for (int i = x; i < x + 4; ++i) {
        if (values[i] & flags) fix(i);
      }
    }
    for (; x < cols_; ++x) {
      if (values[x] & flags) fix(x);
    }
  }

  int cols_;
  std::vector<int32_t> n_, cell_, key_, uncertain_;
};

// The integer difference of spherical.h, in float: with weights <= 2 (32 in
// 1/16) every intermediate is an integer below 2^24, so float is exact, and
// floor(x / 256) of such an x is exact too.
S4D_VECTOR_CLONES
void DifferenceRow(const uint16_t* fr, const uint16_t* ft, const uint16_t* fp,
                   const uint16_t* br, const uint16_t* bt, const uint16_t* bp, int cols,
                   const IntegerWeights& w, const DarkRamp& ramp, uint16_t* d) {
  const float wr = static_cast<float>(w.rho), wt = static_cast<float>(w.theta),
              wp = static_cast<float>(w.phi);
  const float factor = static_cast<float>(ramp.factor);
  if (ramp.levels == 0) {
    for (int x = 0; x < cols; ++x) {
      const int v = w.rho * std::abs(fr[x] - br[x]) + w.theta * std::abs(ft[x] - bt[x]) +
                    w.phi * std::abs(fp[x] - bp[x]);
      d[x] = static_cast<uint16_t>(std::min(v, 65535));
    }
    return;
  }
  const int levels_int = ramp.levels;
  const float factor_256 = factor / 256;  // exact: a power-of-two scaling
  for (int x = 0; x < cols; ++x) {
    const int m = std::min<int>(std::min(fr[x], br[x]), levels_int);
    const float ramp_value = static_cast<float>(
        std::min(static_cast<int>(static_cast<float>(m) * factor_256), 256));
    const float c =
        static_cast<float>(static_cast<int>(ramp_value * ramp_value * (1.0f / 256)));
    const float angles = wt * static_cast<float>(std::abs(ft[x] - bt[x])) +
                         wp * static_cast<float>(std::abs(fp[x] - bp[x]));
    const int v = static_cast<int>(wr * static_cast<float>(std::abs(fr[x] - br[x]))) +
                  static_cast<int>(angles * c * (1.0f / 256));
    d[x] = static_cast<uint16_t>(std::min(v, 65535));
  }
}

void CheckSameSize(cv::Size frame, const SphericalPlanes& background) {
  S4D_CHECK(frame == background.rho.size() && frame == background.theta.size() &&
                frame == background.phi.size(),
            "frame {}x{} vs background {}x{}", frame.width, frame.height,
            background.rho.cols, background.rho.rows);
}

}  // namespace

void ToSpherical(const cv::Mat& bgr, SphericalPlanes* out) {
  S4D_CHECK(bgr.type() == CV_8UC3, "ToSpherical needs BGR 8-bit, got type {}",
            bgr.type());
  out->rho.create(bgr.size(), CV_16UC1);
  out->theta.create(bgr.size(), CV_16UC1);
  out->phi.create(bgr.size(), CV_16UC1);
  RowConverter converter(bgr.cols);
  for (int y = 0; y < bgr.rows; ++y) {
    converter.Convert(bgr.ptr<uint8_t>(y), out->rho.ptr<uint16_t>(y),
                      out->theta.ptr<uint16_t>(y), out->phi.ptr<uint16_t>(y));
  }
}

void SphericalDifference(const SphericalPlanes& frame, const SphericalBackground& bg,
                         const SphericalOptions& options, cv::Mat* diff) {
  const SphericalPlanes& background = bg.planes;
  CheckSameSize(frame.rho.size(), background);
  const IntegerWeights w = ToIntegerWeights(options, bg.median_rho);
  const DarkRamp ramp = MakeDarkRamp(options);
  diff->create(frame.rho.size(), CV_16UC1);
  for (int y = 0; y < frame.rho.rows; ++y) {
    DifferenceRow(frame.rho.ptr<uint16_t>(y), frame.theta.ptr<uint16_t>(y),
                  frame.phi.ptr<uint16_t>(y), background.rho.ptr<uint16_t>(y),
                  background.theta.ptr<uint16_t>(y), background.phi.ptr<uint16_t>(y),
                  frame.rho.cols, w, ramp, diff->ptr<uint16_t>(y));
  }
}

void SphericalDifference(const cv::Mat& frame_bgr, const SphericalBackground& bg,
                         const SphericalOptions& options, cv::Mat* diff,
                         std::vector<uint32_t>* histogram) {
  const SphericalPlanes& background = bg.planes;
  S4D_CHECK(frame_bgr.type() == CV_8UC3, "frame must be BGR 8-bit, got type {}",
            frame_bgr.type());
  CheckSameSize(frame_bgr.size(), background);
  const IntegerWeights w = ToIntegerWeights(options, bg.median_rho);
  const DarkRamp ramp = MakeDarkRamp(options);
  const int cols = frame_bgr.cols;
  diff->create(frame_bgr.size(), CV_16UC1);
  if (histogram) histogram->assign(kHistogramBins, 0);
  RowConverter converter(cols);
  std::vector<uint16_t> rho(cols), theta(cols), phi(cols);
  for (int y = 0; y < frame_bgr.rows; ++y) {
    if (const int ahead = y + core::kPrefetchRowsAhead; ahead < frame_bgr.rows) {
      core::PrefetchRange(frame_bgr.ptr(ahead), 3 * cols);
      core::PrefetchRange(background.rho.ptr(ahead), 2 * cols);
      core::PrefetchRange(background.theta.ptr(ahead), 2 * cols);
      core::PrefetchRange(background.phi.ptr(ahead), 2 * cols);
    }
    converter.Convert(frame_bgr.ptr<uint8_t>(y), rho.data(), theta.data(), phi.data());
    uint16_t* d = diff->ptr<uint16_t>(y);
    DifferenceRow(rho.data(), theta.data(), phi.data(), background.rho.ptr<uint16_t>(y),
                  background.theta.ptr<uint16_t>(y), background.phi.ptr<uint16_t>(y),
                  cols, w, ramp, d);
    if (histogram) {
      uint32_t* h = histogram->data();
      for (int x = 0; x < cols; ++x) ++h[d[x]];
    }
  }
}

RobustThreshold RobustThresholdFromHistogram(const std::vector<uint32_t>& histogram,
                                             const SphericalOptions& options) {
  S4D_CHECK(histogram.size() == static_cast<size_t>(kHistogramBins),
            "histogram has {} bins, expected {}", histogram.size(), kHistogramBins);
  int64_t total = 0;
  for (uint32_t c : histogram) total += c;
  S4D_CHECK(total > 0, "empty histogram");
  // Lower median: the value of rank (total - 1) / 2 (0-based) in sorted order.
  const int64_t median_rank = (total - 1) / 2;
  int64_t cumulative = 0;
  int median = 0;
  for (int v = 0; v < kHistogramBins; ++v) {
    cumulative += histogram[v];
    if (cumulative > median_rank) {
      median = v;
      break;
    }
  }
  RobustThreshold result;
  result.median = median;
  result.positives = static_cast<int>(total - cumulative);
  if (result.positives > 0) {
    const int64_t rank = (result.positives - 1) / 2;
    int64_t above = 0;
    for (int v = median + 1; v < kHistogramBins; ++v) {
      above += histogram[v];
      if (above > rank) {
        result.scale = v - median;
        break;
      }
    }
  }
  const double scale =
      std::max<double>(result.scale, options.min_noise_scale * kWeightScale);
  const double max_median = options.max_background_median * kWeightScale;
  result.fallback = result.median > max_median;
  // Under the fallback s is no noise scale either: the threshold is absolute.
  result.threshold = result.fallback
                         ? max_median + options.k * options.min_noise_scale * kWeightScale
                         : result.median + options.k * scale;
  return result;
}

RobustThreshold ComputeRobustThreshold(const cv::Mat& diff,
                                       const SphericalOptions& options) {
  S4D_CHECK(diff.type() == CV_16UC1 && !diff.empty(), "difference must be CV_16UC1");
  // Two histograms, even and odd pixels, halve the store-to-load chains on
  // the bins of the (very common) background values.
  std::vector<uint32_t> histogram(kHistogramBins, 0), odd(kHistogramBins, 0);
  uint32_t* h0 = histogram.data();
  uint32_t* h1 = odd.data();
  for (int y = 0; y < diff.rows; ++y) {
    const uint16_t* d = diff.ptr<uint16_t>(y);
    int x = 0;
    for (; x + 1 < diff.cols; x += 2) {
      ++h0[d[x]];
      ++h1[d[x + 1]];
    }
    if (x < diff.cols) ++h0[d[x]];
  }
  for (int v = 0; v < kHistogramBins; ++v) h0[v] += h1[v];
  return RobustThresholdFromHistogram(histogram, options);
}

namespace {

// 0 - (d > t) as a byte is 255 or 0; this form vectorises.
S4D_VECTOR_CLONES
void ThresholdRow(const uint16_t* d, int cols, uint16_t t, uint8_t* m) {
  for (int x = 0; x < cols; ++x)
    m[x] = static_cast<uint8_t>(-static_cast<uint8_t>(d[x] > t));
}

}  // namespace

void ThresholdDifference(const cv::Mat& diff, double threshold, cv::Mat* mask) {
  S4D_CHECK(diff.type() == CV_16UC1, "difference must be CV_16UC1");
  S4D_CHECK(threshold >= 0, "negative threshold {}", threshold);
  // D > T  <=>  D > floor(T) for integer D.
  const uint16_t t = static_cast<uint16_t>(std::min(std::floor(threshold), 65535.0));
  mask->create(diff.size(), CV_8UC1);
  for (int y = 0; y < diff.rows; ++y) {
    ThresholdRow(diff.ptr<uint16_t>(y), diff.cols, t, mask->ptr<uint8_t>(y));
  }
}

}  // namespace studio4d::segment
