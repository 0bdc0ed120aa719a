// One frame's masks from all cameras: the same masks as each camera's own
// segmenter, safe from several threads at once, and errors that name the
// camera.
#include "studio4d/segment/frame_segmenter.h"

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/test_util.h"
#include "studio4d/segment/test_scene.h"

namespace studio4d::segment {
namespace {

struct ThreeCameras {
  std::vector<std::string> names = {"cam00", "cam01", "cam02"};
  std::vector<testing::Scene> scenes;
  std::vector<std::vector<cv::Mat>> backgrounds;
  std::vector<cv::Mat> frame;
  ThreeCameras() {
    for (int c = 0; c < 3; ++c) {
      testing::SceneOptions o;
      o.width = 160;
      o.height = 120;
      o.seed = 7 + c;
      scenes.push_back(testing::MakeScene(o));
      backgrounds.push_back(scenes.back().background);
      frame.push_back(scenes.back().frame);
    }
  }
};

int Differing(const cv::Mat& a, const cv::Mat& b) { return cv::countNonZero(a != b); }

TEST(FrameSegmenter, GivesEachCamerasOwnSegmentersMasks) {
  const ThreeCameras rig;
  const SegmentOptions options;
  const FrameSegmenter segmenter(rig.names, rig.backgrounds, options);
  const FrameMasks masks = segmenter.Segment(rig.frame);
  ASSERT_EQ(masks.masks.size(), 3u);
  double mean = 0;
  for (int c = 0; c < 3; ++c) {
    SegmentInfo info;
    const cv::Mat own =
        MakeSegmenter(rig.backgrounds[c], options)->Segment(rig.frame[c], &info);
    EXPECT_EQ(Differing(masks.masks[c], own), 0) << rig.names[c];
    EXPECT_DOUBLE_EQ(masks.infos[c].threshold, info.threshold);
    EXPECT_GT(cv::countNonZero(own), 0);
    mean += info.foreground_fraction / 3;
  }
  EXPECT_DOUBLE_EQ(masks.mean_foreground_fraction, mean);
  EXPECT_TRUE(masks.images.empty());
}

TEST(FrameSegmenter, PreparesEachImageFirst) {
  const ThreeCameras rig;
  std::vector<std::vector<cv::Mat>> halves(3);
  for (int c = 0; c < 3; ++c) {
    for (const cv::Mat& b : rig.backgrounds[c]) {
      cv::Mat half;
      cv::resize(b, half, cv::Size(80, 60), 0, 0, cv::INTER_AREA);
      halves[c].push_back(half);
    }
  }
  const FrameSegmenter segmenter(rig.names, halves, {});
  FrameSegmenter::Prepare prepare;
  prepare.whole = [](int, const cv::Mat& image) {
    cv::Mat half;
    cv::resize(image, half, cv::Size(80, 60), 0, 0, cv::INTER_AREA);
    return half;
  };
  const FrameMasks masks = segmenter.Segment(rig.frame, prepare);
  ASSERT_EQ(masks.images.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(masks.images[c].size(), cv::Size(80, 60));
    EXPECT_EQ(masks.masks[c].size(), cv::Size(80, 60));
  }
}

TEST(FrameSegmenter, PreparesOnlyTheSampleRowsAndTheRegionInParts) {
  // Two cameras shrunk to half size: whole, or in parts where each is
  // segmented within a region around its figure. In parts, only the
  // threshold's sample rows and the region are made, and the masks are the
  // same bit for bit.
  std::vector<std::string> names = {"cam00", "cam01"};
  std::vector<cv::Mat> frame;
  std::vector<std::vector<cv::Mat>> halves(2);
  const cv::Size half_size(800, 300);
  const auto shrink = [&](const cv::Mat& image) {
    cv::Mat half;
    cv::resize(image, half, half_size, 0, 0, cv::INTER_AREA);
    return half;
  };
  for (int c = 0; c < 2; ++c) {
    testing::SceneOptions o;
    o.width = 1600;  // wide, so that a region is a small part of it
    o.height = 600;
    o.seed = 11 + c;
    const testing::Scene scene = testing::MakeScene(o);
    for (const cv::Mat& b : scene.background) halves[c].push_back(shrink(b));
    frame.push_back(scene.frame);
  }
  const FrameSegmenter segmenter(names, halves, {});
  FrameSegmenter::Prepare whole;
  whole.whole = [&](int, const cv::Mat& image) { return shrink(image); };
  const FrameMasks first = segmenter.Segment(frame, whole);
  std::vector<cv::Rect> regions;
  for (int c = 0; c < 2; ++c) {
    const cv::Rect box = cv::boundingRect(first.masks[c]);
    ASSERT_FALSE(box.empty());
    regions.push_back(cv::Rect(box.x - 20, box.y - 20, box.width + 40, box.height + 40) &
                      cv::Rect(cv::Point(), half_size));
    ASSERT_LT(3 * regions[c].area(), half_size.area()) << "the figure fills the image";
  }
  const FrameMasks reference = segmenter.Segment(frame, whole, regions);

  std::vector<cv::Mat> made(2);
  for (cv::Mat& m : made) m = cv::Mat::zeros(half_size, CV_8UC1);
  std::vector<int> calls(2, 0);
  FrameSegmenter::Prepare parts = whole;
  parts.size = [&](int) { return half_size; };
  parts.fill = [&](int c, const cv::Mat& image, const cv::Rect& rect, int row_step,
                   cv::Mat* prepared) {
    ASSERT_EQ(prepared->size(), half_size);
    ASSERT_GE(row_step, 1);
    for (int y = rect.y; y < rect.br().y; y += row_step) {
      const cv::Rect row(rect.x, y, rect.width, 1);
      cv::Mat out = (*prepared)(row);
      cv::resize(image(cv::Rect(2 * row.x, 2 * row.y, 2 * row.width, 2)), out, row.size(),
                 0, 0, cv::INTER_AREA);
      made[c](row).setTo(255);
    }
    ++calls[c];
  };
  const FrameMasks masks = segmenter.Segment(frame, parts, regions);
  for (int c = 0; c < 2; ++c) {
    SCOPED_TRACE(names[c]);
    EXPECT_TRUE(masks.infos[c].within_region);
    EXPECT_DOUBLE_EQ(masks.infos[c].threshold, reference.infos[c].threshold);
    EXPECT_EQ(Differing(masks.masks[c], reference.masks[c]), 0);
    EXPECT_GT(cv::countNonZero(masks.masks[c]), 0);
    // What was made: the region and the sample rows (step / 2, then every
    // step-th), as in the whole image.
    const int step = SampleRowStep(half_size);
    cv::Mat expected = cv::Mat::zeros(half_size, CV_8UC1);
    expected(regions[c]).setTo(255);
    for (int y = step / 2; y < half_size.height; y += step) expected.row(y).setTo(255);
    EXPECT_EQ(Differing(made[c], expected), 0);
    EXPECT_EQ(calls[c], 2);  // the sample rows in one call, then the region
    EXPECT_EQ(cv::norm(masks.images[c](regions[c]), reference.images[c](regions[c]),
                       cv::NORM_INF),
              0);
  }
}

TEST(FrameSegmenter, FramesFromSeveralThreadsGiveTheSameMasks) {
  const ThreeCameras rig;
  const FrameSegmenter segmenter(rig.names, rig.backgrounds, {});
  const FrameMasks once = segmenter.Segment(rig.frame);
  std::vector<FrameMasks> many(16);
  tbb::parallel_for(0, 16, [&](int i) { many[i] = segmenter.Segment(rig.frame); });
  for (const FrameMasks& m : many) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(Differing(m.masks[c], once.masks[c]), 0);
  }
}

TEST(FrameSegmenter, ErrorsNameTheCamera) {
  const ThreeCameras rig;
  std::vector<std::vector<cv::Mat>> backgrounds = rig.backgrounds;
  backgrounds[1].clear();
  core::ExpectInputError([&] { FrameSegmenter(rig.names, backgrounds, {}); }, "cam01");
  const FrameSegmenter segmenter(rig.names, rig.backgrounds, {});
  std::vector<cv::Mat> frame = rig.frame;
  frame[2] = cv::Mat(50, 40, CV_8UC3, cv::Scalar::all(0));
  core::ExpectInputError([&] { segmenter.Segment(frame); }, "camera cam02");
  // The set it borrowed went back: the next frame is fine.
  EXPECT_EQ(segmenter.Segment(rig.frame).masks.size(), 3u);
}

}  // namespace
}  // namespace studio4d::segment
