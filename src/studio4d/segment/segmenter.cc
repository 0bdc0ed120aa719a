// The three segmentation methods behind Segmenter (see segmenter.h).
#include "studio4d/segment/segmenter.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include "studio4d/core/error.h"
#include "studio4d/segment/background_model.h"
#include "studio4d/segment/photometric.h"

namespace studio4d::segment {

const char* MethodName(Method method) {
  switch (method) {
    case Method::kSpherical:
      return "spherical";
    case Method::kRgb:
      return "rgb";
    case Method::kMog2:
      return "mog2";
    case Method::kChroma:
      return "chroma";
    case Method::kDark:
      return "dark";
  }
  return "?";
}

Method ParseMethod(const std::string& name) {
  for (Method m : {Method::kSpherical, Method::kRgb, Method::kMog2, Method::kChroma,
                   Method::kDark}) {
    if (name == MethodName(m)) return m;
  }
  ThrowInputError(
      "unknown segmentation method '{}'; use spherical, rgb or mog2 (with background "
      "plates), chroma (green/blue screen) or dark (black background)",
      name);
}

bool MethodNeedsBackground(Method method) {
  return method != Method::kChroma && method != Method::kDark;
}

void RgbOptions::Check() const {
  S4D_CHECK(threshold >= 0 && threshold <= 255,
            "rgb.threshold must be in [0, 255], got {}", threshold);
  S4D_CHECK(noise_k >= 0 && noise_k <= 100, "rgb.noise_k must be in [0, 100], got {}",
            noise_k);
}

void Mog2Options::Check() const {
  S4D_CHECK(var_threshold > 0 && std::isfinite(var_threshold),
            "mog2.var_threshold must be > 0, got {}", var_threshold);
  S4D_CHECK(seed_passes >= 1 && seed_passes <= 100,
            "mog2.seed_passes must be in [1, 100], got {}", seed_passes);
}

void SegmentOptions::Check() const {
  spherical.Check();
  rgb.Check();
  mog2.Check();
  chroma.Check();
  dark.Check();
  clean.Check();
}

cv::Mat Segmenter::Segment(const cv::Mat& frame, SegmentInfo* info) {
  SegmentInfo local;
  SegmentInfo* out = info ? info : &local;
  *out = SegmentInfo{};
  cv::Mat mask = RawMask(frame, out);
  CleanMask(clean_, &mask);
  Summarize(mask, out);
  return mask;
}

void Segmenter::Summarize(const cv::Mat& mask, SegmentInfo* info, cv::Rect within) const {
  if (within.empty()) within = cv::Rect(0, 0, mask.cols, mask.rows);
  const cv::Mat part = mask(within);
  const int64_t foreground = cv::countNonZero(part);
  info->foreground_box = cv::Rect();
  if (foreground > 0) info->foreground_box = cv::boundingRect(part) + within.tl();
  info->foreground_fraction =
      static_cast<double>(foreground) / (static_cast<double>(mask.rows) * mask.cols);
  if (info->warning.empty() && info->foreground_fraction > 0.5) {
    info->warning = fmt::format(
        "{:.0f}% of the image is foreground; the background model may not match this "
        "frame",
        100 * info->foreground_fraction);
  }
}

int SampleRowStep(const cv::Size& size) {
  constexpr int kPixels = 32768, kMaxStep = 16;
  if (size.width <= 0 || size.height <= 0) return 1;
  const int rows = (kPixels + size.width - 1) / size.width;
  return std::clamp(size.height / rows, 1, kMaxStep);
}

namespace {

// Zeroes what of the 8-bit `*image` lies outside `keep` (in its own
// pixels), row by row with memset: cv::Mat::setTo copies a pattern in, which
// took several times as long on these narrow bands.
void ZeroOutside(cv::Mat* image, cv::Rect keep) {
  keep &= cv::Rect(0, 0, image->cols, image->rows);
  const size_t width = static_cast<size_t>(image->cols);
  for (int y = 0; y < image->rows; ++y) {
    uint8_t* row = image->ptr<uint8_t>(y);
    if (keep.empty() || y < keep.y || y >= keep.br().y) {
      std::memset(row, 0, width);
      continue;
    }
    std::memset(row, 0, static_cast<size_t>(keep.x));
    std::memset(row + keep.br().x, 0, width - static_cast<size_t>(keep.br().x));
  }
}

// Masks SegmentWithin keeps per segmenter: as many as the frames in flight
// hold at once, and a few more.
constexpr size_t kMaskPoolSize = 6;

}  // namespace

cv::Mat Segmenter::ReuseMask(cv::Size size, const cv::Rect& padded) {
  for (PooledMask& pooled : mask_pool_) {
    // Held by the pool alone: nobody else can take it meanwhile, since only
    // this (single-threaded) segmenter hands it out. The count is read as
    // OpenCV writes it, atomically.
    if (pooled.mask.size() != size ||
        __atomic_load_n(&pooled.mask.u->refcount, __ATOMIC_ACQUIRE) != 1) {
      continue;
    }
    // Zero what was written last outside `padded`, within the written box.
    const cv::Rect written = pooled.written;
    cv::Mat part = pooled.mask(written);
    ZeroOutside(&part, padded - written.tl());
    pooled.written = padded;
    return pooled.mask;
  }
  cv::Mat mask(size, CV_8UC1);
  ZeroOutside(&mask, padded);
  if (mask_pool_.size() < kMaskPoolSize) mask_pool_.push_back({mask, padded});
  return mask;
}

cv::Mat Segmenter::SegmentWithin(const cv::Mat& frame, const cv::Rect& region_in,
                                 int sample_row_step, SegmentInfo* info,
                                 const Materialize& materialize) {
  S4D_CHECK(sample_row_step >= 1, "sample_row_step must be >= 1, got {}",
            sample_row_step);
  const cv::Rect image(0, 0, frame.cols, frame.rows);
  // The cleaning's reach: an opening or closing moves an edge by its radius
  // twice, so the region is cleaned with that margin around it, where the
  // raw mask is 0 as it is outside.
  const int reach = 2 * (clean_.open_radius + clean_.close_radius) + 2;
  SegmentInfo local;
  SegmentInfo* out = info ? info : &local;
  bool overflowed = false, outside = false;
  cv::Rect region = region_in & image;
  // A silhouette that reaches an edge of the region that is not the
  // image's may go on outside it: the region grows on that side by its own
  // size, twice at most, before the whole image is segmented.
  for (int attempt = 0; attempt < 3; ++attempt) {
    const cv::Rect padded =
        cv::Rect(region.x - reach, region.y - reach, region.width + 2 * reach,
                 region.height + 2 * reach) &
        image;
    if (region.empty() || 2 * padded.area() > image.area()) break;
    *out = SegmentInfo{};
    const cv::Mat raw = RawMaskWithin(frame, region, sample_row_step, materialize, out);
    if (out->foreground_outside_region) {
      outside = true;
      break;
    }
    if (raw.empty()) break;
    // Cleaned within `padded` (the raw mask, 0 around it), then placed in
    // the whole mask, which is 0 outside `padded`: each pixel of the mask is
    // written once, where zeroing it all and copying the padded part out and
    // back wrote that part three times.
    cv::Mat cleaned(padded.size(), CV_8UC1);
    ZeroOutside(&cleaned, region - padded.tl());
    raw.copyTo(cleaned(region - padded.tl()));
    CleanMask(clean_, &cleaned, static_cast<int64_t>(image.area()));
    cv::Mat mask = ReuseMask(frame.size(), padded);
    cleaned.copyTo(mask(padded));
    // Foreground on the region's edges, once the noise is cleaned away.
    const cv::Mat kept = mask(region);
    const auto any = [&](const cv::Rect& r) { return cv::countNonZero(kept(r)) > 0; };
    const bool left = region.x > 0 && any({0, 0, 1, kept.rows});
    const bool top = region.y > 0 && any({0, 0, kept.cols, 1});
    const bool right =
        region.br().x < frame.cols && any({kept.cols - 1, 0, 1, kept.rows});
    const bool bottom =
        region.br().y < frame.rows && any({0, kept.rows - 1, kept.cols, 1});
    if (!(left || top || right || bottom)) {
      out->within_region = true;
      out->region_overflow = overflowed;
      Summarize(mask, out, padded);  // 0 outside `padded`
      return mask;
    }
    overflowed = true;
    const int x0 = region.x - (left ? region.width : 0);
    const int y0 = region.y - (top ? region.height : 0);
    const int x1 = region.br().x + (right ? region.width : 0);
    const int y1 = region.br().y + (bottom ? region.height : 0);
    region = cv::Rect(x0, y0, x1 - x0, y1 - y0) & image;
  }
  if (materialize) materialize(image, 1);
  cv::Mat mask = Segment(frame, out);
  out->region_overflow = overflowed;
  out->foreground_outside_region = outside;
  return mask;
}

namespace {

class SphericalSegmenter : public Segmenter {
 public:
  SphericalSegmenter(const std::vector<cv::Mat>& frames, const SegmentOptions& options)
      : Segmenter(options.clean),
        options_(options.spherical),
        background_(BackgroundModel::FromFrames(frames)) {
    background_planes_ = MakeSphericalBackground(background_.median());
  }

  cv::Mat RawMask(const cv::Mat& frame, SegmentInfo* info) override {
    CheckFrameMatchesBackground(frame, background_, "frame");
    const std::optional<ChannelGains> gains =
        Gains(frame, background_.median(), kGainSamples);
    const cv::Mat* input = &frame;
    if (gains) {
      CompensateFrame(frame, background_.median(), *gains, &compensated_);
      input = &compensated_;
    }
    SphericalDifference(*input, background_planes_, options_, &diff_, &histogram_);
    const RobustThreshold t = RobustThresholdFromHistogram(histogram_, options_);
    cv::Mat mask;
    ThresholdDifference(diff_, t.threshold, &mask);
    Report(t, info);
    return mask;
  }

 protected:
  cv::Mat RawMaskWithin(const cv::Mat& frame, const cv::Rect& region, int sample_row_step,
                        const Materialize& materialize, SegmentInfo* info) override {
    CheckFrameMatchesBackground(frame, background_, "frame");
    // The threshold and the exposure gains: the whole image's statistics,
    // from every step-th row.
    const Sample& sample = RowSample(frame.rows, sample_row_step);
    if (materialize && !sample.rows.empty()) {
      const int first = sample.rows.front(), last = sample.rows.back();
      materialize(cv::Rect(0, first, frame.cols, last - first + 1), sample_row_step);
    }
    for (size_t i = 0; i < sample.rows.size(); ++i)
      frame.row(sample.rows[i]).copyTo(sampled_.row(static_cast<int>(i)));
    if (materialize) materialize(region, 1);
    // Asked for half of the whole image's 8000 samples, the grid's step
    // (rounded down) gives about as many from the sample rows (8k from
    // SampleRowStep's rows of a half-size studio image, 10k from the whole).
    const std::optional<ChannelGains> gains =
        Gains(sampled_, sample.background_bgr, kGainSamples / 2);
    const cv::Mat* input = &sampled_;
    if (gains) {
      CompensateFrame(sampled_, sample.background_bgr, *gains, &compensated_);
      input = &compensated_;
    }
    SphericalDifference(*input, sample.background, options_, &diff_, &histogram_);
    const RobustThreshold t = RobustThresholdFromHistogram(histogram_, options_);
    Report(t, info);
    // Beyond the region widened by its own size: nearer foreground is the
    // silhouette going on past the region's edge, which SegmentWithin
    // follows by growing the region.
    const cv::Rect reach = cv::Rect(region.x - region.width, region.y - region.height,
                                    3 * region.width, 3 * region.height) &
                           cv::Rect(0, 0, frame.cols, frame.rows);
    if (ForegroundOutside(sample.rows, reach, t.threshold)) {
      info->foreground_outside_region = true;
      return {};
    }
    // The region's pixels against the same background, cut to the region.
    const SphericalBackground within{
        {background_planes_.planes.rho(region), background_planes_.planes.theta(region),
         background_planes_.planes.phi(region)},
        background_planes_.median_rho};
    cv::Mat region_frame = frame(region);
    if (gains) {
      CompensateFrame(region_frame, background_.median()(region), *gains, &compensated_);
      region_frame = compensated_;
    }
    SphericalDifference(region_frame, within, options_, &diff_, nullptr);
    cv::Mat mask;
    ThresholdDifference(diff_, t.threshold, &mask);
    return mask;
  }

 private:
  // The exposure gains of `frame` against `background` (the median, or the
  // same rows of it) to compensate, or none.
  std::optional<ChannelGains> Gains(const cv::Mat& frame, const cv::Mat& background,
                                    int max_samples) const {
    if (!options_.photometric_compensation) return std::nullopt;
    const ChannelGains gains = EstimateChannelGains(frame, background, max_samples);
    // Below half a percent the gain is noise; leave the frame bit for bit.
    if (PlausibleCameraGains(gains) &&
        std::any_of(gains.bgr.begin(), gains.bgr.end(),
                    [](double g) { return std::abs(g - 1.0) > 0.005; })) {
      return gains;
    }
    return std::nullopt;
  }

  // Whether a sample row holds, outside `region`, a run of pixels above the
  // threshold long enough to outlast the cleaning: something that entered
  // the image away from the tracked silhouette. diff_ holds the rows'
  // differences.
  bool ForegroundOutside(const std::vector<int>& rows, const cv::Rect& region,
                         double threshold) const {
    const uint16_t t = static_cast<uint16_t>(std::min(std::floor(threshold), 65535.0));
    const auto run_above = [&](const uint16_t* d, int x0, int x1) {
      int run = 0;
      for (int x = x0; x < x1; ++x) {
        run = d[x] > t ? run + 1 : 0;
        if (run >= kOutsideRun) return true;
      }
      return false;
    };
    for (size_t i = 0; i < rows.size(); ++i) {
      const uint16_t* d = diff_.ptr<uint16_t>(static_cast<int>(i));
      const bool crosses = rows[i] >= region.y && rows[i] < region.br().y;
      if (!crosses) {
        if (run_above(d, 0, diff_.cols)) return true;
      } else if (run_above(d, 0, region.x) || run_above(d, region.br().x, diff_.cols)) {
        return true;
      }
    }
    return false;
  }
  // Pixels in a row: a person or a prop coming in, not noise (an opening of
  // radius 1 already takes runs of up to 2).
  static constexpr int kOutsideRun = 8;

  void Report(const RobustThreshold& t, SegmentInfo* info) const {
    info->threshold = t.threshold;
    if (t.fallback) {
      info->warning = fmt::format(
          "the median difference to the background is {:.1f} levels (above "
          "max_background_median, {}): most of the image changed, so the threshold is "
          "absolute; check the background frames and the lighting",
          static_cast<double>(t.median) / kWeightScale, options_.max_background_median);
    }
  }

  // Every step-th row of the background, stacked, as RawMaskWithin's
  // threshold sample; made once per step.
  struct Sample {
    int step = 0;
    std::vector<int> rows;
    cv::Mat background_bgr;
    SphericalBackground background;
  };
  const Sample& RowSample(int height, int step) {
    if (sample_.step != step) {
      sample_ = Sample{};
      sample_.step = step;
      for (int y = step / 2; y < height; y += step) sample_.rows.push_back(y);
      const int n = static_cast<int>(sample_.rows.size());
      const cv::Mat& median = background_.median();
      sample_.background_bgr.create(n, median.cols, CV_8UC3);
      for (int i = 0; i < n; ++i)
        median.row(sample_.rows[i]).copyTo(sample_.background_bgr.row(i));
      ToSpherical(sample_.background_bgr, &sample_.background.planes);
      // The weights follow the whole background's brightness.
      sample_.background.median_rho = background_planes_.median_rho;
      sampled_.create(n, median.cols, CV_8UC3);
    }
    return sample_;
  }

  SphericalOptions options_;
  BackgroundModel background_;
  SphericalBackground background_planes_;
  Sample sample_;
  cv::Mat sampled_;
  cv::Mat compensated_;
  cv::Mat diff_;
  std::vector<uint32_t> histogram_;
};

class RgbSegmenter : public Segmenter {
 public:
  RgbSegmenter(const std::vector<cv::Mat>& frames, const SegmentOptions& options)
      : Segmenter(options.clean),
        options_(options.rgb),
        background_(BackgroundModel::FromFrames(frames)) {}

  cv::Mat RawMask(const cv::Mat& frame, SegmentInfo* info) override {
    CheckFrameMatchesBackground(frame, background_, "frame");
    cv::Mat mask(frame.size(), CV_8UC1);
    const bool per_pixel = options_.noise_k > 0;
    const float noise_k = static_cast<float>(options_.noise_k);
    const float global = static_cast<float>(options_.threshold);
    for (int y = 0; y < frame.rows; ++y) {
      const uint8_t* f = frame.ptr<uint8_t>(y);
      const uint8_t* b = background_.median().ptr<uint8_t>(y);
      const float* noise = background_.noise().ptr<float>(y);
      uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < frame.cols; ++x) {
        int d = 0;
        for (int c = 0; c < 3; ++c)
          d = std::max(d, std::abs(f[3 * x + c] - b[3 * x + c]));
        const float t = per_pixel ? std::max(global, noise_k * noise[x]) : global;
        m[x] = static_cast<float>(d) > t ? 255 : 0;
      }
    }
    info->threshold = options_.threshold;
    return mask;
  }

 private:
  RgbOptions options_;
  BackgroundModel background_;
};

class Mog2Segmenter : public Segmenter {
 public:
  Mog2Segmenter(const std::vector<cv::Mat>& frames, const SegmentOptions& options)
      : Segmenter(options.clean) {
    // Validates the frames with the same messages as the other methods.
    const BackgroundModel model = BackgroundModel::FromFrames(frames);
    size_ = model.size();
    const int history = static_cast<int>(frames.size()) * options.mog2.seed_passes;
    model_ = cv::createBackgroundSubtractorMOG2(history, options.mog2.var_threshold,
                                                options.mog2.detect_shadows);
    cv::Mat ignored;
    for (int pass = 0; pass < options.mog2.seed_passes; ++pass) {
      for (const cv::Mat& f : frames) model_->apply(f, ignored, -1);
    }
  }

  cv::Mat RawMask(const cv::Mat& frame, SegmentInfo* info) override {
    if (frame.empty()) ThrowInputError("frame is empty");
    if (frame.type() != CV_8UC3) {
      ThrowInputError("frame is not an 8-bit BGR image (type {})", frame.type());
    }
    if (frame.size() != size_) {
      ThrowInputError(
          "frame is {}x{} but the background of its camera is {}x{}; frames and "
          "background "
          "must come from the same camera at the same resolution",
          frame.cols, frame.rows, size_.width, size_.height);
    }
    cv::Mat labels;
    model_->apply(frame, labels, 0.0);
    info->threshold = model_->getVarThreshold();
    return labels == 255;  // 127 = shadow: background
  }

 private:
  cv::Size size_;
  cv::Ptr<cv::BackgroundSubtractorMOG2> model_;
};

// The known-colour methods: no model, each frame on its own.
class KeyColourSegmenter : public Segmenter {
 public:
  explicit KeyColourSegmenter(const SegmentOptions& options)
      : Segmenter(options.clean),
        method_(options.method),
        chroma_(options.chroma),
        dark_(options.dark) {}

  cv::Mat RawMask(const cv::Mat& frame, SegmentInfo* info) override {
    if (method_ == Method::kChroma) {
      info->threshold = chroma_.ratio;
      return ChromaKeyMask(frame, chroma_);
    }
    int threshold = 0;
    cv::Mat mask = DarkBackgroundMask(frame, dark_, &threshold);
    info->threshold = threshold;
    if (dark_.threshold == 0 &&
        (threshold == dark_.min_auto || threshold == dark_.max_auto)) {
      info->warning = fmt::format(
          "the automatic threshold hit its bound ({}); the background may not be dark, "
          "or the object not bright: check the mask or give the threshold",
          threshold);
    }
    return mask;
  }

 private:
  Method method_;
  ChromaOptions chroma_;
  DarkOptions dark_;
};

}  // namespace

std::unique_ptr<Segmenter> MakeSegmenter(const std::vector<cv::Mat>& background_frames,
                                         const SegmentOptions& options) {
  options.Check();
  switch (options.method) {
    case Method::kSpherical:
      return std::make_unique<SphericalSegmenter>(background_frames, options);
    case Method::kRgb:
      return std::make_unique<RgbSegmenter>(background_frames, options);
    case Method::kMog2:
      return std::make_unique<Mog2Segmenter>(background_frames, options);
    case Method::kChroma:
    case Method::kDark:
      return std::make_unique<KeyColourSegmenter>(options);
  }
  S4D_CHECK(false, "unknown method {}", static_cast<int>(options.method));
  return nullptr;
}

}  // namespace studio4d::segment
