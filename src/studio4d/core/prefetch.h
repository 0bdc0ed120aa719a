// PrefetchRange: asks for a range of memory to be brought into the cache
// ahead of its use. The row loops over a tracked region read a few hundred
// bytes of each of many rows (images, background planes), and on the 2-core
// VMs the hardware prefetcher did not keep up with such short rows: the
// kernels waited on memory for about half their time (docs/BENCHMARKS.md,
// "Prefetching short rows").
#pragma once

#include <cstddef>
#include <cstdint>

namespace studio4d::core {

// Rows this far ahead of the one being processed are prefetched: a few
// microseconds of work, about what a read from memory takes.
inline constexpr int kPrefetchRowsAhead = 3;

// The last byte first, and no early return for an empty range: written
// with one, GCC 12 dropped every prefetch of the function.
inline void PrefetchRange(const void* start, size_t bytes) {
  const char* p = static_cast<const char*>(start);
  __builtin_prefetch(p + (bytes > 0 ? bytes - 1 : 0));
  for (size_t i = 0; i < bytes; i += 64) __builtin_prefetch(p + i);
}

}  // namespace studio4d::core
