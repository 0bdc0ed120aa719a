// Logging (spdlog, to stderr) and progress reporting for long loops.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

#include <spdlog/spdlog.h>

namespace studio4d::core {

// Sets the global spdlog level from a name: trace, debug, info, warn, error,
// off. InputError on an unknown name.
void SetLogLevel(const std::string& level);

// Silences the libraries' own stderr lines (OpenCV's logger): every failure
// they report reaches the user as our one-line error instead. Process-wide,
// so only the binary's main() calls it.
void SilenceLibraryLogs();

// Counts finished work items and, when stderr is a terminal, redraws one line
// "label: done/total  rate/s  ETA". Thread-safe: workers call Tick() from any
// thread. When stderr is not a terminal it logs at ~10% steps instead.
class Progress {
 public:
  Progress(std::string label, int total, std::string unit = "frames");
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Tick(int count = 1);
  // Prints the final line (idempotent; the destructor calls it).
  void Finish();
  int done() const { return done_.load(); }

 private:
  void Report(bool final);

  std::string label_;
  std::string unit_;
  int total_;
  std::atomic<int> done_{0};
  bool tty_;
  bool finished_ = false;
  int last_logged_decile_ = 0;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
};

}  // namespace studio4d::core
