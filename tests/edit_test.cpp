// Tests of deep/edit.h: flag editing with id selection, and premultiplying by
// coverage and back. Expected values are hand-derived or the contract's table
// (docs/deep-format.md section 6); the exact flattener turns samples into pixels.
#include "deep/edit.h"

#include <gtest/gtest.h>

#include <utility>

#include <cmath>

#include "common/error.h"
#include "deep/flatten.h"
#include "test_support.h"

namespace deepref::deep {
namespace {

DeepSample sample(float z, float a, float r, float g, float b, SubpixelMask mask, uint32_t flags) {
  DeepSample s;
  s.z = s.zBack = z;
  s.a = a, s.r = r, s.g = g, s.b = b, s.mask = mask, s.flags = SampleFlags(flags);
  return s;
}

// Two samples in one pixel with object ids 1 and 2 (manifest: 1 = "ball", 2 = "ground").
DeepImage withIds() {
  DeepImage image = DeepImage::fromPixels(
      Box2i::fromSize(1, 1), {{sample(1, 1, 1, 0, 0, {}, 0), sample(2, 1, 0, 0, 1, {}, 0)}},
      ChannelLayout{{}, {"objectid"}});
  image.allIds() = {1, 2};
  image.idManifest()["objectid"] = {{1, "ball"}, {2, "ground"}};
  return image;
}

FlatPixel flat(const DeepImage& image, int x = 0) {
  const ConstPixelRef p = image.pixel(x, 0);
  return flattenPixel(p.samples, p.count);
}

TEST(SetSurfaceType, ChangesOnlyTheSelectedIds) {
  DeepImage image = withIds();
  EXPECT_EQ(setSurfaceType(image, true, SampleSelector::parse("objectid=2", image)), 1u);
  EXPECT_FALSE(image.allSamples()[0].flags.hardSurface());
  EXPECT_TRUE(image.allSamples()[1].flags.hardSurface());
  EXPECT_EQ(setSurfaceType(image, false), 2u);
  EXPECT_EQ(image.allSamples()[1].flags.bits(), 0u);
}

TEST(SampleSelector, ResolvesManifestNamesAndRejectsUnknownOnes) {
  const DeepImage image = withIds();
  const SampleSelector s = SampleSelector::parse("objectid=ground,1", image);
  EXPECT_EQ(s.values, (std::vector<uint32_t>{2, 1}));
  EXPECT_THROW(SampleSelector::parse("objectid=tree", image), Error);
  EXPECT_THROW(SampleSelector::parse("materialid=1", image), Error);
  EXPECT_THROW(SampleSelector::parse("objectid", image), Error);
}

TEST(SetMatte, AMatteSampleHoldsOutWithoutContributing) {
  // The contract's matte case: black opaque sample at 1 over white at 2. As a plain
  // sample the pixel is black and opaque (0,0,0,1); once matte it is (0,0,0,0).
  DeepImage image = DeepImage::fromPixels(
      Box2i::fromSize(1, 1), {{sample(1, 1, 0, 0, 0, SubpixelMask::full(), 1),
                               sample(2, 1, 1, 1, 1, SubpixelMask::full(), 1)}},
      ChannelLayout{{}, {"objectid"}});
  image.allIds() = {7, 8};
  EXPECT_NEAR(flat(image).a, 1.0, 1e-7);
  EXPECT_EQ(setMatte(image, true, SampleSelector::parse("objectid=7", image)), 1u);
  EXPECT_EQ(image.allSamples()[0].flags.bits(), 3u);  // hard matte
  const FlatPixel f = flat(image);
  EXPECT_NEAR(f.r, 0.0, 1e-7);
  EXPECT_NEAR(f.a, 0.0, 1e-7);
  EXPECT_EQ(setMatte(image, false), 2u);
  EXPECT_EQ(image.allSamples()[0].flags.bits(), 1u);
}

TEST(SetMatte, WritesMattesBlackAndClearRestoresTheColour) {
  // OpenDCX adds a matte sample's stored colour (docs/deep-format.md section 7), so --set
  // moves it to the deepref.matte.colour AOVs; --clear puts it back and drops the AOVs.
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(1, 0.5f, 0.4f, 0.2f, 0.1f, {}, 1)}});
  setMatte(image, true);
  const DeepSample& s = image.allSamples()[0];
  EXPECT_TRUE(s.flags.matte());
  EXPECT_EQ(s.r, 0.0f);
  EXPECT_EQ(s.g, 0.0f);
  EXPECT_EQ(s.b, 0.0f);
  EXPECT_EQ(s.a, 0.5f);
  ASSERT_EQ(image.layout().extraChannels,
            (std::vector<std::string>{kMatteColour[0], kMatteColour[1], kMatteColour[2]}));
  EXPECT_EQ(image.allExtras(), (std::vector<float>{0.4f, 0.2f, 0.1f}));
  setMatte(image, true);  // again: the stored colour stays
  EXPECT_EQ(image.allExtras(), (std::vector<float>{0.4f, 0.2f, 0.1f}));
  setMatte(image, false);
  const DeepSample& c = image.allSamples()[0];
  EXPECT_FALSE(c.flags.matte());
  EXPECT_EQ(c.r, 0.4f);
  EXPECT_EQ(c.g, 0.2f);
  EXPECT_EQ(c.b, 0.1f);
  EXPECT_TRUE(image.layout().extraChannels.empty());
}

TEST(SetMatte, ClearKeepsTheColourOfAMatteWrittenBeforeTheChange) {
  // A file written before: a coloured matte (flags 3), no AOVs. --clear only clears the flag.
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(1, 1, 0.8f, 0.2f, 0.2f, {}, 3)}});
  EXPECT_EQ(setMatte(image, false), 1u);
  const DeepSample& s = image.allSamples()[0];
  EXPECT_EQ(s.flags.bits(), 1u);
  EXPECT_EQ(s.r, 0.8f);
  EXPECT_EQ(s.g, 0.2f);
  EXPECT_TRUE(image.layout().extraChannels.empty());
}

TEST(PremultiplyByCoverage, FoldsCoverageIntoAWeightedLegacySample) {
  // The contract's partial case (1,1,0.5,(0.5,0.5,0.5),left,1): 32 of 64 bits, so colour
  // and alpha halve, the mask clears, flags = 1 | 4 | (128 << 8) = 32773; flattened
  // alone it is still (0.25, 0.25, 0.25, 0.25).
  DeepImage image =
      DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(1, 0.5f, 0.5f, 0.5f, 0.5f, kLeftHalfMask, 1)}});
  const PremultStats stats = premultiplyByCoverage(image);
  EXPECT_EQ(stats.changed, 1u);
  const DeepSample& s = image.allSamples()[0];
  EXPECT_EQ(s.a, 0.25f);
  EXPECT_EQ(s.r, 0.25f);
  EXPECT_TRUE(s.mask.isEmpty());
  EXPECT_EQ(s.flags.bits(), 32773u);
  EXPECT_EQ(image.layout().extraChannels, (std::vector<std::string>{kPremultMaskSp1, kPremultMaskSp2}));
  const FlatPixel f = flat(image);
  EXPECT_NEAR(f.r, 0.25, 1e-7);
  EXPECT_NEAR(f.a, 0.25, 1e-7);
}

TEST(PremultiplyByCoverage, OverlapBFlattensBackToTheMaskedImageAndComplementaryHalvesStillSum) {
  // Pixel 0, overlap B: red left at 1, blue right at 2. Folded, both are ADDITIVE samples
  // of weight 0.5 (count 128) covering the pixel: one additive group whose members stand
  // side by side (docs/deep-format.md section 5), so it flattens to the masked result
  // (0.5, 0, 0.5, 1), as OpenDCX does, not the legacy red-over-blue (0.5, 0, 0.25, 0.75).
  // Pixel 1: red left and red right at the same depth (one surface's two halves): folded
  // they are coincident ADDITIVE samples, which sum to (1, 0, 0, 1), the masked pixel.
  DeepImage image = DeepImage::fromPixels(
      Box2i::fromSize(2, 1), {{sample(1, 1, 1, 0, 0, kLeftHalfMask, 1), sample(2, 1, 0, 0, 1, kRightHalfMask, 1)},
                              {sample(1, 1, 1, 0, 0, kLeftHalfMask, 1), sample(1, 1, 1, 0, 0, kRightHalfMask, 1)}});
  EXPECT_NEAR(flat(image, 0).b, 0.5, 1e-7);
  premultiplyByCoverage(image);
  const FlatPixel b = flat(image, 0);
  EXPECT_NEAR(b.r, 0.5, 1e-6);
  EXPECT_NEAR(b.b, 0.5, 1e-6);
  EXPECT_NEAR(b.a, 1.0, 1e-6);
  const FlatPixel halves = flat(image, 1);
  EXPECT_NEAR(halves.r, 1.0, 1e-6);
  EXPECT_NEAR(halves.a, 1.0, 1e-6);
}

TEST(PremultiplyByCoverage, ClosesTheGroupBeforeASampleBehindItsMembers) {
  // Overlap A: red left at 1, blue left at 2 (the masked pixel (0.5, 0, 0, 0.5)). Folded, both
  // are weight-0.5 members of additive groups (docs/deep-format.md section 5); side by side in
  // one group they would give (0.5, 0, 0.5, 1), blue beside red where it was behind it. So a
  // filler (a zero point at red's depth, count 128) closes red's group and blue starts the next:
  // by hand, red fills its half: 0.5; blue is seen through red's group, 1 - 0.5: 0.25; alpha
  // 0.75, the legacy row (the position inside the pixel is what folding loses). OpenDCX adds
  // red and the filler at visibility 1, reaches weight 1 and updates: the same.
  DeepImage image = DeepImage::fromPixels(
      Box2i::fromSize(1, 1), {{sample(1, 1, 1, 0, 0, kLeftHalfMask, 1), sample(2, 1, 0, 0, 1, kLeftHalfMask, 1)}});
  const DeepImage original = image;
  const PremultStats stats = premultiplyByCoverage(image);
  EXPECT_EQ(stats.changed, 2u);
  EXPECT_EQ(stats.fillers, 1u);
  ASSERT_EQ(image.totalSamples(), 3u);
  const FlatPixel f = flat(image);
  EXPECT_NEAR(f.r, 0.5, 1e-6);
  EXPECT_NEAR(f.b, 0.25, 1e-6);
  EXPECT_NEAR(f.a, 0.75, 1e-6);
  const ConstPixelRef p = std::as_const(image).pixel(0, 0);
  const OpenDcxPixel d = flattenPixelOpenDcx(p.samples, p.count);
  EXPECT_NEAR(d.r, 0.5, 1e-6);
  EXPECT_NEAR(d.b, 0.25, 1e-6);
  EXPECT_NEAR(d.a, 0.75, 1e-6);
  // The inverse removes the filler and restores both samples.
  const PremultStats back = unpremultiplyByCoverage(image);
  EXPECT_EQ(back.changed, 2u);
  EXPECT_EQ(back.fillers, 1u);
  ASSERT_EQ(image.totalSamples(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(image.allSamples()[i].mask, kLeftHalfMask) << i;
    EXPECT_EQ(image.allSamples()[i].flags, original.allSamples()[i].flags) << i;
    EXPECT_EQ(image.allSamples()[i].b, original.allSamples()[i].b) << i;
  }
}

TEST(UnpremultiplyByCoverage, ReadsTheMaskChannelNamesWrittenBeforeTheRename) {
  // Files folded before the rename keep the words in deepref.premult.sp1/sp2 (which OpenDCX
  // took for its own mask channels); --inverse still restores them and drops the channels.
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(1, 0.5f, 0.5f, 0.5f, 0.5f, kLeftHalfMask, 1)}});
  premultiplyByCoverage(image);
  ChannelLayout old = image.layout();
  old.extraChannels = {kPremultMaskSp1Old, kPremultMaskSp2Old};
  DeepImage renamed = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{image.allSamples()[0]}}, old);
  renamed.allExtras() = image.allExtras();
  EXPECT_EQ(unpremultiplyByCoverage(renamed).changed, 1u);
  EXPECT_EQ(renamed.allSamples()[0].mask, kLeftHalfMask);
  EXPECT_EQ(renamed.allSamples()[0].a, 0.5f);
  EXPECT_TRUE(renamed.layout().extraChannels.empty());
}

TEST(UnpremultiplyByCoverage, PremultThenUnpremultIsTheIdentityOnMaskedData) {
  // Every mask size 1..63 (low bits, a checker, a NaN low word), plus full and legacy
  // samples that premult leaves alone. Masks, flags and layout come back exactly;
  // colour and alpha within float rounding (x * n/64 / (n/64): at most 1 ulp each way).
  std::vector<std::vector<DeepSample>> pixels;
  for (int n = 1; n <= 63; ++n) {
    const uint64_t bits = (uint64_t{1} << n) - 1;
    pixels.push_back({sample(1.0f + n, 0.9f, 0.3f, 0.6f, 0.1f * (n % 7), SubpixelMask(bits), n % 4 == 0 ? 3 : 1)});
  }
  pixels.push_back({sample(1, 0.7f, 0.7f, 0.2f, 0.2f, SubpixelMask(0x5555555555555555ull), 0),
                    sample(2, 0.5f, 0.5f, 0.5f, 0.5f, SubpixelMask(0x00000000FFFFFFFFull), 1),
                    sample(3, 1, 1, 1, 1, SubpixelMask::full(), 1), sample(4, 0.3f, 0.1f, 0.1f, 0.1f, {}, 0)});
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(static_cast<int>(pixels.size()), 1), pixels,
                                          ChannelLayout{{"N.X"}, {}});
  for (size_t i = 0; i < image.allExtras().size(); ++i) image.allExtras()[i] = 0.125f * static_cast<float>(i);
  const DeepImage original = image;
  const PremultStats folded = premultiplyByCoverage(image);
  EXPECT_EQ(folded.changed, 65u);  // 63 + checker + half; full and legacy untouched
  const PremultStats back = unpremultiplyByCoverage(image);
  EXPECT_EQ(back.changed, 65u);
  EXPECT_EQ(back.skipped, 0u);
  ASSERT_EQ(image.layout(), original.layout());
  EXPECT_EQ(image.allExtras(), original.allExtras());
  for (size_t i = 0; i < original.totalSamples(); ++i) {
    const DeepSample &x = image.allSamples()[i], &y = original.allSamples()[i];
    EXPECT_EQ(x.mask, y.mask) << i;
    EXPECT_EQ(x.flags, y.flags) << i;
    EXPECT_EQ(x.z, y.z) << i;
    for (auto [u, v] : {std::pair{x.r, y.r}, {x.g, y.g}, {x.b, y.b}, {x.a, y.a}}) {
      const float ulp = std::nextafter(std::fabs(v), INFINITY) - std::fabs(v);
      EXPECT_LE(std::fabs(u - v), 2.0f * ulp) << "sample " << i << ": " << u << " vs " << v;
    }
  }
}

TEST(UnpremultiplyByCoverage, LeavesRendererPartialCoverageWithoutAStoredMask) {
  // A sample with a coverage count of its own (weight 0.5) and no stored mask: nothing to restore.
  DeepImage image =
      DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(1, 0.5f, 0.5f, 0, 0, {}, 32772)}});
  const PremultStats stats = unpremultiplyByCoverage(image);
  EXPECT_EQ(stats.changed, 0u);
  EXPECT_EQ(stats.skipped, 1u);
  EXPECT_EQ(image.allSamples()[0].a, 0.5f);
}

}  // namespace
}  // namespace deepref::deep
