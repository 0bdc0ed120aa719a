// Recording over real GigE Vision: Aravis's camera simulator
// (arv-fake-gv-camera-0.8, one per address) in a network namespace of this
// test's own, 127.0.0.2-4 on its loopback. The test process enters the
// namespace before Aravis starts a thread, so discovery, control and the
// streams, and the studio4d binaries it runs, all stay inside it.
//
// Needs root (network namespaces, tmpfs); without it the test fails, it
// does not skip. Cleanup: the environment's TearDown kills the simulators
// and deletes the namespace; a guard process does the same if this process
// dies first (a crash, ctest's timeout), and a later run removes the
// namespaces of runs whose process is gone.
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <future>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "studio4d/acquire/aravis_camera.h"
#include "studio4d/acquire/extract.h"
#include "studio4d/acquire/recorder.h"
#include "studio4d/acquire/test_streams.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/test_util.h"

extern char** environ;

namespace studio4d::acquire {
namespace {

namespace fs = std::filesystem;
using core::TempDir;

constexpr int kCameras = 3;
constexpr const char* kSimulator = "arv-fake-gv-camera-0.8";
const std::string kNamespacePrefix = "s4d-gige-";

std::string Address(int i) { return "127.0.0." + std::to_string(i + 2); }
std::string Serial(int i) { return "S4DSIM" + std::to_string(i); }

int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs a studio4d command line (inside the namespace: children inherit it).
Result Studio4d(const std::string& args, const fs::path& tmp) {
  const fs::path out = tmp / "stdout.txt", err = tmp / "stderr.txt";
  Result r;
  r.code = Shell(std::string(STUDIO4D_BINARY) + " " + args + " >" + out.string() + " 2>" +
                 err.string());
  r.out = core::ReadTextFile(out);
  r.err = core::ReadTextFile(err);
  return r;
}

class Simulators : public ::testing::Environment {
 public:
  static Simulators* instance;

  void SetUp() override {
    if (geteuid() != 0) {
      FAIL()
          << "gige_test needs root for its network namespace (ip netns add) and tmpfs; "
             "CI runs as root. Run: sudo ctest -R acquire/gige_test";
    }
    if (Shell(std::string("command -v ") + kSimulator + " >/dev/null") != 0 ||
        Shell("command -v ip >/dev/null") != 0) {
      FAIL() << kSimulator
             << " or ip missing: run scripts/install-deps.sh (aravis-tools, "
             << "iproute2)";
    }
    RemoveStaleNamespaces();
    name_ = kNamespacePrefix + std::to_string(getpid());
    ASSERT_EQ(Shell("ip netns add " + name_), 0) << "ip netns add " << name_;
    StartGuard();
    ASSERT_EQ(Shell("ip -n " + name_ + " link set lo up"), 0);
    for (int i = 0; i < kCameras; ++i) {
      ASSERT_EQ(Shell("ip -n " + name_ + " addr add " + Address(i) + "/8 dev lo"), 0);
    }
    const int fd = ::open(("/run/netns/" + name_).c_str(), O_RDONLY | O_CLOEXEC);
    ASSERT_GE(fd, 0) << "open /run/netns/" << name_;
    ASSERT_EQ(setns(fd, CLONE_NEWNET), 0) << std::strerror(errno);
    ::close(fd);
    pids_.assign(kCameras, -1);
    for (int i = 0; i < kCameras; ++i) Start(i);
    ASSERT_TRUE(WaitForCameras(kCameras)) << "the simulators did not appear";
  }

  void TearDown() override {
    for (int i = 0; i < static_cast<int>(pids_.size()); ++i) Kill(i);
    if (!name_.empty()) Shell("ip netns del " + name_ + " 2>/dev/null");
    if (guard_pipe_ >= 0) ::close(guard_pipe_);  // the guard finds nothing left
    if (guard_pid_ > 0) waitpid(guard_pid_, nullptr, 0);
  }

  void Start(int i) {
    if (pids_[i] > 0) return;
    const std::string address = Address(i), serial = Serial(i);
    const std::string log = "/dev/null";
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, log.c_str(), O_WRONLY, 0);
    const char* argv[] = {kSimulator, "-i",           address.c_str(),
                          "-s",       serial.c_str(), nullptr};
    pid_t pid = -1;
    const int rc = posix_spawnp(&pid, kSimulator, &actions, nullptr,
                                const_cast<char* const*>(argv), environ);
    posix_spawn_file_actions_destroy(&actions);
    ASSERT_EQ(rc, 0) << "cannot start " << kSimulator;
    pids_[i] = pid;
  }

  void Kill(int i) {
    if (pids_[i] <= 0) return;
    ::kill(pids_[i], SIGKILL);
    waitpid(pids_[i], nullptr, 0);
    pids_[i] = -1;
  }

  bool WaitForCameras(int n) {
    for (int attempt = 0; attempt < 50; ++attempt) {
      if (static_cast<int>(ListCameras(false).size()) >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

 private:
  // Namespaces of earlier runs whose process is gone (killed before its
  // TearDown and its guard could run).
  void RemoveStaleNamespaces() {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator("/run/netns", ec)) {
      const std::string n = entry.path().filename().string();
      if (n.rfind(kNamespacePrefix, 0) != 0) continue;
      const std::string pid = n.substr(kNamespacePrefix.size());
      if (fs::exists("/proc/" + pid)) continue;
      Shell("for p in $(ip netns pids " + n + "); do kill -9 $p; done; ip netns del " +
            n + " 2>/dev/null");
    }
  }

  // A child in its own session that waits for this process to end (its
  // pipe closes) and then removes what the test made.
  void StartGuard() {
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    guard_pid_ = fork();
    ASSERT_GE(guard_pid_, 0);
    if (guard_pid_ == 0) {
      ::close(fds[1]);
      setsid();
      char c;
      while (::read(fds[0], &c, 1) > 0) {
      }
      const std::string cmd = "for p in $(ip netns pids " + name_ +
                              " 2>/dev/null); do kill -9 $p; done; ip netns del " +
                              name_ + " 2>/dev/null";
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(1);
    }
    ::close(fds[0]);
    guard_pipe_ = fds[1];
    ::fcntl(guard_pipe_, F_SETFD, FD_CLOEXEC);
  }

  std::string name_;
  std::vector<pid_t> pids_;
  pid_t guard_pid_ = -1;
  int guard_pipe_ = -1;
};
Simulators* Simulators::instance = nullptr;

// RIG.json for the simulators.
std::string RigJson(const std::string& pixel_format, int width, int height,
                    const std::string& extra = "", int fps = 25) {
  std::string cams;
  for (int i = 0; i < kCameras; ++i) {
    cams += fmt::format("{}{{\"name\": \"cam{:02d}\", \"id\": \"{}\"}}", i ? ", " : "", i,
                        i == 1 ? "Aravis-Fake-" + Serial(i) : Address(i));
  }
  return fmt::format(R"({{"fps": {}, "pixel_format": "{}", "width": {}, "height": {},
      "exposure_us": 10000, "gain": 0{}, "cameras": [{}]}})",
                     fps, pixel_format, width, height, extra, cams);
}

// The simulator's BayerRG8 image is a function of ((x + y + id) mod 255, x
// parity, y parity) (a colour map of its diagonal ramp, mosaicked): so
// frame id+2 at (x, y) equals frame id at (x + 2, y), and the image is
// constant along anti-diagonals of one parity. Checks that the bytes
// stored are the frame the index says.
void ExpectSimulatorBayerRamp(const CameraFrames& f) {
  const int w = f.format.width, h = f.format.height;
  const std::vector<uint8_t>* previous2 = nullptr;
  std::vector<std::vector<uint8_t>> kept;
  kept.reserve(f.entries.size());
  int checked = 0;
  for (size_t i = 0; i < f.entries.size(); ++i) {
    if (f.entries[i].status != static_cast<uint32_t>(FrameStatus::kComplete)) {
      // An incomplete frame is indexed with no payload (a camera killed
      // while sending one).
      EXPECT_EQ(f.entries[i].payload_size, 0u) << f.camera;
      kept.emplace_back();
      continue;
    }
    kept.push_back(ReadPayload(f, f.entries[i]));
    const std::vector<uint8_t>& p = kept.back();
    bool diagonal = true, varies = false;
    for (int y = 2; y < h && diagonal; ++y) {
      for (int x = 0; x + 2 < w; ++x) {
        diagonal &= p[y * w + x] == p[(y - 2) * w + x + 2];
        varies |= p[y * w + x] != p[y * w];
      }
    }
    EXPECT_TRUE(diagonal && varies) << f.camera << " frame id " << f.entries[i].frame_id;
    previous2 = i >= 2 ? &kept[i - 2] : nullptr;
    if (previous2 && !previous2->empty() &&
        f.entries[i].frame_id == f.entries[i - 2].frame_id + 2) {
      bool shifted = true;
      for (int y = 0; y < h && shifted; ++y) {
        for (int x = 0; x + 2 < w; ++x)
          shifted &= p[y * w + x] == (*previous2)[y * w + x + 2];
      }
      EXPECT_TRUE(shifted) << f.camera << " frame id " << f.entries[i].frame_id;
      ++checked;
    }
  }
  EXPECT_GT(checked, 0) << f.camera;
}

class GigE : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NE(Simulators::instance, nullptr);
    for (int i = 0; i < kCameras; ++i) Simulators::instance->Start(i);
    ASSERT_TRUE(Simulators::instance->WaitForCameras(kCameras));
  }
  void WriteRig(const std::string& json) {
    std::ofstream(tmp_.path() / "RIG.json") << json;
  }
  fs::path Rig() const { return tmp_.path() / "RIG.json"; }
  TempDir tmp_;
};

TEST_F(GigE, ListsEverySimulatorWithItsFormats) {
  const std::vector<DeviceInfo> devices = ListCameras(true);
  ASSERT_EQ(devices.size(), static_cast<size_t>(kCameras));
  for (int i = 0; i < kCameras; ++i) {
    const auto d = std::find_if(devices.begin(), devices.end(), [&](const DeviceInfo& x) {
      return x.serial == Serial(i);
    });
    ASSERT_NE(d, devices.end()) << Serial(i);
    EXPECT_EQ(d->address, Address(i));
    EXPECT_EQ(d->model, "Fake");
    EXPECT_EQ(d->id, "Aravis-Fake-" + Serial(i));
    EXPECT_EQ(d->open_error, "");
    for (const char* f : {"BayerRG8", "RGB8", "Mono8"}) {
      EXPECT_NE(std::find(d->pixel_formats.begin(), d->pixel_formats.end(), f),
                d->pixel_formats.end())
          << f;
    }
  }
  const Result r = Studio4d("cameras", tmp_.path());
  EXPECT_EQ(r.code, 0) << r.err;
  for (int i = 0; i < kCameras; ++i) {
    EXPECT_NE(r.out.find("Aravis-Fake-" + Serial(i)), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("address " + Address(i)), std::string::npos) << r.out;
  }
  EXPECT_NE(r.out.find("pixel formats"), std::string::npos) << r.out;
}

TEST_F(GigE, RecordsEveryFrameOfEverySimulatorAndExtractsThemInSync) {
  // 10 fps: a simulator stamps a frame when its thread wakes, measured up to
  // 30 ms late on a loaded 2-core CI host (real cameras stamp the exposure);
  // a 100 ms period keeps that within a third of it.
  WriteRig(RigJson("BayerRG8", 320, 240, "", 10));
  const RigConfig rig = ReadRigConfig(Rig());
  RecordOptions options;
  options.out_dir = tmp_.path() / "raw";
  options.seconds = 3;
  const RecordReport report = Record(rig, OpenCameras(rig), options);
  EXPECT_EQ(report.info.status, "complete");
  EXPECT_EQ(report.dropped(), 0);
  EXPECT_EQ(report.incomplete(), 0);
  for (const RecordedCamera& c : report.info.cameras) {
    EXPECT_EQ(c.format.width, 320);
    EXPECT_EQ(c.format.height, 240);
    EXPECT_EQ(c.model, "Fake");
    // 3 s at 10 fps. A simulator that wakes late on a loaded host skips
    // the tick (its frame ids stay consecutive: nothing is lost, nothing
    // was sent), hence the lower bound.
    EXPECT_GE(c.frames, 24) << c.config.name;
    EXPECT_LE(c.frames, 32) << c.config.name;
    const CameraFrames f = ReadCameraFrames(options.out_dir, c.config.name);
    ASSERT_EQ(static_cast<int64_t>(f.entries.size()), c.frames);
    for (size_t i = 1; i < f.entries.size(); ++i) {
      const IndexEntry& a = f.entries[i - 1];
      const IndexEntry& b = f.entries[i];
      EXPECT_EQ(b.frame_id, a.frame_id + 1) << c.config.name;
      // Consecutive frames on later ticks: a simulator sleeps to the next
      // multiple of the period, then stamps (late by its wake-up time), so
      // its tick is floor(stamp / period); more than one apart where it
      // skipped a tick.
      EXPECT_GT(b.camera_time_ns / 100'000'000, a.camera_time_ns / 100'000'000)
          << c.config.name << " frame id " << b.frame_id;
      // Arrival after the camera's timestamp, by a transfer time.
      const double lag_ms =
          (static_cast<double>(b.host_time_ns) - b.camera_time_ns) / 1e6;
      EXPECT_GT(lag_ms, -1.0);
      EXPECT_LT(lag_ms, 100.0);
    }
    ExpectSimulatorBayerRamp(f);
  }

  ExtractOptions extract;
  extract.raw_dir = options.out_dir;
  extract.out_dir = tmp_.path() / "capture";
  extract.sync.tolerance = 0.45;
  const ExtractReport er = Extract(extract);
  EXPECT_GE(er.written, 22);
  EXPECT_LE(er.dropped, er.instants / 5);
  const auto sync =
      nlohmann::json::parse(core::ReadTextFile(extract.out_dir / "sync_frames.json"));
  // An oracle independent of extract: a simulator sleeps to the next
  // multiple of the period on the wall clock, then stamps the frame (late by
  // however long its thread took to wake), so a frame's true tick is
  // floor(timestamp / period). In an instant, the cameras' true ticks agree.
  std::vector<CameraFrames> frames;
  for (int c = 0; c < kCameras; ++c) {
    frames.push_back(ReadCameraFrames(options.out_dir, fmt::format("cam{:02d}", c)));
  }
  int complete = 0, agree = 0;
  for (const SyncInstant& instant : er.sync.instants) {
    if (!instant.complete()) continue;
    ++complete;
    std::set<uint64_t> ticks;
    for (int c = 0; c < kCameras; ++c) {
      ticks.insert(frames[c].entries[instant.frame[c]].camera_time_ns / 100'000'000);
    }
    agree += ticks.size() == 1;
  }
  EXPECT_EQ(complete, er.written);
  EXPECT_GE(agree, complete * 9 / 10) << agree << " of " << complete;
  // Every camera has a PNG for each instant written, under the same names
  // (which instants those are depends on which ones a camera missed: the
  // frame index 1 is not always among them).
  std::vector<std::set<std::string>> names(kCameras);
  for (int c = 0; c < kCameras; ++c) {
    for (const auto& entry : fs::directory_iterator(extract.out_dir / "frames" /
                                                    fmt::format("cam{:02d}", c))) {
      if (entry.path().extension() == ".png") names[c].insert(entry.path().filename());
    }
    EXPECT_EQ(static_cast<int>(names[c].size()), er.written) << "cam" << c;
    EXPECT_EQ(names[c], names[0]) << "cam" << c;
  }
}

TEST_F(GigE, RecordsTheCamerasOnePcOwnsFromTheCommandLine) {
  WriteRig(RigJson("RGB8", 160, 120));
  const fs::path raw = tmp_.path() / "raw";
  Result r = Studio4d(fmt::format("record --config {} --out {} --seconds 1.5 --cameras "
                                  "cam00,cam02",
                                  Rig().string(), raw.string()),
                      tmp_.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("complete: 2 cameras"), std::string::npos) << r.err;
  const RecordingInfo info = ReadRecordingJson(raw);
  ASSERT_EQ(info.cameras.size(), 2u);
  EXPECT_EQ(info.cameras[1].config.name, "cam02");
  EXPECT_EQ(info.cameras[1].address, Address(2));
  EXPECT_EQ(info.cameras[0].format.pixel_format, PixelFormat::kRGB8);
  EXPECT_FALSE(fs::exists(raw / "cam01.raw"));
  for (const auto& c : info.cameras) {
    // 1.5 s at 25 fps is 37 frames; a simulator starts streaming some 100 ms
    // after the record starts, more on a loaded machine (33 measured once).
    EXPECT_GE(c.frames, 30) << c.config.name;
    EXPECT_EQ(c.dropped + c.ring_drops + c.incomplete, 0) << c.config.name;
  }
  r = Studio4d(fmt::format("extract --raw {} --out {}", raw.string(),
                           (tmp_.path() / "cap").string()),
               tmp_.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto cj =
      nlohmann::json::parse(core::ReadTextFile(tmp_.path() / "cap/capture.json"));
  EXPECT_EQ(cj["cameras"], nlohmann::json::array({"cam00", "cam02"}));
}

TEST_F(GigE, AKilledCameraLeavesTheOthersRecordingAndTheGapRecorded) {
  WriteRig(RigJson("BayerRG8", 320, 240));
  const RigConfig rig = ReadRigConfig(Rig());
  RecordOptions options;
  options.out_dir = tmp_.path() / "raw";
  options.seconds = 3;
  auto streams = OpenCameras(rig);
  auto recording = std::async(std::launch::async,
                              [&] { return Record(rig, std::move(streams), options); });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const uint64_t killed_ns = HostTimeNs();
  Simulators::instance->Kill(1);
  const RecordReport report = recording.get();
  EXPECT_EQ(report.info.status, "complete");
  const auto& cams = report.info.cameras;
  EXPECT_TRUE(cams[1].lost);
  EXPECT_FALSE(cams[1].lost_reason.empty());
  // Its gap starts at its last frame, just before the kill.
  EXPECT_LT(cams[1].lost_host_time_ns, killed_ns + 50'000'000);
  EXPECT_GT(cams[1].lost_host_time_ns, killed_ns - 100'000'000);
  // Killed 1.5 s after the cameras were opened; starting them takes a while.
  EXPECT_GE(cams[1].frames, 10);
  EXPECT_LE(cams[1].frames, 40);
  for (int c : {0, 2}) {
    EXPECT_FALSE(cams[c].lost) << c;
    EXPECT_GE(cams[c].frames, 60) << c;
    EXPECT_EQ(cams[c].dropped + cams[c].ring_drops + cams[c].incomplete, 0) << c;
  }
  const RecordingInfo info = ReadRecordingJson(options.out_dir);
  EXPECT_TRUE(info.cameras[1].lost);
  for (const auto& c : cams) {
    const CameraFrames f = ReadCameraFrames(options.out_dir, c.config.name);
    // The index holds the complete frames and the incomplete ones (killed
    // in the middle of one: cam01's last may be; seen once in CI).
    EXPECT_EQ(static_cast<int64_t>(f.entries.size()), c.frames + c.incomplete)
        << c.config.name;
    ExpectSimulatorBayerRamp(f);
  }
  ExtractOptions extract;
  extract.raw_dir = options.out_dir;
  extract.out_dir = tmp_.path() / "capture";
  extract.sync.tolerance = 0.45;
  const ExtractReport er = Extract(extract);
  const auto lost =
      std::find_if(er.misses.begin(), er.misses.end(),
                   [](const std::string& m) { return m.rfind("cam01 missed", 0) == 0; });
  ASSERT_NE(lost, er.misses.end());
  EXPECT_NE(lost->find("lost during the take"), std::string::npos) << *lost;
  // After the kill, 1.5 s or more: 35-odd instants missed by cam01, dropped.
  EXPECT_GE(er.dropped, 30);
  EXPECT_GE(er.written, 8);
}

TEST_F(GigE, AFullDiskStopsTheRecordingCleanly) {
  const fs::path mnt = tmp_.path() / "small";
  fs::create_directories(mnt);
  ASSERT_EQ(mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=6m"), 0)
      << std::strerror(errno);
  struct Unmount {
    fs::path path;
    ~Unmount() { umount2(path.c_str(), MNT_DETACH); }
  } unmount{mnt};
  WriteRig(RigJson("Mono8", 512, 512));
  const fs::path raw = mnt / "raw";
  const Result r = Studio4d(fmt::format("record --config {} --out {} --seconds 10",
                                        Rig().string(), raw.string()),
                            tmp_.path());
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("the disk is full; stopping the recording"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("every file readable"), std::string::npos) << r.err;
  const RecordingInfo info = ReadRecordingJson(raw);
  EXPECT_EQ(info.status, "stopped: disk full");
  int64_t total = 0;
  for (const auto& c : info.cameras) {
    const CameraFrames f = ReadCameraFrames(raw, c.config.name);
    EXPECT_EQ(f.trailing_bytes, 0u);
    EXPECT_EQ(f.recovered, 0);
    EXPECT_EQ(static_cast<int64_t>(f.entries.size()), c.frames);
    // Mono8 at 10 ms exposure and gain 0: exactly (x + y + id) mod 255.
    for (const IndexEntry& e : f.entries) {
      EXPECT_TRUE(testing::IsRamp(ReadPayload(f, e), 512, 512, e.frame_id))
          << c.config.name << " frame id " << e.frame_id;
    }
    total += c.frames;
  }
  // 6 MiB less the 1 MiB reserve holds 20 frames of 256 KiB.
  EXPECT_GE(total, 15);
}

// `studio4d live --cameras`: instants assembled from three simulators'
// streams go through the frame path (debayer, segment, hull, colours) and
// live.json counts them. The simulators film a colour ramp, not an actor, so
// the models are not the point here: that every instant offered is done,
// dropped or reported without a model, and that the run ends by itself.
TEST_F(GigE, LiveReconstructsFromTheSimulatorsStreams) {
  const fs::path tiny = tmp_.path() / "tiny";
  Result r =
      Studio4d("synth --preset tiny --frames 1 --out " + tiny.string(), tmp_.path());
  ASSERT_EQ(r.code, 0) << r.err;
  // The tiny rig's first three cameras (cam00..cam02, the simulators' names
  // in RigJson), their background frames and the take's volume.
  core::Rig rig = core::ReadCalibJson(tiny / "truth" / "calib.json");
  rig.cameras.resize(kCameras);
  const fs::path calib = tmp_.path() / "calib3.json";
  core::WriteCalibJson(rig, calib);
  const fs::path cap = tmp_.path() / "cap3";
  nlohmann::json doc = nlohmann::json::parse(core::ReadTextFile(tiny / "capture.json"));
  doc["cameras"] = nlohmann::json::array();
  for (int i = 0; i < kCameras; ++i) {
    const std::string name = fmt::format("cam{:02d}", i);
    doc["cameras"].push_back(name);
    fs::create_directories(cap / "background");
    fs::create_directory_symlink(tiny / "background" / name, cap / "background" / name);
  }
  std::ofstream(cap / "capture.json") << doc.dump(2);
  WriteRig(RigJson("BayerRG8", 320, 240, "", 10));
  const fs::path report = tmp_.path() / "live.json";
  r = Studio4d(
      fmt::format("live --cameras {} --capture {} --calib {} --seconds 3 --report {}",
                  Rig().string(), cap.string(), calib.string(), report.string()),
      tmp_.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json live = nlohmann::json::parse(core::ReadTextFile(report));
  const int offered = live["frames_offered"];
  std::printf(
      "live from the simulators: %d offered, %d done, %d dropped, %d without a model\n",
      offered, live["frames_done"].get<int>(), live["frames_dropped"].get<int>(),
      live["frames_failed"].get<int>());
  // 3 s at 10 fps: the instants whose three frames were taken within half a
  // period of one another (a free-running rig misses a few).
  EXPECT_GE(offered, 15) << live.dump();
  EXPECT_EQ(live["frames_done"].get<int>() + live["frames_dropped"].get<int>() +
                live["frames_failed"].get<int>(),
            offered)
      << live.dump();
  EXPECT_EQ(live["options"]["cameras"], Rig().string());
  // BayerRG8 cameras at half size: their mosaics go in raw, halved by quads.
  EXPECT_EQ(live["options"]["raw_bayer"], true);
}

TEST_F(GigE, BadRigJsonAndUnknownCamerasAreOneLineErrors) {
  const fs::path raw = tmp_.path() / "raw";
  WriteRig(RigJson("BayerRG8", 320, 240, R"(, "exposure": 5)"));
  Result r = Studio4d(fmt::format("record --config {} --out {} --seconds 1",
                                  Rig().string(), raw.string()),
                      tmp_.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err,
            fmt::format("studio4d record: error: {}: unknown field 'exposure' (known: "
                        "cameras, exposure_us, fps, gain, height, packet_size, "
                        "pixel_format, trigger, white_balance, width)\n",
                        Rig().string()));
  WriteRig(R"({"cameras": [{"name": "cam00", "id": "127.0.0.9"}]})");
  r = Studio4d(fmt::format("record --config {} --out {} --seconds 1", Rig().string(),
                           raw.string()),
               tmp_.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(
      r.err.find("cameras[0] (cam00).id: no camera '127.0.0.9' on the network (found: "),
      std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(raw));
}

}  // namespace
}  // namespace studio4d::acquire

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  auto* simulators = new studio4d::acquire::Simulators;
  studio4d::acquire::Simulators::instance = simulators;
  ::testing::AddGlobalTestEnvironment(simulators);
  return RUN_ALL_TESTS();
}
