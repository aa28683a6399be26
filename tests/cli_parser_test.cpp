// The command line as every command shares it (tools/deepref/cli.h): a usage
// error exits 2 with exactly one "deepref: error:" line in every command but
// diff and regress (which exit 5, cli_status_test.cpp); option values may be
// negative or follow '='; a repeated option keeps its last value; "--" ends
// the options; --help prints the usage, arguments and options layout.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "tests/cli_test_support.h"

namespace deepref::testing {
namespace {

namespace fs = std::filesystem;

void expectUsageError(const SplitResult& r, int status, const std::string& what) {
  EXPECT_EQ(r.exitCode, status) << what << "\nstdout: " << r.out << "\nstderr: " << r.err;
  const std::vector<std::string> errLines = lines(r.err);
  ASSERT_EQ(errLines.size(), 1u) << what << "\nstderr: " << r.err;
  EXPECT_EQ(errLines[0].rfind("deepref: error: ", 0), 0u) << what << ": " << errLines[0];
}

struct Fixture {
  std::string dir, a;
};

Fixture makeFixture(const std::string& name) {
  Fixture f;
  f.dir = scratchDir(name);
  f.a = f.dir + "/a.exr";
  EXPECT_EQ(runDeeprefSplit("testcase overlapA -o " + q(f.a)).exitCode, 0);
  return f;
}

TEST(CliParser, EveryCommandButDiffAndRegressExitsTwoForAUsageError) {
  const Fixture f = makeFixture("cli_parser_usage");
  const std::string a = q(f.a), out = q(f.dir + "/out.exr");
  // Each command with otherwise valid arguments plus an unknown option.
  const std::vector<std::string> unknown = {
      "version --bogus",
      "flatten " + a + " -o " + out + " --bogus",
      "info " + a + " --bogus",
      "inspect " + a + " 0 0 --bogus",
      "check " + a + " --bogus",
      "testcase overlapA -o " + out + " --bogus",
      "merge " + a + " -o " + out + " --bogus",
      "holdout " + a + " --by " + a + " -o " + out + " --bogus",
      "surface-type " + a + " --hard -o " + out + " --bogus",
      "matte " + a + " --set -o " + out + " --bogus",
      "premult " + a + " --by-coverage -o " + out + " --bogus",
      "stats " + a + " --bogus",
      "mask " + a + " 0 0 --png " + q(f.dir + "/m.png") + " --bogus",
      "defocus " + a + " --fstop 2 --focus 1 -o " + out + " --bogus",
      "legacy " + a + " -o " + out + " --bogus",
      "render --bogus",
      "prove --bogus",
  };
  for (const std::string& args : unknown) expectUsageError(runDeeprefSplit(args), 2, args);
  // Each command missing a required argument (a positional or a needed option).
  const std::vector<std::string> missing = {
      "flatten " + a,                                   // -o
      "flatten",                                        // IN.exr
      "info",                                           // IN.exr
      "inspect " + a + " 0",                            // Y
      "check",                                          // IN.exr
      "testcase overlapA",                              // -o
      "testcase",                                       // NAME, --list or --all
      "merge -o " + out,                                // A.exr
      "merge " + a,                                     // -o
      "holdout " + a + " -o " + out,                    // --by
      "surface-type " + a + " -o " + out,               // --hard or --volumetric
      "surface-type " + a + " --hard",                  // -o
      "matte " + a + " -o " + out,                      // --set or --clear
      "premult " + a + " -o " + out,                    // --by-coverage or --inverse
      "stats",                                          // IN.exr
      "mask " + a + " 0 0",                             // --png
      "defocus " + a + " --fstop 2 -o " + out,          // --focus
      "defocus " + a + " --focus 1 -o " + out,          // --fstop
      "legacy " + a,                                    // -o
      "render",                                         // SCENE
      "info " + a + " " + a,                            // an extra positional
      "check " + a + " --max",                          // a value
  };
  for (const std::string& args : missing) expectUsageError(runDeeprefSplit(args), 2, args);
  EXPECT_FALSE(fs::exists(f.dir + "/out.exr")) << "a usage error must write nothing";
  EXPECT_FALSE(fs::exists(f.dir + "/m.png"));
}

TEST(CliParser, ExactlyOneOfIsDeclaredOnceAndSaysWhichOnes) {
  const Fixture f = makeFixture("cli_parser_one_of");
  const std::string a = q(f.a), out = q(f.dir + "/out.exr");
  const SplitResult none = runDeeprefSplit("surface-type " + a + " -o " + out);
  expectUsageError(none, 2, "surface-type without a mode");
  EXPECT_NE(none.err.find("needs exactly one of --hard and --volumetric"), std::string::npos) << none.err;
  const SplitResult both = runDeeprefSplit("matte " + a + " --set --clear -o " + out);
  expectUsageError(both, 2, "matte --set --clear");
  EXPECT_NE(both.err.find("--set excludes --clear"), std::string::npos) << both.err;
  const SplitResult modes = runDeeprefSplit("testcase overlapA --list");
  expectUsageError(modes, 2, "testcase NAME --list");
  expectUsageError(runDeeprefSplit("testcase --list --all " + q(f.dir + "/all")), 2, "testcase --list --all");
  expectUsageError(runDeeprefSplit("testcase --all " + q(f.dir + "/all") + " -o " + out), 2, "testcase --all -o");
  const SplitResult neither = runDeeprefSplit("testcase");
  EXPECT_NE(neither.err.find("needs exactly one of NAME, --list and --all"), std::string::npos) << neither.err;
  // premult --inverse takes no --where; --by-coverage does.
  expectUsageError(runDeeprefSplit("premult " + a + " --inverse --where objectid=1 -o " + out), 2,
                   "premult --inverse --where");
  // --list wants nothing else, and -o alongside it is ignored as before.
  EXPECT_EQ(runDeeprefSplit("testcase --list").exitCode, 0);
  EXPECT_FALSE(fs::exists(f.dir + "/out.exr"));
  EXPECT_FALSE(fs::exists(f.dir + "/all"));
}

TEST(CliParser, ValuesMayBeNegativeFollowEqualsAndRepeat) {
  const Fixture f = makeFixture("cli_parser_values");
  const std::string a = q(f.a);
  // A negative value is a value, not an unknown option: the command's own check rejects it.
  const SplitResult background =
      runDeeprefSplit("flatten " + a + " -o " + q(f.dir + "/b.png") + " --background -1,0,0");
  expectUsageError(background, 2, "--background -1,0,0");
  EXPECT_NE(background.err.find("non-negative numbers R,G,B"), std::string::npos) << background.err;
  const SplitResult warn = runDeeprefSplit("check " + a + " --max -5");
  expectUsageError(warn, 2, "--max -5");
  EXPECT_NE(warn.err.find("--max: wants a whole number from 1 to 1000000, not '-5'"), std::string::npos) << warn.err;
  // Negative positionals: inspect -1 0 is a pixel outside the data window (exit 1), not an option.
  const SplitResult outside = runDeeprefSplit("inspect " + a + " -1 0");
  EXPECT_EQ(outside.exitCode, 1) << outside.err;
  EXPECT_NE(outside.err.find("pixel (-1,0) is outside the data window"), std::string::npos) << outside.err;
  // --opt=value, and a repeated option keeps its last value.
  EXPECT_EQ(runDeeprefSplit("check " + a + " --max=5").exitCode, 0);
  EXPECT_EQ(runDeeprefSplit("check " + a + " --max 0 --max 5").exitCode, 0);
  expectUsageError(runDeeprefSplit("check " + a + " --max=0"), 2, "--max=0");
  const SplitResult zoom = runDeeprefSplit("flatten " + a + " -o " + q(f.dir + "/z.png") + " --zoom 1 --zoom=3");
  ASSERT_EQ(zoom.exitCode, 0) << zoom.err;
  EXPECT_EQ(readPng(f.dir + "/z.png").width, 12);  // 4 pixels, 3x each
  expectUsageError(runDeeprefSplit("flatten " + a + " -o " + q(f.dir + "/y.png") + " --zoom 0"), 2, "--zoom 0");
  expectUsageError(runDeeprefSplit("inspect " + a + " x 0"), 2, "inspect x 0");
  // A switch takes no value.
  expectUsageError(runDeeprefSplit("surface-type " + a + " --hard=0 -o " + q(f.dir + "/s.exr")), 2, "--hard=0");
  EXPECT_FALSE(fs::exists(f.dir + "/s.exr"));
  expectUsageError(runDeeprefSplit("defocus " + a + " --fstop nan --focus 1 -o " + q(f.dir + "/d.exr")), 2,
                   "--fstop nan");
}

TEST(CliParser, DoubleDashEndsTheOptions) {
  const Fixture f = makeFixture("cli_parser_dashes");
  // A file whose name starts with '-' is read after "--".
  const std::string odd = f.dir + "/-odd.exr";
  fs::copy_file(f.a, odd);
  const SplitResult r = runDeeprefSplit("info --json -- " + q(odd));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("\"total\": 32"), std::string::npos) << r.out;
  // Without "--" the same word is an option, and an unknown one.
  expectUsageError(runDeeprefSplit("info " + q("-odd.exr")), 2, "info -odd.exr");
  // After "--" an option spelling is a positional: here an extra one.
  expectUsageError(runDeeprefSplit("info " + q(f.a) + " -- --json"), 2, "info A -- --json");
}

TEST(CliParser, HelpKeepsTheLayout) {
  const SplitResult help = runDeeprefSplit("surface-type --help");
  EXPECT_EQ(help.exitCode, 0) << help.err;
  EXPECT_EQ(help.err, "");
  EXPECT_EQ(help.out.rfind("usage: deepref surface-type IN.exr --hard|--volumetric [--where CHANNEL=ID,...] -o "
                           "OUT.exr\n\nSets how samples interpolate",
                           0),
            0u)
      << help.out;
  EXPECT_NE(help.out.find("\narguments:\n  IN.exr\n      deep input\n\noptions:\n  --hard\n      mark samples as hard "
                          "surfaces\n  --volumetric\n"),
            std::string::npos)
      << help.out;
  EXPECT_NE(help.out.find("\n  --where CHANNEL=ID,...\n      only samples with these ids\n"), std::string::npos)
      << help.out;
  EXPECT_NE(help.out.find("\n  -o, --output OUT.exr\n      deep output file\n  -h, --help\n      show this help\n"),
            std::string::npos)
      << help.out;
  const SplitResult flatten = runDeeprefSplit("flatten -h");
  EXPECT_EQ(flatten.exitCode, 0);
  EXPECT_NE(flatten.out.find("\n  --zoom N\n      PNG only: magnify each pixel to an NxN block (nearest neighbour) "
                             "(default: 1)\n"),
            std::string::npos)
      << flatten.out;
  // Every command has a help of this layout.
  for (const char* command : {"version", "flatten", "info", "inspect", "check", "testcase", "merge", "holdout",
                              "surface-type", "matte", "premult", "diff", "stats", "mask", "defocus", "regress",
                              "legacy"}) {
    const SplitResult r = runDeeprefSplit(std::string(command) + " --help");
    EXPECT_EQ(r.exitCode, 0) << command;
    EXPECT_EQ(r.out.rfind("usage: deepref " + std::string(command), 0), 0u) << r.out;
    EXPECT_NE(r.out.find("\noptions:\n"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("TEXT"), std::string::npos) << command << ": an option without a metavar\n" << r.out;
  }
}

}  // namespace
}  // namespace deepref::testing
