// HugePageBlock: aligned, zeroed, writable memory of the size asked for.
#include "studio4d/core/memory.h"

#include <cstdint>
#include <cstring>

#include <gtest/gtest.h>

namespace studio4d::core {
namespace {

TEST(HugePageBlock, IsAlignedZeroedAndWritable) {
  for (const size_t bytes :
       {size_t{0}, size_t{1}, size_t{5} << 20, (size_t{2} << 20) + 3}) {
    HugePageBlock block(bytes);
    EXPECT_EQ(block.size(), bytes);
    ASSERT_NE(block.data(), nullptr);
    // A 2 MiB boundary starts it, so that the kernel can back it by huge pages.
    EXPECT_EQ(reinterpret_cast<uintptr_t>(block.data()) % (uintptr_t{2} << 20), 0u);
    for (size_t i = 0; i < bytes; i += 4093) EXPECT_EQ(block.data()[i], 0) << i;
    if (bytes > 0) {
      std::memset(block.data(), 0xab, bytes);
      EXPECT_EQ(block.data()[bytes - 1], 0xab);
    }
  }
}

TEST(Memory, FormatsBytesAndKnowsThePeak) {
  EXPECT_GT(PeakResidentBytes(), 0);
  EXPECT_EQ(FormatBytes(1.25e9), "1.25 GB");
  EXPECT_EQ(FormatBytes(470e6), "470 MB");
  EXPECT_EQ(FormatBytes(5e3), "5 kB");
}

}  // namespace
}  // namespace studio4d::core
