// What every fuzz target shares: the input as a file (the readers take
// paths, as users give them), and the one outcome allowed besides success,
// an InputError. Anything else (a crash, a sanitizer report, a CheckError or
// another exception escaping) is a bug the target lets through to libFuzzer.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <spdlog/spdlog.h>

#include "studio4d/core/error.h"

namespace studio4d::fuzz {

// A folder of this process's own, made once (libFuzzer runs inputs one after
// another in one process).
inline const std::filesystem::path& WorkDir() {
  // Never destroyed: the exit handler below still needs it.
  static const std::filesystem::path* const dir = [] {
    spdlog::set_level(spdlog::level::off);  // warnings about repaired files
    const auto* base =
        new std::filesystem::path(std::filesystem::temp_directory_path() /
                                  ("studio4d-fuzz-" + std::to_string(getpid())));
    std::filesystem::create_directories(*base);
    // Gone when the process ends normally (libFuzzer's time limit, a replay);
    // a crash leaves it for a look.
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(WorkDir(), ignored);
    });
    return base;
  }();
  return *dir;
}

inline std::filesystem::path WriteInput(const std::string& name, const uint8_t* data,
                                        size_t size) {
  const std::filesystem::path path = WorkDir() / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// Runs `read`; an InputError is the reader doing its job.
template <typename Read>
int Expect(Read&& read) {
  try {
    read();
  } catch (const InputError&) {
  }
  return 0;
}

}  // namespace studio4d::fuzz
