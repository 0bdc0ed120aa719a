// Available memory from /proc and getrlimit (Linux).
#include "studio4d/core/memory.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <limits>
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

}  // namespace studio4d::core
