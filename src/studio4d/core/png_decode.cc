// PNG fast path: chunk walk, one ISA-L inflate, row unfiltering.
#include "studio4d/core/png_decode.h"

#include <isa-l/crc.h>
#include <isa-l/igzip_lib.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "studio4d/core/file_io.h"
#include "studio4d/core/vector_clones.h"

namespace studio4d::core {
namespace {

// Scratch buffers larger than this are freed after the call rather than
// kept for the thread's next image.
constexpr size_t kKeptScratchBytes = size_t{64} << 20;

uint32_t Big32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) |
         uint32_t{p[3]};
}

// Per thread: a capture's frames are decoded one after another on each
// worker, and fresh buffers of a frame's size cost a page fault every 4 KiB.
// ISA-L's inflate state holds its decoding tables (85 KiB).
struct Scratch {
  std::unique_ptr<inflate_state> inflater = std::make_unique<inflate_state>();
  std::vector<unsigned char> zlib, rows, zeros;
};

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// Undoes one row's filter in place: `row` holds the filtered bytes, `up` the
// row above unfiltered (zeros above the first). kBpp is the bytes a pixel.
template <int kBpp>
bool Unfilter(int filter, unsigned char* row, const unsigned char* up, size_t n) {
  switch (filter) {
    case 0:
      return true;
    case 1:  // Sub
      for (size_t i = kBpp; i < n; ++i)
        row[i] = static_cast<unsigned char>(row[i] + row[i - kBpp]);
      return true;
    case 2:  // Up
      for (size_t i = 0; i < n; ++i) row[i] = static_cast<unsigned char>(row[i] + up[i]);
      return true;
    case 3:  // Average
      for (size_t i = 0; i < kBpp && i < n; ++i) {
        row[i] = static_cast<unsigned char>(row[i] + (up[i] >> 1));
      }
      for (size_t i = kBpp; i < n; ++i) {
        row[i] = static_cast<unsigned char>(row[i] + ((row[i - kBpp] + up[i]) >> 1));
      }
      return true;
    case 4:  // Paeth
      for (size_t i = 0; i < kBpp && i < n; ++i) {
        row[i] = static_cast<unsigned char>(row[i] + up[i]);
      }
      for (size_t i = kBpp; i < n; ++i) {
        const int a = row[i - kBpp], b = up[i], c = up[i - kBpp];
        const int pa = std::abs(b - c), pb = std::abs(a - c),
                  pc = std::abs(a + b - 2 * c);
        const int predicted = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
        row[i] = static_cast<unsigned char>(row[i] + predicted);
      }
      return true;
    default:
      return false;
  }
}

// Copies an unfiltered RGB(A) row out as OpenCV's BGR(A): the copy the row
// needs anyway, with the swap in it (GCC's AVX2 clone does it with byte
// shuffles), where a pass of its own swapped the bytes one by one.
template <int kBpp>
S4D_VECTOR_CLONES void CopySwappingRedBlue(const unsigned char* __restrict src,
                                           unsigned char* __restrict dst, size_t n) {
  for (size_t i = 0; i + kBpp <= n; i += kBpp) {
    dst[i] = src[i + 2];
    dst[i + 1] = src[i + 1];
    dst[i + 2] = src[i];
    if constexpr (kBpp == 4) dst[i + 3] = src[i + 3];
  }
}

template <int kBpp>
bool UnfilterAll(unsigned char* rows, const unsigned char* zeros, int height,
                 size_t stride, cv::Mat* out) {
  const unsigned char* up = zeros;
  for (int y = 0; y < height; ++y) {
    unsigned char* row = rows + static_cast<size_t>(y) * (stride + 1);
    const int filter = row[0];
    ++row;
    // Unfiltered in the row buffer, in the file's RGB(A) order (the next
    // row's filter reads this one), then copied out as BGR(A).
    if (!Unfilter<kBpp>(filter, row, up, stride)) return false;
    if constexpr (kBpp > 1) {
      CopySwappingRedBlue<kBpp>(row, out->ptr(y), stride);
    } else {
      std::memcpy(out->ptr(y), row, stride);
    }
    up = row;
  }
  return true;
}

void Release(std::vector<unsigned char>* buffer) {
  if (buffer->capacity() > kKeptScratchBytes) std::vector<unsigned char>().swap(*buffer);
}

}  // namespace

bool DecodeCommonPng(const std::string& bytes, cv::Mat* image) {
  static constexpr unsigned char kSignature[8] = {0x89, 'P',  'N',  'G',
                                                  '\r', '\n', 0x1a, '\n'};
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t size = bytes.size();
  if (size < 8 + 25 || std::memcmp(data, kSignature, 8) != 0) return false;

  // The chunks: IHDR first, the IDATs in one run, IEND last. CRCs of the
  // critical chunks are checked; ancillary ones are skipped (libpng drops
  // those whose CRC fails).
  uint32_t width = 0, height = 0;
  int channels = 0;
  const unsigned char* single_idat = nullptr;
  size_t idat_bytes = 0, idat_chunks = 0;
  bool idat_done = false, ended = false;
  Scratch& scratch = ThreadScratch();
  scratch.zlib.clear();
  for (size_t p = 8; p + 12 <= size && !ended;) {
    const uint32_t length = Big32(data + p);
    if (length > size - p - 12) return false;
    const unsigned char* type = data + p + 4;
    const unsigned char* body = data + p + 8;
    const bool critical = (type[0] & 0x20) == 0;
    // crc32_gzip_refl from 0 is PNG's (and zlib's) CRC-32.
    if (critical && crc32_gzip_refl(0, type, length + 4) != Big32(body + length)) {
      return false;
    }
    const bool is_idat = std::memcmp(type, "IDAT", 4) == 0;
    if (p == 8) {
      if (std::memcmp(type, "IHDR", 4) != 0 || length != 13) return false;
      width = Big32(body);
      height = Big32(body + 4);
      const int depth = body[8], colour = body[9];
      if (depth != 8 || body[10] != 0 || body[11] != 0 || body[12] != 0) return false;
      channels = colour == 0 ? 1 : colour == 2 ? 3 : colour == 6 ? 4 : 0;
      // Beyond DecodeImage's limits: libpng refuses it, with its message.
      if (channels == 0 || width == 0 || height == 0 || width > kMaxPngSide ||
          height > kMaxPngSide ||
          static_cast<double>(width) * height * channels > kMaxDecodedImageBytes) {
        return false;
      }
    } else if (is_idat) {
      if (idat_done) return false;  // IDATs split by another chunk
      if (idat_chunks == 1) {
        scratch.zlib.assign(single_idat, single_idat + idat_bytes);
      }
      if (idat_chunks == 0) {
        single_idat = body;
      } else {
        scratch.zlib.insert(scratch.zlib.end(), body, body + length);
      }
      idat_bytes += length;
      ++idat_chunks;
    } else {
      if (idat_chunks > 0) idat_done = true;
      if (std::memcmp(type, "IEND", 4) == 0) {
        ended = true;
      } else if (std::memcmp(type, "tRNS", 4) == 0) {
        return false;  // transparency becomes alpha: libpng's path
      } else if (std::memcmp(type, "PLTE", 4) == 0) {
        if (channels == 1) return false;  // not allowed with grey
      } else if (critical) {
        return false;
      }
    }
    p += 12 + static_cast<size_t>(length);
  }
  if (!ended || idat_chunks == 0) return false;

  // One inflate into every row with its filter byte; the whole stream must
  // be used and give exactly that many bytes.
  const size_t stride = static_cast<size_t>(width) * channels;
  const size_t inflated = (stride + 1) * height;
  scratch.rows.resize(inflated);
  scratch.zeros.assign(stride, 0);
  const unsigned char* in = idat_chunks == 1 ? single_idat : scratch.zlib.data();
  // ISA-L's lengths are 32-bit; DecodeImage's limits keep a frame far below.
  if (idat_bytes > UINT32_MAX || inflated > UINT32_MAX) return false;
  // ISAL_ZLIB: the zlib header parsed and the Adler-32 of the output checked.
  inflate_state& state = *scratch.inflater;
  isal_inflate_init(&state);
  state.crc_flag = ISAL_ZLIB;
  state.next_in = const_cast<unsigned char*>(in);
  state.avail_in = static_cast<uint32_t>(idat_bytes);
  state.next_out = scratch.rows.data();
  state.avail_out = static_cast<uint32_t>(inflated);
  const int result = isal_inflate_stateless(&state);
  bool ok = result == ISAL_DECOMP_OK && state.block_state == ISAL_BLOCK_FINISH &&
            state.avail_in == 0 && state.total_out == inflated;
  if (ok) {
    cv::Mat out(static_cast<int>(height), static_cast<int>(width), CV_8UC(channels));
    const int h = static_cast<int>(height);
    ok = channels == 1
             ? UnfilterAll<1>(scratch.rows.data(), scratch.zeros.data(), h, stride, &out)
         : channels == 3
             ? UnfilterAll<3>(scratch.rows.data(), scratch.zeros.data(), h, stride, &out)
             : UnfilterAll<4>(scratch.rows.data(), scratch.zeros.data(), h, stride, &out);
    if (ok) *image = out;
  }
  Release(&scratch.zlib);
  Release(&scratch.rows);
  return ok;
}

}  // namespace studio4d::core
