// Timestamp synchronisation: clock fit per camera, common tick phase by a
// circular mean, nearest-tick matching.
#include "studio4d/acquire/sync.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "studio4d/core/error.h"

namespace studio4d::acquire {

void SyncOptions::Check() const {
  if (!(tolerance > 0 && tolerance <= 0.5)) {
    ThrowInputError("--sync-tolerance: {} must be in (0, 0.5] (a fraction of the period)",
                    tolerance);
  }
}

bool SyncInstant::complete() const {
  return std::all_of(frame.begin(), frame.end(), [](int f) { return f >= 0; });
}

int SyncResult::complete_instants() const {
  return static_cast<int>(
      std::count_if(instants.begin(), instants.end(),
                    [](const SyncInstant& i) { return i.complete(); }));
}

namespace {

// Host-time seconds (relative to `origin_ns`) of each frame of one camera.
std::vector<double> HostSeconds(const SyncCameraInput& cam, SyncOptions::Clock clock,
                                uint64_t origin_ns, double* scale) {
  const auto rel = [&](uint64_t ns) {
    return static_cast<double>(static_cast<int64_t>(ns - origin_ns)) * 1e-9;
  };
  std::vector<double> out(cam.frames.size());
  *scale = 1.0;
  if (clock == SyncOptions::Clock::kHost || cam.frames.size() < 2) {
    for (size_t i = 0; i < out.size(); ++i) out[i] = rel(cam.frames[i].host_ns);
    return out;
  }
  // host = a * camera + b by least squares, refitted once without the
  // frames whose arrival was delayed most (a busy host), which would pull
  // the line late.
  const uint64_t c0 = cam.frames.front().camera_ns;
  std::vector<double> x(out.size()), y(out.size());
  for (size_t i = 0; i < out.size(); ++i) {
    x[i] = static_cast<double>(static_cast<int64_t>(cam.frames[i].camera_ns - c0)) * 1e-9;
    y[i] = rel(cam.frames[i].host_ns);
  }
  // Slope (drift) by least squares, refitted once without the frames whose
  // arrival was delayed most (a busy host).
  double a = 1.0, b = 0.0;
  std::vector<bool> use(out.size(), true);
  for (int pass = 0; pass < 2; ++pass) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
    for (size_t i = 0; i < x.size(); ++i) {
      if (!use[i]) continue;
      sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i], n += 1;
    }
    const double den = n * sxx - sx * sx;
    if (n >= 2 && den > 1e-12) {
      a = (n * sxy - sx * sy) / den;
      b = (sy - a * sx) / n;
    } else {
      a = 1.0;
      b = (sy - sx) / std::max(n, 1.0);
    }
    std::vector<double> r(x.size());
    for (size_t i = 0; i < x.size(); ++i) r[i] = std::abs(y[i] - (a * x[i] + b));
    std::vector<double> sorted = r;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double mad = sorted[sorted.size() / 2];
    for (size_t i = 0; i < x.size(); ++i) use[i] = r[i] <= 3 * mad + 1e-6;
  }
  // Offset by the lower envelope: delays only ever make a frame arrive
  // later, so the quickest arrivals (10th percentile, not the single
  // quickest) give exposure plus the bare transfer time, the same for
  // identical cameras, where the mean would carry each host's load.
  std::vector<double> lag(x.size());
  for (size_t i = 0; i < x.size(); ++i) lag[i] = y[i] - a * x[i];
  const size_t q = lag.size() / 10;
  std::nth_element(lag.begin(), lag.begin() + q, lag.end());
  b = lag[q];
  *scale = a;
  for (size_t i = 0; i < out.size(); ++i) out[i] = a * x[i] + b;
  return out;
}

}  // namespace

SyncResult SynchroniseFrames(const std::vector<SyncCameraInput>& cameras, double fps,
                             const SyncOptions& options) {
  options.Check();
  S4D_CHECK(fps > 0, "fps {}", fps);
  SyncResult result;
  const double period = 1.0 / fps;
  result.period_s = period;
  result.cameras.resize(cameras.size());
  uint64_t origin = UINT64_MAX;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (cameras[c].frames.empty()) {
      ThrowInputError("camera {} has no whole frames to synchronise", c);
    }
    origin = std::min(origin, cameras[c].frames.front().host_ns);
  }
  std::vector<std::vector<double>> t(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    t[c] = HostSeconds(cameras[c], options.clock, origin, &result.cameras[c].clock_scale);
  }
  // Tick phase: circular mean of every frame's position within its period.
  double sx = 0, sy = 0;
  for (const auto& times : t) {
    for (double s : times) {
      const double angle = 2 * std::numbers::pi * std::fmod(s, period) / period;
      sx += std::cos(angle);
      sy += std::sin(angle);
    }
  }
  double phase = std::atan2(sy, sx) / (2 * std::numbers::pi) * period;
  if (phase < 0) phase += period;
  const auto tick_of = [&](double s) {
    return static_cast<int64_t>(std::llround((s - phase) / period));
  };
  // The take: from the last camera's first tick to the first stop among
  // cameras that were not lost.
  int64_t first = INT64_MIN, last = INT64_MAX, last_any = INT64_MIN;
  for (size_t c = 0; c < cameras.size(); ++c) {
    first = std::max(first, tick_of(t[c].front()));
    last_any = std::max(last_any, tick_of(t[c].back()));
    if (!cameras[c].lost) last = std::min(last, tick_of(t[c].back()));
  }
  if (last == INT64_MAX) last = last_any;
  if (last < first) ThrowInputError("the cameras' frames do not overlap in time");
  result.first_tick_host_ns =
      origin + static_cast<uint64_t>(std::llround((phase + first * period) * 1e9));
  const size_t n = static_cast<size_t>(last - first + 1);
  result.instants.resize(n);
  std::vector<std::vector<double>> best(n, std::vector<double>(cameras.size(), 1e9));
  for (size_t i = 0; i < n; ++i) {
    result.instants[i].tick = static_cast<int64_t>(i);
    result.instants[i].frame.assign(cameras.size(), -1);
  }
  for (size_t c = 0; c < cameras.size(); ++c) {
    SyncCameraStats& stats = result.cameras[c];
    for (size_t f = 0; f < t[c].size(); ++f) {
      const int64_t k = tick_of(t[c][f]);
      const double residual = std::abs(t[c][f] - phase - k * period);
      if (residual > options.tolerance * period) {
        ++stats.off_tick;
        continue;
      }
      if (k < first || k > last) {
        ++stats.outside;
        continue;
      }
      const size_t i = static_cast<size_t>(k - first);
      if (result.instants[i].frame[c] >= 0) ++stats.duplicates;
      if (residual < best[i][c]) {
        best[i][c] = residual;
        result.instants[i].frame[c] = static_cast<int>(f);
      }
    }
    for (size_t i = 0; i < n; ++i) {
      if (result.instants[i].frame[c] >= 0) {
        stats.max_residual_s = std::max(stats.max_residual_s, best[i][c]);
      }
    }
  }
  return result;
}

}  // namespace studio4d::acquire
