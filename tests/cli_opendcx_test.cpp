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

}  // namespace
