// Available memory from /proc and getrlimit (Linux).
#include "studio4d/core/memory.h"

#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>

#include <fmt/format.h>

namespace studio4d::core {

int64_t PeakResidentBytes() {
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0;
  return static_cast<int64_t>(usage.ru_maxrss) * 1024;  // Linux reports KiB
}

int64_t AvailableMemoryBytes() {
  int64_t available = std::numeric_limits<int64_t>::max();
  bool known = false;
  std::ifstream meminfo("/proc/meminfo");
  for (std::string line; std::getline(meminfo, line);) {
    std::istringstream fields(line);
    std::string key;
    int64_t kb = 0;
    if (fields >> key >> kb && key == "MemAvailable:") {
      available = kb * 1024;
      known = true;
      break;
    }
  }
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    // Pages mapped now (first field of statm) count against the limit already.
    int64_t pages = 0;
    std::ifstream("/proc/self/statm") >> pages;
    const int64_t left = static_cast<int64_t>(limit.rlim_cur) -
                         pages * static_cast<int64_t>(sysconf(_SC_PAGESIZE));
    available = std::min(available, std::max<int64_t>(left, 0));
    known = true;
  }
  return known ? available : 0;
}

std::string FormatBytes(double bytes) {
  if (bytes >= 1e9) return fmt::format("{:.2f} GB", bytes / 1e9);
  if (bytes >= 1e6) return fmt::format("{:.0f} MB", bytes / 1e6);
  return fmt::format("{:.0f} kB", bytes / 1e3);
}

HugePageBlock::HugePageBlock(size_t bytes) : size_(bytes) {
  constexpr size_t kHuge = size_t{2} << 20;
  const size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
  // One huge page more than needed, so that a 2 MiB boundary can start it.
  mapped_ = std::max(rounded, kHuge) + kHuge;
  mapping_ =
      mmap(nullptr, mapped_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (mapping_ == MAP_FAILED) {
    mapping_ = nullptr;
    throw std::bad_alloc();
  }
  const uintptr_t start = reinterpret_cast<uintptr_t>(mapping_);
  data_ = reinterpret_cast<uint8_t*>((start + kHuge - 1) / kHuge * kHuge);
  // Advice only: where the kernel has no transparent huge pages the block
  // is ordinary memory.
  madvise(data_, rounded, MADV_HUGEPAGE);
}

HugePageBlock::~HugePageBlock() {
  if (mapping_ != nullptr) munmap(mapping_, mapped_);
}

}  // namespace studio4d::core
