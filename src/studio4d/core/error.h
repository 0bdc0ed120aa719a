// Error types and precondition checks shared by every module.
//
// Two kinds of failure, kept apart on purpose:
//  - InputError: the user's data is wrong (a missing file, a corrupt image, a
//    calibration that does not converge). The message says what, where, and
//    what to do; the CLI prints it on one line and exits non-zero.
//  - Error from S4D_CHECK: a caller broke a documented precondition. The
//    message carries file:line, like COLMAP's THROW_CHECK, because it points
//    at code, not at data.
#pragma once

#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace studio4d {

// Base of every exception studio4d throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input from a user: the message is meant to be read by that user.
class InputError : public Error {
 public:
  using Error::Error;
};

// What S4D_CHECK throws: what() carries file:line and the condition, for a
// developer; message() is the sentence alone, for a caller that turns a
// failed option check into an InputError a user reads (no source line).
class CheckError : public Error {
 public:
  CheckError(const std::string& what, std::string message)
      : Error(what), message_(std::move(message)) {}
  const std::string& message() const { return message_; }

 private:
  std::string message_;
};

namespace internal {
[[noreturn]] void ThrowCheckFailure(const char* file, int line, const char* condition,
                                    const std::string& message);
}  // namespace internal

// Throws InputError with a formatted message.
template <typename... Args>
[[noreturn]] void ThrowInputError(fmt::format_string<Args...> format, Args&&... args) {
  throw InputError(fmt::format(format, std::forward<Args>(args)...));
}

// Runs options.Check() on options a user chose (flags, files): a failed
// precondition there is the user's to fix, so it becomes an InputError with
// the sentence alone, never a source line.
template <typename Options>
void CheckUserOptions(const Options& options) {
  try {
    options.Check();
  } catch (const InputError&) {
    throw;
  } catch (const CheckError& e) {
    throw InputError("bad option: " + e.message());
  }
}

}  // namespace studio4d

// S4D_CHECK(condition, "format {}", args...): throws studio4d::Error naming
// file:line and the failed condition when `condition` is false.
#define S4D_CHECK(condition, ...)                                             \
  do {                                                                        \
    if (!(condition)) {                                                       \
      ::studio4d::internal::ThrowCheckFailure(__FILE__, __LINE__, #condition, \
                                              ::fmt::format(__VA_ARGS__));    \
    }                                                                         \
  } while (false)
