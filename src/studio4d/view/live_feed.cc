// LiveFeed (see live_feed.h).
#include "studio4d/view/live_feed.h"

#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"

namespace studio4d::view {

LiveFeed::LiveFeed(std::string sequence_json, int keep)
    : sequence_json_(std::move(sequence_json)), keep_(keep) {
  S4D_CHECK(keep >= 1, "LiveFeed: keep must be >= 1, got {}", keep);
}

void LiveFeed::Publish(int index, double time_s, std::string glb) {
  auto bytes = std::make_shared<const std::string>(std::move(glb));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    frames_.push_back({++published_, index, time_s, std::move(bytes)});
    while (static_cast<int>(frames_.size()) > keep_) frames_.pop_front();
  }
  changed_.notify_all();
}

void LiveFeed::Finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    finished_ = true;
  }
  changed_.notify_all();
}

std::optional<LiveFrame> LiveFeed::WaitNewer(int64_t after,
                                             std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return published_ > after || finished_; });
  if (frames_.empty() || frames_.back().sequence <= after) return std::nullopt;
  return frames_.back();
}

bool LiveFeed::finished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return finished_;
}

int64_t LiveFeed::published() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return published_;
}

std::string LiveFeed::StateJson() const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json state = {{"published", published_}, {"finished", finished_}};
  if (frames_.empty()) {
    state["latest"] = nullptr;
  } else {
    const LiveFrame& f = frames_.back();
    state["latest"] = {{"sequence", f.sequence},
                       {"index", f.index},
                       {"time_s", f.time_s},
                       {"bytes", f.glb->size()}};
  }
  return state.dump();
}

}  // namespace studio4d::view
