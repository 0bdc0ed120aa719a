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
  const FrameMasks masks = segmenter.Segment(rig.frame, [](int, const cv::Mat& image) {
    cv::Mat half;
    cv::resize(image, half, cv::Size(80, 60), 0, 0, cv::INTER_AREA);
    return half;
  });
  ASSERT_EQ(masks.images.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(masks.images[c].size(), cv::Size(80, 60));
    EXPECT_EQ(masks.masks[c].size(), cv::Size(80, 60));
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
