// The paper's segmentation kernel (PAPER.md 3.2: spherical colour as in the
// authors' optical-flow study, outliers by the textbook robust test they
// cite): BGR to spherical colour (rho, theta, phi) by equation (1), a
// weighted absolute difference to the background, and a threshold at
// mu_D + k * s, where mu_D is the median of the difference image and s the
// median of its positive deviations from mu_D.
//
// The method is defined on quantised values so that its fast form is exact:
//  - each coordinate is normalised to [0, 1] (rho by 255*sqrt(3), the angles
//    by pi/2) and rounded to kSphericalLevels steps ("levels"); the further
//    normalisation of rho by the background's median rho (an option, on by
//    default) enters through the integer rho weight;
//  - the difference is an integer in 1/kWeightScale level units, with the
//    weights rounded to multiples of 1/kWeightScale;
//  - medians are the lower medians of those integers.
// The fast path (lookup tables of the 8-bit inputs, histogram medians) then
// gives bit-identical results to a double-precision, formula-by-formula
// implementation (reference.h, used by the tests).
//
// Dark pixels: where rho is near 0 the angles are undefined (theta of black)
// or dominated by noise (an angle's noise grows like sigma / rho). The angle
// terms are therefore weighted by c = min(1, (min(rho_f, rho_b) / dark_rho)^2):
// a pixel dark in both images is compared by brightness only, and a dark
// object on a bright background is still found through rho. theta is 0 when
// R = G = 0 and phi is 0 when R = G = B = 0 (values that c then ignores).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace studio4d::segment {

// Quantisation steps of each normalised spherical coordinate (values 0..1024).
inline constexpr int kSphericalLevels = 1024;
// The difference image counts in 1/kWeightScale of a level.
inline constexpr int kWeightScale = 16;

struct SphericalOptions {
  // Weights of |d rho|, |d theta|, |d phi| (normalised units; rounded to
  // multiples of 1/16). rho is not a photometric invariant, so shadows and
  // illumination changes move it: it gets the smaller weight.
  double rho_weight = 0.25;
  // Normalise rho by the median rho of the camera's background (true), not
  // by the sensor's maximum 255*sqrt(3) (false). The angles span their range
  // whatever the exposure, rho does not: in a dim studio the background's rho
  // is a fifth of the maximum, and a rho difference would count five times
  // less than in a bright one. Relative to the background's brightness, the
  // weights mean the same in every camera.
  bool rho_relative_to_background = true;
  // theta = atan(G / R) gets half of phi's: in a green room R is small, so
  // theta is the noisier angle (docs/segmentation.md has the measurements).
  double theta_weight = 0.5;
  double phi_weight = 1.0;
  // Normalised brightness (of 255*sqrt(3)) below which the angle terms fade
  // out, as the square of rho / dark_rho; 0.03 ~ a grey of 8/255. Higher
  // values lose dark garments on a dark floor; 0 disables the handling.
  double dark_rho = 0.03;
  // Object pixels: difference > mu_D + k * s.
  double k = 12.0;
  // Floor of s in levels, for images so clean that s would be 0 (a noiseless
  // render): without it every pixel above the median would be an outlier.
  double min_noise_scale = 1.0;
  // The robust threshold assumes the background covers most of the image.
  // When it does not (an actor in front of the lens, a light switched off)
  // mu_D itself is large, and s means nothing. Above this many levels the
  // threshold becomes absolute, max_background_median + k * min_noise_scale,
  // so large changes stay foreground, and the segmenter warns.
  double max_background_median = 60.0;
  // Divide out a per-channel gain between the frame and the background,
  // estimated per frame from the pixels the background explains
  // (photometric.h), before the difference: auto-exposure and white balance
  // that drift during a take move rho and, near white, the angles too.
  // Default true; the kernel below (SphericalDifference) never compensates.
  bool photometric_compensation = true;

  void Check() const;
};

// Spherical coordinates of one image in levels: three CV_16UC1 planes.
struct SphericalPlanes {
  cv::Mat rho, theta, phi;
};

// A background prepared for the difference: its planes and the lower median
// of its rho levels (the rho normalisation, see SphericalOptions).
struct SphericalBackground {
  SphericalPlanes planes;
  int median_rho = 0;
};
SphericalBackground MakeSphericalBackground(const cv::Mat& background_bgr);

// Levels of one colour, by the fast path (lookup tables). Exposed for tests.
struct SphericalLevels {
  uint16_t rho, theta, phi;
};
SphericalLevels ToSphericalLevels(uint8_t r, uint8_t g, uint8_t b);

// Step 1: BGR 8-bit image to spherical levels.
void ToSpherical(const cv::Mat& bgr, SphericalPlanes* out);

// Step 2: the weighted difference (CV_16UC1, 1/16 level units, saturated).
void SphericalDifference(const SphericalPlanes& frame,
                         const SphericalBackground& background,
                         const SphericalOptions& options, cv::Mat* diff);

// Steps 1 and 2 fused, row by row, for the whole method: the frame's planes
// never leave the cache. Optionally also counts the histogram of step 3
// (kHistogramBins bins). Same result as ToSpherical + SphericalDifference.
inline constexpr int kHistogramBins = 65536;
void SphericalDifference(const cv::Mat& frame_bgr, const SphericalBackground& background,
                         const SphericalOptions& options, cv::Mat* diff,
                         std::vector<uint32_t>* histogram = nullptr);

// Step 3: the two medians and the threshold, in difference units.
struct RobustThreshold {
  int median = 0;     // mu_D
  int scale = 0;      // s: median of (D - mu_D) over D > mu_D; 0 if none
  int positives = 0;  // number of pixels with D > mu_D
  double threshold = 0;
  bool fallback = false;  // mu_D > max_background_median: see the option
};
RobustThreshold ComputeRobustThreshold(const cv::Mat& diff,
                                       const SphericalOptions& options);
// The same from the histogram of the difference image.
RobustThreshold RobustThresholdFromHistogram(const std::vector<uint32_t>& histogram,
                                             const SphericalOptions& options);

// Step 4: mask (CV_8UC1, 0/255) of D > threshold.
void ThresholdDifference(const cv::Mat& diff, double threshold, cv::Mat* mask);

// Shared by the fast path and the reference: the integer weights and the
// dark-pixel confidence (0..256) of the darker of the two pixels' rho levels.
struct IntegerWeights {
  int rho, theta, phi;
};
// median_rho: the background's (SphericalBackground); the rho weight then
// includes the normalisation, 1024 / max(median_rho, 32), when enabled.
IntegerWeights ToIntegerWeights(const SphericalOptions& options, int median_rho);
int DarkConfidence(int min_rho_level, const SphericalOptions& options);

}  // namespace studio4d::segment
