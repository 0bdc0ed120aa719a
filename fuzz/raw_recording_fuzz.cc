// A raw recording (acquire::ReadCameraFrames, then ReadPayload of every
// complete frame) with one of its two files replaced by arbitrary bytes:
// the first input byte picks which (even: the index cam00.idx, odd: the
// frames cam00.raw), the rest is that file; the other is a fixed recording
// of three 16x8 frames.
#include <fstream>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "studio4d/acquire/raw_format.h"
#include "studio4d/core/file_io.h"

namespace {

using namespace studio4d;
namespace fs = std::filesystem;

// The fixed recording's two files, as RawWriter writes them.
struct Recording {
  std::string index, raw;
};

const Recording& Fixed() {
  static const Recording recording = [] {
    const fs::path dir = fuzz::WorkDir() / "recording-fixed";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const acquire::StreamFormat format{16, 8, acquire::PixelFormat::kBayerRG8};
    {
      acquire::RawWriter writer(dir, "cam00", format);
      std::vector<uint8_t> payload(format.payload_bytes());
      for (uint64_t id = 1; id <= 3; ++id) {
        for (size_t i = 0; i < payload.size(); ++i)
          payload[i] = static_cast<uint8_t>(i + id);
        acquire::FrameMeta meta;
        meta.frame_id = id;
        meta.host_time_ns = 40'000'000 * id;
        writer.Append(meta, payload.data(), payload.size());
      }
    }
    return Recording{core::ReadTextFile(acquire::IndexPath(dir, "cam00")),
                     core::ReadTextFile(acquire::RawPath(dir, "cam00"))};
  }();
  return recording;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const Recording& fixed = Fixed();
  const fs::path dir = fuzz::WorkDir() / "recording";
  fs::create_directories(dir);
  const bool fuzz_raw = data[0] & 1;
  const std::string input(reinterpret_cast<const char*>(data + 1), size - 1);
  const std::string& index = fuzz_raw ? fixed.index : input;
  const std::string& raw = fuzz_raw ? input : fixed.raw;
  std::ofstream(acquire::IndexPath(dir, "cam00"), std::ios::binary | std::ios::trunc)
      .write(index.data(), static_cast<std::streamsize>(index.size()));
  std::ofstream(acquire::RawPath(dir, "cam00"), std::ios::binary | std::ios::trunc)
      .write(raw.data(), static_cast<std::streamsize>(raw.size()));
  return fuzz::Expect([&] {
    const acquire::CameraFrames frames = acquire::ReadCameraFrames(dir, "cam00");
    for (const acquire::IndexEntry& entry : frames.entries) {
      if (entry.status == static_cast<uint32_t>(acquire::FrameStatus::kComplete))
        acquire::ReadPayload(frames, entry);
    }
  });
}
