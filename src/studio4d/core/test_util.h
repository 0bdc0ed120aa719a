// Helpers shared by the unit tests of every module (header-only, test use only).
#pragma once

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

// Directory of the shared test data (../shared next to the checkout), or
// empty if it is not there (users do not have it; tests then skip).
inline std::filesystem::path SharedDataDir() {
#ifdef STUDIO4D_SHARED_DIR
  const std::filesystem::path p = std::filesystem::path(STUDIO4D_SHARED_DIR) / "data";
  if (std::filesystem::exists(p)) return p;
#endif
  return {};
}

}  // namespace studio4d::core
