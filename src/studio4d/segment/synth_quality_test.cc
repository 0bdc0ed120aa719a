// Mask quality of the three methods on the synthetic studio (synth/: soft
// floor shadows, a take 3% brighter than the background capture, 1% flicker,
// sensor noise sigma 2, a dark garment close to the background hue), scored
// against its true masks. The bar: the paper's method reaches a mean
// F1 >= 0.98 over all cameras and frames and beats both baselines.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/segment/background_model.h"
#include "studio4d/segment/mask_metrics.h"
#include "studio4d/segment/reference.h"
#include "studio4d/segment/segmenter.h"
#include "studio4d/synth/studio.h"

namespace studio4d::segment {
namespace {

struct Scores {
  double mean_f1 = 0;
  double min_f1 = 1;
};

TEST(SynthQuality, SphericalBeatsBothBaselinesOnTheSmallPreset) {
  synth::SynthOptions so;
  so.preset = synth::Preset::kSmall;
  so.frames = 3;
  so.seed = 3;
  const synth::SyntheticStudio studio(so);
  const int cameras = studio.num_cameras();
  std::vector<std::vector<cv::Mat>> background(cameras);
  for (int c = 0; c < cameras; ++c) {
    for (int b = 0; b < so.background_frames; ++b) {
      background[c].push_back(studio.RenderBackground(c, b));
    }
  }
  std::vector<synth::FrameImages> frames;
  for (int f = 0; f < so.frames; ++f) frames.push_back(studio.RenderFrame(f));

  auto score = [&](Method method) {
    SegmentOptions options;
    options.method = method;
    Scores s;
    int count = 0;
    for (int c = 0; c < cameras; ++c) {
      auto segmenter = MakeSegmenter(background[c], options);
      for (const synth::FrameImages& frame : frames) {
        SegmentInfo info;
        const cv::Mat mask = segmenter->Segment(frame.images[c], &info);
        EXPECT_TRUE(info.warning.empty()) << info.warning;
        const double f1 = CompareMasks(mask, frame.masks[c]).f1;
        s.mean_f1 += f1;
        s.min_f1 = std::min(s.min_f1, f1);
        ++count;
      }
    }
    s.mean_f1 /= count;
    std::printf("%-9s mean F1 %.4f, worst %.4f over %d masks\n", MethodName(method),
                s.mean_f1, s.min_f1, count);
    return s;
  };
  const Scores spherical = score(Method::kSpherical);
  const Scores rgb = score(Method::kRgb);
  const Scores mog2 = score(Method::kMog2);
  EXPECT_GE(spherical.mean_f1, 0.98);
  EXPECT_GE(spherical.min_f1, 0.97);
  EXPECT_GT(spherical.mean_f1, rgb.mean_f1);
  EXPECT_GT(spherical.mean_f1, mog2.mean_f1);
}

// Issue 13's bar: cameras whose auto-exposure steps by +-20% and whose white
// balance shifts during the take (synth auto_exposure) keep the paper's
// method at F1 >= 0.98, within 0.005 of the same take without the drift,
// thanks to the photometric compensation; without it the drift costs more.
TEST(SynthQuality, AutoExposureIsCompensated) {
  auto run = [](bool auto_exposure, bool compensate) {
    synth::SynthOptions so;
    so.preset = synth::Preset::kSmall;
    so.frames = 3;
    so.seed = 3;
    so.auto_exposure = auto_exposure;
    const synth::SyntheticStudio studio(so);
    SegmentOptions options;
    options.spherical.photometric_compensation = compensate;
    Scores s;
    int count = 0;
    std::vector<synth::FrameImages> frames;
    for (int f = 0; f < so.frames; ++f) frames.push_back(studio.RenderFrame(f));
    for (int c = 0; c < studio.num_cameras(); ++c) {
      std::vector<cv::Mat> background;
      for (int b = 0; b < so.background_frames; ++b) {
        background.push_back(studio.RenderBackground(c, b));
      }
      auto segmenter = MakeSegmenter(background, options);
      for (const synth::FrameImages& frame : frames) {
        const double f1 =
            CompareMasks(segmenter->Segment(frame.images[c]), frame.masks[c]).f1;
        s.mean_f1 += f1;
        s.min_f1 = std::min(s.min_f1, f1);
        ++count;
      }
    }
    s.mean_f1 /= count;
    std::printf("auto-exposure %-3s compensation %-3s: mean F1 %.4f, worst %.4f\n",
                auto_exposure ? "on" : "off", compensate ? "on" : "off", s.mean_f1,
                s.min_f1);
    return s;
  };
  const Scores steady = run(false, true);
  const Scores drifting = run(true, true);
  const Scores uncompensated = run(true, false);
  EXPECT_GE(drifting.mean_f1, 0.98);
  EXPECT_GE(drifting.mean_f1, steady.mean_f1 - 0.005);
  EXPECT_GT(drifting.mean_f1, uncompensated.mean_f1);
}

TEST(SynthQuality, TheFloorShadowIsBackground) {
  // The same take with and without the actor's shadows: the spherical masks
  // must hardly change, because the shadow is not foreground.
  synth::SynthOptions with_shadow;
  with_shadow.preset = synth::Preset::kSmall;
  with_shadow.frames = 1;
  synth::SynthOptions without = with_shadow;
  without.shadow_strength = 0;
  const synth::SyntheticStudio a(with_shadow), b(without);
  int64_t shadow_fp = 0, fp = 0, truth = 0;
  const synth::FrameImages fa = a.RenderFrame(0), fb = b.RenderFrame(0);
  for (int c = 0; c < a.num_cameras(); ++c) {
    std::vector<cv::Mat> background;
    for (int i = 0; i < with_shadow.background_frames; ++i) {
      background.push_back(a.RenderBackground(c, i));
    }
    auto segmenter = MakeSegmenter(background, SegmentOptions{});
    const MaskScore sa = CompareMasks(segmenter->Segment(fa.images[c]), fa.masks[c]);
    const MaskScore sb = CompareMasks(segmenter->Segment(fb.images[c]), fb.masks[c]);
    shadow_fp += sa.false_positive;
    fp += sb.false_positive;
    truth += sa.true_positive + sa.false_negative;
  }
  std::printf("false positives with shadows %lld, without %lld, truth %lld px\n",
              static_cast<long long>(shadow_fp), static_cast<long long>(fp),
              static_cast<long long>(truth));
  // Shadows may add a few edge pixels, never the shadow itself.
  EXPECT_LT(shadow_fp - fp, 0.005 * truth);
}

TEST(SynthQuality, FastPathEqualsTheReferenceOnStudioFrames) {
  synth::SynthOptions so;
  so.preset = synth::Preset::kTiny;
  so.frames = 2;
  const synth::SyntheticStudio studio(so);
  for (int c : {0, studio.num_cameras() - 1}) {
    std::vector<cv::Mat> background;
    for (int b = 0; b < so.background_frames; ++b) {
      background.push_back(studio.RenderBackground(c, b));
    }
    const cv::Mat median = BackgroundModel::FromFrames(background).median();
    SegmentOptions options;
    // The kernel against the formula-by-formula reference; the reference has
    // no photometric compensation (photometric_test covers it).
    options.spherical.photometric_compensation = false;
    auto segmenter = MakeSegmenter(background, options);
    for (int f = 0; f < so.frames; ++f) {
      const cv::Mat frame = studio.RenderFrame(f).images[c];
      const cv::Mat fast = segmenter->Segment(frame);
      const cv::Mat ref =
          reference::SegmentSpherical(frame, median, options.spherical, options.clean);
      EXPECT_EQ(cv::countNonZero(fast != ref), 0) << "camera " << c << " frame " << f;
      EXPECT_GT(cv::countNonZero(fast), 0);
    }
  }
}

}  // namespace
}  // namespace studio4d::segment
