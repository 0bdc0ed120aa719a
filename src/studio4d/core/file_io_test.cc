// Tests of the file helpers: atomic writes and image reads that refuse bad files.
#include "studio4d/core/file_io.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/test_util.h"

namespace fs = std::filesystem;

namespace studio4d::core {
namespace {

TEST(FileIo, AtomicWriteLeavesNothingWhenTheWriterFails) {
  const TempDir dir;
  const fs::path target = dir.path() / "out.txt";
  WriteFileAtomic(target, "first");
  EXPECT_THROW(WriteAtomically(target,
                               [](const fs::path& tmp) {
                                 WriteFileAtomic(tmp, "half");
                                 throw InputError("boom");
                               }),
               InputError);
  EXPECT_EQ(ReadTextFile(target), "first");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);  // no temporary left behind
}

TEST(FileIo, MissingFileNamesThePath) {
  ExpectInputError([] { ReadTextFile("/nonexistent/x.json"); }, "/nonexistent/x.json");
}

TEST(FileIo, ImagesRoundTripAndBadImagesAreRefused) {
  const TempDir dir;
  cv::Mat image(40, 60, CV_8UC3, cv::Scalar(10, 200, 30));
  for (const char* ext : {".png", ".jpg", ".ppm"}) {
    const fs::path path = dir.path() / (std::string("img") + ext);
    WriteImage(path, image);
    const cv::Mat back = ReadColorImage(path);
    EXPECT_EQ(back.size(), image.size());
    EXPECT_EQ(back.type(), CV_8UC3);
    const std::string bytes = ReadTextFile(path);
    // Truncated to half.
    const fs::path truncated = dir.path() / (std::string("trunc") + ext);
    WriteFileAtomic(truncated, bytes.substr(0, bytes.size() / 2));
    ExpectInputError([&] { ReadColorImage(truncated); }, truncated.string());
  }
  const fs::path garbage = dir.path() / "garbage.png";
  WriteFileAtomic(garbage, "this is not an image at all");
  ExpectInputError([&] { ReadColorImage(garbage); }, "garbage.png");
  const fs::path empty = dir.path() / "empty.png";
  WriteFileAtomic(empty, "");
  ExpectInputError([&] { ReadGrayImage(empty); }, "empty");
  // A colour image is not a mask.
  ExpectInputError([&] { ReadGrayImage(dir.path() / "img.png"); }, "single-channel");
}

}  // namespace
}  // namespace studio4d::core
