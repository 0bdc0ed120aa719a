// Fingerprints: sensitive to every byte and to how bytes are split, and a
// file's digest is that of its bytes (however the reader splits them).
#include "studio4d/core/fingerprint.h"

#include <gtest/gtest.h>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"

namespace studio4d::core {
namespace {

TEST(Fingerprint, IsStableAndFollowsEveryByte) {
  EXPECT_EQ(Fingerprint().Hex().size(), 16u);
  EXPECT_NE(Fingerprint().Add("ab").Add("c").Hex(),
            Fingerprint().Add("a").Add("bc").Hex());
  EXPECT_NE(Fingerprint().Add(int64_t{1}).Hex(), Fingerprint().Add(int64_t{2}).Hex());
  std::string big(3'000'017, 'x');  // more than the reader's buffer, odd length
  const std::string reference = Fingerprint().Add(big).Hex();
  for (size_t at : {size_t{0}, size_t{31}, size_t{1} << 20, big.size() - 1}) {
    std::string changed = big;
    changed[at] = 'y';
    EXPECT_NE(Fingerprint().Add(changed).Hex(), reference) << at;
  }
}

TEST(Fingerprint, OfAFileIsOfItsBytes) {
  TempDir dir;
  std::string bytes(2'500'003, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 7919 % 251);
  WriteFileAtomic(dir.path() / "a.bin", bytes);
  WriteFileAtomic(dir.path() / "b.bin", bytes);
  EXPECT_EQ(Fingerprint().AddFile(dir.path() / "a.bin").Hex(),
            Fingerprint().AddFile(dir.path() / "b.bin").Hex());
  bytes.back() ^= 1;
  WriteFileAtomic(dir.path() / "b.bin", bytes);
  EXPECT_NE(Fingerprint().AddFile(dir.path() / "a.bin").Hex(),
            Fingerprint().AddFile(dir.path() / "b.bin").Hex());
  ExpectInputError([&] { Fingerprint().AddFile(dir.path() / "none"); }, "none");
}

TEST(FileIo, AtomicWritesLeaveNoTemporary) {
  TempDir dir;
  WriteFileAtomic(dir.path() / "x.json", "{}");
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    ++files;
    EXPECT_FALSE(IsTemporaryPath(entry.path()));
  }
  EXPECT_EQ(files, 1);
  EXPECT_TRUE(IsTemporaryPath(dir.path() / ".x.tmp1234abcd.json"));
  EXPECT_FALSE(IsTemporaryPath(dir.path() / "000001.glb"));
}

}  // namespace
}  // namespace studio4d::core
