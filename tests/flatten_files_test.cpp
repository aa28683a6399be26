// Flattening stored files: the synthetic tricky_5x1 cases (values from the
// shared testdata README, checked there by hand and by OpenImageIO) and the
// files written by OpenDCX 2.2.2, against OpenDCX's own flattened results
// where OpenDCX is exact and against the contract where it is not.
#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <string>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tests/test_support.h"

namespace {

namespace dd = deepref::deep;
using deepref::testing::testdata;

constexpr double kTol = 1e-6;

TEST(FlattenImage, TrickyFiveByOneMatchesACorrectTidy) {
  DEEPREF_REQUIRE_TESTDATA("synthetic/tricky_5x1.exr");
  const dd::DeepImage image = dd::exr::readDeep(testdata("synthetic/tricky_5x1.exr"));
  const dd::FlatImage flat = dd::flattenImage(image);
  ASSERT_EQ(flat.width(), 5);
  const double r[] = {0.5, 0.431802, 0.375, 0.4}, a[] = {0.75, 0.75, 0.75, 1};
  for (int x = 0; x < 4; ++x) {
    EXPECT_NEAR(flat.at(x, 0, 0), r[x], kTol) << "pixel " << x;
    EXPECT_NEAR(flat.at(x, 0, 1), r[x], kTol) << "pixel " << x;  // R = G = B in every sample
    EXPECT_NEAR(flat.at(x, 0, 3), a[x], kTol) << "pixel " << x;
  }
  // Two coincident volumes of alpha 1e-8: only log1p/expm1 keep these digits.
  EXPECT_NEAR(flat.at(4, 0, 0) / 3e-8, 1.0, 1e-5);
  EXPECT_NEAR(flat.at(4, 0, 3) / 2e-8, 1.0, 1e-5);
}

TEST(FlattenImage, TrickyFiveByOneLegacyIsThePlainOver) {
  DEEPREF_REQUIRE_TESTDATA("synthetic/tricky_5x1.exr");
  const dd::FlatImage flat =
      dd::flattenImage(dd::exr::readDeep(testdata("synthetic/tricky_5x1.exr")), dd::FlattenMode::kLegacy);
  // Pixels 1..3: the README's plain-over values (whole samples, no splitting or merging).
  // Pixel 0 holds two points stored far one first (z 5, then z 2, each alpha 0.5, R 0.5 and
  // 0.25): the legacy flattener sorts by Z first, so 0.25 + 0.5 * 0.5 = 0.5. (OpenEXR's
  // CompositeDeepScanLine sorts only when it has several sources, and oiiotool --flatten
  // not at all: both give the file-order 0.5 + 0.5 * 0.25 = 0.625 on this unsorted file.)
  const double r[] = {0.5, 0.45, 0.45, 0.4};
  for (int x = 0; x < 4; ++x) EXPECT_NEAR(flat.at(x, 0, 0), r[x], kTol) << "pixel " << x;
  EXPECT_NEAR(flat.at(4, 0, 0) / 3e-8, 1.0, 1e-5);
}

struct DcxCase {
  const char* name;
  bool opendcxExact;      ///< true: compare with the .flat.exr; false: with `contract`
  double contract[4];     ///< expected RGBA where OpenDCX is not exact (or as stored)
};

// hardhard and mixed: the hand derivations in flatten_vectors_test.cpp.
// linsplit: the linear split for the stored HALF alpha a = 0.7998046875: R = a/2, B = 1 - a/2.
const DcxCase kDcxCases[] = {
    {"overlapA", true, {}},       {"overlapB", true, {}},      {"partial", true, {}},
    {"matte", true, {}},          {"matteleft", true, {}},     {"volumes", true, {}},
    {"logsplit", true, {}},       {"additive", true, {}},      {"additiveflags0", true, {}},
    {"legacy", true, {}},         {"pattern", true, {}},
    // ADDITIVE as partial coverage (docs/deep-format.md section 5): OpenDCX's own results,
    // whose hand derivations are the section's worked vectors.
    {"additive_depths", true, {}}, {"additive_saturate", true, {}}, {"additive_over_solid", true, {}},
    {"additive_masks", true, {}},  {"additive_volume", true, {}},
    {"partial_no_additive_bit", true, {}}, {"matte_coloured", true, {}},
    // OpenDCX adds a whole matte sample's stored colour (its README); the contract holds out.
    {"matte_coloured_full", false, {0, 0, 0, 0}},
    {"linsplit", false, {0.39990234375, 0, 0.60009765625, 1}},
    {"hardhard", false, {0.875, 0, 0.125, 1}},
    {"mixed", false, {0.75 - (1.0 - M_LN2) / (8.0 * M_LN2), 0, 0.25 + (1.0 - M_LN2) / (8.0 * M_LN2), 1}},
};

/// Names the case in test listings (instead of a byte dump).
void PrintTo(const DcxCase& c, std::ostream* os) { *os << c.name; }

class OpenDcxFile : public ::testing::TestWithParam<DcxCase> {};

TEST_P(OpenDcxFile, FlattensToOpenDcxWhereExactAndToTheContractElsewhere) {
  const DcxCase& c = GetParam();
  const std::string deepPath = std::string("opendcx/") + c.name + ".deep.exr";
  const std::string flatPath = std::string("opendcx/") + c.name + ".flat.exr";
  DEEPREF_REQUIRE_TESTDATA(deepPath);
  const dd::FlatImage ours = dd::flattenImage(dd::exr::readDeep(testdata(deepPath)));
  const dd::FlatImage theirs = dd::exr::readFlat(testdata(flatPath));
  ASSERT_EQ(ours.dataWindow, theirs.dataWindow);
  const char* names[] = {"R", "G", "B", "A"};
  int zIndex = theirs.channelIndex("Z");
  ASSERT_GE(zIndex, 0);
  for (int y = ours.dataWindow.minY; y <= ours.dataWindow.maxY; ++y) {
    for (int x = ours.dataWindow.minX; x <= ours.dataWindow.maxX; ++x) {
      for (int ch = 0; ch < 4; ++ch) {
        const int theirIndex = theirs.channelIndex(names[ch]);
        ASSERT_GE(theirIndex, 0);
        const double dcx = theirs.at(x, y, theirIndex);
        const double want = c.opendcxExact ? dcx : c.contract[ch];
        EXPECT_NEAR(ours.at(x, y, ch), want, kTol) << c.name << " pixel (" << x << "," << y << ") " << names[ch];
        const std::string name = c.name;
        if ((name == "hardhard" || name == "mixed") && (ch == 0 || ch == 2)) {
          EXPECT_GT(std::fabs(ours.at(x, y, ch) - dcx), 0.04) << "OpenDCX's 4-step approximation should show";
        }
      }
      // Depth: OpenDCX's ZFront, except that its matte depth counts the matte (contract: 2).
      const bool matteDepth = std::string(c.name) == "matte" || std::string(c.name) == "matte_coloured_full";
      const float wantZ = matteDepth ? 2.0f : theirs.at(x, y, zIndex);
      EXPECT_EQ(ours.at(x, y, 4), wantZ) << c.name << " pixel (" << x << "," << y << ")";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Files, OpenDcxFile, ::testing::ValuesIn(kDcxCases),
                         [](const ::testing::TestParamInfo<DcxCase>& info) { return std::string(info.param.name); });

TEST(FlattenImage, OpenDcxMaskPatternPinsTheBitLayout) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/pattern.deep.exr");
  const dd::FlatImage flat = dd::flattenImage(dd::exr::readDeep(testdata("opendcx/pattern.deep.exr")));
  ASSERT_EQ(flat.width(), 8);
  // One opaque white sample per pixel: R = A = (bits set)/64, or 1 for a 0 mask (covers all).
  const double want[] = {1.0 / 64, 1.0 / 64, 1.0 / 64, 1.0 / 64, 1.0, 0.5, 1.0, 2.0 / 64};
  for (int x = 0; x < 8; ++x) {
    EXPECT_NEAR(flat.at(x, 0, 0), want[x], kTol) << "pixel " << x;
    EXPECT_NEAR(flat.at(x, 0, 3), want[x], kTol) << "pixel " << x;
  }
}

}  // namespace
