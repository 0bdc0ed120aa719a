// Fingerprints: a 64-bit digest of options and input bytes, so that a result
// folder knows what produced it and a resumed run redoes only what changed.
// Not cryptographic: it detects changes, it does not resist forgery.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace studio4d::core {

class Fingerprint {
 public:
  // Bytes, with their length, so that ("ab", "c") and ("a", "bc") differ.
  Fingerprint& Add(std::string_view bytes);
  Fingerprint& Add(int64_t value);
  // The file's whole contents; InputError naming the file if unreadable.
  Fingerprint& AddFile(const std::filesystem::path& path);
  // 16 lower-case hex digits; the same bytes in the same order give the same
  // digest on every machine and run.
  std::string Hex() const;

 private:
  void Absorb(const unsigned char* data, size_t size);
  // Four independent lanes, so that large files hash at memory speed.
  uint64_t lanes_[4] = {0x9E3779B97F4A7C15ull, 0xC2B2AE3D27D4EB4Full,
                        0x165667B19E3779F9ull, 0x27D4EB2F165667C5ull};
  uint64_t length_ = 0;
};

}  // namespace studio4d::core
