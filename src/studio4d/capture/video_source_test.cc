// Tests of takes stored as videos: indexing, frame-by-frame reading forwards
// and backwards, fingerprints, and the errors that name the camera.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/capture/frame_source.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"

namespace fs = std::filesystem;

namespace studio4d::capture {
namespace {

using core::ExpectInputError;

// Frame f of camera c: a smooth gradient whose brightness says f and c (a
// codec keeps such images close).
cv::Mat Frame(int c, int f) {
  cv::Mat image(48, 64, CV_8UC3);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      image.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uint8_t>(30 + 35 * f),
                    static_cast<uint8_t>(2 * x + 40 * c), static_cast<uint8_t>(3 * y));
    }
  }
  return image;
}

// A capture of `cameras` cameras whose take is frames/<cam><ext>, each with
// `frames[c]` frames.
void MakeVideoCapture(const fs::path& root, const std::vector<int>& frames,
                      const std::string& ext) {
  std::vector<std::string> names;
  for (size_t c = 0; c < frames.size(); ++c) names.push_back(fmt::format("cam{:02d}", c));
  WriteCaptureJson(root, names, 25, BoardSpec{});
  for (size_t c = 0; c < frames.size(); ++c) {
    std::vector<fs::path> images;
    for (int f = 0; f < frames[c]; ++f) {
      images.push_back(root / "scratch" / names[c] / fmt::format("{:06d}.png", f));
      core::WriteImage(images.back(), Frame(static_cast<int>(c), f));
    }
    WriteVideo(root / "frames" / (names[c] + ext), images, 25);
    core::WriteImage(root / "background" / names[c] / "000000.png", Frame(c, 0));
  }
  fs::remove_all(root / "scratch");
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L1) / static_cast<double>(a.total() * a.channels());
}

TEST(VideoSource, ReadsEveryFrameForwardsAndBackwards) {
  for (const std::string ext : {".mp4", ".avi", ".mkv"}) {
    SCOPED_TRACE(ext);
    core::TempDir dir;
    MakeVideoCapture(dir.path(), {5, 5}, ext);
    const CaptureInfo info = OpenCapture(dir.path());
    ASSERT_EQ(info.frame_videos.size(), 2u);
    EXPECT_EQ(info.frame_indices, (std::vector<int>{0, 1, 2, 3, 4}));
    EXPECT_EQ(info.image_sizes[1], cv::Size(64, 48));
    const std::unique_ptr<FrameSource> source = OpenFrameSource(info, FrameKind::kTake);
    EXPECT_TRUE(source->sequential());
    for (int f : {0, 1, 3, 4, 2, 0}) {  // forwards, a skip, then back
      const FrameSet set = source->Read(f);
      ASSERT_EQ(set.num_missing(), 0) << set.MissingSummary(info.cameras);
      for (int c = 0; c < 2; ++c) {
        // Within codec loss of its own frame, far from its neighbours (35
        // levels apart in blue).
        EXPECT_LT(MeanAbsDiff(set.images[c], Frame(c, f)), 4.0) << "frame " << f;
        if (f > 0) {
          EXPECT_GT(MeanAbsDiff(set.images[c], Frame(c, f - 1)), 8.0);
        }
      }
    }
    const FrameSet beyond = source->Read(5);
    EXPECT_EQ(beyond.num_missing(), 2);
    EXPECT_NE(beyond.MissingSummary(info.cameras).find("cam00"), std::string::npos);
    // Fingerprints: per frame, stable, and they follow the file's bytes.
    EXPECT_EQ(source->Fingerprint(2),
              OpenFrameSource(info, FrameKind::kTake)->Fingerprint(2));
    EXPECT_NE(source->Fingerprint(2), source->Fingerprint(3));
    // The image readers say the take is a video.
    ExpectInputError([&] { ReadFrame(info, 0, 0); }, "stored as videos");
  }
}

TEST(VideoSource, NamesTheCameraThatLacksAFrameOrAVideo) {
  core::TempDir dir;
  MakeVideoCapture(dir.path() / "short", {4, 3}, ".mkv");
  ExpectInputError([&] { OpenCapture(dir.path() / "short"); },
                   "camera 'cam01' lacks frame 3");
  MakeVideoCapture(dir.path() / "missing", {3, 3}, ".mkv");
  fs::remove(dir.path() / "missing" / "frames" / "cam01.mkv");
  ExpectInputError([&] { OpenCapture(dir.path() / "missing"); },
                   "camera 'cam01' has no video frames/cam01.mp4");
  MakeVideoCapture(dir.path() / "broken", {3, 3}, ".mp4");
  core::WriteFileAtomic(dir.path() / "broken" / "frames" / "cam01.mp4", "not a video");
  ExpectInputError([&] { OpenCapture(dir.path() / "broken"); }, "cam01.mp4: cannot open");
}

}  // namespace
}  // namespace studio4d::capture
