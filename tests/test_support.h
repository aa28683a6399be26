// Shared helpers for the test suite: where the shared test data and the
// scratch folder are, and how to run the deepref command from a test.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "deep/sample.h"

namespace deepref::testing {

/// Absolute path of a file under ../shared/testdata.
inline std::string testdata(const std::string& relative) {
  return std::string(DEEPREF_TESTDATA_DIR) + "/" + relative;
}

/// The whole content of a file ("" when it cannot be read).
inline std::string readFileText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Writes `text` as the whole content of `path`, failing the test if it cannot.
inline void writeFileText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

/// A fresh, empty scratch folder for one test (under the build tree). The
/// running test's suite and name are part of the path, so tests that pick the
/// same `name` never share a folder when ctest runs them in parallel.
inline std::string scratchDir(const std::string& name) {
  namespace fs = std::filesystem;
  std::string owner = "global";
  if (const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info()) {
    owner = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : owner)
      if (c == '/') c = '_';
  }
  fs::path dir = fs::path(DEEPREF_TEST_SCRATCH) / owner / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

struct CommandResult {
  int exitCode = -1;
  std::string output;  ///< stdout and stderr together
};

/// Runs a shell command line, capturing stdout+stderr and the exit code.
inline CommandResult runCommand(const std::string& commandLine) {
  CommandResult result;
  FILE* pipe = popen((commandLine + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) result.output.append(buffer, n);
  const int status = pclose(pipe);
  result.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

/// Runs the built `deepref` executable with the given arguments.
inline CommandResult runDeepref(const std::string& args) {
  return runCommand(std::string("'") + DEEPREF_CLI + "' " + args);
}

/// Bit equality of every field of two samples (memcmp of whole structs would
/// also compare their padding bytes).
inline bool sameSampleBits(const deep::DeepSample& x, const deep::DeepSample& y) {
  const float xs[] = {x.z, x.zBack, x.r, x.g, x.b, x.a}, ys[] = {y.z, y.zBack, y.r, y.g, y.b, y.a};
  return std::memcmp(xs, ys, sizeof xs) == 0 && x.mask == y.mask && x.flags == y.flags;
}

/// True if `program` is on PATH.
inline bool haveProgram(const std::string& program) {
  return runCommand("command -v " + program + " >/dev/null").exitCode == 0;
}

}  // namespace deepref::testing

/// Skips the current test with a clear message when the shared test data is absent.
#define DEEPREF_REQUIRE_TESTDATA(relative)                                              \
  do {                                                                                  \
    if (!std::filesystem::exists(::deepref::testing::testdata(relative)))               \
      GTEST_SKIP() << "shared test data not found: " << ::deepref::testing::testdata(relative); \
  } while (0)
