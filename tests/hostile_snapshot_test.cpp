// FileSnapshot: the private, sealed copy of an input that a pre-check and a
// library both read (the VDB reader), so a file changed between the two reads
// cannot pass the check with one content and be read with another.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/error.h"
#include "common/file_snapshot.h"
#include "common/memory_budget.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using deepref::Error;
using deepref::FileSnapshot;
using deepref::testing::readFileText;
using deepref::testing::scratchDir;
using deepref::testing::writeFileText;

namespace {

int openDescriptors() {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

std::string errorOf(const std::string& path) {
  try {
    FileSnapshot snapshot(path, "s.json: volumes[0]");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(FileSnapshot, ReadsTheFileAsItWasWhateverHappensToItLater) {
  if (!fs::exists("/proc/self/fd")) GTEST_SKIP() << "no /proc here: FileSnapshot reads the file itself";
  const std::string dir = scratchDir("snapshot_later");
  const std::string path = dir + "/grid.vdb";
  writeFileText(path, "checked content");
  const FileSnapshot snapshot(path, "s.json: volumes[0]");
  ASSERT_TRUE(snapshot.isPrivate());
  EXPECT_NE(snapshot.path(), path);
  EXPECT_EQ(snapshot.size(), 15u);
  writeFileText(path, "rewritten in place, longer");  // same inode, truncated and written
  EXPECT_EQ(readFileText(snapshot.path()), "checked content");
  writeFileText(dir + "/other.vdb", "swapped");
  fs::rename(dir + "/other.vdb", path);  // another file put in its place
  EXPECT_EQ(readFileText(snapshot.path()), "checked content");
  EXPECT_EQ(readFileText(snapshot.path()), "checked content") << "a second reader sees the same bytes";
}

TEST(FileSnapshot, TheCopyIsSealedAgainstWritesAndSizeChanges) {
  if (!fs::exists("/proc/self/fd")) GTEST_SKIP() << "no /proc here: FileSnapshot reads the file itself";
  const std::string dir = scratchDir("snapshot_sealed");
  writeFileText(dir + "/a.vdb", "sealed bytes");
  const FileSnapshot snapshot(dir + "/a.vdb", "a");
  ASSERT_TRUE(snapshot.isPrivate());
  const int fd = ::open(snapshot.path().c_str(), O_RDWR);  // reopening is allowed; changing is not
  ASSERT_GE(fd, 0) << snapshot.path();
  errno = 0;
  EXPECT_EQ(::write(fd, "x", 1), -1);
  EXPECT_EQ(errno, EPERM);
  EXPECT_EQ(::ftruncate(fd, 0), -1);
  EXPECT_EQ(::ftruncate(fd, 100), -1);
  ::close(fd);
  EXPECT_EQ(readFileText(snapshot.path()), "sealed bytes");
}

TEST(FileSnapshot, ClosesItsCopyWhenDestroyed) {
  if (!fs::exists("/proc/self/fd")) GTEST_SKIP() << "no /proc here";
  const std::string dir = scratchDir("snapshot_close");
  writeFileText(dir + "/a.vdb", "x");
  const int before = openDescriptors();
  std::string copyPath;
  {
    const FileSnapshot snapshot(dir + "/a.vdb", "a");
    copyPath = snapshot.path();
    EXPECT_EQ(openDescriptors(), before + 1);
  }
  EXPECT_EQ(openDescriptors(), before);
  EXPECT_FALSE(fs::exists(copyPath) && readFileText(copyPath) == "x");
}

TEST(FileSnapshot, RefusesWithOneLineWhatCannotBeCopied) {
  const std::string dir = scratchDir("snapshot_refuse");
  EXPECT_EQ(errorOf(dir + "/missing.vdb"), "s.json: volumes[0]: no such file");
  EXPECT_EQ(errorOf(dir), "s.json: volumes[0]: is a directory, not a file");
  const std::string fifo = dir + "/fifo.vdb";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(errorOf(fifo), "s.json: volumes[0]: is a FIFO, not a regular file") << "a FIFO is refused without blocking";
  const std::string big = dir + "/big.vdb";
  writeFileText(big, std::string(size_t{3} << 20, 'v'));
  const uint64_t budget = deepref::memoryBudget();
  deepref::setMemoryBudget(uint64_t{2} << 20, false);
  const std::string overBudget = errorOf(big);
  deepref::setMemoryBudget(budget, false);
  EXPECT_EQ(overBudget, "s.json: volumes[0]: the file's copy in memory needs 3.0 MiB, more than the memory budget of "
                        "2.0 MiB (--max-memory)");
}

TEST(FileSnapshot, MessagesNameTheFileNotItsCopy) {
  const std::string dir = scratchDir("snapshot_message");
  const std::string path = dir + "/cloud.vdb";
  writeFileText(path, "x");
  const FileSnapshot snapshot(path, "a");
  const std::string p = snapshot.path();
  EXPECT_EQ(snapshot.withOriginalPath("IoError: could not read " + p + " (truncated)"),
            "IoError: could not read " + path + " (truncated)");
  EXPECT_EQ(snapshot.withOriginalPath(p + " and " + p), path + " and " + path);
  if (snapshot.isPrivate()) {
    EXPECT_EQ(snapshot.withOriginalPath(p + "7"), p + "7") << "another descriptor's path is not this file";
  }
  EXPECT_EQ(snapshot.withOriginalPath("no path"), "no path");
}
