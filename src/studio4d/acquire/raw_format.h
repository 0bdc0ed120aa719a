// The raw recording: what `studio4d record` writes and `studio4d extract`
// reads. One folder per take:
//
//   recording.json   the rig as recorded (cameras, their devices and settings),
//                    start time, how it ended, per-camera counts and events
//   <cam>.raw        that camera's frames back to back, each a 32-byte
//                    FrameHeader and the payload exactly as the camera sent it
//   <cam>.idx        a 32-byte IndexHeader, then one 48-byte IndexEntry per
//                    frame: where it is in .raw, its frame id, camera and host
//                    timestamps, its status and how many frames the camera
//                    dropped before it
//
// All integers little-endian. A frame is appended to .raw before its entry
// to .idx, so .idx never points past .raw; the headers in .raw make the index
// rebuildable, and the reader recovers frames written after the last index
// entry (a crash between the two writes). A disk that fills up ends both
// files at the last whole frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "studio4d/acquire/rig_config.h"

namespace studio4d::acquire {

inline constexpr uint32_t kFrameMagic = 0x46443453;  // "S4DF"
inline constexpr char kIndexMagic[8] = {'S', '4', 'D', 'I', 'D', 'X', '0', '1'};

struct FrameHeader {
  uint32_t magic = kFrameMagic;
  uint32_t payload_size = 0;
  uint64_t frame_id = 0;
  uint64_t camera_time_ns = 0;  // the camera's own clock
  uint64_t host_time_ns = 0;    // CLOCK_REALTIME when the frame arrived
};
static_assert(sizeof(FrameHeader) == 32);

struct IndexHeader {
  char magic[8] = {'S', '4', 'D', 'I', 'D', 'X', '0', '1'};
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t pixel_format = 0;  // PFNC code
  uint32_t entry_size = 48;
  uint64_t reserved = 0;
};
static_assert(sizeof(IndexHeader) == 32);

enum class FrameStatus : uint32_t {
  kComplete = 0,
  // Arrived with packets missing: counted and indexed, payload not stored.
  kIncomplete = 1,
};

struct IndexEntry {
  uint64_t offset = 0;  // of the FrameHeader in .raw
  uint32_t payload_size = 0;
  uint32_t status = 0;  // FrameStatus
  uint64_t frame_id = 0;
  uint64_t camera_time_ns = 0;
  uint64_t host_time_ns = 0;
  // Frames the camera numbered between the previous entry and this one that
  // never arrived (frame id gap) or that the recorder could not keep.
  uint32_t dropped_before = 0;
  uint32_t reserved = 0;
};
static_assert(sizeof(IndexEntry) == 48);

// Image geometry of one camera's stream; constant over a recording.
struct StreamFormat {
  int width = 0;
  int height = 0;
  PixelFormat pixel_format = PixelFormat::kBayerRG8;
  size_t payload_bytes() const {
    return static_cast<size_t>(width) * height * BytesPerPixel(pixel_format);
  }
};

// One frame's metadata as the recorder hands it to the writer.
struct FrameMeta {
  uint64_t frame_id = 0;
  uint64_t camera_time_ns = 0;
  uint64_t host_time_ns = 0;
  FrameStatus status = FrameStatus::kComplete;
  uint32_t dropped_before = 0;
};

std::filesystem::path RawPath(const std::filesystem::path& dir,
                              const std::string& camera);
std::filesystem::path IndexPath(const std::filesystem::path& dir,
                                const std::string& camera);
std::filesystem::path RecordingJsonPath(const std::filesystem::path& dir);

// Appends one camera's frames to <cam>.raw and <cam>.idx.
class RawWriter {
 public:
  // Creates both files (InputError if they exist or cannot be created).
  RawWriter(const std::filesystem::path& dir, const std::string& camera,
            const StreamFormat& format);
  ~RawWriter();
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  enum class Result { kOk, kDiskFull };
  // Appends a frame (payload of `size` bytes; 0 for an incomplete frame).
  // kDiskFull when the file system is full: both files are cut back to the
  // last whole frame and every later Append returns kDiskFull. Other write
  // errors are an InputError naming the file.
  Result Append(const FrameMeta& meta, const void* payload, size_t size);
  // Flushes to the device and closes (idempotent; the destructor calls it).
  void Close();

  int64_t frames() const { return frames_; }
  uint64_t bytes() const { return raw_size_ + index_size_; }

 private:
  bool WriteAll(int fd, const void* data, size_t size);
  std::filesystem::path raw_path_, index_path_;
  int raw_fd_ = -1;
  int index_fd_ = -1;
  uint64_t raw_size_ = 0;
  uint64_t index_size_ = 0;
  int64_t frames_ = 0;
  bool full_ = false;
};

// One camera's frames as read back.
struct CameraFrames {
  std::string camera;
  StreamFormat format;
  std::filesystem::path raw_path;
  std::vector<IndexEntry> entries;
  // Whole frames found in .raw after the last index entry (added to entries).
  int recovered = 0;
  // Bytes at the end of .raw that are not a whole frame (ignored).
  uint64_t trailing_bytes = 0;
};

// Reads <cam>.idx and checks it against <cam>.raw. InputError naming the
// file when the index header is bad or an entry points at something that is
// not the frame it says.
CameraFrames ReadCameraFrames(const std::filesystem::path& dir,
                              const std::string& camera);

// Reads the payload of one complete entry (InputError naming the file if it
// cannot be read or its header disagrees with the index).
std::vector<uint8_t> ReadPayload(const CameraFrames& frames, const IndexEntry& entry);

// recording.json.
struct RecordedCamera {
  CameraConfig config;
  StreamFormat format;
  std::string device_id, vendor, model, serial, address;
  // Counts, filled in when the recording ends.
  int64_t frames = 0;      // stored whole
  int64_t incomplete = 0;  // arrived with missing packets
  int64_t dropped = 0;     // frame id gaps: sent by the camera, never arrived
  int64_t ring_drops = 0;  // arrived but the writer fell behind (ring full)
  bool lost = false;       // stopped sending before the recording ended
  std::string lost_reason;
  uint64_t lost_host_time_ns = 0;
  uint64_t first_host_time_ns = 0;
  uint64_t last_host_time_ns = 0;
};

struct RecordingInfo {
  int version = 1;
  double fps = 25.0;
  std::string trigger = "off";
  std::string host;
  uint64_t start_host_time_ns = 0;
  uint64_t stop_host_time_ns = 0;
  // "recording" while it runs; "complete" or "stopped: <why>" afterwards.
  std::string status = "recording";
  std::vector<RecordedCamera> cameras;
  int Find(const std::string& camera) const;  // -1 if absent
};

void WriteRecordingJson(const std::filesystem::path& dir, const RecordingInfo& info);
// InputError naming the file and field when it is not a recording.json.
RecordingInfo ReadRecordingJson(const std::filesystem::path& dir);

}  // namespace studio4d::acquire
