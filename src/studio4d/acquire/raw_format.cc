// Raw recording files: the per-camera writer (pwrite at known offsets, so a
// failed write is undone by truncating back), the reader with its recovery
// scan, and recording.json.
#include "studio4d/acquire/raw_format.h"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"

namespace studio4d::acquire {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path RawPath(const fs::path& dir, const std::string& camera) {
  return dir / (camera + ".raw");
}
fs::path IndexPath(const fs::path& dir, const std::string& camera) {
  return dir / (camera + ".idx");
}
fs::path RecordingJsonPath(const fs::path& dir) { return dir / "recording.json"; }

namespace {

bool IsDiskFull(int err) { return err == ENOSPC || err == EDQUOT; }

int CreateExclusive(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    ThrowInputError("{}: cannot create ({}); record into a new folder", path.string(),
                    std::strerror(errno));
  }
  return fd;
}

}  // namespace

RawWriter::RawWriter(const fs::path& dir, const std::string& camera,
                     const StreamFormat& format)
    : raw_path_(RawPath(dir, camera)), index_path_(IndexPath(dir, camera)) {
  raw_fd_ = CreateExclusive(raw_path_);
  index_fd_ = CreateExclusive(index_path_);
  IndexHeader header;
  header.width = static_cast<uint32_t>(format.width);
  header.height = static_cast<uint32_t>(format.height);
  header.pixel_format = static_cast<uint32_t>(format.pixel_format);
  if (!WriteAll(index_fd_, &header, sizeof(header))) {
    full_ = true;
    ::ftruncate(index_fd_, 0);
    return;
  }
  index_size_ = sizeof(header);
}

RawWriter::~RawWriter() {
  try {
    Close();
  } catch (...) {
    // Close() reports through exceptions; a destructor cannot.
  }
}

// pwrite() loop at the current end; false on a full disk (nothing is
// rolled back here), InputError on any other error.
bool RawWriter::WriteAll(int fd, const void* data, size_t size) {
  const bool raw = fd == raw_fd_;
  uint64_t offset = raw ? raw_size_ : index_size_;
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::pwrite(fd, p, size, static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) continue;
      if (IsDiskFull(errno)) return false;
      ThrowInputError("{}: write failed ({})", (raw ? raw_path_ : index_path_).string(),
                      std::strerror(errno));
    }
    p += n;
    size -= static_cast<size_t>(n);
    offset += static_cast<uint64_t>(n);
  }
  return true;
}

RawWriter::Result RawWriter::Append(const FrameMeta& meta, const void* payload,
                                    size_t size) {
  if (full_) return Result::kDiskFull;
  S4D_CHECK(raw_fd_ >= 0, "Append after Close");
  S4D_CHECK(size <= UINT32_MAX, "frame of {} bytes", size);
  FrameHeader header;
  header.payload_size = static_cast<uint32_t>(size);
  header.frame_id = meta.frame_id;
  header.camera_time_ns = meta.camera_time_ns;
  header.host_time_ns = meta.host_time_ns;
  IndexEntry entry;
  entry.offset = raw_size_;
  entry.payload_size = header.payload_size;
  entry.status = static_cast<uint32_t>(meta.status);
  entry.frame_id = meta.frame_id;
  entry.camera_time_ns = meta.camera_time_ns;
  entry.host_time_ns = meta.host_time_ns;
  entry.dropped_before = meta.dropped_before;

  // One contiguous record: header then payload.
  iovec parts[2] = {{&header, sizeof(header)}, {const_cast<void*>(payload), size}};
  uint64_t done = 0;
  const uint64_t total = sizeof(header) + size;
  bool ok = true;
  while (done < total) {
    // Skip what is written already across the two parts.
    iovec rest[2];
    int n_rest = 0;
    uint64_t skip = done;
    for (const iovec& part : parts) {
      if (skip >= part.iov_len) {
        skip -= part.iov_len;
        continue;
      }
      rest[n_rest++] = {static_cast<char*>(part.iov_base) + skip, part.iov_len - skip};
      skip = 0;
    }
    const ssize_t n =
        ::pwritev(raw_fd_, rest, n_rest, static_cast<off_t>(raw_size_ + done));
    if (n < 0) {
      if (errno == EINTR) continue;
      if (IsDiskFull(errno)) {
        ok = false;
        break;
      }
      ThrowInputError("{}: write failed ({})", raw_path_.string(), std::strerror(errno));
    }
    done += static_cast<uint64_t>(n);
  }
  if (ok && WriteAll(index_fd_, &entry, sizeof(entry))) {
    raw_size_ += total;
    index_size_ += sizeof(entry);
    ++frames_;
    return Result::kOk;
  }
  // Full: cut both files back to the last whole frame. Truncating frees
  // blocks, so it succeeds on a full file system.
  full_ = true;
  if (::ftruncate(raw_fd_, static_cast<off_t>(raw_size_)) != 0 ||
      ::ftruncate(index_fd_, static_cast<off_t>(index_size_)) != 0) {
    ThrowInputError("{}: cannot cut back to the last whole frame ({})",
                    raw_path_.string(), std::strerror(errno));
  }
  return Result::kDiskFull;
}

void RawWriter::Close() {
  for (int* fd : {&raw_fd_, &index_fd_}) {
    if (*fd < 0) continue;
    // fdatasync can fail on a full disk only for data it could not place;
    // every byte counted in raw_size_/index_size_ is already placed.
    ::fdatasync(*fd);
    ::close(*fd);
    *fd = -1;
  }
}

namespace {

struct File {
  explicit File(const fs::path& path) : fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {}
  ~File() {
    if (fd >= 0) ::close(fd);
  }
  bool ReadAt(void* out, size_t size, uint64_t offset) const {
    char* p = static_cast<char*>(out);
    while (size > 0) {
      const ssize_t n = ::pread(fd, p, size, static_cast<off_t>(offset));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      p += n;
      size -= static_cast<size_t>(n);
      offset += static_cast<uint64_t>(n);
    }
    return true;
  }
  int fd;
};

}  // namespace

CameraFrames ReadCameraFrames(const fs::path& dir, const std::string& camera) {
  CameraFrames out;
  out.camera = camera;
  out.raw_path = RawPath(dir, camera);
  const fs::path index_path = IndexPath(dir, camera);
  std::error_code ec;
  const uint64_t raw_size = fs::file_size(out.raw_path, ec);
  if (ec) {
    ThrowInputError("{}: cannot read ({}); is {} a recording?", out.raw_path.string(),
                    ec.message(), dir.string());
  }
  const uint64_t index_size = fs::file_size(index_path, ec);
  if (ec) ThrowInputError("{}: cannot read ({})", index_path.string(), ec.message());
  File index(index_path), raw(out.raw_path);
  if (index.fd < 0 || raw.fd < 0) {
    ThrowInputError("{}: cannot open ({})",
                    (index.fd < 0 ? index_path : out.raw_path).string(),
                    std::strerror(errno));
  }
  IndexHeader header;
  if (index_size < sizeof(header) || !index.ReadAt(&header, sizeof(header), 0) ||
      std::memcmp(header.magic, kIndexMagic, sizeof(kIndexMagic)) != 0 ||
      header.entry_size != sizeof(IndexEntry)) {
    ThrowInputError("{}: not a studio4d frame index (bad header)", index_path.string());
  }
  const auto pixel_format = PixelFormatFromCode(header.pixel_format);
  if (!pixel_format || header.width == 0 || header.height == 0) {
    ThrowInputError("{}: bad image format in the header ({}x{}, pixel format 0x{:08x})",
                    index_path.string(), header.width, header.height,
                    header.pixel_format);
  }
  out.format = {static_cast<int>(header.width), static_cast<int>(header.height),
                *pixel_format};
  // Entries beyond a whole multiple are a write cut short: ignored.
  const uint64_t n = (index_size - sizeof(header)) / sizeof(IndexEntry);
  out.entries.resize(n);
  if (n > 0 &&
      !index.ReadAt(out.entries.data(), n * sizeof(IndexEntry), sizeof(header))) {
    ThrowInputError("{}: read failed", index_path.string());
  }
  uint64_t end = 0;
  for (uint64_t i = 0; i < n; ++i) {
    const IndexEntry& e = out.entries[i];
    FrameHeader fh;
    if (e.offset + sizeof(fh) + e.payload_size > raw_size ||
        !raw.ReadAt(&fh, sizeof(fh), e.offset) || fh.magic != kFrameMagic ||
        fh.frame_id != e.frame_id || fh.payload_size != e.payload_size) {
      ThrowInputError(
          "{}: entry {} (frame id {}) does not match {} at offset {}; the "
          "recording is damaged",
          index_path.string(), i, e.frame_id, out.raw_path.filename().string(), e.offset);
    }
    end = e.offset + sizeof(fh) + e.payload_size;
  }
  // Whole frames after the last indexed one (written, index entry not).
  while (end + sizeof(FrameHeader) <= raw_size) {
    FrameHeader fh;
    if (!raw.ReadAt(&fh, sizeof(fh), end) || fh.magic != kFrameMagic ||
        end + sizeof(fh) + fh.payload_size > raw_size) {
      break;
    }
    IndexEntry e;
    e.offset = end;
    e.payload_size = fh.payload_size;
    e.status = static_cast<uint32_t>(fh.payload_size == 0 ? FrameStatus::kIncomplete
                                                          : FrameStatus::kComplete);
    e.frame_id = fh.frame_id;
    e.camera_time_ns = fh.camera_time_ns;
    e.host_time_ns = fh.host_time_ns;
    if (!out.entries.empty() && fh.frame_id > out.entries.back().frame_id + 1) {
      e.dropped_before =
          static_cast<uint32_t>(fh.frame_id - out.entries.back().frame_id - 1);
    }
    out.entries.push_back(e);
    ++out.recovered;
    end += sizeof(fh) + fh.payload_size;
  }
  out.trailing_bytes = raw_size - end;
  return out;
}

std::vector<uint8_t> ReadPayload(const CameraFrames& frames, const IndexEntry& entry) {
  File raw(frames.raw_path);
  FrameHeader fh;
  std::vector<uint8_t> data(entry.payload_size);
  if (raw.fd < 0 || !raw.ReadAt(&fh, sizeof(fh), entry.offset) ||
      fh.magic != kFrameMagic || fh.frame_id != entry.frame_id ||
      !raw.ReadAt(data.data(), data.size(), entry.offset + sizeof(fh))) {
    ThrowInputError("{}: cannot read frame id {} at offset {}", frames.raw_path.string(),
                    entry.frame_id, entry.offset);
  }
  return data;
}

int RecordingInfo::Find(const std::string& camera) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].config.name == camera) return static_cast<int>(i);
  }
  return -1;
}

void WriteRecordingJson(const fs::path& dir, const RecordingInfo& info) {
  json j;
  j["format"] = "studio4d-raw";
  j["version"] = info.version;
  j["fps"] = info.fps;
  j["trigger"] = info.trigger;
  j["host"] = info.host;
  j["start_host_time_ns"] = info.start_host_time_ns;
  j["stop_host_time_ns"] = info.stop_host_time_ns;
  j["status"] = info.status;
  j["cameras"] = json::array();
  for (const RecordedCamera& c : info.cameras) {
    json cj;
    cj["name"] = c.config.name;
    cj["id"] = c.config.id;
    cj["device_id"] = c.device_id;
    cj["vendor"] = c.vendor;
    cj["model"] = c.model;
    cj["serial"] = c.serial;
    cj["address"] = c.address;
    cj["pixel_format"] = PixelFormatName(c.format.pixel_format);
    cj["width"] = c.format.width;
    cj["height"] = c.format.height;
    if (c.config.exposure_us) cj["exposure_us"] = *c.config.exposure_us;
    if (c.config.gain) cj["gain"] = *c.config.gain;
    cj["white_balance"] = c.config.white_balance;
    cj["frames"] = c.frames;
    cj["incomplete"] = c.incomplete;
    cj["dropped"] = c.dropped;
    cj["ring_drops"] = c.ring_drops;
    cj["lost"] = c.lost;
    if (c.lost) {
      cj["lost_reason"] = c.lost_reason;
      cj["lost_host_time_ns"] = c.lost_host_time_ns;
    }
    cj["first_host_time_ns"] = c.first_host_time_ns;
    cj["last_host_time_ns"] = c.last_host_time_ns;
    j["cameras"].push_back(cj);
  }
  core::WriteFileAtomic(RecordingJsonPath(dir), j.dump(2) + "\n");
}

namespace {

// recording.json's numbers, read only when they are what the field holds:
// nlohmann converts any number to any type, and a float out of the target's
// range (1e300 frames) is undefined behaviour.
template <typename Int>
Int IntegerField(const json& j, const char* key, const fs::path& path,
                 std::optional<Int> fallback = std::nullopt) {
  if (!j.contains(key)) {
    if (fallback) return *fallback;
    ThrowInputError("{}: \"{}\" is missing", path.string(), key);
  }
  const json& v = j[key];
  const uint64_t max = static_cast<uint64_t>(std::numeric_limits<Int>::max());
  const bool fits =
      v.is_number_unsigned() ? v.get<uint64_t>() <= max
      : v.is_number_integer()
          ? v.get<int64_t>() >= 0 && static_cast<uint64_t>(v.get<int64_t>()) <= max
          : false;
  if (!fits) {
    ThrowInputError("{}: \"{}\" must be a whole number in [0, {}], got {}", path.string(),
                    key, max, v.dump());
  }
  return v.get<Int>();
}

double RealField(const json& j, const char* key, const fs::path& path) {
  const json& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    ThrowInputError("{}: \"{}\" must be a number, got {}", path.string(), key, v.dump());
  }
  return v.get<double>();
}

}  // namespace

RecordingInfo ReadRecordingJson(const fs::path& dir) {
  const fs::path path = RecordingJsonPath(dir);
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    ThrowInputError("{}: no recording.json; is {} a folder written by studio4d record?",
                    path.string(), dir.string());
  }
  const std::string text = core::ReadTextFile(path);
  RecordingInfo info;
  try {
    const json j = json::parse(text);
    if (j.value("format", "") != "studio4d-raw") {
      ThrowInputError("{}: not a studio4d raw recording (format is not \"studio4d-raw\")",
                      path.string());
    }
    info.version = IntegerField<int>(j, "version", path);
    if (info.version != 1) {
      ThrowInputError("{}: version {} is newer than this studio4d reads (1)",
                      path.string(), info.version);
    }
    info.fps = RealField(j, "fps", path);
    if (!(info.fps > 0 && info.fps <= 10000))
      ThrowInputError("{}: fps must be in (0, 10000], got {}", path.string(), info.fps);
    info.trigger = j.value("trigger", "off");
    info.host = j.value("host", "");
    info.start_host_time_ns = IntegerField<uint64_t>(j, "start_host_time_ns", path, 0);
    info.stop_host_time_ns = IntegerField<uint64_t>(j, "stop_host_time_ns", path, 0);
    info.status = j.value("status", "");
    for (const json& cj : j.at("cameras")) {
      RecordedCamera c;
      c.config.name = cj.at("name").get<std::string>();
      c.config.id = cj.value("id", "");
      c.device_id = cj.value("device_id", "");
      c.vendor = cj.value("vendor", "");
      c.model = cj.value("model", "");
      c.serial = cj.value("serial", "");
      c.address = cj.value("address", "");
      c.format.pixel_format = ParsePixelFormat(cj.at("pixel_format").get<std::string>(),
                                               path.string() + ": pixel_format");
      c.config.pixel_format = c.format.pixel_format;
      c.format.width = IntegerField<int>(cj, "width", path);
      c.format.height = IntegerField<int>(cj, "height", path);
      if (cj.contains("exposure_us"))
        c.config.exposure_us = RealField(cj, "exposure_us", path);
      if (cj.contains("gain")) c.config.gain = RealField(cj, "gain", path);
      if (cj.contains("white_balance")) {
        c.config.white_balance = cj["white_balance"].get<std::array<double, 3>>();
      }
      c.frames = IntegerField<int64_t>(cj, "frames", path, 0);
      c.incomplete = IntegerField<int64_t>(cj, "incomplete", path, 0);
      c.dropped = IntegerField<int64_t>(cj, "dropped", path, 0);
      c.ring_drops = IntegerField<int64_t>(cj, "ring_drops", path, 0);
      c.lost = cj.value("lost", false);
      c.lost_reason = cj.value("lost_reason", "");
      c.lost_host_time_ns = IntegerField<uint64_t>(cj, "lost_host_time_ns", path, 0);
      c.first_host_time_ns = IntegerField<uint64_t>(cj, "first_host_time_ns", path, 0);
      c.last_host_time_ns = IntegerField<uint64_t>(cj, "last_host_time_ns", path, 0);
      info.cameras.push_back(std::move(c));
    }
  } catch (const json::exception& e) {
    ThrowInputError("{}: malformed ({})", path.string(), e.what());
  }
  if (info.cameras.empty()) ThrowInputError("{}: lists no cameras", path.string());
  return info;
}

}  // namespace studio4d::acquire
