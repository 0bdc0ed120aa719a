// File helpers: reads that name the file and the problem, atomic writes.
#include "studio4d/core/file_io.h"

#include <fcntl.h>
#include <png.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <system_error>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/durable_writes.h"
#include "studio4d/core/error.h"
#include "studio4d/core/png_decode.h"

namespace fs = std::filesystem;

namespace studio4d::core {

std::string ReadTextFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    ThrowInputError("{}: file not found; check the path", path.string());
  }
  if (fs::is_directory(path, ec)) {
    ThrowInputError("{}: is a folder, expected a file", path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in)
    ThrowInputError("{}: cannot open for reading; check its permissions", path.string());
  // Sized once and read in one call: a stream buffer's growth copies a
  // frame's PNGs several times over (a sixth of a run's set-up).
  std::string contents;
  const uintmax_t size = fs::file_size(path, ec);
  if (!ec) {
    contents.resize(size);
    in.read(contents.data(), static_cast<std::streamsize>(size));
    contents.resize(static_cast<size_t>(in.gcount()));
  }
  // Whatever the size did not cover (a file still growing, or one whose size
  // the file system does not know).
  std::ostringstream rest;
  rest << in.rdbuf();
  contents += rest.str();
  return contents;
}

namespace {

fs::path TemporaryPathFor(const fs::path& path) {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  // Keep the extension: OpenCV picks the image encoder from it.
  return path.parent_path() / fmt::format(".{}.tmp{:08x}{}", path.stem().string(),
                                          rng() & 0xffffffffu, path.extension().string());
}

// A failed write, for the user: a full disk says what to do (a resumed run
// keeps what was finished), anything else the system's reason.
[[noreturn]] void ThrowWriteError(const fs::path& path, int error) {
  if (error == ENOSPC || error == EDQUOT) {
    ThrowInputError("{}: cannot write: the disk is full; free some space and run again",
                    path.string());
  }
  ThrowInputError("{}: cannot write: {}", path.string(), std::strerror(error));
}

// fsync of a file or a folder: the bytes (or the rename) reach the disk
// before the next step, so a crash leaves either the old file or the whole
// new one. Returns 0 or the errno of a failed fsync: a file system that
// allocates late reports a full disk there, not at write().
int Sync(const fs::path& path, bool folder) {
  const int fd = ::open(path.c_str(), folder ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return 0;  // the rename still makes the file appear whole
  const int error = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return error;
}

// The crash-test hook: STUDIO4D_TEST_KILL_AT_WRITE=N kills the process with
// SIGKILL at its N-th atomic write, after the temporary is written and
// synced, before the rename: the worst moment for a crash.
thread_local int durable_scopes = 0;

void MaybeKillForTest() {
  static const long kill_at = [] {
    const char* value = std::getenv("STUDIO4D_TEST_KILL_AT_WRITE");
    return value ? std::strtol(value, nullptr, 10) : 0L;
  }();
  if (kill_at <= 0) return;
  static std::atomic<long> writes{0};
  if (++writes == kill_at) ::raise(SIGKILL);
}

}  // namespace

void WriteAtomically(const fs::path& path,
                     const std::function<void(const fs::path&)>& write) {
  std::error_code ec;
  if (path.has_parent_path()) {
    fs::create_directories(path.parent_path(), ec);
    if (ec) {
      ThrowInputError("{}: cannot create folder {}: {}", path.string(),
                      path.parent_path().string(), ec.message());
    }
  }
  const fs::path temporary = TemporaryPathFor(path);
  try {
    write(temporary);
  } catch (...) {
    fs::remove(temporary, ec);
    throw;
  }
  const bool durable = durable_scopes > 0;
  if (durable) {
    if (const int error = Sync(temporary, false); error != 0) {
      fs::remove(temporary, ec);
      ThrowWriteError(path, error);
    }
  }
  MaybeKillForTest();
  fs::rename(temporary, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    ThrowInputError("{}: cannot write: {}", path.string(), ec.message());
  }
  if (durable) Sync(path.has_parent_path() ? path.parent_path() : fs::path("."), true);
}

DurableWrites::DurableWrites() { ++durable_scopes; }
DurableWrites::~DurableWrites() { --durable_scopes; }

bool IsTemporaryPath(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.size() > 1 && name[0] == '.' && name.find(".tmp") != std::string::npos;
}

void WriteFileAtomic(const fs::path& path, const std::string& contents) {
  WriteAtomically(path, [&](const fs::path& temporary) {
    // POSIX calls rather than a stream: a failure keeps its errno, so a full
    // disk is named as such.
    const int fd =
        ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) ThrowWriteError(path, errno);
    size_t written = 0;
    while (written < contents.size()) {
      const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        const int error = errno;
        ::close(fd);
        ThrowWriteError(path, error);
      }
      written += static_cast<size_t>(n);
    }
    if (::close(fd) != 0) ThrowWriteError(path, errno);
  });
}

namespace {

// OpenCV decodes a truncated JPEG with only a warning (grey rows at the
// bottom), so check that the encoded stream is complete before decoding.
void CheckImageComplete(const std::string& source, const std::string& bytes) {
  auto starts = [&](std::initializer_list<unsigned char> magic) {
    if (bytes.size() < magic.size()) return false;
    size_t i = 0;
    for (unsigned char c : magic) {
      if (static_cast<unsigned char>(bytes[i++]) != c) return false;
    }
    return true;
  };
  if (starts({0xFF, 0xD8})) {  // JPEG: must end with the EOI marker FF D9
    size_t end = bytes.size();
    while (end > 2 && (bytes[end - 1] == '\0' || bytes[end - 1] == '\n')) --end;
    if (end < 4 || static_cast<unsigned char>(bytes[end - 2]) != 0xFF ||
        static_cast<unsigned char>(bytes[end - 1]) != 0xD9) {
      ThrowInputError("{}: truncated JPEG (no end-of-image marker); re-export the image",
                      source);
    }
  } else if (starts({0x89, 'P', 'N', 'G'})) {  // PNG: must contain the IEND chunk
    if (bytes.size() < 12 || bytes.compare(bytes.size() - 8, 4, "IEND") != 0) {
      ThrowInputError("{}: truncated PNG (no IEND chunk); re-export the image", source);
    }
  }
}

// libpng reports through callbacks: errors longjmp back into ReadPng with
// the message kept here; warnings (an odd colour profile) are not failures
// and are dropped, so neither reaches stderr.
struct PngSource {
  const std::string* bytes = nullptr;
  size_t offset = 0;
  char message[200] = {};
};

void PngRead(png_structp png, png_bytep out, size_t length) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (length > src->bytes->size() - src->offset) png_error(png, "unexpected end of file");
  std::memcpy(out, src->bytes->data() + src->offset, length);
  src->offset += length;
}

void PngError(png_structp png, png_const_charp message) {
  auto* src = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(src->message, sizeof(src->message), "%s", message);
  png_longjmp(png, 1);
}

void PngWarning(png_structp, png_const_charp) {}

// The setjmp lives here, apart from any C++ object with a destructor: a
// longjmp out of libpng lands on it, skipping the destructors of anything
// between, so `image` and the row pointers (the caller's) are only written
// through pointers. Returns false with src->message set on failure.
bool ReadPng(png_structp png, png_infop info, cv::Mat* image,
             std::vector<png_bytep>* rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, colour = 0, interlace = 0;
  png_get_IHDR(png, info, &width, &height, &bit_depth, &colour, &interlace, nullptr,
               nullptr);
  // What cv::IMREAD_UNCHANGED gives: palettes and low bit depths expanded,
  // transparency as alpha, grey with alpha as BGRA, colour as BGR(A), 16 bits kept.
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (colour == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  if (bit_depth == 16) png_set_swap(png);  // PNG is big-endian, cv::Mat native
  png_set_bgr(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const int depth = png_get_bit_depth(png, info);
  if ((channels != 1 && channels != 3 && channels != 4) || (depth != 8 && depth != 16)) {
    png_error(png, "unsupported channel layout");
  }
  if (static_cast<double>(width) * height * channels * (depth / 8) >
      kMaxDecodedImageBytes) {
    png_error(png, "image too large");
  }
  image->create(static_cast<int>(height), static_cast<int>(width),
                CV_MAKETYPE(depth == 16 ? CV_16U : CV_8U, channels));
  rows->resize(height);
  for (png_uint_32 r = 0; r < height; ++r) (*rows)[r] = image->ptr(static_cast<int>(r));
  png_read_image(png, rows->data());
  png_read_end(png, nullptr);
  return true;
}

cv::Mat DecodePng(const std::string& bytes, const std::string& source) {
  cv::Mat image;
  if (DecodeCommonPng(bytes, &image)) return image;
  PngSource src;
  src.bytes = &bytes;
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &src, PngError, PngWarning);
  if (png == nullptr) ThrowInputError("{}: cannot decode PNG (out of memory)", source);
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    ThrowInputError("{}: cannot decode PNG (out of memory)", source);
  }
  // Headers claiming more than the budget never get their rows allocated.
  png_set_user_limits(png, kMaxPngSide, kMaxPngSide);
  png_set_read_fn(png, &src, PngRead);
  std::vector<png_bytep> rows;
  const bool ok = ReadPng(png, info, &image, &rows);
  png_destroy_read_struct(&png, &info, nullptr);
  if (!ok) {
    ThrowInputError("{}: corrupt PNG ({}); re-export the image", source, src.message);
  }
  return image;
}

}  // namespace

cv::Mat DecodeImage(const std::string& bytes, const std::string& source) {
  if (bytes.empty()) ThrowInputError("{}: empty file, expected an image", source);
  CheckImageComplete(source, bytes);
  if (bytes.size() >= 8 &&
      png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0) {
    return DecodePng(bytes, source);
  }
  if (bytes.size() > static_cast<size_t>(std::numeric_limits<int>::max())) {
    ThrowInputError("{}: file too large for an image", source);
  }
  cv::Mat image;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8U,
                         const_cast<char*>(bytes.data()));
    image = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    ThrowInputError("{}: cannot decode image: {}", source, e.err);
  }
  if (image.empty()) {
    ThrowInputError("{}: not a readable image (corrupt or unsupported format)", source);
  }
  return image;
}

cv::Mat ReadColorImage(const fs::path& path) {
  cv::Mat image = DecodeImage(ReadTextFile(path), path.string());
  if (image.depth() != CV_8U) {
    ThrowInputError("{}: expected an 8-bit image, got depth {}", path.string(),
                    image.depth());
  }
  if (image.channels() == 3) return image;
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::Mat planes[] = {image, image, image};
    cv::merge(planes, 3, bgr);
    return bgr;
  }
  if (image.channels() == 4) {
    cv::Mat planes[4];
    cv::split(image, planes);
    cv::merge(planes, 3, bgr);
    return bgr;
  }
  ThrowInputError("{}: expected a colour image, got {} channels", path.string(),
                  image.channels());
}

cv::Mat ReadGrayImage(const fs::path& path) {
  cv::Mat image = DecodeImage(ReadTextFile(path), path.string());
  if (image.depth() != CV_8U || image.channels() != 1) {
    ThrowInputError(
        "{}: expected an 8-bit single-channel image, got {} channels of depth {}",
        path.string(), image.channels(), image.depth());
  }
  return image;
}

cv::Mat ReadImageAsGray(const fs::path& path) {
  cv::Mat image = DecodeImage(ReadTextFile(path), path.string());
  if (image.depth() != CV_8U) {
    ThrowInputError("{}: expected an 8-bit image, got depth {}", path.string(),
                    image.depth());
  }
  if (image.channels() == 1) return image;
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    ThrowInputError("{}: expected a grey or colour image, got {} channels", path.string(),
                    image.channels());
  }
  return gray;
}

void WriteImage(const fs::path& path, const cv::Mat& image) {
  S4D_CHECK(!image.empty(), "WriteImage({}): empty image", path.string());
  // Encoded in memory, then written as any file: cv::imwrite ignores a
  // failed fwrite on a full disk and reports success for a truncated PNG.
  std::vector<uchar> encoded;
  bool ok = false;
  try {
    ok = cv::imencode(path.extension().string(), image, encoded);
  } catch (const cv::Exception& e) {
    ThrowInputError("{}: cannot write image: {}", path.string(), e.what());
  }
  if (!ok) ThrowInputError("{}: cannot write image (unknown extension?)", path.string());
  WriteFileAtomic(path, std::string(encoded.begin(), encoded.end()));
}

}  // namespace studio4d::core
