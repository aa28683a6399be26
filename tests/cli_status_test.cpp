// The exit status of `deepref diff` and `deepref regress`
// (tools/deepref/compare_status.h): 0 same, 1 warning, 2 failure, 3 a
// structural difference, 4 an unreadable input, 5 a usage error, each made
// by a real case here.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "tests/cli_test_support.h"

namespace deepref::testing {
namespace {

namespace fs = std::filesystem;

deep::DeepSample point(float z, float a, float r, deep::SubpixelMask mask, uint32_t flags) {
  deep::DeepSample s;
  s.z = s.zBack = z;
  s.a = a, s.r = r, s.g = 0, s.b = 0, s.mask = mask, s.flags = deep::SampleFlags(flags);
  return s;
}

/// A 2x2 file whose every pixel holds `samples`.
std::string writeFile(const std::string& path, const std::vector<deep::DeepSample>& samples) {
  deep::exr::writeDeep(path, deep::DeepImage::fromPixels(deep::Box2i::fromSize(2, 2), {samples, samples, samples, samples}));
  return path;
}

void expectStatus(const SplitResult& r, int status, const std::string& what) {
  EXPECT_EQ(r.exitCode, status) << what << "\nstdout: " << r.out << "\nstderr: " << r.err;
}

void expectOneErrorLine(const SplitResult& r, int status, const std::string& what) {
  expectStatus(r, status, what);
  const std::vector<std::string> errLines = lines(r.err);
  ASSERT_EQ(errLines.size(), 1u) << what << "\nstderr: " << r.err;
  EXPECT_EQ(errLines[0].rfind("deepref: error: ", 0), 0u) << what << ": " << errLines[0];
}

TEST(CliStatus, DiffHasOneExitStatusPerOutcome) {
  const std::string dir = scratchDir("cli_status_diff");
  const deep::SubpixelMask full = deep::SubpixelMask::full();
  // Red of 0.5 and 0.52 at one depth: a difference of 0.02 in R only.
  const std::string a = q(writeFile(dir + "/a.exr", {point(1, 1, 0.5f, full, 1)}));
  const std::string near = q(writeFile(dir + "/near.exr", {point(1, 1, 0.52f, full, 1)}));
  const std::string two = q(writeFile(dir + "/two.exr", {point(1, 1, 0.5f, full, 1), point(2, 1, 0.5f, full, 1)}));
  const std::string matte = q(writeFile(dir + "/matte.exr", {point(1, 1, 0.5f, full, 3)}));
  const std::string left = q(writeFile(dir + "/left.exr", {point(1, 1, 0.5f, deep::kLeftHalfMask, 1)}));
  std::ofstream(dir + "/text.exr") << "not an OpenEXR file\n";

  expectStatus(runDeeprefSplit("diff " + a + " " + a), 0, "same");
  expectStatus(runDeeprefSplit("diff " + a + " " + near + " --warn 0.01 --fail 0.1"), 1, "over --warn");
  expectStatus(runDeeprefSplit("diff " + a + " " + near + " --warn 0.01 --fail 0.015"), 2, "over --fail");
  expectStatus(runDeeprefSplit("diff " + a + " " + near + " --warn 0.03"), 0, "--fail follows a larger --warn");
  // Structural: another sample count, another flag, another mask; with thresholds that
  // would excuse any value difference.
  const SplitResult count = runDeeprefSplit("diff " + a + " " + two + " --warn 10 --fail 10");
  expectStatus(count, 3, "sample count");
  EXPECT_NE(count.out.find("sample-count mismatches: 4 pixels"), std::string::npos) << count.out;
  EXPECT_NE(count.out.find("FAILURE (structural difference)"), std::string::npos) << count.out;
  expectStatus(runDeeprefSplit("diff " + a + " " + matte + " --warn 10 --fail 10"), 3, "flags");
  expectStatus(runDeeprefSplit("diff " + a + " " + left + " --warn 10 --fail 10"), 3, "mask");
  // --flat compares flattened pixels: the left-half mask is a value difference there.
  expectStatus(runDeeprefSplit("diff --flat " + a + " " + left), 2, "flat: half the alpha");
  // Unreadable inputs: a missing file, a text file, a folder.
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + q(dir + "/missing.exr")), 4, "missing file");
  expectOneErrorLine(runDeeprefSplit("diff " + q(dir + "/text.exr") + " " + a), 4, "text file");
  expectOneErrorLine(runDeeprefSplit("diff --flat " + a + " " + q(dir)), 4, "a folder");
  // An unwritable difference picture is an error too, not a warning.
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + a + " --png " + q(dir + "/no/such/d.png")), 4,
                     "unwritable --png");
  // Usage errors.
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + a + " --bogus"), 5, "unknown option");
  expectOneErrorLine(runDeeprefSplit("diff " + a), 5, "missing B.exr");
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + a + " " + a), 5, "an extra file");
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + a + " --warn 0.5 --fail 0.1"), 5, "--warn over --fail");
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + a + " --warn -1"), 5, "negative --warn");
  expectOneErrorLine(runDeeprefSplit("diff " + a + " " + a + " --fail"), 5, "--fail without a value");
  // The help says so.
  const SplitResult help = runDeeprefSplit("diff --help");
  EXPECT_EQ(help.exitCode, 0);
  EXPECT_NE(help.out.find("3 structural difference"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("4 an input cannot be read"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("5 usage error"), std::string::npos) << help.out;
}

TEST(CliStatus, RegressHasOneExitStatusPerOutcome) {
  const std::string dir = scratchDir("cli_status_regress");
  std::ofstream(dir + "/suite.json") << R"({"cases": [{"testcase": "overlapA"}, {"testcase": "legacyA"}]})";
  const std::string deepref = std::string("'") + DEEPREF_CLI + "'";
  auto regress = [&](const std::string& compositor, const std::string& rest = "") {
    return runDeeprefSplit("regress --compositor \"" + compositor + "\" " + q(dir) + " --report " +
                           q(dir + "/rep") + rest);
  };
  // Our own exact flattener agrees with ours.
  const SplitResult same = regress(deepref + " flatten {in} -o {out}");
  expectStatus(same, 0, "deepref flatten");
  EXPECT_NE(same.out.find("2 of 2 cases agree"), std::string::npos) << same.out;
  // The legacy "over" differs by 0.5 on overlapA (legacyA has no masks and agrees).
  expectStatus(regress(deepref + " flatten --legacy {in} -o {out}"), 2, "deepref flatten --legacy");
  expectStatus(regress(deepref + " flatten --legacy {in} -o {out}", " --threshold 0.6"), 0, "within --threshold");
  // Structural: no output at all, or an output 8x wider and taller.
  const SplitResult none = regress("true {in} {out}");
  expectStatus(none, 3, "no output");
  EXPECT_NE(none.out.find("ERROR"), std::string::npos) << none.out;
  expectStatus(regress(deepref + " flatten --subpixels {in} -o {out}"), 3, "wrong size");
  // The compositor fails to run, or writes something unreadable.
  expectStatus(regress("false {in} {out}"), 4, "compositor exits 1");
  expectStatus(regress("echo junk > {out} #{in}"), 4, "unreadable output");
  // The most severe case decides: overlapA differs (2) while legacyA's compositor fails (4) or
  // writes nothing (3).
  const std::string legacyOver = "; " + deepref + " flatten --legacy {in} -o {out}";
  expectStatus(regress("case {in} in *legacyA*) exit 1;; esac" + legacyOver), 4, "2 and 4");
  expectStatus(regress("case {in} in *legacyA*) exit 0;; esac" + legacyOver), 3, "2 and 3");
  // Unreadable inputs of the suite itself: a case file that is missing, no suite.json.
  fs::create_directories(dir + "/mixed");
  std::ofstream(dir + "/mixed/suite.json") << R"({"cases": [{"testcase": "overlapA"}, {"file": "nothing.exr"}]})";
  const SplitResult missing = runDeeprefSplit("regress --compositor 'true {in} {out}' " + q(dir + "/mixed") +
                                              " --report " + q(dir + "/rep2"));
  expectStatus(missing, 4, "a case file that is missing");  // after the progress lines of the cases before it
  EXPECT_NE(missing.err.find("deepref: error: "), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("nothing.exr not found"), std::string::npos) << missing.err;
  expectOneErrorLine(runDeeprefSplit("regress --compositor 'true {in} {out}' " + q(dir + "/no-suite")), 4,
                     "no suite.json");
  // Usage errors.
  expectOneErrorLine(runDeeprefSplit("regress " + q(dir)), 5, "no --compositor");
  expectOneErrorLine(runDeeprefSplit("regress --compositor 'cp {in} x.exr' " + q(dir)), 5, "no {out}");
  expectOneErrorLine(runDeeprefSplit("regress --compositor 'true {in} {out}' " + q(dir) + " --bogus"), 5,
                     "unknown option");
  expectOneErrorLine(runDeeprefSplit("regress --compositor 'true {in} {out}'"), 5, "no SUITE_DIR");
  expectOneErrorLine(runDeeprefSplit("regress --compositor 'true {in} {out}' " + q(dir) + " --threshold x"), 5,
                     "--threshold x");
  const SplitResult help = runDeeprefSplit("regress --help");
  EXPECT_EQ(help.exitCode, 0);
  EXPECT_NE(help.out.find("3 structural difference"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("5 usage error"), std::string::npos) << help.out;
}

}  // namespace
}  // namespace deepref::testing
