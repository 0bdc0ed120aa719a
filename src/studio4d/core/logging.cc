// Log level parsing and the terminal progress line.
#include "studio4d/core/logging.h"

#include <unistd.h>

#include <cstdio>

#include <opencv2/core/utils/logger.hpp>

#include "studio4d/core/error.h"

namespace studio4d::core {

void SetLogLevel(const std::string& level) {
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") {
    ThrowInputError("unknown log level '{}'; use trace, debug, info, warn, error or off",
                    level);
  }
  spdlog::set_level(parsed);
}

void SilenceLibraryLogs() {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
}

Progress::Progress(std::string label, int total, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      tty_(isatty(STDERR_FILENO) != 0 && spdlog::get_level() <= spdlog::level::info),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { Finish(); }

void Progress::Tick(int count) {
  done_.fetch_add(count);
  std::lock_guard<std::mutex> lock(mutex_);
  Report(false);
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  Report(true);
  finished_ = true;
}

void Progress::Report(bool final) {
  const auto now = std::chrono::steady_clock::now();
  const int done = done_.load();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0.0;
  if (tty_) {
    if (!final && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    std::fprintf(stderr, "\r%s: %d/%d %s  %.1f %s/s  ETA %.0f s   %s", label_.c_str(),
                 done, total_, unit_.c_str(), rate, unit_.c_str(), eta,
                 final ? "\n" : "");
    std::fflush(stderr);
    return;
  }
  const int decile = total_ > 0 ? done * 10 / total_ : 10;
  if (final) {
    spdlog::info("{}: {}/{} {} in {:.1f} s ({:.1f} {}/s)", label_, done, total_, unit_,
                 elapsed, rate, unit_);
  } else if (decile > last_logged_decile_ && decile < 10) {
    last_logged_decile_ = decile;
    spdlog::info("{}: {}/{} {}, ETA {:.0f} s", label_, done, total_, unit_, eta);
  }
}

}  // namespace studio4d::core
