// AtomicOutputFile and OutputSet in-process: unnamed temporaries leave no name
// behind, the named fallback is removed, only regular files are replaced,
// symlinks are written through, stale temporaries of dead processes are swept,
// and an output set commits all or nothing, in order.
#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using deepref::AtomicOutputFile;
using deepref::Error;
using deepref::OutputSet;
using deepref::testing::readFileText;
using deepref::testing::scratchDir;
using deepref::testing::writeFileText;

namespace {

std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

/// A pid that surely belonged to a process and is now dead (a reaped child).
pid_t deadPid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  return child;
}

/// Sets DEEPREF_NO_O_TMPFILE for one scope.
struct NamedFallback {
  NamedFallback() { setenv("DEEPREF_NO_O_TMPFILE", "1", 1); }
  ~NamedFallback() { unsetenv("DEEPREF_NO_O_TMPFILE"); }
};

}  // namespace

TEST(AtomicOutputFile, UnnamedTemporaryLeavesNoNameWhileWritingAndAfterAbandon) {
  const std::string dir = scratchDir("unnamed");
  const std::string path = dir + "/out.txt";
  {
    AtomicOutputFile out(path);
    EXPECT_EQ(out.tempPath().rfind("/proc/self/fd/", 0), 0u) << out.tempPath();
    writeFileText(out.tempPath(), "partial");
    EXPECT_TRUE(entries(dir).empty());
  }
  EXPECT_TRUE(entries(dir).empty());
}

TEST(AtomicOutputFile, CommitCreatesThenReplacesARegularFileAtomically) {
  const std::string dir = scratchDir("replace");
  const std::string path = dir + "/out.txt";
  for (const std::string text : {"first", "second, longer"}) {
    AtomicOutputFile out(path);
    writeFileText(out.tempPath(), text);
    EXPECT_EQ(readFileText(path), text == "first" ? "" : "first");  // the old content until commit
    out.commit();
    EXPECT_EQ(readFileText(path), text);
    EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
  }
}

TEST(AtomicOutputFile, NamedFallbackIsHiddenRegisteredAndRemoved) {
  NamedFallback fallback;
  const std::string dir = scratchDir("named");
  const std::string path = dir + "/out.txt";
  {
    AtomicOutputFile out(path);
    const std::string name = fs::path(out.tempPath()).filename().string();
    EXPECT_EQ(name.rfind(".out.txt.tmp-" + std::to_string(getpid()) + "-", 0), 0u) << name;
    EXPECT_TRUE(fs::exists(out.tempPath()));
  }
  EXPECT_TRUE(entries(dir).empty());
  AtomicOutputFile out(path);
  writeFileText(out.tempPath(), "done");
  out.commit();
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
  AtomicOutputFile pending(path);
  deepref::removeTemporariesOnSignal();  // what the executable's handler does
  EXPECT_FALSE(fs::exists(pending.tempPath()));
  EXPECT_EQ(readFileText(path), "done");
}

TEST(AtomicOutputFile, RefusesFifoSocketDirectoryAndDevice) {
  const std::string dir = scratchDir("special");
  const std::string fifo = dir + "/fifo.exr";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_NE(errorOf([&] { AtomicOutputFile out(fifo); }).find("fifo.exr: is a FIFO;"), std::string::npos);
  EXPECT_TRUE(fs::is_fifo(fifo));

  const std::string sock = dir + "/s.exr";
  const int s = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", sock.c_str());
  if (sock.size() < sizeof addr.sun_path && bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    EXPECT_NE(errorOf([&] { AtomicOutputFile out(sock); }).find("is a socket"), std::string::npos);
  }
  close(s);

  EXPECT_NE(errorOf([&] { AtomicOutputFile out(dir); }).find("is a directory"), std::string::npos);
  EXPECT_NE(errorOf([&] { AtomicOutputFile out("/dev/null"); }).find("/dev/null: is a character device"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { AtomicOutputFile out(dir + "/missing/x.exr"); }).find("does not exist"),
            std::string::npos);
}

TEST(AtomicOutputFile, RefusesAFileThatBecameAFifoBeforeCommit) {
  const std::string dir = scratchDir("late");
  const std::string path = dir + "/out.txt";
  AtomicOutputFile out(path);
  writeFileText(out.tempPath(), "x");
  ASSERT_EQ(mkfifo(path.c_str(), 0644), 0);
  EXPECT_NE(errorOf([&] { out.commit(); }).find("is a FIFO"), std::string::npos);
  EXPECT_TRUE(fs::is_fifo(path));
}

TEST(AtomicOutputFile, WritesThroughASymlinkAndKeepsIt) {
  const std::string dir = scratchDir("symlink");
  fs::create_directories(dir + "/real");
  writeFileText(dir + "/real/target.txt", "old");
  fs::create_symlink("real/target.txt", dir + "/link.txt");
  AtomicOutputFile out(dir + "/link.txt");
  writeFileText(out.tempPath(), "new");
  out.commit();
  EXPECT_TRUE(fs::is_symlink(dir + "/link.txt"));
  EXPECT_EQ(readFileText(dir + "/real/target.txt"), "new");
  EXPECT_EQ(entries(dir + "/real"), std::vector<std::string>{"target.txt"});

  fs::create_symlink("nowhere.txt", dir + "/dangling.txt");
  EXPECT_NE(errorOf([&] { AtomicOutputFile o(dir + "/dangling.txt"); }).find("symlink to a missing file"),
            std::string::npos);
  fs::create_symlink("/dev/null", dir + "/null.txt");
  EXPECT_NE(errorOf([&] { AtomicOutputFile o(dir + "/null.txt"); }).find("is a symlink to a character device"),
            std::string::npos);
}

TEST(AtomicOutputFile, SweepsOnlyExactStaleTemporariesOfDeadProcesses) {
  const std::string dir = scratchDir("stale");
  const std::string dead = std::to_string(deadPid());
  const std::vector<std::string> stale = {".out.exr.tmp-" + dead + "-0", ".a.b.png.tmp-" + dead + "-17"};
  const std::vector<std::string> kept = {
      ".out.exr.tmp-1-0",                              // pid 1 is alive
      ".out.exr.tmp-" + std::to_string(getpid()) + "-3",  // ours
      "out.exr.tmp-" + dead + "-0",                    // not hidden
      ".out.exr.tmp-" + dead + "-0x",                  // trailing junk
      ".out.exr.tmp-" + dead,                          // no counter
      "..tmp-" + dead + "-0",                          // no NAME
      ".out.exr.tmp" + dead + "-0",                    // no dash
  };
  for (const auto& n : stale) writeFileText(dir + "/" + n, "stale");
  for (const auto& n : kept) writeFileText(dir + "/" + n, "keep");
  fs::create_directory(dir + "/.d.tmp-" + dead + "-1");  // not a regular file
  {
    AtomicOutputFile out(dir + "/new.exr");  // opening an output sweeps its folder
  }
  std::vector<std::string> expect = kept;
  expect.push_back(".d.tmp-" + dead + "-1");
  std::sort(expect.begin(), expect.end());
  EXPECT_EQ(entries(dir), expect);
  EXPECT_EQ(deepref::removeStaleTemporaries(dir), 0u);
}

TEST(OutputSet, CommitsNothingUntilAllAreFinishedThenAllInOrder) {
  const std::string dir = scratchDir("set");
  const std::string a = dir + "/a.exr", b = dir + "/b.png", c = dir + "/c.json";
  {
    OutputSet set({a, "", b, c});
    for (const std::string& p : {c, a}) {
      AtomicOutputFile out(p);
      writeFileText(out.tempPath(), p);
      out.commit();
    }
    EXPECT_TRUE(entries(dir).empty());
    EXPECT_EQ(readFileText(set.readablePath(a)), a);  // readable before commit
    EXPECT_NE(errorOf([&] { set.readablePath(b); }).find("not finished"), std::string::npos);
    EXPECT_NE(errorOf([&] { set.commit(); }).find("nothing written: " + b), std::string::npos);
    EXPECT_TRUE(entries(dir).empty());
  }
  EXPECT_TRUE(entries(dir).empty());  // the abandoned set discarded its temporaries

  OutputSet set({a, b, c});
  for (const std::string& p : {c, b, a}) {
    AtomicOutputFile out(p);
    writeFileText(out.tempPath(), p);
    out.commit();
  }
  ASSERT_EQ(mkfifo(b.c_str(), 0644), 0);  // b cannot go in place: a is committed before it, c not
  const std::string message = errorOf([&] { set.commit(); });
  EXPECT_NE(message.find("b.png: is a FIFO"), std::string::npos) << message;
  EXPECT_NE(message.find("already written: " + a), std::string::npos) << message;
  EXPECT_EQ(readFileText(a), a);
  EXPECT_FALSE(fs::exists(c));
}

TEST(OutputSet, NamedFallbackTemporariesGoInPlaceOnCommit) {
  NamedFallback fallback;
  const std::string dir = scratchDir("setnamed");
  const std::string a = dir + "/a.txt", b = dir + "/b.txt";
  OutputSet set({b, a});
  for (const std::string& p : {a, b}) {
    AtomicOutputFile out(p);
    writeFileText(out.tempPath(), p);
    out.commit();
  }
  EXPECT_EQ(entries(dir).size(), 2u);  // two hidden temporaries
  set.commit();
  EXPECT_EQ(entries(dir), (std::vector<std::string>{"a.txt", "b.txt"}));
  EXPECT_EQ(readFileText(b), b);
}
