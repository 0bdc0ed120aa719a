// FrameRing: a mutex and a condition variable are plenty at camera rates
// (hundreds of frames a second); the payload copy happens outside the lock.
#include "studio4d/acquire/frame_ring.h"

#include <algorithm>
#include <cstring>

#include "studio4d/core/error.h"

namespace studio4d::acquire {

FrameRing::FrameRing(int slots, size_t payload_bytes) {
  S4D_CHECK(slots > 0, "FrameRing needs at least one slot, got {}", slots);
  slots_.resize(slots);
  for (FrameSlot& s : slots_) {
    // Touch the pages now so the first frames do not page-fault in the
    // receive path.
    s.data.assign(payload_bytes, 0);
    free_.push_back(&s);
  }
}

FrameSlot* FrameRing::TryAcquire() {
  std::lock_guard lock(mutex_);
  if (free_.empty() || closed_) return nullptr;
  FrameSlot* s = free_.back();
  free_.pop_back();
  return s;
}

void FrameRing::Commit(FrameSlot* slot) {
  {
    std::lock_guard lock(mutex_);
    filled_.push_back(slot);
    high_water_ = std::max(high_water_, static_cast<int>(filled_.size()));
  }
  filled_cv_.notify_one();
}

FrameSlot* FrameRing::WaitFilled(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  filled_cv_.wait_for(lock, timeout, [&] { return !filled_.empty() || closed_; });
  if (filled_.empty()) return nullptr;
  FrameSlot* s = filled_.front();
  filled_.pop_front();
  return s;
}

void FrameRing::Release(FrameSlot* slot) {
  std::lock_guard lock(mutex_);
  slot->size = 0;
  free_.push_back(slot);
}

void FrameRing::Close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  filled_cv_.notify_all();
}

bool FrameRing::closed_and_drained() {
  std::lock_guard lock(mutex_);
  return closed_ && filled_.empty();
}

int FrameRing::high_water() const {
  std::lock_guard lock(mutex_);
  return high_water_;
}

}  // namespace studio4d::acquire
