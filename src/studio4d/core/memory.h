// How much memory this process may still take, so that a stage can refuse
// work that would not fit (with the figure) instead of dying of bad_alloc.
#pragma once

#include <cstddef>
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

// Memory for images that are read a few hundred bytes of a row at a time,
// all over, frame after frame: a live take held in memory, which the frame
// path reads within each camera's tracked region. Every such row is on a
// 4 KiB page of its own (a studio image's row is 4.9 KB), and on the 2-core
// VMs the page walks of a virtual machine made those reads wait; in 2 MiB
// pages a frame's reads touch a few hundred pages instead of tens of
// thousands. Mapped anonymous, aligned to 2 MiB and advised for transparent
// huge pages (madvise MADV_HUGEPAGE, which the kernel's "always" and
// "madvise" modes honour; under "never" it is ordinary memory). Zeroed.
class HugePageBlock {
 public:
  // std::bad_alloc when the memory cannot be mapped.
  explicit HugePageBlock(size_t bytes);
  ~HugePageBlock();
  HugePageBlock(const HugePageBlock&) = delete;
  HugePageBlock& operator=(const HugePageBlock&) = delete;
  uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  void* mapping_ = nullptr;
  size_t mapped_ = 0;
  uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace studio4d::core
