// Record(): per camera a receive thread (FrameStream -> FrameRing) and a
// writer thread (FrameRing -> RawWriter); the calling thread starts the
// cameras, watches the clock, and writes recording.json at both ends.
#include "studio4d/acquire/recorder.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <mutex>
#include <thread>

#include <spdlog/spdlog.h>

#include "studio4d/acquire/frame_ring.h"
#include "studio4d/core/error.h"

namespace studio4d::acquire {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

uint64_t HostTimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull +
         static_cast<uint64_t>(ts.tv_nsec);
}

uint64_t FrameIdGap(uint64_t previous, uint64_t id) {
  if (id > previous) return id - previous - 1;
  // 16-bit wrap: 65535 -> 1 (0 is not a valid GigE Vision 1 frame id).
  if (previous <= 0xFFFF && id <= 0xFFFF && previous - id > 0x8000) {
    return (0xFFFF - previous) + (id - 1);
  }
  return 0;
}

void RecordOptions::Check(double fps) const {
  if (out_dir.empty()) ThrowInputError("--out: the take's folder is required");
  if (!(seconds > 0)) ThrowInputError("--seconds: {} must be positive", seconds);
  if (ring_frames < 2)
    ThrowInputError("--ring-frames: {} must be at least 2", ring_frames);
  if (!(lost_after_s >= 3.0 / fps)) {
    ThrowInputError("--lost-after: {} s is under 3 frame periods ({:.3f} s)",
                    lost_after_s, 3.0 / fps);
  }
}

int64_t RecordReport::frames() const {
  int64_t n = 0;
  for (const auto& c : info.cameras) n += c.frames;
  return n;
}
int64_t RecordReport::dropped() const {
  int64_t n = 0;
  for (const auto& c : info.cameras) n += c.dropped + c.ring_drops;
  return n;
}
int64_t RecordReport::incomplete() const {
  int64_t n = 0;
  for (const auto& c : info.cameras) n += c.incomplete;
  return n;
}

namespace {

// An empty or absent folder to record into; InputError otherwise.
void PrepareOutDir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) {
      ThrowInputError("--out: {} exists and is not a folder", dir.string());
    }
    if (!fs::is_empty(dir, ec)) {
      ThrowInputError(
          "--out: {} is not empty; record each take into a new folder (nothing "
          "is overwritten)",
          dir.string());
    }
  }
  fs::create_directories(dir, ec);
  if (ec) ThrowInputError("--out: cannot create {} ({})", dir.string(), ec.message());
}

// A file holding `bytes` of real blocks, deleted to make room for the final
// recording.json when the disk is full.
class SpaceReserve {
 public:
  SpaceReserve(const fs::path& path, uint64_t bytes) : path_(path) {
    if (bytes == 0) return;
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
      ThrowInputError("{}: cannot create ({})", path.string(), std::strerror(errno));
    const std::vector<char> zeros(64 << 10, 0);
    uint64_t left = bytes;
    while (left > 0) {
      const size_t n = static_cast<size_t>(std::min<uint64_t>(left, zeros.size()));
      const ssize_t w = ::write(fd, zeros.data(), n);
      if (w <= 0) {
        ::close(fd);
        fs::remove(path);
        ThrowInputError("{}: the disk is already (nearly) full; free space first",
                        path.parent_path().string());
      }
      left -= static_cast<uint64_t>(w);
    }
    ::close(fd);
    held_ = true;
  }
  ~SpaceReserve() { Free(); }
  void Free() {
    if (!held_) return;
    std::error_code ec;
    fs::remove(path_, ec);
    held_ = false;
  }

 private:
  fs::path path_;
  bool held_ = false;
};

struct CameraState {
  RecordedCamera* recorded = nullptr;
  FrameStream* stream = nullptr;
  std::unique_ptr<FrameRing> ring;
  std::unique_ptr<RawWriter> writer;
  std::atomic<bool> done{false};  // receive thread ended (lost or stopped)
  std::atomic<int64_t> stored{0};
  uint64_t bytes = 0;
};

void ReceiveLoop(CameraState* cam, double fps, double lost_after_s,
                 const std::atomic<bool>* stop) {
  RecordedCamera& rc = *cam->recorded;
  const auto timeout = std::chrono::milliseconds(
      std::max<int>(20, static_cast<int>(2000.0 / fps)));  // two frame periods
  bool have_id = false;
  uint64_t last_id = 0;
  uint32_t pending_drops = 0;  // frames lost since the last slot committed
  auto last_frame = Clock::now();
  uint64_t last_host_ns = HostTimeNs();
  while (!stop->load()) {
    FrameStream::Frame f;
    std::string why;
    const FrameStream::Status status = cam->stream->Next(timeout, &f, &why);
    if (status == FrameStream::Status::kTimeout) {
      const double silent =
          std::chrono::duration<double>(Clock::now() - last_frame).count();
      if (silent < lost_after_s) continue;
      why = fmt::format("no frame for {:.1f} s", silent);
    }
    if (status == FrameStream::Status::kLost || status == FrameStream::Status::kTimeout) {
      rc.lost = true;
      rc.lost_reason = why.empty() ? "camera lost" : why;
      rc.lost_host_time_ns = last_host_ns;
      spdlog::warn("{}: lost ({}); recording goes on with the other cameras",
                   rc.config.name, rc.lost_reason);
      break;
    }
    last_frame = Clock::now();
    last_host_ns = f.host_time_ns;
    uint32_t gap = 0;
    if (have_id) gap = static_cast<uint32_t>(FrameIdGap(last_id, f.frame_id));
    have_id = true;
    last_id = f.frame_id;
    rc.dropped += gap;
    pending_drops += gap;
    const bool incomplete = status == FrameStream::Status::kIncomplete;
    if (incomplete) ++rc.incomplete;
    FrameSlot* slot = cam->ring->TryAcquire();
    if (!slot) {
      ++rc.ring_drops;
      ++pending_drops;
      cam->stream->Release();
      continue;
    }
    slot->meta.frame_id = f.frame_id;
    slot->meta.camera_time_ns = f.camera_time_ns;
    slot->meta.host_time_ns = f.host_time_ns;
    slot->meta.status = incomplete ? FrameStatus::kIncomplete : FrameStatus::kComplete;
    slot->meta.dropped_before = pending_drops;
    pending_drops = 0;
    slot->size = 0;
    if (!incomplete) {
      S4D_CHECK(f.size <= slot->data.size(), "{}: frame of {} bytes in a {}-byte slot",
                rc.config.name, f.size, slot->data.size());
      std::memcpy(slot->data.data(), f.data, f.size);
      slot->size = f.size;
    }
    cam->stream->Release();
    cam->ring->Commit(slot);
  }
  cam->done = true;
  cam->ring->Close();
}

void WriteLoop(CameraState* cam, std::atomic<bool>* disk_full, std::atomic<bool>* stop,
               std::exception_ptr* error, std::mutex* error_mutex) {
  RecordedCamera& rc = *cam->recorded;
  try {
    while (true) {
      FrameSlot* slot = cam->ring->WaitFilled(std::chrono::milliseconds(100));
      if (!slot) {
        if (cam->ring->closed_and_drained()) break;
        continue;
      }
      if (!disk_full->load()) {
        const RawWriter::Result r =
            cam->writer->Append(slot->meta, slot->data.data(), slot->size);
        if (r == RawWriter::Result::kDiskFull) {
          if (!disk_full->exchange(true)) {
            spdlog::error("{}: the disk is full; stopping the recording", rc.config.name);
          }
          stop->store(true);
        } else if (slot->meta.status == FrameStatus::kComplete) {
          ++rc.frames;
          if (rc.first_host_time_ns == 0) rc.first_host_time_ns = slot->meta.host_time_ns;
          rc.last_host_time_ns = slot->meta.host_time_ns;
          cam->stored.fetch_add(1);
        }
      }
      cam->ring->Release(slot);
    }
  } catch (...) {
    std::lock_guard lock(*error_mutex);
    if (!*error) *error = std::current_exception();
    stop->store(true);
    // Drain so the receiver never waits on a dead writer.
    while (FrameSlot* slot = cam->ring->WaitFilled(std::chrono::milliseconds(0))) {
      cam->ring->Release(slot);
    }
  }
  cam->bytes = cam->writer->bytes();
  cam->writer->Close();
}

std::string HostName() {
  char name[256] = {0};
  if (gethostname(name, sizeof(name) - 1) != 0) return "";
  return name;
}

}  // namespace

RecordReport Record(const RigConfig& rig,
                    std::vector<std::unique_ptr<FrameStream>> streams,
                    const RecordOptions& options) {
  rig.Check();
  options.Check(rig.fps);
  S4D_CHECK(streams.size() == rig.cameras.size(), "{} streams for {} cameras",
            streams.size(), rig.cameras.size());
  PrepareOutDir(options.out_dir);
  SpaceReserve reserve(options.out_dir / ".reserve", options.reserve_bytes);

  RecordReport report;
  RecordingInfo& info = report.info;
  info.fps = rig.fps;
  info.trigger = rig.trigger;
  info.host = HostName();
  info.cameras.resize(rig.cameras.size());
  std::vector<std::unique_ptr<CameraState>> cams;
  for (size_t i = 0; i < streams.size(); ++i) {
    const CameraDescription& d = streams[i]->description();
    RecordedCamera& rc = info.cameras[i];
    rc.config = rig.cameras[i];
    rc.format = d.format;
    rc.device_id = d.device_id;
    rc.vendor = d.vendor;
    rc.model = d.model;
    rc.serial = d.serial;
    rc.address = d.address;
    auto cam = std::make_unique<CameraState>();
    cam->recorded = &rc;
    cam->stream = streams[i].get();
    cam->ring =
        std::make_unique<FrameRing>(options.ring_frames, d.format.payload_bytes());
    cam->writer = std::make_unique<RawWriter>(options.out_dir, rc.config.name, d.format);
    cams.push_back(std::move(cam));
  }
  info.start_host_time_ns = HostTimeNs();
  WriteRecordingJson(options.out_dir, info);

  std::atomic<bool> stop{false}, disk_full{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  size_t started = 0;
  try {
    for (; started < cams.size(); ++started) cams[started]->stream->Start();
  } catch (...) {
    for (size_t i = 0; i < started; ++i) cams[i]->stream->Stop();
    throw;
  }
  for (auto& cam : cams) {
    threads.emplace_back(ReceiveLoop, cam.get(), rig.fps, options.lost_after_s, &stop);
    threads.emplace_back(WriteLoop, cam.get(), &disk_full, &stop, &error, &error_mutex);
  }
  const auto deadline = start + std::chrono::duration<double>(options.seconds);
  auto next_progress = start + std::chrono::seconds(1);
  while (!stop.load()) {
    const auto now = Clock::now();
    if (now >= deadline) break;
    if (options.cancel && options.cancel->load()) {
      report.cancelled = true;
      break;
    }
    if (std::all_of(cams.begin(), cams.end(),
                    [](const auto& c) { return c->done.load(); })) {
      break;
    }
    if (options.on_progress && now >= next_progress) {
      int64_t n = 0;
      for (const auto& c : cams) n += c->stored.load();
      options.on_progress(n, std::chrono::duration<double>(now - start).count());
      next_progress += std::chrono::seconds(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  stop = true;
  for (auto& t : threads) t.join();
  for (auto& cam : cams) {
    if (cam->recorded->lost) {
      cam->stream->Abandon();
    } else {
      cam->stream->Stop();
    }
  }
  info.stop_host_time_ns = HostTimeNs();
  report.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  report.disk_full = disk_full.load();
  for (const auto& cam : cams) {
    report.bytes += cam->bytes;
    report.ring_high_water = std::max(report.ring_high_water, cam->ring->high_water());
  }
  const bool all_lost = std::all_of(info.cameras.begin(), info.cameras.end(),
                                    [](const RecordedCamera& c) { return c.lost; });
  if (error) {
    info.status = "stopped: write error";
  } else if (report.disk_full) {
    info.status = "stopped: disk full";
  } else if (all_lost) {
    info.status = "stopped: every camera lost";
  } else if (report.cancelled) {
    info.status = "stopped: cancelled";
  } else {
    info.status = "complete";
  }
  // The reserve makes room for this on a full disk.
  reserve.Free();
  WriteRecordingJson(options.out_dir, info);
  if (error) std::rethrow_exception(error);
  return report;
}

}  // namespace studio4d::acquire
