// The synthetic cases must hold exactly the samples of docs/deep-format.md
// section 6: these checks restate the table's inputs independently of
// deep/testcases.cpp (mask words, flag values, alphas) so a typo there fails.
#include <gtest/gtest.h>

#include "common/error.h"
#include "deep/testcases.h"

namespace deepref::deep {
namespace {

TEST(TestCases, ListsTheFifteenContractCasesInOrder) {
  const std::vector<std::string> expected = {"overlapA", "overlapB", "legacyA",  "legacyB", "partial",
                                             "matte",    "matteleft", "volumes", "logsplit", "linsplit",
                                             "hardhard", "mixed",    "additive", "additiveflags0", "pattern"};
  EXPECT_EQ(testCaseNames(), expected);
}

TEST(TestCases, EveryCaseHasOneExpectationPerPixelAndUniformWindows) {
  for (const std::string& name : testCaseNames()) {
    const TestCase c = makeTestCase(name);
    EXPECT_EQ(c.name, name);
    EXPECT_FALSE(c.description.empty()) << name;
    EXPECT_EQ(c.expected.size(), c.image.pixelCount()) << name;
    EXPECT_EQ(c.image.dataWindow(), c.image.displayWindow()) << name;
    const int wantWidth = name == "pattern" ? 8 : 4, wantHeight = name == "pattern" ? 1 : 4;
    EXPECT_EQ(c.image.width(), wantWidth) << name;
    EXPECT_EQ(c.image.height(), wantHeight) << name;
  }
}

TEST(TestCases, OverlapAHoldsRedAndBlueOnTheLeftHalf) {
  const TestCase c = makeTestCase("overlapA");
  ASSERT_EQ(c.image.totalSamples(), 32u);  // 16 pixels x 2 samples
  const ConstPixelRef p = c.image.pixel(3, 2);
  ASSERT_EQ(p.count, 2u);
  EXPECT_EQ(p.samples[0].mask.bits(), 0x0F0F0F0F0F0F0F0Full);
  EXPECT_EQ(p.samples[1].mask.bits(), 0x0F0F0F0F0F0F0F0Full);
  EXPECT_EQ(p.samples[0].flags.toFloat(), 1.0f);
  EXPECT_EQ(p.samples[0].z, 1.0f);
  EXPECT_EQ(p.samples[1].z, 2.0f);
  EXPECT_EQ(p.samples[0].r, 1.0f);
  EXPECT_EQ(p.samples[1].b, 1.0f);
  EXPECT_FALSE(c.plainOpenExr);
  EXPECT_EQ(c.expected[0], (std::array<double, 5>{0.5, 0, 0, 0.5, 1}));
}

TEST(TestCases, OverlapBPutsBlueOnTheRightHalf) {
  const TestCase c = makeTestCase("overlapB");
  EXPECT_EQ(c.image.pixel(0, 0).samples[1].mask.bits(), 0xF0F0F0F0F0F0F0F0ull);
  EXPECT_EQ(c.expected[5], (std::array<double, 5>{0.5, 0, 0.5, 1, 1}));
}

TEST(TestCases, LegacyCasesFoldCoverageIntoAlphaWithoutMasks) {
  for (const char* name : {"legacyA", "legacyB"}) {
    const TestCase c = makeTestCase(name);
    EXPECT_TRUE(c.plainOpenExr) << name;
    const ConstPixelRef p = c.image.pixel(1, 1);
    ASSERT_EQ(p.count, 2u);
    for (size_t i = 0; i < 2; ++i) {
      EXPECT_EQ(p.samples[i].a, 0.5f);
      EXPECT_TRUE(p.samples[i].mask.isEmpty());
      EXPECT_EQ(p.samples[i].flags.bits(), 0u);
    }
    EXPECT_EQ(c.expected[15], (std::array<double, 5>{0.5, 0, 0.25, 0.75, 1}));
  }
}

TEST(TestCases, FlagValuesMatchTheContractExamples) {
  // Section 4: hard matte 3.0; weight 0.5 = 32772.0; volumetric 0.
  EXPECT_EQ(makeTestCase("matte").image.pixel(0, 0).samples[0].flags.toFloat(), 3.0f);
  EXPECT_EQ(makeTestCase("matteleft").image.pixel(0, 0).samples[0].mask.bits(), 0x0F0F0F0F0F0F0F0Full);
  const TestCase additive = makeTestCase("additive");
  EXPECT_EQ(additive.image.pixel(0, 0).samples[0].flags.toFloat(), 32772.0f);
  EXPECT_EQ(additive.image.pixel(0, 0).samples[1].flags.toFloat(), 32772.0f);
  EXPECT_EQ(makeTestCase("additiveflags0").image.pixel(0, 0).samples[0].flags.toFloat(), 0.0f);
  EXPECT_EQ(makeTestCase("volumes").image.pixel(0, 0).samples[0].flags.toFloat(), 0.0f);
  EXPECT_EQ(makeTestCase("mixed").image.pixel(0, 0).samples[1].flags.toFloat(), 1.0f);
}

TEST(TestCases, VolumeCasesSpanTheirDepthRanges) {
  const TestCase mixedCase = makeTestCase("mixed");
  const ConstPixelRef mixed = mixedCase.image.pixel(2, 3);
  EXPECT_EQ(mixed.samples[0].z, 1.0f);
  EXPECT_EQ(mixed.samples[0].zBack, 3.0f);
  EXPECT_EQ(mixed.samples[0].a, 0.75f);
  EXPECT_EQ(mixed.samples[1].zBack, 4.0f);
  EXPECT_FALSE(mixed.samples[0].isPoint());
  EXPECT_TRUE(makeTestCase("logsplit").image.pixel(0, 0).samples[1].isPoint());
  EXPECT_EQ(makeTestCase("linsplit").image.pixel(0, 0).samples[0].a, 0.8f);
}

TEST(TestCases, PatternPinsTheMaskBitLayout) {
  // testdata/opendcx/README.md: sp1/sp2 words per pixel and coverage 1/64 ... 2/64.
  const TestCase c = makeTestCase("pattern");
  const uint32_t sp1[8] = {0x00000001, 0x80000000, 0, 0, 0xFFFFFFFF, 0x55555555, 0, 0x00000001};
  const uint32_t sp2[8] = {0, 0, 0x00000001, 0x80000000, 0xFFFFFFFF, 0x55555555, 0, 0x80000000};
  const double coverage[8] = {0.015625, 0.015625, 0.015625, 0.015625, 1, 0.5, 1, 0.03125};
  for (int x = 0; x < 8; ++x) {
    const ConstPixelRef p = c.image.pixel(x, 0);
    ASSERT_EQ(p.count, 1u);
    EXPECT_EQ(p.samples[0].mask.lowWord(), sp1[x]) << x;
    EXPECT_EQ(p.samples[0].mask.highWord(), sp2[x]) << x;
    EXPECT_EQ(c.expected[x][0], coverage[x]) << x;
    EXPECT_EQ(c.expected[x][3], coverage[x]) << x;
  }
}

TEST(TestCases, UnknownNameIsAnErrorListingTheKnownOnes) {
  try {
    makeTestCase("overlapC");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("overlapC"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("overlapA"), std::string::npos);
  }
}

}  // namespace
}  // namespace deepref::deep
