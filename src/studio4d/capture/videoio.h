// OpenCV's videoio header without the C++20 deprecation warnings its enums
// raise (arithmetic between enumerations), which -Werror would turn fatal.
#pragma once

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-enum-enum-conversion"
#include <opencv2/videoio.hpp>
#pragma GCC diagnostic pop
