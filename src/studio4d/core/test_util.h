// Helpers shared by the unit tests of every module (header-only, test use only).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"

namespace studio4d::core {

// A fresh folder under the system temp dir, removed with its contents.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("studio4d_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Expects `f` to throw InputError whose one-line message contains `fragment`.
inline void ExpectInputError(const std::function<void()>& f,
                             const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "expected InputError containing '" << fragment << "'";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "not one line: " << message;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InputError, got: " << e.what();
  }
}

// Directory of the shared test data (../shared/data next to the checkout),
// or empty if it is not there (users do not have it; tests then skip).
// CTest passes the folder in STUDIO4D_SHARED_DIR, at run time rather than as
// a compile definition: a definition would put the checkout's path into every
// test's compile command, and a clone elsewhere would then miss ccache for
// all of them. A test run by hand looks beside the source tree that holds its
// build folder (build/tests/<test> -> ../../../shared).
inline std::filesystem::path SharedDataDir() {
  std::filesystem::path shared;
  if (const char* env = std::getenv("STUDIO4D_SHARED_DIR"); env && *env) {
    shared = env;
  } else {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) return {};
    shared = exe.parent_path().parent_path().parent_path().parent_path() / "shared";
  }
  const std::filesystem::path data = shared / "data";
  std::error_code ec;
  if (std::filesystem::exists(data, ec)) return data;
  return {};
}

}  // namespace studio4d::core
