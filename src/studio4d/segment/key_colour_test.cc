// Tests of the known-background-colour methods on synthetic images: a green
// and a blue screen with shading and a shadow, and a black background with
// lit cloth folds, each with objects whose colours a key must keep.
#include "studio4d/segment/key_colour.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/segment/mask_metrics.h"
#include "studio4d/segment/segment_capture.h"
#include "studio4d/segment/segmenter.h"

namespace studio4d::segment {
namespace {

struct Scene {
  cv::Mat image, truth;
};

void AddNoise(cv::Mat* image, double sigma, unsigned seed) {
  cv::Mat noise(image->size(), CV_16SC3);
  cv::theRNG().state = seed;
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(sigma));
  cv::Mat wide;
  image->convertTo(wide, CV_16SC3);
  wide += noise;
  wide.convertTo(*image, CV_8UC3);
}

// A screen of `key` (BGR) lit from one side (brightness 35%..100%), an actor's
// shadow on it, and three objects: skin, mid grey, near black.
Scene ScreenScene(const cv::Vec3b& key) {
  Scene s;
  s.image.create(240, 320, CV_8UC3);
  for (int y = 0; y < s.image.rows; ++y) {
    for (int x = 0; x < s.image.cols; ++x) {
      const double light = 0.35 + 0.65 * x / (s.image.cols - 1.0);
      for (int c = 0; c < 3; ++c) {
        s.image.at<cv::Vec3b>(y, x)[c] = cv::saturate_cast<uint8_t>(key[c] * light);
      }
    }
  }
  // The shadow: half the light, same hue.
  cv::Mat shadow = s.image(cv::Rect(200, 150, 100, 60));
  shadow *= 0.5;
  s.truth = cv::Mat::zeros(s.image.size(), CV_8UC1);
  const struct {
    cv::Point centre;
    cv::Scalar colour;
  } objects[] = {{{70, 80}, {120, 150, 210}},  // skin
                 {{160, 120}, {128, 128, 128}},
                 {{250, 70}, {18, 16, 20}}};  // a black garment
  for (const auto& o : objects) {
    cv::circle(s.image, o.centre, 30, o.colour, cv::FILLED);
    cv::circle(s.truth, o.centre, 30, 255, cv::FILLED);
  }
  AddNoise(&s.image, 3.0, 7);
  return s;
}

// Black cloth with folds that catch light (grey 6..70, continuous as on the
// temple's cloth), a bright object with darker grooves (95..200).
Scene DarkScene() {
  Scene s;
  s.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(6, 6, 8));
  for (int x = 0; x < 90; ++x) {
    const int v = 6 + static_cast<int>(64 * std::abs(std::sin(x * 0.15)));
    cv::line(s.image, {x, 0}, {x, 239}, cv::Scalar(v, v, v + 4));
  }
  s.truth = cv::Mat::zeros(s.image.size(), CV_8UC1);
  const cv::Rect body(120, 40, 120, 160);
  s.image(body).setTo(cv::Scalar(150, 180, 200));
  for (int y = body.y + 10; y < body.br().y; y += 20) {
    s.image(cv::Rect(body.x, y, body.width, 3)).setTo(cv::Scalar(95, 105, 110));
  }
  s.truth(body).setTo(255);
  AddNoise(&s.image, 2.0, 11);
  return s;
}

TEST(ChromaKey, FindsObjectsOfEveryColourButTheKeyOnShadedScreens) {
  for (const bool green : {true, false}) {
    const Scene scene =
        ScreenScene(green ? cv::Vec3b(40, 190, 50) : cv::Vec3b(200, 90, 30));
    ChromaOptions options;
    options.key = green ? KeyColour::kGreen : KeyColour::kBlue;
    const cv::Mat raw = ChromaKeyMask(scene.image, options);
    const MaskScore score = CompareMasks(raw, scene.truth);
    EXPECT_GT(score.f1, 0.995) << (green ? "green" : "blue");
    // The other screen's key keeps all of this screen.
    options.key = green ? KeyColour::kBlue : KeyColour::kGreen;
    EXPECT_LT(CompareMasks(ChromaKeyMask(scene.image, options), scene.truth).f1, 0.5);
  }
}

TEST(DarkBackground, AutomaticThresholdKeepsTheClothFoldsOut) {
  const Scene scene = DarkScene();
  int threshold = 0;
  const cv::Mat raw = DarkBackgroundMask(scene.image, {}, &threshold);
  EXPECT_GT(threshold, 74);  // above the brightest fold
  EXPECT_LT(threshold, 95);  // below the object's grooves
  EXPECT_GT(CompareMasks(raw, scene.truth).f1, 0.999);
  // A naive fixed threshold takes the folds for the object.
  DarkOptions naive;
  naive.threshold = 25;
  EXPECT_LT(CompareMasks(DarkBackgroundMask(scene.image, naive), scene.truth).f1, 0.8);
}

TEST(KeyColourSegmenter, WorksWithoutBackgroundFramesAndCleansLikeTheOthers) {
  Scene scene = DarkScene();
  // Salt noise the morphology must remove.
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    scene.image.at<cv::Vec3b>(rng() % 240, 250 + rng() % 60) = cv::Vec3b(255, 255, 255);
  }
  SegmentOptions options;
  options.method = ParseMethod("dark");
  EXPECT_FALSE(MethodNeedsBackground(options.method));
  EXPECT_TRUE(MethodNeedsBackground(Method::kSpherical));
  const auto segmenter = MakeSegmenter({}, options);
  SegmentInfo info;
  const cv::Mat mask = segmenter->Segment(scene.image, &info);
  EXPECT_GT(CompareMasks(mask, scene.truth).f1, 0.995);
  EXPECT_EQ(CompareMasks(mask, scene.truth).false_positive, 0);
  EXPECT_TRUE(info.warning.empty()) << info.warning;
  EXPECT_GT(
      CompareMasks(segmenter->RawMask(scene.image, &info), scene.truth).false_positive,
      100);
  options.method = ParseMethod("chroma");
  const Scene screen = ScreenScene(cv::Vec3b(40, 190, 50));
  EXPECT_GT(
      CompareMasks(MakeSegmenter({}, options)->Segment(screen.image), screen.truth).f1,
      0.995);
  core::ExpectInputError([] { ParseMethod("greenscreen"); }, "chroma");
}

TEST(KeyColourSegmenter, SegmentsACaptureThatHasNoBackgroundFolder) {
  const core::TempDir dir;
  const Scene scene = DarkScene();
  for (const char* cam : {"a", "b"}) {
    core::WriteImage(dir.path() / "frames" / cam / "000000.png", scene.image);
  }
  capture::WriteCaptureJson(dir.path(), {"a", "b"}, 25, {});
  const capture::CaptureInfo capture = capture::OpenCapture(dir.path());
  SegmentCaptureOptions options;
  core::ExpectInputError([&] { SegmentCapture(capture, options, dir.path() / "out"); },
                         "--method chroma");
  options.segment.method = Method::kDark;
  const SegmentCaptureReport report =
      SegmentCapture(capture, options, dir.path() / "out");
  EXPECT_EQ(report.num_frames, 1);
  const cv::Mat mask = core::ReadGrayImage(MaskPath(dir.path() / "out", "b", 0));
  EXPECT_GT(CompareMasks(mask, scene.truth).f1, 0.995);
}

}  // namespace
}  // namespace studio4d::segment
