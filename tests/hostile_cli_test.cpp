// deepref under hostile conditions, as a real process: renders killed with
// SIGKILL at pseudo-random moments never leave a partial file, nor a temporary
// but the complete hidden link of the two-system-call commit window when an
// output is replaced (swept by the next run);
// SIGINT, SIGTERM and SIGHUP remove the temporaries and exit 128 + signal; the
// named fallback's leftovers of a killed run are swept by the next run; an
// output that is a FIFO or a device is refused.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "deep/exr/deep_exr.h"
#include "deep/testcases.h"
#include "tests/cli_test_support.h"

namespace fs = std::filesystem;
using namespace deepref::testing;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kScene = std::string(DEEPREF_SOURCE_DIR) + "/scenes/transparent_sphere.json";
// Long enough that the kills land in every phase (load, trace, the writes).
const std::vector<std::string> kRenderFlags = {"--resolution", "160x120", "--spp-per-cell", "2", "--threads", "2",
                                               "--quiet"};

std::vector<std::string> renderArgs(const std::string& dir) {
  std::vector<std::string> args = {"render", kScene, "-o", dir + "/out.exr", "--legacy", dir + "/out.legacy.exr"};
  args.insert(args.end(), kRenderFlags.begin(), kRenderFlags.end());
  return args;
}

/// Starts deepref with `args`, stdout and stderr to `log`; `named` forces the named-temporary fallback.
pid_t spawn(const std::vector<std::string>& args, const std::string& log, bool named) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(fd, 1);
  dup2(fd, 2);
  if (named) setenv("DEEPREF_NO_O_TMPFILE", "1", 1);
  std::vector<char*> argv = {const_cast<char*>(DEEPREF_CLI)};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  execv(DEEPREF_CLI, argv.data());
  _exit(127);
}

/// The exit status, or minus the signal that killed the process (so that a
/// handler's _exit(130) is told apart from death by an unhandled SIGINT).
int waitFor(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::vector<std::string> temporaries(const std::string& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name[0] == '.' || name.find(".tmp-") != std::string::npos) found.push_back(name);
  }
  return found;
}

/// `path` reads back as the complete output `name` (one of render's five).
void expectComplete(const std::string& path, const std::string& name, const std::string& when) {
  try {
    if (name == "out.exr" || name == "out.legacy.exr") {
      deepref::deep::exr::readDeep(path);
    } else if (name == "out.beauty.exr") {
      deepref::deep::exr::readFlat(path);
    } else if (name == "out.png") {
      EXPECT_EQ(readPng(path).width, 160) << when << ": " << name;
    } else if (name == "out.report.json") {
      EXPECT_TRUE(nlohmann::json::parse(readText(path)).contains("outputs")) << when;
    } else {
      ADD_FAILURE() << when << ": unexpected file " << name;
    }
  } catch (const std::exception& ex) {
    ADD_FAILURE() << when << ": " << name << " is not complete: " << ex.what();
  }
}

/// The output a commit-window link `.NAME.tmp-PID-N` of process `pid` stands for, or "".
std::string commitLinkOf(const std::string& temporary, pid_t pid) {
  const std::string tag = ".tmp-" + std::to_string(pid) + "-";
  const size_t at = temporary.rfind(tag);
  if (temporary[0] != '.' || at == std::string::npos || at < 2) return "";
  const std::string n = temporary.substr(at + tag.size());
  if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos) return "";
  return temporary.substr(1, at - 1);
}

/// Every file in `dir` is a complete output and none is a temporary; returns how many there are.
/// With `killed`, the one thing a SIGKILL may leave (docs/robustness.md, "Commit") is allowed:
/// the hidden link of a finished output made to replace an existing one, killed between its
/// linkat() and rename(); it must be complete, and `*commitLinks` counts it.
int expectOnlyCompleteOutputs(const std::string& dir, const std::string& when, pid_t killed = 0,
                              int* commitLinks = nullptr) {
  int files = 0;
  for (const std::string& t : temporaries(dir)) {
    const std::string output = killed ? commitLinkOf(t, killed) : "";
    if (output.empty() || !fs::exists(dir + "/" + output)) {
      ADD_FAILURE() << when << ": temporary left: " << t;
      continue;
    }
    expectComplete(dir + "/" + t, output, when + " (commit link " + t + ")");
    if (commitLinks) ++*commitLinks;
  }
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name[0] == '.') continue;
    ++files;
    expectComplete(e.path().string(), name, when);
  }
  return files;
}

/// Waits until a named temporary of the deep output has existed for 30 ms (not a passing probe).
bool waitForDeepTemporary(const std::string& dir, pid_t pid) {
  const Clock::time_point end = Clock::now() + std::chrono::seconds(60);
  std::string seen;
  while (Clock::now() < end) {
    std::string now;
    for (const std::string& t : temporaries(dir))
      if (t.rfind(".out.exr.tmp-", 0) == 0) now = t;
    if (!now.empty() && now == seen) return true;
    seen = now;
    if (waitpid(pid, nullptr, WNOHANG) != 0) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  return false;
}

double timedRender(const std::string& dir, const std::string& log) {
  const Clock::time_point start = Clock::now();
  EXPECT_EQ(waitFor(spawn(renderArgs(dir), log, false)), 0) << readText(log);
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

TEST(HostileRender, SigkillAtTwentyMomentsNeverLeavesATemporaryOrAPartialFile) {
  const std::string dir = scratchDir("out"), log = scratchDir("log") + "/render.txt";
  const double seconds = timedRender(dir, log);
  ASSERT_EQ(expectOnlyCompleteOutputs(dir, "complete render"), 5);
  std::uint64_t state = 18;  // fixed seed: the same moments every run
  int commitLinks = 0;
  for (int i = 0; i < 20; ++i) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = (i + static_cast<double>(state >> 11) / 9007199254740992.0) / 20.0;  // stratified over the run
    const auto delay = std::chrono::duration<double>(u * seconds * 1.1);
    const pid_t pid = spawn(renderArgs(dir), log, false);
    std::this_thread::sleep_for(delay);
    kill(pid, SIGKILL);
    const int status = waitFor(pid);
    EXPECT_TRUE(status == -SIGKILL || status == 0) << "kill " << i << ": " << status << " " << readText(log);
    expectOnlyCompleteOutputs(dir, "kill " + std::to_string(i) + " at " + std::to_string(delay.count()) + " s", pid,
                              &commitLinks);
  }
  // A commit link left by a kill is swept by the next run, which leaves nothing but its outputs.
  EXPECT_EQ(waitFor(spawn(renderArgs(dir), log, false)), 0) << readText(log);
  EXPECT_EQ(expectOnlyCompleteOutputs(dir, "after a last complete run"), 5);
  std::printf("kills that landed in a commit window (linkat to rename): %d of 20\n", commitLinks);
}

TEST(HostileRender, NamedFallbackLeftoversOfAKilledRunAreSweptByTheNext) {
  const std::string dir = scratchDir("out"), log = scratchDir("log") + "/render.txt";
  const pid_t pid = spawn(renderArgs(dir), log, true);
  ASSERT_TRUE(waitForDeepTemporary(dir, pid)) << readText(log);
  kill(pid, SIGKILL);
  EXPECT_EQ(waitFor(pid), -SIGKILL);
  EXPECT_FALSE(temporaries(dir).empty());  // SIGKILL cannot be handled: the named temporary stays
  EXPECT_EQ(waitFor(spawn(renderArgs(dir), log, true)), 0) << readText(log);
  EXPECT_EQ(expectOnlyCompleteOutputs(dir, "after the next run"), 5);
}

class HostileSignal : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(HostileSignal, RemovesTheTemporariesAndExitsWith128PlusTheSignal) {
  const auto [sig, named] = GetParam();
  const std::string dir = scratchDir("out"), log = scratchDir("log") + "/render.txt";
  double seconds = 0;
  if (!named) seconds = timedRender(scratchDir("timing"), log);
  const pid_t pid = spawn(renderArgs(dir), log, named);
  if (named) ASSERT_TRUE(waitForDeepTemporary(dir, pid)) << readText(log);
  else std::this_thread::sleep_for(std::chrono::duration<double>(seconds / 2));
  kill(pid, sig);
  const int status = waitFor(pid);
  EXPECT_EQ(status, 128 + sig) << readText(log);
  EXPECT_NE(readText(log).find("deepref: error: "), std::string::npos) << readText(log);
  EXPECT_TRUE(temporaries(dir).empty());
  expectOnlyCompleteOutputs(dir, "after the signal");
}

INSTANTIATE_TEST_SUITE_P(Signals, HostileSignal,
                         ::testing::Values(std::make_tuple(SIGINT, true), std::make_tuple(SIGINT, false),
                                           std::make_tuple(SIGTERM, true), std::make_tuple(SIGHUP, true)));

TEST(HostileOutput, FifoIsRefusedWithOneLineAndLeftAlone) {
  const std::string dir = scratchDir("fifo");
  const std::string fifo = dir + "/fifo.exr";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  const SplitResult r = runDeeprefSplit("testcase overlapA -o " + q(fifo));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(lines(r.err), std::vector<std::string>{"deepref: error: " + fifo +
                                                    ": is a FIFO; deepref writes only regular files and will not "
                                                    "replace it"});
  EXPECT_TRUE(fs::is_fifo(fifo));
  const std::string preview = dir + "/p.png";
  ASSERT_EQ(mkfifo(preview.c_str(), 0644), 0);
  const SplitResult render = runDeeprefSplit("render " + q(kScene) + " --quiet -o " + q(dir + "/r.exr") +
                                             " --preview " + q(preview));
  EXPECT_EQ(render.exitCode, 1) << render.err;
  EXPECT_NE(render.err.find("p.png: is a FIFO"), std::string::npos) << render.err;
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 2);  // nothing rendered
}

TEST(HostileOutput, DeviceIsRefused) {
  const SplitResult r = runDeeprefSplit("testcase overlapA -o /dev/null");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("/dev/null: is a character device"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  if (geteuid() != 0) GTEST_SKIP() << "not root: no scratch device node (mknod needs root); /dev/null was checked";
  const std::string dev = scratchDir("dev") + "/null.exr";
  ASSERT_EQ(mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)), 0);
  const SplitResult s = runDeeprefSplit("testcase overlapA -o " + q(dev));
  EXPECT_EQ(s.exitCode, 1);
  EXPECT_NE(s.err.find("null.exr: is a character device"), std::string::npos) << s.err;
  EXPECT_TRUE(fs::is_character_file(dev));
}

TEST(HostileOutput, SymlinkIsWrittenThroughAndStays) {
  const std::string dir = scratchDir("link");
  ASSERT_EQ(runDeeprefSplit("testcase overlapB -o " + q(dir + "/real.exr")).exitCode, 0);
  fs::create_symlink("real.exr", dir + "/link.exr");
  const SplitResult r = runDeeprefSplit("testcase overlapA -o " + q(dir + "/link.exr"));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir + "/link.exr"));
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/direct.exr")).exitCode, 0);
  // inspect's report without its first line (which names the file).
  auto samples = [&](const std::string& name) {
    const std::string out = runDeeprefSplit("inspect " + q(dir + "/" + name) + " 3 0").out;
    return out.substr(std::min(out.size(), out.find('\n')));
  };
  EXPECT_EQ(samples("real.exr"), samples("direct.exr"));  // the target is overlapA now
  EXPECT_NE(samples("real.exr"), "");
  ASSERT_EQ(runDeeprefSplit("testcase overlapB -o " + q(dir + "/b.exr")).exitCode, 0);
  EXPECT_NE(samples("b.exr"), samples("direct.exr"));  // the comparison can tell A from B
}

TEST(HostileOutput, StaleTemporariesOfDeadProcessesAreSweptByTheNextWrite) {
  const std::string dir = scratchDir("stale");
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  const std::string stale = dir + "/.old.exr.tmp-" + std::to_string(child) + "-4";
  const std::string alive = dir + "/.old.exr.tmp-" + std::to_string(getpid()) + "-4";  // this test is alive
  std::ofstream(stale) << "partial";
  std::ofstream(alive) << "partial";
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/new.exr")).exitCode, 0);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(alive));
  EXPECT_TRUE(fs::exists(dir + "/new.exr"));
}

// What `deepref render` does with an OutputSet: the deep file, written by the
// library's own AtomicOutputFile, is read back from its uncommitted temporary
// to make a second output, and both appear only at OutputSet::commit().
TEST(HostileOutputSet, DeepFileIsReadBackBeforeCommitAndCommittedWithTheRest) {
  const std::string dir = scratchDir("set");
  const std::string deepPath = dir + "/a.exr", legacyPath = dir + "/a.legacy.exr";
  deepref::OutputSet set({deepPath, legacyPath});
  const deepref::deep::DeepImage image = deepref::deep::makeTestCase("overlapA").image;
  deepref::deep::exr::writeDeep(deepPath, image);
  EXPECT_TRUE(fs::is_empty(dir));
  const deepref::deep::DeepImage back = deepref::deep::exr::readDeep(set.readablePath(deepPath));
  EXPECT_EQ(back.totalSamples(), image.totalSamples());
  deepref::deep::exr::WriteOptions plain;
  plain.writeMaskAndFlags = false;
  deepref::deep::exr::writeDeep(legacyPath, back, plain);
  EXPECT_TRUE(fs::is_empty(dir));
  set.commit();
  EXPECT_EQ(deepref::deep::exr::readDeep(deepPath).totalSamples(), image.totalSamples());
  EXPECT_EQ(deepref::deep::exr::readDeep(legacyPath).totalSamples(), image.totalSamples());
  EXPECT_TRUE(temporaries(dir).empty());
}
