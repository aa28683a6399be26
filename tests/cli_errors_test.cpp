// Every broken input and every mistake ends the same way: exit 1 (2 for a
// usage error), exactly one line on stderr starting "deepref: error:", no
// crash, and for commands that write, nothing (not even a temp file) left in
// the output folder.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/cli_test_support.h"

namespace deepref::testing {
namespace {

namespace fs = std::filesystem;

void expectOneErrorLine(const SplitResult& r, int exitCode, const std::string& what) {
  EXPECT_EQ(r.exitCode, exitCode) << what << "\nstdout: " << r.out << "\nstderr: " << r.err;
  const std::vector<std::string> errLines = lines(r.err);
  ASSERT_EQ(errLines.size(), 1u) << what << "\nstderr: " << r.err;
  EXPECT_EQ(errLines[0].rfind("deepref: error: ", 0), 0u) << what << ": " << errLines[0];
}

void expectEmptyFolder(const std::string& dir, const std::string& what) {
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(dir)) left.push_back(entry.path().filename().string());
  EXPECT_TRUE(left.empty()) << what << " left " << left.size() << " file(s), first: " << (left.empty() ? "" : left[0]);
}

/// Runs every reading command on `input` and checks each fails cleanly.
void expectRejected(const std::string& input, const std::string& what) {
  const std::string out = scratchDir("cli_err_out");
  for (const std::string& target : {out + "/flat.exr", out + "/flat.png"}) {
    expectOneErrorLine(runDeeprefSplit("flatten " + q(input) + " -o " + q(target)), 1, what + " (flatten)");
    expectEmptyFolder(out, what + " (flatten)");
  }
  expectOneErrorLine(runDeeprefSplit("info " + q(input)), 1, what + " (info)");
  expectOneErrorLine(runDeeprefSplit("info --json " + q(input)), 1, what + " (info --json)");
  expectOneErrorLine(runDeeprefSplit("check " + q(input)), 1, what + " (check)");
  expectOneErrorLine(runDeeprefSplit("inspect " + q(input) + " 0 0"), 1, what + " (inspect)");
}

TEST(CliErrors, EveryDamagedFileIsRejectedCleanly) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/Damaged");
  size_t count = 0;
  for (const auto& entry : fs::directory_iterator(testdata("openexr-images/Damaged"))) {
    expectRejected(entry.path().string(), entry.path().filename().string());
    ++count;
  }
  EXPECT_EQ(count, 10u);  // the folder's content as shipped
}

TEST(CliErrors, BrokenInputsAreRejectedCleanly) {
  const std::string dir = scratchDir("cli_err_inputs");
  ASSERT_EQ(runDeeprefSplit("testcase overlapB -o " + q(dir + "/good.exr")).exitCode, 0);
  const std::string good = readText(dir + "/good.exr");
  ASSERT_GT(good.size(), 100u);
  std::ofstream(dir + "/truncated.exr", std::ios::binary) << good.substr(0, good.size() / 2);
  std::ofstream(dir + "/empty.exr", std::ios::binary);
  std::ofstream(dir + "/text.exr") << "this is not an OpenEXR file\n";
  expectRejected(dir + "/truncated.exr", "truncated copy");
  expectRejected(dir + "/empty.exr", "empty file");
  expectRejected(dir + "/text.exr", "text file");
  expectRejected(dir + "/does-not-exist.exr", "nonexistent path");
  expectRejected(dir, "a folder");
}

TEST(CliErrors, FlatFileIsNotADeepFile) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/overlapA.flat.exr");
  expectRejected(testdata("opendcx/overlapA.flat.exr"), "flat EXR");
}

TEST(CliErrors, UnknownOptionExitsTwo) {
  const std::string dir = scratchDir("cli_err_usage");
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  const std::string a = q(dir + "/a.exr");
  for (const std::string& args : {"flatten " + a + " -o " + q(dir + "/x.exr") + " --bogus", "info " + a + " --bogus",
                                  "inspect " + a + " 0 0 --bogus", "check " + a + " --bogus",
                                  "testcase overlapA -o " + q(dir + "/y.exr") + " --bogus"}) {
    expectOneErrorLine(runDeeprefSplit(args), 2, args);
  }
  EXPECT_FALSE(fs::exists(dir + "/x.exr"));
  EXPECT_FALSE(fs::exists(dir + "/y.exr"));
  expectOneErrorLine(runDeeprefSplit("check " + a + " --max 0"), 2, "--max 0");
}

TEST(CliErrors, UnwritableOutputExitsOne) {
  const std::string dir = scratchDir("cli_err_unwritable");
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  const std::string a = q(dir + "/a.exr");
  const std::string missing = dir + "/no/such/folder";
  expectOneErrorLine(runDeeprefSplit("flatten " + a + " -o " + q(missing + "/f.exr")), 1, "flatten to missing folder");
  expectOneErrorLine(runDeeprefSplit("flatten " + a + " -o " + q(missing + "/f.png")), 1, "png to missing folder");
  expectOneErrorLine(runDeeprefSplit("testcase overlapA -o " + q(missing + "/t.exr")), 1, "testcase to missing folder");
  fs::create_directories(dir + "/isdir.exr");
  expectOneErrorLine(runDeeprefSplit("flatten " + a + " -o " + q(dir + "/isdir.exr")), 1, "flatten onto a folder");
  // A file where the --all folder should be.
  std::ofstream(dir + "/plainfile") << "x";
  expectOneErrorLine(runDeeprefSplit("testcase --all " + q(dir + "/plainfile")), 1, "testcase --all onto a file");
  // Nothing but the input, the folder and the file we made are left behind (no temp files).
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"a.exr", "isdir.exr", "plainfile"}));
}

}  // namespace
}  // namespace deepref::testing
