// deepref against OpenDCX 2.2.2 itself (../shared/tools/opendcx/dcxflat, an
// independent oracle): the additive files flatten the same in both, and the
// files `premult --by-coverage` writes mean the same to both (no channel that
// OpenDCX takes for one of its own). Skipped, with a message, without dcxflat.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

namespace dd = deepref::deep;
using deepref::testing::runCommand;
using deepref::testing::runDeepref;
using deepref::testing::scratchDir;
using deepref::testing::testdata;

std::string dcxflat() { return std::string(DEEPREF_SOURCE_DIR) + "/../shared/tools/opendcx/dcxflat"; }

#define DEEPREF_REQUIRE_DCXFLAT()                                               \
  do {                                                                          \
    if (runCommand("test -x '" + dcxflat() + "'").exitCode != 0)                \
      GTEST_SKIP() << "no OpenDCX oracle (dcxflat) at " << dcxflat();           \
  } while (0)

/// Largest RGBA difference between deepref's flattening and OpenDCX's of one deep file.
double flattenDifference(const std::string& deepPath, const std::string& dir, const std::string& name) {
  const std::string ours = dir + "/" + name + ".ours.exr", theirs = dir + "/" + name + ".dcx.exr";
  EXPECT_EQ(runDeepref("flatten '" + deepPath + "' -o '" + ours + "'").exitCode, 0);
  EXPECT_EQ(runCommand("'" + dcxflat() + "' flat '" + deepPath + "' '" + theirs + "'").exitCode, 0);
  const dd::FlatImage a = dd::exr::readFlat(ours), b = dd::exr::readFlat(theirs);
  EXPECT_EQ(a.dataWindow, b.dataWindow);
  double worst = 0.0;
  const char* names[] = {"R", "G", "B", "A"};
  for (int y = a.dataWindow.minY; y <= a.dataWindow.maxY; ++y)
    for (int x = a.dataWindow.minX; x <= a.dataWindow.maxX; ++x)
      for (const char* n : names)
        worst = std::max(worst, std::fabs(static_cast<double>(a.at(x, y, a.channelIndex(n))) -
                                          b.at(x, y, b.channelIndex(n))));
  return worst;
}

TEST(OpenDcxOracle, AdditiveFilesFlattenAsInOpenDcx) {
  DEEPREF_REQUIRE_DCXFLAT();
  DEEPREF_REQUIRE_TESTDATA("opendcx/additive_depths.deep.exr");
  const std::string dir = scratchDir("cli_opendcx_additive");
  for (const char* name : {"additive_depths", "additive_saturate", "additive_over_solid", "additive_masks",
                           "additive_volume", "additive", "partial_no_additive_bit"}) {
    const std::string path = testdata(std::string("opendcx/") + name + ".deep.exr");
    EXPECT_LE(flattenDifference(path, dir, name), 1e-6) << name;
  }
}

TEST(OpenDcxOracle, PremultByCoverageMeansTheSameToOpenDcx) {
  DEEPREF_REQUIRE_DCXFLAT();
  const std::string dir = scratchDir("cli_opendcx_premult");
  ASSERT_EQ(runDeepref("testcase --all '" + dir + "'").exitCode, 0);
  for (const char* name : {"overlapA", "overlapB", "partial", "volumes"}) {
    const std::string folded = dir + "/" + name + ".folded.exr";
    ASSERT_EQ(runDeepref("premult '" + dir + "/" + name + ".deep.exr' --by-coverage -o '" + folded + "'").exitCode, 0)
        << name;
    const auto chans = runCommand("'" + dcxflat() + "' chans '" + folded + "'");
    EXPECT_EQ(chans.output.find("COLLISION"), std::string::npos) << name << ":\n" << chans.output;
    EXPECT_LE(flattenDifference(folded, dir, std::string(name) + ".folded"), 1e-6) << name;
  }
  // overlapB folded flattens back to the masked image in both (red left, blue right).
  const dd::FlatImage b = dd::exr::readFlat(dir + "/overlapB.folded.ours.exr");
  EXPECT_NEAR(b.at(0, 0, b.channelIndex("B")), 0.5, 1e-6);
  EXPECT_NEAR(b.at(0, 0, b.channelIndex("A")), 1.0, 1e-6);
}

/// For every file of ../shared/testdata/opendcx/, `flatten --opendcx` gives OpenDCX's own
/// *.flat.exr (written by OpenDCX's library, independent of deepref) within 1e-6 on R, G, B, A,
/// and on Z and ZBack where OpenDCX's are finite (infinite where OpenDCX's are).
TEST(OpenDcxOracle, FlattenOpenDcxReproducesEveryOpenDcxFile) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/hardhard.deep.exr");
  const std::string dir = scratchDir("cli_opendcx_mode");
  int files = 0;
  for (const char* name :
       {"overlapA", "overlapB", "partial", "matte", "matteleft", "volumes", "logsplit", "linsplit", "hardhard", "mixed",
        "additive", "additiveflags0", "legacy", "pattern", "additive_depths", "additive_saturate",
        "additive_over_solid", "additive_masks", "partial_no_additive_bit", "matte_coloured", "matte_coloured_full",
        "additive_volume"}) {
    const std::string in = testdata(std::string("opendcx/") + name + ".deep.exr");
    const std::string out = dir + "/" + name + ".exr";
    ASSERT_EQ(runDeepref("flatten '" + in + "' --opendcx -o '" + out + "'").exitCode, 0) << name;
    const dd::FlatImage ours = dd::exr::readFlat(out);
    const dd::FlatImage dcx = dd::exr::readFlat(testdata(std::string("opendcx/") + name + ".flat.exr"));
    ASSERT_EQ(ours.dataWindow, dcx.dataWindow) << name;
    for (const char* c : {"R", "G", "B", "A", "Z", "ZBack"}) {
      ASSERT_GE(ours.channelIndex(c), 0) << name << " " << c;
      ASSERT_GE(dcx.channelIndex(c), 0) << name << " " << c;
      for (int y = ours.dataWindow.minY; y <= ours.dataWindow.maxY; ++y)
        for (int x = ours.dataWindow.minX; x <= ours.dataWindow.maxX; ++x) {
          const float a = ours.at(x, y, ours.channelIndex(c)), b = dcx.at(x, y, dcx.channelIndex(c));
          if (std::isfinite(b)) EXPECT_NEAR(a, b, 1e-6) << name << " " << c << " at " << x << "," << y;
          else EXPECT_EQ(a, b) << name << " " << c << " at " << x << "," << y;
        }
    }
    ++files;
  }
  EXPECT_EQ(files, 22);
}

/// `flatten` (exact) keeps the contract's values on the files where OpenDCX departs from it:
/// hardhard and mixed (hand-derived in the README beside the files), matte_coloured_full.
TEST(OpenDcxOracle, ExactFlattenKeepsTheContractOnOpenDcxFiles) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/hardhard.deep.exr");
  const std::string dir = scratchDir("cli_opendcx_exact");
  struct Case { const char* name; float r, g, b, a; };
  const Case cases[] = {{"hardhard", 0.875f, 0.0f, 0.125f, 1.0f},
                        {"mixed", 0.694663f, 0.0f, 0.305337f, 1.0f},
                        {"matte_coloured_full", 0.0f, 0.0f, 0.0f, 0.0f},
                        {"additive_depths", 0.5f, 0.0f, 0.5f, 1.0f}};
  for (const Case& c : cases) {
    const std::string out = dir + "/" + c.name + ".exr";
    ASSERT_EQ(runDeepref("flatten '" + testdata(std::string("opendcx/") + c.name + ".deep.exr") + "' -o '" + out + "'")
                  .exitCode, 0);
    const dd::FlatImage f = dd::exr::readFlat(out);
    EXPECT_NEAR(f.at(0, 0, f.channelIndex("R")), c.r, 2e-6) << c.name;
    EXPECT_NEAR(f.at(0, 0, f.channelIndex("G")), c.g, 2e-6) << c.name;
    EXPECT_NEAR(f.at(0, 0, f.channelIndex("B")), c.b, 2e-6) << c.name;
    EXPECT_NEAR(f.at(0, 0, f.channelIndex("A")), c.a, 2e-6) << c.name;
  }
}

/// `diff --flat --mode-b opendcx --explain` names the rule: hardhard's 16 pixels (4x4) differ by
/// OpenDCX's overlap approximation (0.0474, README beside the file), matte_coloured_full's by
/// the matte colour it adds.
TEST(OpenDcxOracle, DiffExplainsWhereOpenDcxDeparts) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/hardhard.deep.exr");
  const std::string hard = testdata("opendcx/hardhard.deep.exr");
  const auto r = runDeepref("diff '" + hard + "' '" + hard + "' --flat --mode-b opendcx --explain --warn 1e-5");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.output.find("overlap approximation 16;"), std::string::npos) << r.output;
  const std::string matte = testdata("opendcx/matte_coloured_full.deep.exr");
  const auto m = runDeepref("diff '" + matte + "' '" + matte + "' --flat --mode-b opendcx --explain --warn 1e-5");
  EXPECT_NE(m.output.find("matte colour 16;"), std::string::npos) << m.output;
  EXPECT_EQ(runDeepref("diff '" + hard + "' '" + hard + "' --explain").exitCode, 5);
}

/// --opendcx is one flattener among three: it does not combine with --legacy or --subpixels
/// (usage errors, exit 2, one line naming both options).
TEST(OpenDcxOracle, FlattenOpenDcxRefusesOtherModes) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/hardhard.deep.exr");
  const std::string in = testdata("opendcx/hardhard.deep.exr"), out = scratchDir("cli_opendcx_usage") + "/x.exr";
  const auto legacy = runDeepref("flatten '" + in + "' --opendcx --legacy -o '" + out + "'");
  EXPECT_EQ(legacy.exitCode, 2);
  EXPECT_NE(legacy.output.find("--legacy and --opendcx"), std::string::npos) << legacy.output;
  const auto sub = runDeepref("flatten '" + in + "' --opendcx --subpixels -o '" + out + "'");
  EXPECT_EQ(sub.exitCode, 2);
  EXPECT_NE(sub.output.find("--opendcx"), std::string::npos) << sub.output;
  EXPECT_NE(runCommand("test -e '" + out + "'").exitCode, 0);  // nothing written
}

}  // namespace
