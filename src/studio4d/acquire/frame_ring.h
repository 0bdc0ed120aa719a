// A ring of preallocated frame slots between a camera's receive thread and
// its disk writer: the receiver never allocates or waits on the disk, and a
// writer that falls behind shows up as counted ring drops, not as a stalled
// camera stream.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <vector>

#include "studio4d/acquire/raw_format.h"

namespace studio4d::acquire {

struct FrameSlot {
  FrameMeta meta;
  std::vector<uint8_t> data;  // capacity: the stream's payload size
  size_t size = 0;            // bytes used
};

class FrameRing {
 public:
  // `slots` slots of `payload_bytes` each, allocated (and touched) now.
  FrameRing(int slots, size_t payload_bytes);

  // Producer: a free slot, or nullptr when the ring is full (the caller
  // counts a drop). Never blocks.
  FrameSlot* TryAcquire();
  // Producer: hands a filled slot to the consumer, in order.
  void Commit(FrameSlot* slot);
  // Consumer: the oldest filled slot; waits up to `timeout`. nullptr on
  // timeout, or when closed and drained.
  FrameSlot* WaitFilled(std::chrono::milliseconds timeout);
  // Consumer: returns a slot to the free list.
  void Release(FrameSlot* slot);
  // No more commits; WaitFilled returns what is left, then nullptr.
  void Close();
  bool closed_and_drained();

  int capacity() const { return static_cast<int>(slots_.size()); }
  // Most slots ever filled at once: how close the writer came to dropping.
  int high_water() const;

 private:
  std::vector<FrameSlot> slots_;
  std::vector<FrameSlot*> free_;
  std::deque<FrameSlot*> filled_;
  bool closed_ = false;
  int high_water_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable filled_cv_;
};

}  // namespace studio4d::acquire
