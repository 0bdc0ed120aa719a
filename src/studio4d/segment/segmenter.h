// Foreground segmentation behind one interface: the paper's spherical-colour
// method (PAPER.md 3.2; spherical.h) and two baselines to compare it with, a
// plain RGB difference threshold and OpenCV's BackgroundSubtractorMOG2
// (Zivkovic 2004) seeded with the background frames. All three share the mask
// cleaning of morphology.h, so a comparison measures the classifiers.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "studio4d/segment/key_colour.h"
#include "studio4d/segment/morphology.h"
#include "studio4d/segment/spherical.h"

namespace studio4d::segment {

// kChroma and kDark compare each pixel with a known background colour
// (key_colour.h) and need no background frames.
enum class Method { kSpherical, kRgb, kMog2, kChroma, kDark };

// "spherical", "rgb", "mog2", "chroma", "dark".
const char* MethodName(Method method);
// InputError naming the valid names on anything else.
Method ParseMethod(const std::string& name);
// False for the methods that need no background frames.
bool MethodNeedsBackground(Method method);

struct RgbOptions {
  // Object pixels: the largest channel difference to the background median
  // is above this (grey levels).
  int threshold = 25;
  // When > 0, the threshold of a pixel is at least noise_k times its
  // background noise (BackgroundModel::noise); 0 uses the global one only.
  double noise_k = 0.0;

  void Check() const;
};

struct Mog2Options {
  // OpenCV's squared Mahalanobis threshold (its default is 16).
  double var_threshold = 16.0;
  // OpenCV marks shadows (darker, same chromaticity) as 127; they are
  // background here.
  bool detect_shadows = true;
  // Times the background frames are fed to the model before the take; the
  // model is frozen afterwards (learning rate 0) so the actor never fades in.
  int seed_passes = 2;

  void Check() const;
};

struct SegmentOptions {
  Method method = Method::kSpherical;
  SphericalOptions spherical;
  RgbOptions rgb;
  Mog2Options mog2;
  ChromaOptions chroma;
  DarkOptions dark;
  CleanOptions clean;

  void Check() const;
};

// What one call found besides the mask.
struct SegmentInfo {
  double threshold = 0;  // method units (spherical: 1/16 level; rgb: grey level)
  double foreground_fraction = 0;  // after cleaning
  // Non-empty when the result is defined but suspect (the caller logs it with
  // the camera and frame): most of the image changed, or the robust threshold
  // hit its cap.
  std::string warning;
  // SegmentWithin: only the region was segmented (the threshold from a
  // sample of the whole image's rows); false when the whole image was.
  bool within_region = false;
  // SegmentWithin: the foreground reached the region's edge, so a larger
  // region (within_region) or the whole image was segmented after all.
  bool region_overflow = false;
  // SegmentWithin: the threshold's sample rows held foreground outside the
  // region (something entered elsewhere), so the whole image was segmented.
  bool foreground_outside_region = false;
  // The foreground's bounding box in the mask (empty when there is none):
  // the next frame's region, found here within the part of the mask that
  // can hold foreground rather than by the caller over the whole mask.
  cv::Rect foreground_box;
};

class Segmenter {
 public:
  virtual ~Segmenter() = default;
  // Foreground mask (CV_8UC1, 0/255, the frame's size) of a BGR 8-bit frame.
  // InputError if the frame is empty, not BGR 8-bit, or not the background's
  // size. Not thread-safe: one segmenter per camera and thread.
  cv::Mat Segment(const cv::Mat& frame, SegmentInfo* info = nullptr);
  // The same where the foreground is known to lie inside `region` (the
  // previous frame's silhouette, widened): only the region's pixels are
  // segmented, the mask is 0 outside it, and the robust threshold comes from
  // every `sample_row_step`-th row of the whole image, so that it is the
  // whole image's statistic. Where the foreground reaches an edge of the
  // region (inside the image) the region grows there, up to twice, then the
  // whole image is segmented; info->region_overflow says so. Outside the
  // spherical method, and for a region of most of the image, this is
  // Segment().
  //
  // `materialize` (optional): for a frame whose pixels are made on demand (a
  // shrunk image of which only what is read is shrunk), called with each
  // part of `frame` before it is read, as a rectangle and a row step (rows
  // rect.y, rect.y + row_step, ... of it): for each region tried, the
  // sample rows (one call) and the region (step 1); or the whole image.
  // Nothing else of `frame` is read.
  //
  // The mask is read-only to the caller: its buffer is the segmenter's, and
  // a later call writes it again once nobody holds it, zeroing only where
  // this call wrote. Clone it before changing it.
  using Materialize = std::function<void(const cv::Rect& rect, int row_step)>;
  cv::Mat SegmentWithin(const cv::Mat& frame, const cv::Rect& region, int sample_row_step,
                        SegmentInfo* info = nullptr,
                        const Materialize& materialize = nullptr);
  // The mask before cleaning (for tests and the benchmark).
  virtual cv::Mat RawMask(const cv::Mat& frame, SegmentInfo* info) = 0;

 protected:
  explicit Segmenter(const CleanOptions& clean) : clean_(clean) {}
  // The raw mask of `region` only (CV_8UC1 of the region's size), or empty
  // when the method segments whole images only (then before reading any
  // pixel) or when the sample rows show foreground outside the region (then
  // with info->foreground_outside_region set). Reads the sample rows and the
  // region only, each after `materialize` (non-null) was called for it.
  virtual cv::Mat RawMaskWithin(const cv::Mat& /*frame*/, const cv::Rect& /*region*/,
                                int /*sample_row_step*/,
                                const Materialize& /*materialize*/,
                                SegmentInfo* /*info*/) {
    return {};
  }

 private:
  // Foreground fraction and the warning of a finished mask.
  // `within`: the part of the mask that can be non-zero (the rest is 0);
  // empty for the whole mask.
  void Summarize(const cv::Mat& mask, SegmentInfo* info, cv::Rect within = {}) const;
  // A whole-image mask for SegmentWithin that is 0 outside `padded`, where
  // the caller writes every pixel. Masks handed out before are taken again
  // once nobody else holds them, and only what of the rectangle they were
  // written in last lies outside `padded` is zeroed: the silhouette moves
  // little from frame to frame, and zeroing each camera's whole half-size
  // mask, 85% of it outside the region, cost 2% of a live frame.
  cv::Mat ReuseMask(cv::Size size, const cv::Rect& padded);
  struct PooledMask {
    cv::Mat mask;
    cv::Rect written;  // the mask is 0 outside it
  };
  std::vector<PooledMask> mask_pool_;
  CleanOptions clean_;
};

// The row step of SegmentWithin's threshold sample that the frame path uses
// for an image of `size`: rows enough for 32k pixels (the whole image's
// threshold to a level), at most every 16th row, so that the sample spans
// the image. A half-size studio image (812x618) gets every 15th row: masks,
// hull and colours as good as from every 8th (docs/BENCHMARKS.md), at half
// the sample's cost.
int SampleRowStep(const cv::Size& size);

// A segmenter for one camera from its background frames (BGR 8-bit, one
// size). InputError if there are none or they disagree (background_model.h);
// kChroma and kDark ignore them (there may be none).
std::unique_ptr<Segmenter> MakeSegmenter(const std::vector<cv::Mat>& background_frames,
                                         const SegmentOptions& options);

}  // namespace studio4d::segment
