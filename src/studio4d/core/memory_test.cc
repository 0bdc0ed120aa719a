// The memory helpers: the peak resident set, and byte counts for messages.
#include "studio4d/core/memory.h"

#include <gtest/gtest.h>

namespace studio4d::core {
namespace {

TEST(Memory, FormatsBytesAndKnowsThePeak) {
  EXPECT_GT(PeakResidentBytes(), 0);
  EXPECT_EQ(FormatBytes(1.25e9), "1.25 GB");
  EXPECT_EQ(FormatBytes(470e6), "470 MB");
  EXPECT_EQ(FormatBytes(5e3), "5 kB");
}

}  // namespace
}  // namespace studio4d::core
