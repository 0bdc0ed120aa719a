// Out-of-line part of the precondition checks.
#include "studio4d/core/error.h"

#include <cstring>

namespace studio4d::internal {

void ThrowCheckFailure(const char* file, int line, const char* condition,
                       const std::string& message) {
  // Keep only the path below src/ so messages do not depend on the checkout.
  const char* shown = std::strstr(file, "studio4d/");
  throw CheckError(fmt::format("{}:{}: check failed: {}{}{}", shown ? shown : file, line,
                               condition, message.empty() ? "" : ": ", message),
                   message.empty() ? std::string(condition) : message);
}

}  // namespace studio4d::internal
