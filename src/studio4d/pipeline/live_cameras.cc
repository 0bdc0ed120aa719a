// CameraLiveSource (see live_cameras.h).
#include "studio4d/pipeline/live_cameras.h"

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "studio4d/acquire/extract.h"
#include "studio4d/acquire/rig_config.h"
#include "studio4d/core/error.h"

namespace studio4d::pipeline {

CameraLiveSource::CameraLiveSource(
    std::vector<std::unique_ptr<acquire::FrameStream>> streams,
    std::vector<std::string> names, std::vector<std::array<double, 3>> white_balance,
    double fps, double seconds, bool raw)
    : streams_(std::move(streams)),
      names_(std::move(names)),
      white_balance_(std::move(white_balance)),
      fps_(fps),
      seconds_(seconds),
      raw_(raw) {
  if (streams_.empty()) ThrowInputError("no cameras to go live with");
  if (names_.size() != streams_.size() || white_balance_.size() != streams_.size()) {
    ThrowInputError("{} camera streams for {} names and {} white balances",
                    streams_.size(), names_.size(), white_balance_.size());
  }
  if (!(fps > 0 && fps <= 1000))
    ThrowInputError("camera fps must be in (0, 1000], got {}", fps);
  if (!(seconds >= 0)) ThrowInputError("--seconds must be >= 0, got {}", seconds);
  for (size_t c = 0; raw_ && c < streams_.size(); ++c) {
    const acquire::PixelFormat format = streams_[c]->description().format.pixel_format;
    if (format != acquire::PixelFormat::kBayerRG8) {
      ThrowInputError("camera {} delivers {}, not BayerRG8: it cannot be read raw",
                      names_[c], acquire::PixelFormatName(format));
    }
  }
}

CameraLiveSource::~CameraLiveSource() = default;

void CameraLiveSource::Run(const Offer& offer, const std::function<bool()>& stop) {
  const int nc = static_cast<int>(streams_.size());
  struct Slot {
    std::vector<uint8_t> payload;
    uint64_t host_time_ns = 0;
    bool fresh = false;  // not yet part of an offered instant
  };
  std::mutex mutex;
  std::condition_variable arrived;
  std::vector<Slot> slots(nc);
  std::atomic<bool> done{false};
  std::string lost;  // the first camera lost, and why

  for (auto& stream : streams_) stream->Start();
  std::vector<std::thread> receivers;
  for (int c = 0; c < nc; ++c) {
    receivers.emplace_back([&, c] {
      acquire::FrameStream& stream = *streams_[c];
      while (!done) {
        acquire::FrameStream::Frame frame;
        std::string why;
        const auto status = stream.Next(std::chrono::milliseconds(100), &frame, &why);
        if (status == acquire::FrameStream::Status::kLost) {
          std::lock_guard<std::mutex> lock(mutex);
          if (lost.empty()) lost = "camera " + names_[c] + " lost: " + why;
          arrived.notify_all();
          return;
        }
        if (status != acquire::FrameStream::Status::kFrame) {
          if (status == acquire::FrameStream::Status::kIncomplete) stream.Release();
          continue;  // a timeout, or a frame with packets missing
        }
        {
          std::lock_guard<std::mutex> lock(mutex);
          Slot& slot = slots[c];
          const auto* bytes = static_cast<const uint8_t*>(frame.data);
          slot.payload.assign(bytes, bytes + frame.size);
          slot.host_time_ns = frame.host_time_ns;
          slot.fresh = true;
        }
        stream.Release();
        arrived.notify_all();
      }
    });
  }

  const auto start = LiveClock::now();
  const uint64_t tolerance_ns = static_cast<uint64_t>(0.5e9 / fps_);
  std::string error;
  int index = 0;
  std::vector<std::vector<uint8_t>> payloads(nc);
  while (true) {
    if (stop && stop()) break;
    if (seconds_ > 0 &&
        std::chrono::duration<double>(LiveClock::now() - start).count() >= seconds_)
      break;
    {
      std::unique_lock<std::mutex> lock(mutex);
      arrived.wait_for(lock, std::chrono::milliseconds(50));
      if (!lost.empty()) {
        error = lost;
        break;
      }
      bool all_fresh = true;
      uint64_t newest = 0, oldest = UINT64_MAX;
      for (const Slot& slot : slots) {
        all_fresh &= slot.fresh;
        newest = std::max(newest, slot.host_time_ns);
        oldest = std::min(oldest, slot.host_time_ns);
      }
      if (!all_fresh) continue;
      if (newest - oldest > tolerance_ns) {
        // Frames of two instants: the stale ones wait for their next frame.
        ++incomplete_;
        for (Slot& slot : slots) {
          if (newest - slot.host_time_ns > tolerance_ns) slot.fresh = false;
        }
        continue;
      }
      for (int c = 0; c < nc; ++c) {
        payloads[c].swap(slots[c].payload);
        slots[c].fresh = false;
      }
    }
    const LiveClock::time_point arrival = LiveClock::now();
    capture::FrameSet set;
    set.index = index++;
    set.time_s = std::chrono::duration<double>(arrival - start).count();
    set.images.resize(nc);
    set.errors.resize(nc);
    if (raw_) set.bayer = capture::Bayer::kRGGB;
    for (int c = 0; c < nc; ++c) {
      const acquire::StreamFormat& format = streams_[c]->description().format;
      if (payloads[c].size() != format.payload_bytes()) {
        set.errors[c] = "frame of the wrong size";
        continue;
      }
      if (raw_) {
        // A copy: the payload buffer takes the camera's next frame.
        set.images[c] =
            cv::Mat(format.height, format.width, CV_8UC1, payloads[c].data()).clone();
        continue;
      }
      set.images[c] = acquire::DecodeFrame(
          payloads[c], format, acquire::Debayer::kEdgeAware, white_balance_[c]);
    }
    offer(set, arrival);
  }
  done = true;
  for (std::thread& t : receivers) t.join();
  for (auto& stream : streams_) {
    if (lost.empty()) {
      stream->Stop();
    } else {
      stream->Abandon();
    }
  }
  if (!error.empty()) ThrowInputError("{}", error);
}

}  // namespace studio4d::pipeline
