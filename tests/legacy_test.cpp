// The legacy export (deep/legacy.h): coverage folded into alpha, checked
// against the contract's "same, legacy" row (docs/deep-format.md section 6),
// against OpenDCX's own legacy file, and through the `deepref legacy` command.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "deep/legacy.h"
#include "tests/test_support.h"

namespace deepref::deep {
namespace {

DeepSample point(float z, float a, float r, float g, float b, SubpixelMask mask, uint32_t flags) {
  DeepSample s;
  s.z = s.zBack = z;
  s.a = a, s.r = r, s.g = g, s.b = b;
  s.mask = mask;
  s.flags = SampleFlags(flags);
  return s;
}

std::vector<DeepSample> overlapA() {
  return {point(1, 1, 1, 0, 0, kLeftHalfMask, 1), point(2, 1, 0, 0, 1, kLeftHalfMask, 1)};
}
std::vector<DeepSample> overlapB() {
  return {point(1, 1, 1, 0, 0, kLeftHalfMask, 1), point(2, 1, 0, 0, 1, kRightHalfMask, 1)};
}

FlatPixel legacyFlatten(const std::vector<DeepSample>& samples) {
  const DeepImage legacy = toLegacy(DeepImage::fromPixels(Box2i::fromSize(1, 1), {samples}));
  const ConstPixelRef p = legacy.pixel(size_t{0});
  for (size_t i = 0; i < p.count; ++i) {
    EXPECT_TRUE(p.samples[i].mask.isEmpty());
    EXPECT_EQ(p.samples[i].flags.bits(), 0u);
  }
  return flattenPixelLegacy(p.samples, p.count);
}

void expectRgba(const FlatPixel& p, double r, double g, double b, double a) {
  EXPECT_NEAR(p.r, r, 1e-6);
  EXPECT_NEAR(p.g, g, 1e-6);
  EXPECT_NEAR(p.b, b, 1e-6);
  EXPECT_NEAR(p.a, a, 1e-6);
}

TEST(ToLegacy, GivesTheContractsLegacyRowForOverlapAAndB) {
  // "same, legacy": both samples alpha 0.5, masks 0 -> (0.5, 0, 0.25, 0.75) for A and B alike.
  expectRgba(legacyFlatten(overlapA()), 0.5, 0, 0.25, 0.75);
  expectRgba(legacyFlatten(overlapB()), 0.5, 0, 0.25, 0.75);
  // While the masked form gives (0.5,0,0,0.5) and (0.5,0,0.5,1): the error the masks fix.
  const std::vector<DeepSample> b = overlapB();
  expectRgba(flattenPixel(b.data(), b.size()), 0.5, 0, 0.5, 1);
}

TEST(ToLegacy, IsExactForASingleFullCoverageSample) {
  const std::vector<DeepSample> one = {point(3, 0.6f, 0.3f, 0.2f, 0.1f, SubpixelMask::full(), 1)};
  const FlatPixel exact = flattenPixel(one.data(), one.size());
  const FlatPixel legacy = legacyFlatten(one);
  EXPECT_EQ(legacy.r, exact.r);
  EXPECT_EQ(legacy.g, exact.g);
  EXPECT_EQ(legacy.b, exact.b);
  EXPECT_EQ(legacy.a, exact.a);
  expectRgba(legacy, 0.3, 0.2, 0.1, 0.6);
}

TEST(ToLegacy, FoldsPartialMaskCoverageIntoAlpha) {
  // The contract's "partial" case (1,1,0.5,(0.5,0.5,0.5),left,1) flattens to 0.25
  // each; folded, alpha 0.5 * 32/64 = 0.25 gives the same.
  expectRgba(legacyFlatten({point(1, 0.5f, 0.5f, 0.5f, 0.5f, kLeftHalfMask, 1)}), 0.25, 0.25, 0.25, 0.25);
}

TEST(ToLegacy, SumsCoincidentAdditiveSamplesLikeTheMaskedFlattener) {
  // Contract "additive": two points (1,1,0.5,(0.5,0,0),full,32772) -> (1,0,0,1).
  const std::vector<DeepSample> twice = {point(1, 0.5f, 0.5f, 0, 0, SubpixelMask::full(), 32772),
                                         point(1, 0.5f, 0.5f, 0, 0, SubpixelMask::full(), 32772)};
  expectRgba(legacyFlatten(twice), 1, 0, 0, 1);
  LegacyStats stats;
  const DeepImage legacy = toLegacy(DeepImage::fromPixels(Box2i::fromSize(1, 1), {twice}), &stats);
  EXPECT_EQ(legacy.totalSamples(), 1u);
  EXPECT_EQ(stats.additiveSummed, 1u);
  // With flags 0 they are not additive: kept apart, plain over -> 0.75 (the contract's flags-0 row).
  std::vector<DeepSample> plain = twice;
  for (DeepSample& s : plain) s.flags = SampleFlags();
  expectRgba(legacyFlatten(plain), 0.75, 0, 0, 0.75);
}

TEST(ToLegacy, FollowsTheAdditiveGroupRuleAtTwoDepths) {
  // Contract "additive depths" (docs/deep-format.md section 5, worked by hand): red (1, 0.5,
  // w 0.5) and blue (2, 0.5, w 0.5), full masks: one group, side by side: (0.5, 0, 0.5, 1).
  // A plain "over" of the samples as stored would give (0.5, 0, 0.25, 0.75); the legacy form
  // divides blue by what its group lets through in front of it (1 - 0.5): alpha 1, blue 1.
  const SubpixelMask full = SubpixelMask::full();
  const std::vector<DeepSample> depths = {point(1, 0.5f, 0.5f, 0, 0, full, 32772),
                                          point(2, 0.5f, 0, 0, 0.5f, full, 32772)};
  expectRgba(legacyFlatten(depths), 0.5, 0, 0.5, 1);
  const FlatPixel exact = flattenPixel(depths.data(), depths.size());
  expectRgba(exact, 0.5, 0, 0.5, 1);
  // A plain green point (alpha 0.5) between them, at 1.5. By hand: red fills its half: 0.5 red;
  // green is seen through the group's 1 - 0.5 in front of it: 0.25 green; blue, opaque in its
  // half, is seen through the green: 0.5 * 0.5 = 0.25 blue; alpha 1.
  const std::vector<DeepSample> between = {depths[0], point(1.5f, 0.5f, 0, 0.5f, 0, full, 1), depths[1]};
  expectRgba(flattenPixel(between.data(), between.size()), 0.5, 0.25, 0.25, 1);
  expectRgba(legacyFlatten(between), 0.5, 0.25, 0.25, 1);
  // Two groups: weights 0.5 + 0.5 close the first at depth 2; a third additive point (3, 0.5
  // white, w 0.5) starts a new one and is seen through nothing of its own group: alpha stays 1.
  const std::vector<DeepSample> three = {depths[0], depths[1], point(3, 0.5f, 0.5f, 0.5f, 0.5f, full, 32772)};
  expectRgba(legacyFlatten(three), 0.5, 0, 0.5, 1);
}

TEST(ToLegacy, WritesMattesAsBlackHoldouts) {
  // Black matte (1,1,1,0,full,3) over white (2,2,1,1,full,1): masked (0,0,0,0).
  // A plain reader has no matte: the holdout stays black but counts its alpha.
  const std::vector<DeepSample> m = {point(1, 1, 0.7f, 0.7f, 0.7f, SubpixelMask::full(), 3),
                                     point(2, 1, 1, 1, 1, SubpixelMask::full(), 1)};
  expectRgba(legacyFlatten(m), 0, 0, 0, 1);
}

TEST(ToLegacy, KeepsWindowsIdsAndOrdersByDepth) {
  ChannelLayout layout;
  layout.idChannels = {"objectid"};
  const Box2i data{2, 3, 3, 3};
  DeepImage image = DeepImage::fromPixels(
      data, Box2i::fromSize(8, 8),
      {{point(5, 1, 1, 0, 0, kLeftHalfMask, 1), point(2, 1, 0, 1, 0, kRightHalfMask, 1)}, {}}, layout);
  image.allIds() = {7, 9};
  image.idManifest()["objectid"] = {{7, "far"}, {9, "near"}};
  const DeepImage legacy = toLegacy(image);
  EXPECT_EQ(legacy.dataWindow(), data);
  EXPECT_EQ(legacy.displayWindow(), Box2i::fromSize(8, 8));
  EXPECT_EQ(legacy.layout(), layout);
  ASSERT_EQ(legacy.sampleCount(size_t{0}), 2u);
  EXPECT_EQ(legacy.sampleCount(size_t{1}), 0u);
  const ConstPixelRef p = legacy.pixel(size_t{0});
  EXPECT_EQ(p.samples[0].z, 2.0f);
  EXPECT_EQ(p.ids[0], 9u);
  EXPECT_EQ(p.ids[1], 7u);
  EXPECT_FLOAT_EQ(p.samples[0].g, 0.5f);
  EXPECT_EQ(legacy.idManifest().at("objectid").at(9), "near");
}

TEST(ToLegacy, MatchesOpenDcxsLegacyFileForOverlapA) {
  // OpenDCX wrote overlapA with masks and, separately, "legacy" = the folded
  // form (1,1,0.5,(0.5,0,0)); (2,2,0.5,(0,0,0.5)). Folding the first must give the second.
  DEEPREF_REQUIRE_TESTDATA("opendcx/overlapA.deep.exr");
  const DeepImage folded = toLegacy(exr::readDeep(testing::testdata("opendcx/overlapA.deep.exr")));
  const DeepImage reference = exr::readDeep(testing::testdata("opendcx/legacy.deep.exr"));
  ASSERT_EQ(folded.pixelCount(), reference.pixelCount());
  for (size_t i = 0; i < folded.pixelCount(); ++i) {
    const ConstPixelRef a = folded.pixel(i), b = reference.pixel(i);
    ASSERT_EQ(a.count, b.count) << "pixel " << i;
    std::vector<DeepSample> bs(b.samples, b.samples + b.count);
    std::stable_sort(bs.begin(), bs.end(), sampleDepthLess);
    for (size_t s = 0; s < a.count; ++s) {
      EXPECT_EQ(a.samples[s].z, bs[s].z);
      EXPECT_EQ(a.samples[s].a, bs[s].a);
      EXPECT_EQ(a.samples[s].r, bs[s].r);
      EXPECT_EQ(a.samples[s].b, bs[s].b);
      EXPECT_EQ(a.samples[s].mask.bits(), 0u);
    }
    const FlatPixel p = flattenPixelLegacy(a.samples, a.count);
    expectRgba(p, 0.5, 0, 0.25, 0.75);
  }
}

TEST(LegacyCommand, WritesAPlainOpenExrFileWithoutMaskOrFlagChannels) {
  const std::string dir = testing::scratchDir("legacy_command");
  const std::string in = dir + "/overlapB.exr", out = dir + "/overlapB_legacy.exr";
  exr::writeDeep(in, DeepImage::fromPixels(Box2i::fromSize(2, 1), {overlapB(), overlapB()}));
  const testing::CommandResult r = testing::runDeepref("legacy '" + in + "' -o '" + out + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  exr::DeepFileInfo info;
  const DeepImage legacy = exr::readDeep(out, {}, &info);
  EXPECT_EQ(info.maskChannels, "");
  EXPECT_EQ(info.flagsChannel, "");
  for (const exr::ChannelInfo& c : info.channels) EXPECT_EQ(c.name.find("deep"), std::string::npos) << c.name;
  for (size_t i = 0; i < legacy.pixelCount(); ++i) {
    const ConstPixelRef p = legacy.pixel(i);
    expectRgba(flattenPixelLegacy(p.samples, p.count), 0.5, 0, 0.25, 0.75);
  }
  // Bad input: one error line, exit 1, no output.
  const std::string missing = dir + "/missing_out.exr";
  const testing::CommandResult bad = testing::runDeepref("legacy '" + dir + "/nope.exr' -o '" + missing + "'");
  EXPECT_EQ(bad.exitCode, 1) << bad.output;
  EXPECT_NE(bad.output.find("deepref: error:"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(missing));
  EXPECT_EQ(testing::runDeepref("legacy '" + in + "'").exitCode, 2);
}

}  // namespace
}  // namespace deepref::deep
