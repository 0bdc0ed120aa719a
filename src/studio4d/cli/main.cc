// Entry point of the `studio4d` binary: dispatches to one subcommand per file
// and turns exceptions into a one-line error and a non-zero exit code.
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/core/logging.h"
#include "studio4d/core/version.h"

namespace studio4d::cli {

const std::vector<Command>& Commands() {
  static const std::vector<Command> commands = {
      {"demo", "the whole chain on a synthetic capture, measured against its truth",
       RunDemo},
      {"synth", "render a synthetic capture of the virtual studio with ground truth",
       RunSynth},
      {"import-calib",
       "convert Middlebury, COLMAP, OpenCV, P-matrix calibrations to calib.json",
       RunImportCalib},
      {"calibrate",
       "calibrate the rig from chessboard images (calib.json, OpenCV YAML, COLMAP)",
       RunCalibrate},
      {"cameras", "list the GigE Vision cameras on the network (model, serial, formats)",
       RunCameras},
      {"record", "record raw synchronised video from RIG.json's GigE Vision cameras",
       RunRecord},
      {"extract",
       "raw recording -> capture folder (sync by timestamps, debayer, white balance)",
       RunExtract},
      {"led-schedule", "LED ring and trigger plan of a rig (JSON + C header, duty cycle)",
       RunLedSchedule},
      {"make-capture", "a capture folder from one image per camera (and masks)",
       RunMakeCapture},
      {"segment",
       "foreground masks of a capture (spherical colour, rgb, mog2, chroma, dark)",
       RunSegment},
      {"reconstruct", "masks -> visual hull -> closed meshes per frame (PLY + GLB)",
       RunReconstruct},
      {"texture", "colour meshes from the cameras: graph-cut view selection, one atlas",
       RunTexture},
      {"run", "capture -> textured 4D sequence in one command (sequence.json, report)",
       RunRun},
      {"eval", "score a result against a synthetic capture's ground truth", RunEval},
      {"render", "render a mesh from one calibrated camera (CPU rasterizer) to a PNG",
       RunRender},
      {"view", "serve a result folder and the free-viewpoint web viewer (HTTP)", RunView},
      {"live",
       "replay a capture as live cameras, reconstruct as frames arrive, stream to the "
       "viewer",
       RunLive},
      {"compose",
       "export a mixed-reality scene (scene.json) as one GLB, still or animated",
       RunCompose},
  };
  return commands;
}

int ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "studio4d %s: error: %s (see studio4d %s --help)\n",
                 app.get_name().c_str(), e.what(), app.get_name().c_str());
    return 2;
  }
  return -1;
}

namespace {

void PrintUsage(std::FILE* out) {
  std::fprintf(
      out,
      "studio4d %s: software of a 4D reconstruction studio\n\n"
      "usage: studio4d <command> [options]   (studio4d <command> --help)\n\ncommands:\n",
      kVersion);
  for (const auto& c : Commands()) std::fprintf(out, "  %-14s %s\n", c.name, c.summary);
}

// glibc's malloc keeps its heaps in transparent huge pages only when the
// glibc.malloc.hugetlb tunable says so, and it reads tunables from the
// environment when a process starts. The frame path's working data (each
// camera's background model, the images, masks, depth buffers, the hull's
// bricks) is read a few hundred bytes of a row at a time, each row on a
// 4 KiB page of its own, and a frame's first pass over new blocks faults
// them in page by page, which costs some microseconds a page on a VM. In
// 2 MiB pages on the 2-core VM (docs/BENCHMARKS.md): the live frame took
// 5-11% less CPU (Intel host), and `run` 10-19% less time a frame at its
// defaults and 3-10% at 5 mm with the atlas, with half the set-up time (AMD
// host, memory full of page cache or not). So `live` and `run` run
// themselves again, once, with the tunable added, unless the environment
// already names it (GLIBC_TUNABLES=glibc.malloc.hugetlb=0 opts out), the
// kernel has no transparent huge pages, or a sanitizer owns the allocator.
// One earlier measurement went the other way: `run` 15-25% slower on the
// Intel host, where the cause (compaction for each new huge page?) was not
// found.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define STUDIO4D_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define STUDIO4D_SANITIZED 1
#endif
#endif
constexpr char kHugeTlbTunable[] = "glibc.malloc.hugetlb";
constexpr char kHugeTlbOn[] = "glibc.malloc.hugetlb=1";
void RunAgainWithHugePageHeaps(int argc, char** argv) {
#ifndef STUDIO4D_SANITIZED
  if (argc < 2 || (std::strcmp(argv[1], "live") != 0 && std::strcmp(argv[1], "run") != 0))
    return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables != nullptr && std::strstr(tunables, kHugeTlbTunable) != nullptr) return;
  std::FILE* mode = std::fopen("/sys/kernel/mm/transparent_hugepage/enabled", "r");
  if (mode == nullptr) return;
  char line[128] = {};
  const bool read = std::fgets(line, sizeof line, mode) != nullptr;
  std::fclose(mode);
  if (!read || std::strstr(line, "[never]") != nullptr) return;
  std::string value = kHugeTlbOn;
  if (tunables != nullptr && *tunables) value = std::string(tunables) + ":" + value;
  if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  // Not run again (no /proc): go on with ordinary pages, and without the
  // variable, which would otherwise pass to the processes this one starts.
  if (tunables != nullptr) {
    setenv("GLIBC_TUNABLES", tunables, 1);
  } else {
    unsetenv("GLIBC_TUNABLES");
  }
#else
  (void)argc;
  (void)argv;
#endif
}

}  // namespace
}  // namespace studio4d::cli

int main(int argc, char** argv) {
  using namespace studio4d;
  cli::RunAgainWithHugePageHeaps(argc, argv);
  // Every frame allocates images, masks and meshes of a few MB each. By
  // default glibc maps such blocks fresh and unmaps them at free, so each
  // frame faults its pages in again: on a VM that costs a fifth of a live
  // frame's work. Kept on the heap instead, they are reused frame after frame.
  // 32 MiB is the largest threshold glibc accepts (half its 64 MiB arena
  // heaps; mallopt refuses more and leaves the threshold moving with each
  // free, which made a 5 mm run fault twice the pages); blocks beyond it
  // (a fine hull's grids) are still mapped.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  spdlog::set_default_logger(spdlog::stderr_color_mt("studio4d"));
  spdlog::set_pattern("[%H:%M:%S.%e] %^%l%$ %v");
  core::SilenceLibraryLogs();
  // STUDIO4D_LOG_LEVEL=debug|info|warn|error|off: how much goes to stderr.
  if (const char* level = std::getenv("STUDIO4D_LOG_LEVEL"); level && *level) {
    try {
      core::SetLogLevel(level);
    } catch (const InputError& e) {
      std::fprintf(stderr, "studio4d: error: STUDIO4D_LOG_LEVEL: %s\n", e.what());
      return 2;
    }
  }
  if (const char* tunables = std::getenv("GLIBC_TUNABLES");
      tunables != nullptr && std::strstr(tunables, cli::kHugeTlbOn) != nullptr) {
    spdlog::debug("malloc: heaps in transparent huge pages (GLIBC_TUNABLES={})",
                  tunables);
  }
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    cli::PrintUsage(stdout);
    return argc < 2 ? 2 : 0;
  }
  if (!std::strcmp(argv[1], "--version")) {
    std::printf("studio4d %s\n", kVersion);
    return 0;
  }
  for (const auto& command : cli::Commands()) {
    if (command.name != std::string(argv[1])) continue;
    try {
      return command.run(argc - 1, argv + 1);
    } catch (const InputError& e) {
      std::fprintf(stderr, "studio4d %s: error: %s\n", command.name, e.what());
      return 1;
    } catch (const std::exception& e) {
      // One line even when a library's message has several (OpenCV's do).
      std::string what = e.what();
      for (char& c : what) c = c == '\n' ? ' ' : c;
      std::fprintf(stderr, "studio4d %s: internal error: %s (please report this)\n",
                   command.name, what.c_str());
      return 3;
    }
  }
  std::fprintf(stderr,
               "studio4d: unknown command '%s'; run 'studio4d --help' for the list\n",
               argv[1]);
  return 2;
}
