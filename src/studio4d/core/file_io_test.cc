// Tests of the file helpers: atomic writes and image reads that refuse bad files.
#include "studio4d/core/file_io.h"

#include <zlib.h>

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

// libpng's own handler prints "libpng error: ..." on stderr before OpenCV
// returns an empty image; the decoder here must say it once, in the error.
TEST(FileIo, CorruptPngIsOneErrorAndNothingOnStderr) {
  const TempDir dir;
  cv::Mat image(64, 64, CV_8UC3);
  cv::randu(image, 0, 255);
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", image, png));
  // Flip a byte inside the IDAT data: a CRC error (a bad filter value, a
  // broken deflate stream: the same path).
  const std::string bytes(png.begin(), png.end());
  const size_t idat = bytes.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  std::string corrupt = bytes;
  corrupt[idat + 40] = static_cast<char>(corrupt[idat + 40] ^ 0x5a);
  const fs::path path = dir.path() / "corrupt.png";
  WriteFileAtomic(path, corrupt);
  ::testing::internal::CaptureStderr();
  ExpectInputError([&] { ReadColorImage(path); }, "corrupt.png: corrupt PNG");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

TEST(FileIo, PngsOfEveryLayoutDecodeAsOpenCvDoes) {
  const TempDir dir;
  cv::Mat grey(20, 30, CV_8UC1), bgr(20, 30, CV_8UC3), bgra(20, 30, CV_8UC4),
      deep(20, 30, CV_16UC1);
  cv::randu(grey, 0, 255);
  cv::randu(bgr, 0, 255);
  cv::randu(bgra, 0, 255);
  cv::randu(deep, 0, 65535);
  for (const cv::Mat& m : {grey, bgr, bgra, deep}) {
    std::vector<uchar> png;
    ASSERT_TRUE(cv::imencode(".png", m, png));
    const std::string bytes(png.begin(), png.end());
    const cv::Mat ours = DecodeImage(bytes, "test.png");
    const cv::Mat theirs = cv::imdecode(png, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(ours.type(), theirs.type());
    ASSERT_EQ(ours.size(), theirs.size());
    EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0);
  }
  // A header that claims 100000 x 100000 pixels is refused before allocating.
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", grey, png));
  std::string huge(png.begin(), png.end());
  const auto put32 = [&](size_t at, uint32_t v) {
    for (int b = 0; b < 4; ++b) huge[at + b] = static_cast<char>(v >> (24 - 8 * b));
  };
  put32(16, 100000);  // IHDR width, height, then the chunk's CRC after 13 bytes
  put32(20, 100000);
  put32(29, static_cast<uint32_t>(
                crc32(0, reinterpret_cast<const Bytef*>(huge.data() + 12), 17)));
  ExpectInputError([&] { DecodeImage(huge, "huge.png"); }, "huge.png: corrupt PNG");
}

}  // namespace
}  // namespace studio4d::core
