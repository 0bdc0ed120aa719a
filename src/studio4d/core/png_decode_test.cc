// The PNG fast path against OpenCV's decoder (libpng) on every filter, layout
// and chunk split libpng writes, and its refusals of what it leaves to libpng.
#include "studio4d/core/png_decode.h"

#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/core/file_io.h"

namespace studio4d::core {
namespace {

void Append(png_structp png, png_bytep data, size_t length) {
  static_cast<std::string*>(png_get_io_ptr(png))
      ->append(reinterpret_cast<char*>(data), length);
}

// A PNG written by libpng with one filter choice and IDAT chunks of at most
// `chunk` bytes; `image` is grey, BGR or BGRA (written as RGB(A)).
bool WritePng(const cv::Mat& image, int filters, size_t chunk, bool interlaced,
              std::string* out) {
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, out, Append, nullptr);
  const int colour = image.channels() == 1   ? PNG_COLOR_TYPE_GRAY
                     : image.channels() == 3 ? PNG_COLOR_TYPE_RGB
                                             : PNG_COLOR_TYPE_RGBA;
  png_set_IHDR(png, info, image.cols, image.rows, 8, colour,
               interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, filters);
  png_set_compression_buffer_size(png, chunk);
  png_write_info(png, info);
  if (image.channels() > 1) png_set_bgr(png);
  std::vector<png_bytep> rows(image.rows);
  for (int y = 0; y < image.rows; ++y) rows[y] = const_cast<png_bytep>(image.ptr(y));
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

cv::Mat Random(int rows, int cols, int channels, int seed) {
  cv::Mat m(rows, cols, CV_8UC(channels));
  cv::theRNG().state = static_cast<uint64_t>(seed);
  cv::randu(m, 0, 256);
  // Smooth parts too, where the predictors differ most from plain bytes.
  for (int y = 0; y < rows / 2; ++y) {
    for (int x = 0; x < cols * channels; ++x) m.ptr(y)[x] = static_cast<uchar>(x + 3 * y);
  }
  return m;
}

void ExpectSame(const cv::Mat& ours, const std::string& png) {
  const std::vector<uchar> buffer(png.begin(), png.end());
  const cv::Mat theirs = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(ours.type(), theirs.type());
  ASSERT_EQ(ours.size(), theirs.size());
  EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0);
}

TEST(PngDecode, EveryFilterLayoutAndChunkSplitDecodesAsLibpng) {
  const int filters[] = {PNG_FILTER_NONE, PNG_FILTER_SUB,   PNG_FILTER_UP,
                         PNG_FILTER_AVG,  PNG_FILTER_PAETH, PNG_ALL_FILTERS};
  const cv::Size sizes[] = {{1, 1}, {2, 3}, {7, 5}, {33, 17}};
  int seed = 1;
  for (int channels : {1, 3, 4}) {
    for (int f : filters) {
      for (const cv::Size& size : sizes) {
        for (size_t chunk : {size_t{8192}, size_t{64}}) {
          SCOPED_TRACE(::testing::Message() << channels << " channels, filters " << f
                                            << ", " << size << ", chunks of " << chunk);
          const cv::Mat image = Random(size.height, size.width, channels, seed++);
          std::string png;
          ASSERT_TRUE(WritePng(image, f, chunk, false, &png));
          cv::Mat ours;
          ASSERT_TRUE(DecodeCommonPng(png, &ours));
          ExpectSame(ours, png);
          EXPECT_EQ(cv::norm(ours, image, cv::NORM_INF), 0);
        }
      }
    }
  }
}

TEST(PngDecode, OpenCvsOwnPngsTakeTheFastPath) {
  for (int channels : {1, 3, 4}) {
    const cv::Mat image = Random(61, 97, channels, 40 + channels);
    std::vector<uchar> encoded;
    ASSERT_TRUE(cv::imencode(".png", image, encoded));
    const std::string png(encoded.begin(), encoded.end());
    cv::Mat ours;
    ASSERT_TRUE(DecodeCommonPng(png, &ours));
    EXPECT_EQ(cv::norm(ours, image, cv::NORM_INF), 0);
    // And DecodeImage, which takes this path first, gives the same.
    EXPECT_EQ(cv::norm(DecodeImage(png, "x.png"), image, cv::NORM_INF), 0);
  }
}

// PNGs put together by hand: chunks with their CRCs, rows as given.
std::string Chunk(const char* type, const std::string& body) {
  std::string c;
  const auto put32 = [&](uint32_t v) {
    for (int b = 0; b < 4; ++b) c.push_back(static_cast<char>(v >> (24 - 8 * b)));
  };
  put32(static_cast<uint32_t>(body.size()));
  const std::string typed = std::string(type, 4) + body;
  c += typed;
  put32(static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(typed.data()),
                                    static_cast<uInt>(typed.size()))));
  return c;
}

std::string Header(uint32_t w, uint32_t h, int depth, int colour) {
  std::string b;
  for (uint32_t v : {w, h}) {
    for (int k = 0; k < 4; ++k) b.push_back(static_cast<char>(v >> (24 - 8 * k)));
  }
  b += {static_cast<char>(depth), static_cast<char>(colour), 0, 0, 0};
  return Chunk("IHDR", b);
}

std::string Deflate(const std::string& raw) {
  uLongf n = compressBound(static_cast<uLong>(raw.size()));
  std::string z(n, '\0');
  compress(reinterpret_cast<Bytef*>(z.data()), &n,
           reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()));
  z.resize(n);
  return z;
}

const std::string kSignature("\x89PNG\r\n\x1a\n", 8);

// A 4x2 grey image: its rows with filter byte `filter` (0 leaves them plain).
std::string GreyRows(char filter) {
  return std::string(1, filter) + "\x10\x20\x30\x40" + std::string(1, '\0') +
         "\x50\x60\x70\x80";
}

TEST(PngDecode, HandMadeFilesAreDecodedOrLeftToLibpng) {
  const std::string header = Header(4, 2, 8, 0), end = Chunk("IEND", "");
  cv::Mat ours;
  // The plain file decodes.
  ASSERT_TRUE(DecodeCommonPng(
      kSignature + header + Chunk("IDAT", Deflate(GreyRows(0))) + end, &ours));
  EXPECT_EQ(ours.at<uchar>(1, 3), 0x80);
  // Ancillary chunks anywhere before IEND are skipped, even with a bad CRC.
  std::string text = Chunk("tEXt", std::string("Comment\0hello", 13));
  text[text.size() - 1] ^= 1;
  ASSERT_TRUE(DecodeCommonPng(
      kSignature + header + text + Chunk("IDAT", Deflate(GreyRows(0))) + text + end,
      &ours));

  const cv::Mat untouched(3, 3, CV_8UC1, cv::Scalar(7));
  const auto refused = [&](const std::string& png, const char* why) {
    SCOPED_TRACE(why);
    cv::Mat image = untouched.clone();
    EXPECT_FALSE(DecodeCommonPng(png, &image));
    EXPECT_EQ(image.size(), untouched.size());  // left as it was
  };
  const std::string z = Deflate(GreyRows(0));
  refused(kSignature + header + Chunk("IDAT", Deflate(GreyRows(5))) + end,
          "filter byte 5");
  refused(kSignature + header + Chunk("IDAT", z + "xx") + end, "data after the stream");
  refused(kSignature + header + Chunk("IDAT", z.substr(0, z.size() - 3)) + end,
          "short stream");
  refused(kSignature + header + Chunk("IDAT", Deflate(GreyRows(0) + "\x01")) + end,
          "a byte too many");
  refused(kSignature + header + Chunk("IDAT", z.substr(0, 5)) +
              Chunk("tEXt", std::string("a\0b", 3)) + Chunk("IDAT", z.substr(5)) + end,
          "IDATs split by another chunk");
  refused(
      kSignature + header + Chunk("tRNS", std::string(2, '\0')) + Chunk("IDAT", z) + end,
      "transparency");
  refused(
      kSignature + header + Chunk("PLTE", std::string(3, '\0')) + Chunk("IDAT", z) + end,
      "palette with grey");
  refused(kSignature + header + Chunk("XXXX", "") + Chunk("IDAT", z) + end,
          "unknown critical chunk");
  std::string bad_adler = z;  // the stream's own checksum, under a good CRC
  bad_adler.back() = static_cast<char>(bad_adler.back() ^ 1);
  refused(kSignature + header + Chunk("IDAT", bad_adler) + end, "zlib's Adler-32");
  refused(kSignature + header + Chunk("IDAT", z), "no IEND");
  refused(kSignature + header + end, "no IDAT");
  refused(kSignature + Header(4, 2, 16, 0) + Chunk("IDAT", z) + end, "16 bits");
  refused(kSignature + Header(4, 2, 8, 3) + Chunk("IDAT", z) + end, "palette");
  refused(kSignature + Header(2, 2, 8, 4) + Chunk("IDAT", z) + end, "grey and alpha");
  refused(kSignature + Header(0, 2, 8, 0) + Chunk("IDAT", z) + end, "zero width");
  refused(kSignature + Header(200000, 2, 8, 0) + Chunk("IDAT", z) + end, "too wide");
  std::string bad_crc = kSignature + header + Chunk("IDAT", z) + end;
  bad_crc[kSignature.size() + header.size() + 10] ^= 0x40;
  refused(bad_crc, "IDAT CRC");
  std::string interlaced;
  ASSERT_TRUE(WritePng(Random(9, 9, 3, 5), PNG_ALL_FILTERS, 8192, true, &interlaced));
  refused(interlaced, "interlaced");
  refused("not a png at all, not at all, not at all", "no signature");
}

}  // namespace
}  // namespace studio4d::core
