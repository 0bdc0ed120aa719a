// The project version, from CMake's project() at configure time.
#pragma once

namespace studio4d {
inline constexpr const char* kVersion = STUDIO4D_VERSION;
}
