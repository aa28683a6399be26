// Tests of deep/compare.h. Expected numbers are hand-derived from the inputs.
#include "deep/compare.h"

#include <gtest/gtest.h>

#include "test_support.h"

namespace deepref::deep {
namespace {

DeepSample sample(float z, float a, float c, SubpixelMask mask = {}, uint32_t flags = 1) {
  DeepSample s;
  s.z = s.zBack = z;
  s.a = a, s.r = s.g = s.b = c, s.mask = mask, s.flags = SampleFlags(flags);
  return s;
}

// 2x1: pixel 0 two samples, pixel 1 one sample (3 samples, 18 compared values).
DeepImage base() {
  return DeepImage::fromPixels(Box2i::fromSize(2, 1),
                               {{sample(1, 0.5f, 0.5f, kLeftHalfMask), sample(2, 1, 1)}, {sample(3, 1, 0.25f)}});
}

TEST(CompareDeep, SameSamplesInAnotherOrderAreTheSame) {
  const DeepImage a = base();
  const DeepImage b = DeepImage::fromPixels(
      Box2i::fromSize(2, 1), {{sample(2, 1, 1), sample(1, 0.5f, 0.5f, kLeftHalfMask)}, {sample(3, 1, 0.25f)}});
  const CompareSummary s = compareDeep(a, b);
  EXPECT_EQ(s.maxAbs, 0.0);
  EXPECT_EQ(s.differingPixels, 0u);
  EXPECT_EQ(s.pixels, 2u);
  EXPECT_EQ(s.verdict({}), Verdict::kSame);
}

TEST(CompareDeep, ReportsTheWorstPixelChannelAndMean) {
  const DeepImage a = base();
  DeepImage b = base();
  b.pixel(1, 0).samples[0].g = 0.5f;  // G differs by 0.25 at pixel (1,0)
  const CompareSummary s = compareDeep(a, b);
  EXPECT_DOUBLE_EQ(s.maxAbs, 0.25);
  EXPECT_EQ(s.worstX, 1);
  EXPECT_EQ(s.worstY, 0);
  EXPECT_EQ(s.worstChannel, "G");
  EXPECT_DOUBLE_EQ(s.meanAbs, 0.25 / 18.0);
  EXPECT_EQ(s.differingPixels, 1u);
  EXPECT_FLOAT_EQ(s.difference.at(1, 0, 0), 0.25f);
  EXPECT_FLOAT_EQ(s.difference.at(0, 0, 0), 0.0f);
  EXPECT_EQ(s.verdict({0.1, 0.5}), Verdict::kWarn);
  EXPECT_EQ(s.verdict({0.3, 0.5}), Verdict::kSame);
  EXPECT_EQ(s.verdict({}), Verdict::kFail);
}

TEST(CompareDeep, MaskFlagAndCountDifferencesFail) {
  const DeepImage a = base();
  DeepImage b = base();
  b.pixel(0, 0).samples[0].mask = kRightHalfMask;
  b.pixel(1, 0).samples[0].flags = SampleFlags(3);
  CompareSummary s = compareDeep(a, b);
  EXPECT_EQ(s.maskMismatches, 1u);
  EXPECT_EQ(s.flagMismatches, 1u);
  EXPECT_EQ(s.maxAbs, 0.0);
  EXPECT_EQ(s.verdict({1, 1}), Verdict::kFail);
  EXPECT_EQ(s.difference.at(0, 0, 1), 1.0f);

  const DeepImage c = DeepImage::fromPixels(Box2i::fromSize(2, 1), {{sample(2, 1, 1)}, {sample(3, 1, 0.25f)}});
  s = compareDeep(a, c);
  EXPECT_EQ(s.countMismatchPixels, 1u);
  EXPECT_EQ(s.verdict({1, 1}), Verdict::kFail);
}

TEST(CompareDeep, ListsChannelsPresentInOneImageOnly) {
  const DeepImage a = base();
  const DeepImage b(Box2i::fromSize(2, 1), Box2i::fromSize(2, 1), ChannelLayout{{"N.X"}, {"objectid"}});
  const CompareSummary s = compareDeep(a, b);
  EXPECT_EQ(s.onlyInB, (std::vector<std::string>{"N.X", "objectid"}));
  EXPECT_EQ(s.countMismatchPixels, 2u);
}

TEST(CompareFlat, ComparesTheUnionOfWindowsWithMissingPixelsAsZero) {
  FlatImage a(Box2i{0, 0, 0, 0}, Box2i{0, 0, 1, 0}, {"R", "A", "Z"});
  a.at(0, 0, 0) = 0.5f, a.at(0, 0, 1) = 0.5f, a.at(0, 0, 2) = 1.0f;
  FlatImage b(Box2i{0, 0, 1, 0}, Box2i{0, 0, 1, 0}, {"A", "R"});
  b.at(0, 0, 0) = 0.5f, b.at(0, 0, 1) = 0.25f;  // R differs by 0.25
  b.at(1, 0, 0) = 0.125f;                       // A = 0.125 where a has no pixel
  const CompareSummary s = compareFlat(a, b);
  EXPECT_EQ(s.pixels, 2u);
  EXPECT_DOUBLE_EQ(s.maxAbs, 0.25);
  EXPECT_EQ(s.worstChannel, "R");
  EXPECT_DOUBLE_EQ(s.meanAbs, (0.25 + 0.125) / 4.0);  // 2 pixels x 2 common channels
  EXPECT_EQ(s.onlyInA, (std::vector<std::string>{"Z"}));
  EXPECT_EQ(s.differingPixels, 2u);
  const CompareSummary onlyA = compareFlat(a, b, {}, {"A"});
  EXPECT_DOUBLE_EQ(onlyA.maxAbs, 0.125);
  EXPECT_TRUE(onlyA.onlyInA.empty());
}

}  // namespace
}  // namespace deepref::deep
