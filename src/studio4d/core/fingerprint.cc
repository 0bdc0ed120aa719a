// A four-lane multiply-xorshift digest (see fingerprint.h).
#include "studio4d/core/fingerprint.h"

#include <cstring>
#include <fstream>
#include <vector>

#include <fmt/format.h>

#include "studio4d/core/error.h"

namespace studio4d::core {

namespace {
constexpr uint64_t kPrime = 0x9FB21C651E98DF25ull;

uint64_t Mix(uint64_t h) {
  h ^= h >> 32;
  h *= kPrime;
  h ^= h >> 29;
  return h;
}
}  // namespace

void Fingerprint::Absorb(const unsigned char* data, size_t size) {
  length_ += size;
  size_t i = 0;
  // 32 bytes at a time, one word per lane; the lanes are independent, so
  // their multiplications overlap.
  for (; i + 32 <= size; i += 32) {
    for (int lane = 0; lane < 4; ++lane) {
      uint64_t word;
      std::memcpy(&word, data + i + 8 * lane, 8);
      lanes_[lane] = (lanes_[lane] ^ word) * kPrime;
      lanes_[lane] ^= lanes_[lane] >> 31;
    }
  }
  // The tail, byte by byte into lane 0 (a whole word per byte).
  for (; i < size; ++i) {
    lanes_[0] = (lanes_[0] ^ data[i]) * kPrime;
    lanes_[0] ^= lanes_[0] >> 31;
  }
}

Fingerprint& Fingerprint::Add(std::string_view bytes) {
  Add(static_cast<int64_t>(bytes.size()));
  Absorb(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
  return *this;
}

Fingerprint& Fingerprint::Add(int64_t value) {
  unsigned char bytes[8];
  for (int b = 0; b < 8; ++b) bytes[b] = static_cast<unsigned char>(value >> (8 * b));
  Absorb(bytes, 8);
  return *this;
}

Fingerprint& Fingerprint::AddFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError("{}: cannot open for reading; check the path", path.string());
  std::vector<char> buffer(1 << 20);
  int64_t total = 0;
  // The buffer is a multiple of 32 bytes and ifstream fills it whole until
  // the end, so the digest does not depend on how the reads split.
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize got = in.gcount();
    if (got <= 0) break;
    total += got;
    Absorb(reinterpret_cast<const unsigned char*>(buffer.data()),
           static_cast<size_t>(got));
  }
  if (in.bad()) ThrowInputError("{}: read failed", path.string());
  Add(total);
  return *this;
}

std::string Fingerprint::Hex() const {
  uint64_t h = length_ * kPrime;
  for (uint64_t lane : lanes_) h = Mix(h ^ Mix(lane));
  return fmt::format("{:016x}", h);
}

}  // namespace studio4d::core
