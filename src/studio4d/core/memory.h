// How much memory this process may still take, so that a stage can refuse
// work that would not fit (with the figure) instead of dying of bad_alloc.
#pragma once

#include <cstdint>
#include <string>

namespace studio4d::core {

// Bytes this process can still allocate: the smaller of the system's
// available memory (MemAvailable) and what the address-space limit
// (ulimit -v) leaves beyond the current mappings. 0 when unknown.
int64_t AvailableMemoryBytes();

// The process's peak resident set so far (getrusage's ru_maxrss), bytes.
int64_t PeakResidentBytes();

// "1.25 GB": for messages.
std::string FormatBytes(double bytes);

}  // namespace studio4d::core
