// The three methods behind Segmenter on painted scenes, the mask metrics, and
// bad input (wrong sizes, no background, all-foreground and empty frames).
#include "studio4d/segment/segmenter.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/test_util.h"
#include "studio4d/segment/mask_metrics.h"
#include "studio4d/segment/test_scene.h"

namespace studio4d::segment {
namespace {

double F1Of(Method method, const testing::Scene& scene) {
  SegmentOptions options;
  options.method = method;
  auto segmenter = MakeSegmenter(scene.background, options);
  return CompareMasks(segmenter->Segment(scene.frame), scene.truth).f1;
}

TEST(Segmenter, MethodNamesRoundTrip) {
  for (Method m : {Method::kSpherical, Method::kRgb, Method::kMog2}) {
    EXPECT_EQ(ParseMethod(MethodName(m)), m);
  }
  core::ExpectInputError([] { ParseMethod("grabcut"); }, "use spherical, rgb or mog2");
}

TEST(Segmenter, PaintedSceneSphericalBeatsTheBaselines) {
  double spherical = 0, rgb = 0, mog2 = 0;
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    testing::SceneOptions so;
    so.seed = seed;
    const testing::Scene scene = testing::MakeScene(so);
    spherical += F1Of(Method::kSpherical, scene) / 3;
    rgb += F1Of(Method::kRgb, scene) / 3;
    mog2 += F1Of(Method::kMog2, scene) / 3;
  }
  RecordProperty("f1_spherical", std::to_string(spherical));
  RecordProperty("f1_rgb", std::to_string(rgb));
  RecordProperty("f1_mog2", std::to_string(mog2));
  std::printf("painted scene F1: spherical %.4f rgb %.4f mog2 %.4f\n", spherical, rgb,
              mog2);
  EXPECT_GE(spherical, 0.98);
  EXPECT_GT(spherical, rgb);
  EXPECT_GT(spherical, mog2);
}

TEST(Segmenter, EveryMethodRefusesFramesOfAnotherSize) {
  const testing::Scene scene = testing::MakeScene({});
  const cv::Mat small(10, 10, CV_8UC3, cv::Scalar::all(0));
  for (Method m : {Method::kSpherical, Method::kRgb, Method::kMog2}) {
    SegmentOptions options;
    options.method = m;
    auto segmenter = MakeSegmenter(scene.background, options);
    core::ExpectInputError([&] { segmenter->Segment(small); },
                           "frame is 10x10 but the background of its camera is 320x240");
    core::ExpectInputError([&] { segmenter->Segment(cv::Mat()); }, "frame is empty");
    core::ExpectInputError([&] { MakeSegmenter({}, options); }, "no background frames");
  }
}

TEST(Segmenter, AnUnchangedFrameHasNoForeground) {
  const testing::Scene scene = testing::MakeScene({});
  for (Method m : {Method::kSpherical, Method::kRgb, Method::kMog2}) {
    SegmentOptions options;
    options.method = m;
    auto segmenter = MakeSegmenter(scene.background, options);
    SegmentInfo info;
    const cv::Mat mask = segmenter->Segment(scene.background[1], &info);
    EXPECT_EQ(cv::countNonZero(mask), 0) << MethodName(m);
    EXPECT_TRUE(info.foreground_box.empty()) << MethodName(m);
    EXPECT_TRUE(info.warning.empty()) << info.warning;
  }
}

TEST(Segmenter, AllForegroundFrameWarnsAndIsAllForeground) {
  const testing::Scene scene = testing::MakeScene({});
  // Someone stands in front of the lens: a skin-coloured frame.
  const cv::Mat frame(scene.frame.size(), CV_8UC3, cv::Scalar(120, 150, 205));
  for (Method m : {Method::kSpherical, Method::kRgb, Method::kMog2}) {
    SegmentOptions options;
    options.method = m;
    auto segmenter = MakeSegmenter(scene.background, options);
    SegmentInfo info;
    const cv::Mat mask = segmenter->Segment(frame, &info);
    EXPECT_GT(cv::countNonZero(mask), 0.99 * mask.total()) << MethodName(m);
    EXPECT_FALSE(info.warning.empty()) << MethodName(m);
  }
}

TEST(Segmenter, UniformFramesAreDefined) {
  // A flat background and a flat frame: zero difference everywhere, or a
  // uniform change; neither may crash or divide by zero.
  const std::vector<cv::Mat> background = {
      cv::Mat(40, 50, CV_8UC3, cv::Scalar(50, 160, 60))};
  SegmentOptions options;
  auto segmenter = MakeSegmenter(background, options);
  EXPECT_EQ(cv::countNonZero(segmenter->Segment(background[0])), 0);
  const cv::Mat black(40, 50, CV_8UC3, cv::Scalar::all(0));
  SegmentInfo info;
  const cv::Mat mask = segmenter->Segment(black, &info);
  EXPECT_EQ(mask.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(mask), 40 * 50);  // the lights went out: everything changed
  EXPECT_FALSE(info.warning.empty());
}

// A figure in a wide image: the studio scene at half the cameras' size.
testing::Scene HalfSizeScene() {
  testing::SceneOptions so;
  so.width = 812;
  so.height = 618;
  return testing::MakeScene(so);
}

// The region a tracked silhouette's box gives: 30 pixels around it.
cv::Rect RegionAround(const cv::Rect& box, const cv::Mat& image) {
  return cv::Rect(box.x - 30, box.y - 30, box.width + 60, box.height + 60) &
         cv::Rect(0, 0, image.cols, image.rows);
}

// A 100x100 region in a top corner of `image` away from `box`.
cv::Rect AwayFrom(const cv::Rect& box, const cv::Mat& image) {
  return box.x > image.cols / 2 ? cv::Rect(4, 4, 100, 100)
                                : cv::Rect(image.cols - 104, 4, 100, 100);
}

TEST(Segmenter, WithinARegionIsTheWholeImagesMaskThere) {
  // A figure in a wide image: segmented within a region around its
  // silhouette, the mask is the whole image's (the threshold from every
  // 8th row is the whole image's statistic to a level or two) and nothing
  // outside; a region that cuts the figure grows, or gives way to the whole
  // image.
  const testing::Scene scene = HalfSizeScene();
  auto segmenter = MakeSegmenter(scene.background, SegmentOptions());
  SegmentInfo whole_info;
  const cv::Mat whole = segmenter->Segment(scene.frame, &whole_info);
  const cv::Rect box = cv::boundingRect(whole);
  ASSERT_FALSE(box.empty());
  EXPECT_EQ(whole_info.foreground_box, box);
  const cv::Rect region = RegionAround(box, scene.frame);
  ASSERT_LT(2 * region.area(), static_cast<int>(scene.frame.total()));
  SegmentInfo info;
  const cv::Mat within = segmenter->SegmentWithin(scene.frame, region, 8, &info);
  EXPECT_TRUE(info.within_region);
  EXPECT_FALSE(info.region_overflow);
  EXPECT_NEAR(info.threshold, whole_info.threshold, 0.1 * whole_info.threshold);
  cv::Mat outside = within.clone();
  outside(region).setTo(0);
  EXPECT_EQ(cv::countNonZero(outside), 0);
  EXPECT_EQ(info.foreground_box, cv::boundingRect(within));
  const MaskScore agreement = CompareMasks(within, whole);
  std::printf(
      "within a region: threshold %.0f (whole image %.0f), F1 against the whole "
      "image's mask %.5f\n",
      info.threshold, whole_info.threshold, agreement.f1);
  EXPECT_GE(agreement.f1, 0.999);
  EXPECT_NEAR(CompareMasks(within, scene.truth).f1, CompareMasks(whole, scene.truth).f1,
              0.002);

  // The figure's top half only: it reaches the region's lower edge, and the
  // region grows there once.
  const cv::Rect half(region.x, region.y, region.width, region.height / 2);
  const cv::Mat grown = segmenter->SegmentWithin(scene.frame, half, 8, &info);
  EXPECT_TRUE(info.region_overflow);
  EXPECT_TRUE(info.within_region);
  EXPECT_GE(CompareMasks(grown, whole).f1, 0.999);
  EXPECT_EQ(info.foreground_box, cv::boundingRect(grown));
  // A tenth of it: the figure goes on beyond the region widened by its own
  // size, where the sample rows find it: the whole image.
  const cv::Rect tenth(region.x, region.y, region.width, region.height / 10);
  const cv::Mat fallback = segmenter->SegmentWithin(scene.frame, tenth, 8, &info);
  EXPECT_TRUE(info.foreground_outside_region);
  EXPECT_FALSE(info.within_region);
  EXPECT_EQ(cv::countNonZero(fallback != whole), 0);
  EXPECT_EQ(info.foreground_box, box);
  // A region away from the figure (someone who entered elsewhere): the
  // sample rows find it outside, and the image is segmented whole.
  const cv::Rect away = AwayFrom(box, scene.frame);
  ASSERT_TRUE((away & box).empty());
  const cv::Mat found = segmenter->SegmentWithin(scene.frame, away, 8, &info);
  EXPECT_TRUE(info.foreground_outside_region);
  EXPECT_FALSE(info.within_region);
  EXPECT_EQ(cv::countNonZero(found != whole), 0);
  // Around the figure, nothing outside.
  segmenter->SegmentWithin(scene.frame, region, 8, &info);
  EXPECT_FALSE(info.foreground_outside_region);
  // Most of the image: segmented whole.
  segmenter->SegmentWithin(scene.frame, cv::Rect(0, 0, 800, 600), 8, &info);
  EXPECT_FALSE(info.within_region);
  EXPECT_FALSE(info.region_overflow);
}

TEST(Segmenter, WithinARegionTakesBackOnlyMasksNobodyHoldsAndLeavesNothingBehind) {
  // SegmentWithin takes its masks back once nobody else holds them: a mask
  // taken again is 0 outside its new region, and one still held stays as it
  // was, however many masks are made meanwhile.
  const testing::Scene scene = HalfSizeScene();
  auto segmenter = MakeSegmenter(scene.background, SegmentOptions());
  const cv::Rect box = cv::boundingRect(segmenter->Segment(scene.frame));
  ASSERT_FALSE(box.empty());
  const cv::Rect region = RegionAround(box, scene.frame);
  // The empty studio, segmented within a region away from the figure.
  const cv::Mat& empty = scene.background[0];
  const cv::Rect away = AwayFrom(box, scene.frame);
  ASSERT_TRUE((away & region).empty());
  const auto zero_outside = [](const cv::Mat& mask, const cv::Rect& r) {
    cv::Mat outside = mask.clone();
    outside(r).setTo(0);
    return cv::countNonZero(outside) == 0;
  };
  SegmentInfo info;
  cv::Mat held = segmenter->SegmentWithin(scene.frame, region, 8, &info);
  ASSERT_TRUE(info.within_region);
  const cv::Mat copy = held.clone();
  ASSERT_GT(cv::countNonZero(copy), 0);
  for (int i = 0; i < 10; ++i) {
    std::vector<cv::Mat> masks(i % 3 + 1);  // some held a while, as frames in flight
    for (cv::Mat& m : masks) {
      m = segmenter->SegmentWithin(empty, away, 8, &info);
      ASSERT_TRUE(info.within_region);
      EXPECT_TRUE(zero_outside(m, away)) << "round " << i;
    }
  }
  EXPECT_EQ(cv::countNonZero(held != copy), 0);
  // Let go: the figure's mask is taken again and cleared outside `away`.
  held.release();
  for (int i = 0; i < 10; ++i) {
    const cv::Mat m = segmenter->SegmentWithin(empty, away, 8, &info);
    EXPECT_TRUE(zero_outside(m, away)) << "round " << i;
  }
  // And the figure again, within its region: the first mask to the pixel.
  const cv::Mat again = segmenter->SegmentWithin(scene.frame, region, 8, &info);
  EXPECT_EQ(cv::countNonZero(again != copy), 0);
}

TEST(Segmenter, SampleRowStepKeeps32kPixelsSpreadOverTheImage) {
  // Half-size studio images: 41 rows needed, every 15th gives 41.
  EXPECT_EQ(SampleRowStep(cv::Size(812, 618)), 15);
  // Full size: 21 rows would do, but no step is above 16.
  EXPECT_EQ(SampleRowStep(cv::Size(1624, 1236)), 16);
  // Small images need most of their rows; tiny ones all.
  EXPECT_EQ(SampleRowStep(cv::Size(320, 240)), 2);
  EXPECT_EQ(SampleRowStep(cv::Size(160, 120)), 1);
  EXPECT_EQ(SampleRowStep(cv::Size(0, 0)), 1);
  for (const cv::Size size :
       {cv::Size(812, 618), cv::Size(320, 240), cv::Size(640, 480)}) {
    const int step = SampleRowStep(size);
    const int rows = (size.height - step / 2 + step - 1) / step;
    EXPECT_GE(static_cast<int64_t>(rows) * size.width, 32768) << size;
  }
}

TEST(MaskMetrics, CountsAndRatios) {
  cv::Mat mask = cv::Mat::zeros(10, 10, CV_8U), truth = cv::Mat::zeros(10, 10, CV_8U);
  mask(cv::Rect(0, 0, 5, 4)).setTo(255);   // 20 px
  truth(cv::Rect(0, 0, 5, 2)).setTo(1);    // 10 px, inside
  truth(cv::Rect(9, 9, 1, 1)).setTo(255);  // 1 px, missed
  const MaskScore s = CompareMasks(mask, truth);
  EXPECT_EQ(s.true_positive, 10);
  EXPECT_EQ(s.false_positive, 10);
  EXPECT_EQ(s.false_negative, 1);
  EXPECT_EQ(s.true_negative, 79);
  EXPECT_DOUBLE_EQ(s.precision, 0.5);
  EXPECT_DOUBLE_EQ(s.recall, 10.0 / 11);
  EXPECT_DOUBLE_EQ(s.f1, 20.0 / 31);
  EXPECT_DOUBLE_EQ(s.iou, 10.0 / 21);
  const MaskScore empty =
      CompareMasks(cv::Mat::zeros(3, 3, CV_8U), cv::Mat::zeros(3, 3, CV_8U));
  EXPECT_EQ(empty.f1, 1.0);
  core::ExpectInputError([&] { CompareMasks(mask, cv::Mat::zeros(3, 3, CV_8U)); },
                         "mask is 10x10 but the true mask is 3x3");
}

}  // namespace
}  // namespace studio4d::segment
