// A pool of idle objects that are expensive to make and not thread-safe
// (per-camera segmenters, a hull's scratch): each task in flight borrows one
// and gives it back. A pool, not thread-local storage: TBB may run another
// task on a thread that waits inside this task's parallel loop.
#pragma once

#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace studio4d::core {

template <typename T>
class ObjectPool {
 public:
  // An idle object, or make() (returning std::unique_ptr<T>) when none is.
  template <typename Make>
  std::unique_ptr<T> Acquire(const Make& make) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!idle_.empty()) {
        std::unique_ptr<T> object = std::move(idle_.back());
        idle_.pop_back();
        return object;
      }
    }
    return make();
  }
  // Makes objects until `count` are idle (before work starts, so that the
  // first tasks in flight do not wait for them).
  template <typename Make>
  void Reserve(int count, const Make& make) {
    while (true) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (static_cast<int>(idle_.size()) >= count) return;
      }
      Release(make());
    }
  }
  void Release(std::unique_ptr<T> object) {
    if (!object) return;
    std::lock_guard<std::mutex> lock(mutex_);
    idle_.push_back(std::move(object));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<T>> idle_;
};

// Borrows an object for a scope and gives it back at its end, also when the
// scope ends by an exception.
template <typename T>
class Borrowed {
 public:
  template <typename Make>
  Borrowed(ObjectPool<T>& pool, const Make& make)
      : pool_(pool), object_(pool.Acquire(make)) {}
  ~Borrowed() { pool_.Release(std::move(object_)); }
  Borrowed(const Borrowed&) = delete;
  Borrowed& operator=(const Borrowed&) = delete;
  T& operator*() const { return *object_; }
  T* operator->() const { return object_.get(); }

 private:
  ObjectPool<T>& pool_;
  std::unique_ptr<T> object_;
};

}  // namespace studio4d::core
