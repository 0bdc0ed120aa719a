// CameraLiveSource over in-process cameras on a real clock: frame sets of
// one instant each, in order; a lost camera ends the run naming it.
#include "studio4d/pipeline/live_cameras.h"

#include <gtest/gtest.h>

#include "studio4d/acquire/test_streams.h"
#include "studio4d/core/test_util.h"

namespace studio4d::pipeline {
namespace {

std::vector<std::unique_ptr<acquire::FrameStream>> Streams(
    int n, const acquire::testing::SyntheticStreamOptions& options) {
  std::vector<std::unique_ptr<acquire::FrameStream>> streams;
  for (int c = 0; c < n; ++c)
    streams.push_back(std::make_unique<acquire::testing::SyntheticStream>(options));
  return streams;
}

TEST(CameraLiveSourceTest, OffersOneInstantOfEveryCameraAtATime) {
  acquire::testing::SyntheticStreamOptions options;
  options.fps = 50;
  CameraLiveSource source(Streams(3, options), {"a", "b", "c"},
                          std::vector<std::array<double, 3>>(3, {1.0, 1.0, 1.0}), 50,
                          /*seconds=*/0.6);
  int sets = 0, last_index = -1;
  std::vector<std::vector<int>> offsets;  // per set: each camera's id - camera 0's
  source.Run(
      [&](const capture::FrameSet& set, LiveClock::time_point) {
        EXPECT_EQ(set.index, last_index + 1);
        last_index = set.index;
        EXPECT_EQ(set.num_missing(), 0);
        ++sets;
        // The ramp's value at (0, 0) is the frame id (mod 255).
        const int id0 = set.images[0].at<cv::Vec3b>(0, 0)[0];
        std::vector<int> offset;
        for (const cv::Mat& image : set.images) {
          EXPECT_EQ(image.type(), CV_8UC3);
          EXPECT_EQ(image.cols, 64);
          offset.push_back((image.at<cv::Vec3b>(0, 0)[0] - id0 + 255) % 255);
        }
        offsets.push_back(offset);
        return true;
      },
      nullptr);
  // 0.6 s at 50 fps is 30 instants; the first arrive once all cameras run.
  EXPECT_GE(sets, 15);
  EXPECT_LE(sets, 31);
  // The cameras count their frames from when each was started, so their ids
  // may differ by a constant; one instant in every set means that constant
  // never changes (a set mixed from two ticks would shift it by one).
  for (const std::vector<int>& offset : offsets) EXPECT_EQ(offset, offsets.front());
}

TEST(CameraLiveSourceTest, RawBayerCamerasAreOfferedAsTheirMosaics) {
  acquire::testing::SyntheticStreamOptions options;
  options.fps = 50;
  options.pixel_format = acquire::PixelFormat::kBayerRG8;
  CameraLiveSource source(Streams(2, options), {"a", "b"},
                          std::vector<std::array<double, 3>>(2, {1.5, 1.0, 1.2}), 50,
                          /*seconds=*/0.3, /*raw=*/true);
  int sets = 0;
  source.Run(
      [&](const capture::FrameSet& set, LiveClock::time_point) {
        ++sets;
        EXPECT_EQ(set.bayer, capture::Bayer::kRGGB);
        for (const cv::Mat& image : set.images) {
          // The payload as the camera sent it: no debayering, no gains.
          EXPECT_EQ(image.type(), CV_8UC1);
          EXPECT_EQ(image.size(), cv::Size(64, 48));
          if (image.type() != CV_8UC1 || image.size() != cv::Size(64, 48)) continue;
          std::vector<uint8_t> bytes(image.datastart, image.dataend);
          EXPECT_TRUE(acquire::testing::IsRamp(bytes, 64, 48, image.at<uint8_t>(0, 0)));
        }
        return true;
      },
      nullptr);
  EXPECT_GE(sets, 5);

  // A camera that is not a Bayer sensor cannot be read raw.
  acquire::testing::SyntheticStreamOptions mono = options;
  mono.pixel_format = acquire::PixelFormat::kMono8;
  auto streams = Streams(1, options);
  streams.push_back(std::make_unique<acquire::testing::SyntheticStream>(mono));
  core::ExpectInputError(
      [&] {
        CameraLiveSource(std::move(streams), {"a", "cam09"},
                         std::vector<std::array<double, 3>>(2, {1.0, 1.0, 1.0}), 50, 1,
                         true);
      },
      "camera cam09 delivers Mono8, not BayerRG8");
}

TEST(CameraLiveSourceTest, ALostCameraIsNamed) {
  acquire::testing::SyntheticStreamOptions options;
  options.fps = 50;
  auto streams = Streams(2, options);
  acquire::testing::SyntheticStreamOptions lost = options;
  lost.lost_after_id = 5;
  streams.push_back(std::make_unique<acquire::testing::SyntheticStream>(lost));
  CameraLiveSource source(std::move(streams), {"a", "b", "cam07"},
                          std::vector<std::array<double, 3>>(3, {1.0, 1.0, 1.0}), 50, 5);
  core::ExpectInputError(
      [&] {
        source.Run([](const capture::FrameSet&, LiveClock::time_point) { return true; },
                   nullptr);
      },
      "camera cam07 lost");
}

}  // namespace
}  // namespace studio4d::pipeline
