// Extract(): raw recording -> synchronised, debayered, white-balanced
// capture folder. Images go to a hidden folder first and are renamed into
// place only when every one is written.
#include "studio4d/acquire/extract.h"

#include <unistd.h>

#include <atomic>
#include <mutex>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/logging.h"

namespace studio4d::acquire {

namespace fs = std::filesystem;
using nlohmann::json;

Debayer ParseDebayer(const std::string& name) {
  if (name == "bilinear") return Debayer::kBilinear;
  if (name == "ea") return Debayer::kEdgeAware;
  if (name == "vng") return Debayer::kVng;
  ThrowInputError("--debayer: '{}' is not a method (bilinear, ea, vng)", name);
}

WhiteBalance ParseWhiteBalance(const std::string& name) {
  if (name == "rig") return WhiteBalance::kRig;
  if (name == "gray-world") return WhiteBalance::kGrayWorld;
  if (name == "none") return WhiteBalance::kNone;
  ThrowInputError("--white-balance: '{}' is not a mode (rig, gray-world, none)", name);
}

void ExtractOptions::Check() const {
  if (raw_dir.empty()) ThrowInputError("--raw: the recording folder is required");
  if (out_dir.empty()) ThrowInputError("--out: the capture folder is required");
  if (kind != "frames" && kind != "background" && kind != "calibration") {
    ThrowInputError(
        "--kind: '{}' is not a part of a capture (frames, background, calibration)",
        kind);
  }
  sync.Check();
}

cv::Mat DecodeFrame(const std::vector<uint8_t>& payload, const StreamFormat& format,
                    Debayer debayer, const std::array<double, 3>& gains_rgb) {
  S4D_CHECK(payload.size() == format.payload_bytes(), "payload of {} bytes for {}x{} {}",
            payload.size(), format.width, format.height,
            PixelFormatName(format.pixel_format));
  cv::Mat bgr;
  switch (format.pixel_format) {
    case PixelFormat::kBayerRG8: {
      const cv::Mat mosaic(format.height, format.width, CV_8UC1,
                           const_cast<uint8_t*>(payload.data()));
      // OpenCV names Bayer patterns by the second row's second and third
      // pixels: an RGGB sensor is its "BG" pattern.
      const int code = debayer == Debayer::kBilinear ? cv::COLOR_BayerBG2BGR
                       : debayer == Debayer::kVng    ? cv::COLOR_BayerBG2BGR_VNG
                                                     : cv::COLOR_BayerBG2BGR_EA;
      cv::cvtColor(mosaic, bgr, code);
      break;
    }
    case PixelFormat::kRGB8: {
      const cv::Mat rgb(format.height, format.width, CV_8UC3,
                        const_cast<uint8_t*>(payload.data()));
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      break;
    }
    case PixelFormat::kMono8: {
      const cv::Mat mono(format.height, format.width, CV_8UC1,
                         const_cast<uint8_t*>(payload.data()));
      cv::cvtColor(mono, bgr, cv::COLOR_GRAY2BGR);
      break;
    }
  }
  if (gains_rgb != std::array<double, 3>{1.0, 1.0, 1.0}) {
    // Saturating multiply per channel (BGR order).
    cv::multiply(bgr, cv::Scalar(gains_rgb[2], gains_rgb[1], gains_rgb[0]), bgr);
  }
  return bgr;
}

namespace {

// Gains that make the mean of the unsaturated pixels grey (G fixed at 1).
std::array<double, 3> GrayWorldGains(const std::vector<cv::Mat>& images,
                                     const std::string& camera) {
  double sum[3] = {0, 0, 0};
  double count = 0;
  for (const cv::Mat& bgr : images) {
    for (int y = 0; y < bgr.rows; ++y) {
      const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
      for (int x = 0; x < bgr.cols; ++x) {
        if (p[x][0] >= 250 || p[x][1] >= 250 || p[x][2] >= 250) continue;
        sum[0] += p[x][0], sum[1] += p[x][1], sum[2] += p[x][2];
        count += 1;
      }
    }
  }
  if (count == 0 || sum[0] <= 0 || sum[1] <= 0 || sum[2] <= 0) {
    ThrowInputError(
        "{}: gray-world white balance needs unsaturated pixels in every channel; "
        "use --white-balance rig or none",
        camera);
  }
  return {sum[1] / sum[2], 1.0, sum[1] / sum[0]};
}

std::string TickRanges(const std::vector<int64_t>& ticks) {
  std::vector<std::string> parts;
  for (size_t i = 0; i < ticks.size();) {
    size_t j = i;
    while (j + 1 < ticks.size() && ticks[j + 1] == ticks[j] + 1) ++j;
    parts.push_back(i == j ? fmt::format("{}", ticks[i])
                           : fmt::format("{}-{}", ticks[i], ticks[j]));
    i = j + 1;
  }
  if (parts.size() > 6) {
    const size_t more = parts.size() - 6;
    parts.resize(6);
    parts.push_back(fmt::format("and {} more", more));
  }
  return fmt::format("{}", fmt::join(parts, ", "));
}

}  // namespace

ExtractReport Extract(const ExtractOptions& options) {
  options.Check();
  const RecordingInfo info = ReadRecordingJson(options.raw_dir);
  const size_t n_cams = info.cameras.size();
  ExtractReport report;
  std::vector<CameraFrames> frames;
  std::vector<SyncCameraInput> inputs(n_cams);
  std::vector<std::vector<size_t>> entry_of(n_cams);  // sync frame index -> entry
  for (size_t c = 0; c < n_cams; ++c) {
    const std::string& name = info.cameras[c].config.name;
    report.cameras.push_back(name);
    frames.push_back(ReadCameraFrames(options.raw_dir, name));
    if (frames[c].recovered > 0) {
      spdlog::warn("{}: {} frames after the last index entry recovered from {}", name,
                   frames[c].recovered, frames[c].raw_path.filename().string());
    }
    for (size_t e = 0; e < frames[c].entries.size(); ++e) {
      const IndexEntry& entry = frames[c].entries[e];
      if (entry.status != static_cast<uint32_t>(FrameStatus::kComplete)) continue;
      inputs[c].frames.push_back({entry.camera_time_ns, entry.host_time_ns});
      entry_of[c].push_back(e);
    }
    inputs[c].lost = info.cameras[c].lost;
    if (inputs[c].frames.empty()) {
      ThrowInputError("{}: camera {} has no whole frames; extract needs every camera",
                      options.raw_dir.string(), name);
    }
  }
  report.sync = SynchroniseFrames(inputs, info.fps, options.sync);
  const SyncResult& sync = report.sync;
  report.instants = static_cast<int>(sync.instants.size());

  // The capture folder: its cameras must be these; the part must be new.
  const fs::path capture_json = options.out_dir / "capture.json";
  std::error_code ec;
  if (fs::exists(capture_json, ec)) {
    const capture::CaptureInfo existing =
        capture::OpenCapture(options.out_dir, {.check_all_sizes = false});
    if (existing.cameras != report.cameras) {
      ThrowInputError(
          "{}: names cameras {} but the recording has {}; extract into a capture "
          "folder of the same rig",
          capture_json.string(), fmt::join(existing.cameras, ","),
          fmt::join(report.cameras, ","));
    }
  }
  const fs::path final_dir = options.out_dir / options.kind;
  if (fs::exists(final_dir, ec)) {
    ThrowInputError(
        "{}: exists already; extract into a new capture folder or remove it "
        "(nothing is overwritten)",
        final_dir.string());
  }

  // White balance per camera.
  for (size_t c = 0; c < n_cams; ++c) {
    std::array<double, 3> gains = {1.0, 1.0, 1.0};
    if (options.white_balance == WhiteBalance::kRig) {
      gains = info.cameras[c].config.white_balance;
    } else if (options.white_balance == WhiteBalance::kGrayWorld) {
      std::vector<cv::Mat> samples;
      const size_t n = entry_of[c].size();
      for (size_t s = 0; s < std::min<size_t>(n, 8); ++s) {
        const IndexEntry& e =
            frames[c].entries[entry_of[c][s * n / std::min<size_t>(n, 8)]];
        samples.push_back(DecodeFrame(ReadPayload(frames[c], e), frames[c].format,
                                      options.debayer, {1.0, 1.0, 1.0}));
      }
      gains = GrayWorldGains(samples, report.cameras[c]);
    }
    report.gains.push_back(gains);
  }

  // Which instants to write, and who missed what.
  std::vector<size_t> todo;
  std::vector<std::vector<int64_t>> missed(n_cams);
  for (size_t i = 0; i < sync.instants.size(); ++i) {
    const SyncInstant& instant = sync.instants[i];
    for (size_t c = 0; c < n_cams; ++c) {
      if (instant.frame[c] < 0) missed[c].push_back(instant.tick);
    }
    if (instant.complete()) {
      todo.push_back(i);
    } else {
      ++report.dropped;
    }
  }
  for (size_t c = 0; c < n_cams; ++c) {
    if (missed[c].empty()) continue;
    report.misses.push_back(fmt::format(
        "{} missed {} instants (ticks {}){}", report.cameras[c], missed[c].size(),
        TickRanges(missed[c]), info.cameras[c].lost ? ", lost during the take" : ""));
  }

  const fs::path partial = options.out_dir / fmt::format(".{}.partial-{}", options.kind,
                                                         static_cast<long>(getpid()));
  fs::remove_all(partial, ec);
  try {
    for (const std::string& name : report.cameras) fs::create_directories(partial / name);
    core::Progress progress("extract", static_cast<int>(todo.size()));
    std::atomic<int> written{0};
    tbb::parallel_for(size_t{0}, todo.size(), [&](size_t k) {
      const SyncInstant& instant = sync.instants[todo[k]];
      for (size_t c = 0; c < n_cams; ++c) {
        const IndexEntry& e = frames[c].entries[entry_of[c][instant.frame[c]]];
        const cv::Mat bgr = DecodeFrame(ReadPayload(frames[c], e), frames[c].format,
                                        options.debayer, report.gains[c]);
        core::WriteImage(
            partial / report.cameras[c] / fmt::format("{:06d}.png", instant.tick), bgr);
      }
      written.fetch_add(1);
      progress.Tick();
    });
    report.written = written.load();
  } catch (...) {
    fs::remove_all(partial, ec);
    throw;
  }
  fs::rename(partial, final_dir, ec);
  if (ec) {
    fs::remove_all(partial, ec);
    ThrowInputError("{}: cannot move the images into place ({})", final_dir.string(),
                    ec.message());
  }

  // sync_<kind>.json: per instant, which frame of which camera.
  json sj;
  sj["fps"] = info.fps;
  sj["first_tick_host_ns"] = sync.first_tick_host_ns;
  sj["clock"] = options.sync.clock == SyncOptions::Clock::kCamera ? "camera" : "host";
  sj["cameras"] = report.cameras;
  sj["instants"] = sync.instants.size();
  sj["dropped"] = report.dropped;
  json cams = json::array();
  for (size_t c = 0; c < n_cams; ++c) {
    const SyncCameraStats& s = sync.cameras[c];
    cams.push_back({{"name", report.cameras[c]},
                    {"clock_scale", s.clock_scale},
                    {"max_residual_ms", s.max_residual_s * 1e3},
                    {"off_tick", s.off_tick},
                    {"duplicates", s.duplicates},
                    {"missed", missed[c]},
                    {"white_balance", report.gains[c]},
                    {"lost", info.cameras[c].lost}});
  }
  sj["per_camera"] = cams;
  json rows = json::array();
  for (const SyncInstant& instant : sync.instants) {
    json ids = json::array();
    for (size_t c = 0; c < n_cams; ++c) {
      if (instant.frame[c] < 0) {
        ids.push_back(nullptr);
      } else {
        ids.push_back(frames[c].entries[entry_of[c][instant.frame[c]]].frame_id);
      }
    }
    rows.push_back({{"index", instant.tick}, {"frame_ids", ids}});
  }
  sj["frames"] = rows;
  core::WriteFileAtomic(options.out_dir / fmt::format("sync_{}.json", options.kind),
                        sj.dump(1) + "\n");

  if (!fs::exists(capture_json, ec)) {
    capture::WriteCaptureJson(options.out_dir, report.cameras, info.fps,
                              capture::BoardSpec{});
  }
  return report;
}

}  // namespace studio4d::acquire
