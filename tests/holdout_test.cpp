// Tests of deep/holdout.h. Expected values are hand-derived (comments) or the
// contract's table (docs/deep-format.md section 6); the exact flattener, which
// holdout does not use, turns the results into pixels.
#include "deep/holdout.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "deep/edit.h"

#include <cmath>

#include "deep/flatten.h"
#include "test_support.h"

namespace deepref::deep {
namespace {

DeepSample sample(float z, float zBack, float a, float c, SubpixelMask mask = {}, uint32_t flags = 0) {
  DeepSample s;
  s.z = z, s.zBack = zBack, s.a = a, s.r = c, s.g = c, s.b = c, s.mask = mask, s.flags = SampleFlags(flags);
  return s;
}

DeepImage onePixel(std::vector<DeepSample> samples) {
  return DeepImage::fromPixels(Box2i::fromSize(1, 1), {std::move(samples)});
}

FlatPixel flat(const DeepImage& image) {
  const ConstPixelRef p = image.pixel(0, 0);
  return flattenPixel(p.samples, p.count);
}

TEST(HoldoutImage, MatteModeWritesTheHoldoutBlackAndKeepsItsColour) {
  // OpenDCX adds a matte's stored colour (docs/deep-format.md section 7): the holdout's
  // samples are written black, their colour kept in the deepref.matte.colour AOVs.
  const DeepImage in = onePixel({sample(2, 2, 1, 1, SubpixelMask::full(), 1)});
  const DeepImage hold = onePixel({sample(1, 1, 1, 0.75f, SubpixelMask::full(), 1)});
  const DeepImage out = holdoutImage(in, hold, HoldoutMode::kMatte);
  ASSERT_EQ(out.sampleCount(0, 0), 2u);
  const ConstPixelRef p = out.pixel(0, 0);
  const std::vector<std::string>& e = out.layout().extraChannels;
  const auto at = [&](const char* n) { return static_cast<size_t>(std::find(e.begin(), e.end(), n) - e.begin()); };
  ASSERT_LT(at(kMatteColour[0]), e.size());
  for (size_t i = 0; i < p.count; ++i) {
    if (!p.samples[i].flags.matte()) continue;
    EXPECT_EQ(p.samples[i].r, 0.0f);
    EXPECT_EQ(p.samples[i].b, 0.0f);
    EXPECT_EQ(p.extras[i * p.extraCount + at(kMatteColour[0])], 0.75f);
  }
}

TEST(HoldoutImage, MatteSampleHoldsOutExactlyWhatItCovers) {
  // The contract's "matte" case with the matte on the left half only: white opaque
  // surface at z = 2, opaque holdout at z = 1 over the left four columns -> 0.5.
  const DeepImage in = onePixel({sample(2, 2, 1, 1, SubpixelMask::full(), 1)});
  const DeepImage hold = onePixel({sample(1, 1, 1, 0, kLeftHalfMask, 1)});
  const DeepImage matte = holdoutImage(in, hold, HoldoutMode::kMatte);
  ASSERT_EQ(matte.sampleCount(0, 0), 2u);
  EXPECT_TRUE(matte.pixel(0, 0).samples[0].flags.matte());
  EXPECT_EQ(matte.pixel(0, 0).samples[0].a, 1.0f);  // alpha kept: it still holds out
  FlatPixel f = flat(matte);
  EXPECT_NEAR(f.r, 0.5, 1e-6);
  EXPECT_NEAR(f.a, 0.5, 1e-6);

  HoldoutStats stats;
  const DeepImage cut = holdoutImage(in, hold, HoldoutMode::kDestructive, &stats);
  ASSERT_EQ(cut.sampleCount(0, 0), 1u);  // only the right half of the white sample is left
  EXPECT_EQ(cut.pixel(0, 0).samples[0].mask, kRightHalfMask);
  EXPECT_EQ(stats.removedSamples, 1u);
  f = flat(cut);
  EXPECT_NEAR(f.r, 0.5, 1e-6);
  EXPECT_NEAR(f.a, 0.5, 1e-6);
}

TEST(HoldoutImage, PartialHoldoutAttenuatesByItsTransmission) {
  // Holdout alpha 0.5 in front of opaque white: 1 * (1 - 0.5) = 0.5 either way.
  const DeepImage in = onePixel({sample(2, 2, 1, 1, {}, 1)});
  const DeepImage hold = onePixel({sample(1, 1, 0.5f, 0.5f)});
  const DeepImage cut = holdoutImage(in, hold, HoldoutMode::kDestructive);
  ASSERT_EQ(cut.sampleCount(0, 0), 1u);
  EXPECT_NEAR(cut.pixel(0, 0).samples[0].a, 0.5, 1e-7);
  EXPECT_NEAR(cut.pixel(0, 0).samples[0].r, 0.5, 1e-7);
  EXPECT_NEAR(flat(holdoutImage(in, hold, HoldoutMode::kMatte)).r, 0.5, 1e-6);
}

TEST(HoldoutImage, HoldoutBehindTheImageChangesNothing) {
  const DeepImage in = onePixel({sample(1, 1, 0.75f, 0.5f, kLeftHalfMask, 1)});
  const DeepImage hold = onePixel({sample(3, 3, 1, 0, {}, 1)});
  const DeepImage cut = holdoutImage(in, hold, HoldoutMode::kDestructive);
  ASSERT_EQ(cut.sampleCount(0, 0), 1u);
  const DeepSample& s = cut.pixel(0, 0).samples[0];
  EXPECT_EQ(s.a, 0.75f);
  EXPECT_EQ(s.r, 0.5f);
  EXPECT_EQ(s.mask, kLeftHalfMask);
}

TEST(HoldoutImage, DestructiveSplitsAVolumeAtTheHoldoutDepth) {
  // Red log volume (1,3) alpha 0.75, opaque holdout point at 2 (the contract's log split
  // with the blue point as a holdout): the front half has alpha 1 - 0.25^0.5 = 0.5 and
  // colour 0.5; the back half is held out completely. Flattened: (0.5, 0.5).
  DeepSample red = sample(1, 3, 0.75f, 0);
  red.r = 0.75f;
  const DeepImage in = onePixel({red});
  const DeepImage hold = onePixel({sample(2, 2, 1, 0, {}, 1)});
  HoldoutStats stats;
  const DeepImage cut = holdoutImage(in, hold, HoldoutMode::kDestructive, &stats);
  ASSERT_EQ(cut.sampleCount(0, 0), 1u);
  EXPECT_EQ(cut.pixel(0, 0).samples[0].zBack, 2.0f);
  EXPECT_NEAR(cut.pixel(0, 0).samples[0].a, 0.5, 1e-6);
  EXPECT_NEAR(cut.pixel(0, 0).samples[0].r, 0.5, 1e-6);
  EXPECT_EQ(stats.splitSamples, 1u);
  const FlatPixel m = flat(holdoutImage(in, hold, HoldoutMode::kMatte));
  EXPECT_NEAR(m.r, 0.5, 1e-6);
  EXPECT_NEAR(m.a, 0.5, 1e-6);
}

TEST(HoldoutImage, PartialVolumeHoldoutInsideAVolumeMatchesTheAnalyticIntegral) {
  // Grey log volume (1,3) alpha 0.75 (colour/alpha = 1), holdout log volume (2,4) alpha 0.5.
  // Densities per unit depth: ln 2 and ln 2 / 2. Visible alpha =
  //   (1 - 2^-1) + 2^-1 * (1 - 2^-1.5) / 1.5 = 0.5 + (1 - 0.35355339)/3 = 0.71548220.
  const double expected = 0.5 + (1.0 - std::pow(2.0, -1.5)) / 3.0;
  const DeepImage in = onePixel({sample(1, 3, 0.75f, 0.75f)});
  const DeepImage hold = onePixel({sample(2, 4, 0.5f, 0)});
  const FlatPixel cut = flat(holdoutImage(in, hold, HoldoutMode::kDestructive));
  EXPECT_NEAR(cut.a, expected, 1e-6);
  EXPECT_NEAR(cut.r, expected, 1e-6);
  const FlatPixel matte = flat(holdoutImage(in, hold, HoldoutMode::kMatte));
  EXPECT_NEAR(matte.a, expected, 1e-6);
  EXPECT_NEAR(matte.r, expected, 1e-6);
}

TEST(HoldoutImage, DestructiveIsExactForSeveralSamplesBehindAPartialHoldout) {
  // Holdout alpha 0.5 at z = 1, then (a 0.5, c 0.5) at 2 and opaque white at 3.
  // Exact (matte): 0.5*0.5 + 0.5*(1-0.5)*1 = 0.5, alpha 0.5*(0.5 + 0.5*1) = 0.5.
  // Scaling both samples by the holdout's 0.5 alone would show the back one
  // through alpha 0.25 instead of 0.5 (0.25 + 0.75*0.5 = 0.625); the back sample
  // is compensated by (1-0.5)/(1-0.25) = 2/3, giving 0.25 + 0.75/3 = 0.5.
  const DeepImage in = onePixel({sample(2, 2, 0.5f, 0.5f), sample(3, 3, 1, 1)});
  const DeepImage hold = onePixel({sample(1, 1, 0.5f, 0)});
  EXPECT_NEAR(flat(holdoutImage(in, hold, HoldoutMode::kMatte)).r, 0.5, 1e-6);
  const FlatPixel cut = flat(holdoutImage(in, hold, HoldoutMode::kDestructive));
  EXPECT_NEAR(cut.r, 0.5, 1e-6);
  EXPECT_NEAR(cut.a, 0.5, 1e-6);
}

TEST(HoldoutImage, DestructiveMatchesMatteWithMasksAndSeveralPartialLayers) {
  // Partial holdouts on the left half (alpha 0.4 at z 1.5) and everywhere
  // (alpha 0.3 at z 2.5), in front of, between and behind IN's points with
  // different masks: per subpixel the cut must flatten to the deferred result.
  const DeepImage in = onePixel({sample(1, 1, 0.6f, 0.6f, kRightHalfMask, 1), sample(2, 2, 0.5f, 0.4f),
                                 sample(3, 3, 0.7f, 0.2f, kLeftHalfMask, 1), sample(4, 4, 1, 0.9f)});
  const DeepImage hold = onePixel({sample(1.5f, 1.5f, 0.4f, 0, kLeftHalfMask), sample(2.5f, 2.5f, 0.3f, 0)});
  const FlatPixel matte = flat(holdoutImage(in, hold, HoldoutMode::kMatte));
  const FlatPixel cut = flat(holdoutImage(in, hold, HoldoutMode::kDestructive));
  EXPECT_NEAR(cut.r, matte.r, 1e-6);
  EXPECT_NEAR(cut.g, matte.g, 1e-6);
  EXPECT_NEAR(cut.a, matte.a, 1e-6);
  // And by hand for a left subpixel: holdout 0.4 at 1.5, IN 0.5/0.4 at 2, holdout 0.3 at 2.5,
  // IN 0.7/0.2 at 3, IN 1/0.9 at 4 (the right-half sample at 1 is absent):
  // T = 0.6 after 1.5; 0.6*0.4 = 0.24; then T = 0.6*0.5*0.7 = 0.21: 0.21*0.2 = 0.042;
  // then T = 0.21*0.3 = 0.063: 0.063*0.9 = 0.0567. Sum 0.3387. Right subpixel: IN 0.6 at 1,
  // then 0.4*0.4 = 0.16, then T = 0.4*0.5*0.7 = 0.14 before z 4: 0.14*0.9 = 0.126; sum 0.886.
  EXPECT_NEAR(matte.r, (0.3387 + 0.886) / 2, 1e-6);
}

TEST(HoldoutImage, CoincidentPointsShareAsTheFlattenerMergesThem) {
  // Opaque white point and an opaque holdout point at the same depth: OpenEXR's rule for
  // two coincident alpha-1 points averages their colours, and the matte's is 0, so half
  // of the white stays: 0.5. A holdout point of alpha 0.5 at the depth of a white point
  // of alpha 0.5: alpha 0.75, u = ln 2 each, white keeps v1 * 0.75 / (2 ln 2) = 0.75 of
  // itself: colour 0.375, alpha 0.375.
  for (HoldoutMode mode : {HoldoutMode::kMatte, HoldoutMode::kDestructive}) {
    FlatPixel f = flat(holdoutImage(onePixel({sample(2, 2, 1, 1, {}, 1)}), onePixel({sample(2, 2, 1, 0, {}, 1)}), mode));
    EXPECT_NEAR(f.r, 0.5, 1e-6);
    EXPECT_NEAR(f.a, 0.5, 1e-6);
    f = flat(holdoutImage(onePixel({sample(2, 2, 0.5f, 0.5f)}), onePixel({sample(2, 2, 0.5f, 0)}), mode));
    EXPECT_NEAR(f.r, 0.375, 1e-6);
    EXPECT_NEAR(f.a, 0.375, 1e-6);
  }
}

DeepSample additivePoint(float z, float a, float r, float g, float b) {
  DeepSample s;
  s.z = s.zBack = z, s.a = a, s.r = r, s.g = g, s.b = b;
  s.flags = SampleFlags(32772);  // ADDITIVE, count 128: weight 0.5
  return s;
}

void expectRgba(const FlatPixel& f, double r, double g, double b, double a, const std::string& what) {
  EXPECT_NEAR(f.r, r, 1e-6) << what;
  EXPECT_NEAR(f.g, g, 1e-6) << what;
  EXPECT_NEAR(f.b, b, 1e-6) << what;
  EXPECT_NEAR(f.a, a, 1e-6) << what;
}

TEST(HoldoutImage, AHoldoutsAdditiveGroupHoldsOutAsOneLayer) {
  // The holdout is a partial-coverage group at two depths (docs/deep-format.md section 5):
  // points of alpha 0.5, weight 0.5 at z 1 and z 2, side by side: the group is opaque from
  // z 2 on, so the opaque white point at z 3 is held out completely: (0, 0, 0, 0). Held out
  // by independent factors it would keep 0.5 * 0.5 = 0.25.
  const DeepImage hold = onePixel({additivePoint(1, 0.5f, 0.5f, 0.5f, 0.5f), additivePoint(2, 0.5f, 0.5f, 0.5f, 0.5f)});
  for (HoldoutMode mode : {HoldoutMode::kMatte, HoldoutMode::kDestructive}) {
    const std::string what = mode == HoldoutMode::kMatte ? "matte" : "destructive";
    expectRgba(flat(holdoutImage(onePixel({sample(3, 3, 1, 1, {}, 1)}), hold, mode)), 0, 0, 0, 0, what);
    // The image's own group and the holdout's stay apart: a holdout group of one point (z 1,
    // alpha 0.25, weight 0.5, open) in front of the image's red additive point (z 2, alpha 0.5,
    // weight 0.5, opaque in its half): the red is seen through 1 - 0.25: (0.375, 0, 0, 0.375).
    // In one merged group the red would stand beside the matte and keep 0.5.
    const DeepImage red = onePixel({additivePoint(2, 0.5f, 0.5f, 0, 0)});
    expectRgba(flat(holdoutImage(red, onePixel({additivePoint(1, 0.25f, 0, 0, 0)}), mode)), 0.375, 0, 0, 0.375, what);
  }
}

TEST(HoldoutImage, AnImagesAdditiveGroupIsCutBesideItself) {
  // The image is a group at two depths: red (z 1, alpha 0.5, weight 0.5) and blue (z 3, alpha
  // 0.5, weight 0.5), each opaque in its half; the holdout plain points of alpha 0.5 at z 0.5
  // and z 2. By hand: red's half sees the first holdout: 0.5 * 0.5 = 0.25 red; blue's half
  // sees both: 0.5 * 0.25 = 0.125 blue; alpha 0.375. The destructive cut must not compensate
  // blue for the red's attenuation (red is beside blue, not in front of it).
  const DeepImage image = onePixel({additivePoint(1, 0.5f, 0.5f, 0, 0), additivePoint(3, 0.5f, 0, 0, 0.5f)});
  const DeepImage hold = onePixel({sample(0.5f, 0.5f, 0.5f, 0), sample(2, 2, 0.5f, 0)});
  for (HoldoutMode mode : {HoldoutMode::kMatte, HoldoutMode::kDestructive})
    expectRgba(flat(holdoutImage(image, hold, mode)), 0.25, 0, 0.125, 0.375,
               mode == HoldoutMode::kMatte ? "matte" : "destructive");
}

TEST(HoldoutImage, MatteModeUnitesWindowsAndKeepsTheHoldoutFlags) {
  const DeepImage in = DeepImage::fromPixels(Box2i{0, 0, 0, 0}, {{sample(2, 2, 1, 1, {}, 1)}});
  const DeepImage hold = DeepImage::fromPixels(Box2i{1, 0, 1, 0}, {{sample(1, 2, 0.5f, 0)}});
  const DeepImage out = holdoutImage(in, hold, HoldoutMode::kMatte);
  EXPECT_EQ(out.dataWindow(), (Box2i{0, 0, 1, 0}));
  ASSERT_EQ(out.sampleCount(1, 0), 1u);
  EXPECT_EQ(out.pixel(1, 0).samples[0].flags.bits(), SampleFlags::kMatte);  // volumetric matte = 2
}

}  // namespace
}  // namespace deepref::deep
