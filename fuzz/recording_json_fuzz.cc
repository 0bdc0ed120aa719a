// A raw recording's recording.json (acquire::ReadRecordingJson) on
// arbitrary bytes.
#include "fuzz/fuzz_util.h"
#include "studio4d/acquire/raw_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  std::filesystem::create_directories(fuzz::WorkDir() / "recording-json");
  fuzz::WriteInput("recording-json/recording.json", data, size);
  return fuzz::Expect(
      [&] { acquire::ReadRecordingJson(fuzz::WorkDir() / "recording-json"); });
}
