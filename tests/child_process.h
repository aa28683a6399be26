// The hostile-input tests' way of running the deepref command: as a child
// process whose exit status (or signal), error text and peak memory (wait4's
// ru_maxrss) are checked, and the check that a refusal is one clean line.
#pragma once

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/cli_test_support.h"

namespace deepref::testing {

/// What a refused input may use at most (issue 18: under 256 MB), in KB.
constexpr long kMaxRefusalRssKb = 256 * 1024;

struct ChildOutcome {
  int status = -1;  ///< exit status, or minus the signal
  std::string err;
  long maxRssKb = 0;
};

/// Runs `deepref args...` with stdout to `outPath` and stderr to `errPath`
/// (files beside, not inside, the folder a test watches).
inline ChildOutcome runDeeprefChild(const std::vector<std::string>& args, const std::string& outPath,
                                    const std::string& errPath) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int out = open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(out, 1);
    dup2(err, 2);
    std::vector<char*> argv = {const_cast<char*>(DEEPREF_CLI)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(DEEPREF_CLI, argv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage usage {};
  wait4(pid, &status, 0, &usage);
  ChildOutcome o;
  o.status = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  o.err = readText(errPath);
  o.maxRssKb = usage.ru_maxrss;
  return o;
}

/// Exit 1, one line "deepref: error: ..." without a raw control character,
/// containing every one of `expected`, under kMaxRefusalRssKb.
inline void expectOneCleanErrorLine(const ChildOutcome& o, const std::vector<std::string>& expected) {
  EXPECT_EQ(o.status, 1) << o.err;
  ASSERT_FALSE(o.err.empty());
  EXPECT_EQ(o.err.back(), '\n');
  EXPECT_EQ(o.err.find('\n'), o.err.size() - 1) << "more than one line: " << o.err;
  EXPECT_EQ(o.err.rfind("deepref: error: ", 0), 0u) << o.err;
  for (size_t i = 0; i + 1 < o.err.size(); ++i) {
    const auto c = static_cast<unsigned char>(o.err[i]);
    EXPECT_TRUE(c >= 0x20 && c != 0x7f) << "raw control character " << int(c) << " at " << i << ": " << o.err;
  }
  for (const std::string& e : expected) EXPECT_NE(o.err.find(e), std::string::npos) << "no '" << e << "' in: " << o.err;
  EXPECT_LT(o.maxRssKb, kMaxRefusalRssKb) << o.err;
}

}  // namespace deepref::testing
