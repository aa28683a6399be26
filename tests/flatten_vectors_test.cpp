// The test vectors of docs/deep-format.md section 6, one test per row, and the
// hand derivations of the two rows that no other tool computes exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "deep/flatten.h"
#include "tests/test_support.h"

namespace {

using deepref::deep::DeepSample;
using deepref::deep::FlatPixel;
using deepref::deep::flattenPixel;
using deepref::deep::flattenPixelLegacy;
using deepref::deep::kLeftHalfMask;
using deepref::deep::kRightHalfMask;
using deepref::deep::SampleFlags;
using deepref::deep::SubpixelMask;

constexpr double kTol = 1e-6;

/// A sample as the table writes it: (Z, ZBack, alpha, rgb, mask, flags).
DeepSample sample(float z, float zBack, float a, float r, float g, float b, SubpixelMask mask, uint32_t flags) {
  DeepSample s;
  s.z = z;
  s.zBack = zBack;
  s.a = a;
  s.r = r;
  s.g = g;
  s.b = b;
  s.mask = mask;
  s.flags = SampleFlags(flags);
  return s;
}

FlatPixel flatten(const std::vector<DeepSample>& v) { return flattenPixel(v.data(), v.size()); }

void expectRgba(const FlatPixel& p, double r, double g, double b, double a, double tol = kTol) {
  EXPECT_NEAR(p.r, r, tol);
  EXPECT_NEAR(p.g, g, tol);
  EXPECT_NEAR(p.b, b, tol);
  EXPECT_NEAR(p.a, a, tol);
}

const SubpixelMask kFull = SubpixelMask::full();

TEST(FlattenPixel, OverlapAKeepsRedInFrontOfBlueOnTheLeftHalf) {
  // Both samples cover the left half: red hides blue there; the right half is empty.
  const FlatPixel p = flatten({sample(1, 1, 1, 1, 0, 0, kLeftHalfMask, 1), sample(2, 2, 1, 0, 0, 1, kLeftHalfMask, 1)});
  expectRgba(p, 0.5, 0, 0, 0.5);
  EXPECT_EQ(p.z, 1.0f);
}

TEST(FlattenPixel, OverlapBShowsBothHalves) {
  const FlatPixel p = flatten({sample(1, 1, 1, 1, 0, 0, kLeftHalfMask, 1), sample(2, 2, 1, 0, 0, 1, kRightHalfMask, 1)});
  expectRgba(p, 0.5, 0, 0.5, 1);
}

TEST(FlattenPixelLegacy, CoverageFoldedIntoAlphaGivesTheSameWrongAnswerForAAndB) {
  // Coverage 1/2 folded into alpha, masks 0: red over blue = (0.5, 0, 0.5*0.5, 0.5 + 0.5*0.5).
  const std::vector<DeepSample> v = {sample(1, 1, 0.5f, 0.5f, 0, 0, SubpixelMask(), 0),
                                     sample(2, 2, 0.5f, 0, 0, 0.5f, SubpixelMask(), 0)};
  expectRgba(flattenPixelLegacy(v.data(), v.size()), 0.5, 0, 0.25, 0.75);
  // The exact flattener agrees here: with masks 0 both samples cover every subpixel.
  expectRgba(flatten(v), 0.5, 0, 0.25, 0.75);
}

TEST(FlattenPixelLegacy, IgnoresMasks) {
  // The real overlap B samples through a mask-unaware compositor: red alone (opaque, in front).
  const std::vector<DeepSample> v = {sample(2, 2, 1, 0, 0, 1, kRightHalfMask, 1),
                                     sample(1, 1, 1, 1, 0, 0, kLeftHalfMask, 1)};
  expectRgba(flattenPixelLegacy(v.data(), v.size()), 1, 0, 0, 1);
}

TEST(FlattenPixel, PartialMaskAveragesOverSubpixels) {
  expectRgba(flatten({sample(1, 1, 0.5f, 0.5f, 0.5f, 0.5f, kLeftHalfMask, 1)}), 0.25, 0.25, 0.25, 0.25);
}

TEST(FlattenPixel, FullMatteHoldsOutEverythingBehind) {
  const FlatPixel p = flatten({sample(1, 1, 1, 0, 0, 0, kFull, 3), sample(2, 2, 1, 1, 1, 1, kFull, 1)});
  expectRgba(p, 0, 0, 0, 0);
  EXPECT_EQ(p.z, 2.0f);  // the matte does not count for depth
}

TEST(FlattenPixel, LeftHalfMatteHoldsOutOnlyTheLeftHalf) {
  const FlatPixel p = flatten({sample(1, 1, 1, 0, 0, 0, kLeftHalfMask, 3), sample(2, 2, 1, 1, 1, 1, kFull, 1)});
  expectRgba(p, 0.5, 0.5, 0.5, 0.5);
}

TEST(FlattenPixel, CoincidentVolumesShareTheirOpacity) {
  // A = 1 - 0.5^2 = 0.75, shared equally by equal optical depths: 0.375 each.
  expectRgba(flatten({sample(1, 2, 0.5f, 0.5f, 0, 0, kFull, 0), sample(1, 2, 0.5f, 0, 0.5f, 0, kFull, 0)}), 0.375,
             0.375, 0, 0.75);
}

TEST(FlattenPixel, LogSplitOfAVolumeByAPoint) {
  // Half of [1,3] lies in front of z = 2: alpha 1 - 0.25^0.5 = 0.5 of red, then blue behind.
  expectRgba(flatten({sample(1, 3, 0.75f, 0.75f, 0, 0, kFull, 0), sample(2, 2, 1, 0, 0, 1, kFull, 1)}), 0.5, 0, 0.5, 1);
}

TEST(FlattenPixel, LinearSplitOfAHardSurfaceByAPoint) {
  // Hard: a(2) = 0.8 * 0.5 = 0.4 in front; the point behind gets 1 - 0.4.
  expectRgba(flatten({sample(1, 3, 0.8f, 0.8f, 0, 0, kFull, 1), sample(2, 2, 1, 0, 0, 1, kFull, 1)}), 0.4, 0, 0.6, 1,
             1e-6);
}

TEST(FlattenPixel, IntersectingHardSurfacesBlendLinearly) {
  // Hand derivation: a_r(z) = (z-1)/2 on [1,3], a_b(z) = (z-2)/2 on [2,4], both opaque.
  // R = int_1^3 (1/2)(1 - a_b) dz = int_1^2 1/2 + int_2^3 (1/2)(1 - (z-2)/2) = 0.5 + 0.375 = 0.875.
  // B = int_2^4 (1/2)(1 - a_r) dz = int_2^3 (1/2)(3-z)/2 dz + 0 = 0.125.  A = 1 - 0*0 = 1.
  expectRgba(flatten({sample(1, 3, 1, 1, 0, 0, kFull, 1), sample(2, 4, 1, 0, 0, 1, kFull, 1)}), 0.875, 0, 0.125, 1);
}

TEST(FlattenPixel, VolumeIntersectingAHardSurface) {
  // Hand derivation: k = ln 2, 1 - a_v(z) = 0.25^((z-1)/2) = 2^-(z-1), dc_v = k 2^-(z-1) dz
  // (colour/alpha = 1). R = int_1^2 k 2^-(z-1) dz + int_2^3 k 2^-(z-1) (1 - (z-2)/2) dz
  //   = 1/2 + (k/2) [ int_0^1 2^-s ds - (1/2) int_0^1 s 2^-s ds ]
  //   = 1/2 + (k/2) [ 1/(2k) - (1/2)(1/2 - k/2)/k^2 ] = 3/4 - (1 - k)/(8k) = 0.6946628...
  // A = 1 (the hard sample is opaque at z = 4), so B = 1 - R.
  const double k = std::log(2.0);
  const double r = 0.75 - (1.0 - k) / (8.0 * k);
  EXPECT_NEAR(r, 0.694663, 5e-7);
  expectRgba(flatten({sample(1, 3, 0.75f, 0.75f, 0, 0, kFull, 0), sample(2, 4, 1, 0, 0, 1, kFull, 1)}), r, 0, 1.0 - r,
             1);
}

TEST(FlattenPixel, CoincidentAdditiveSamplesSum) {
  const FlatPixel p =
      flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 32772), sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 32772)});
  expectRgba(p, 1, 0, 0, 1);
}

TEST(FlattenPixel, CoincidentPlainSamplesMergeByTheOpenExrRule) {
  // alpha = 0.75; equal u, so colour = (0.5 v + 0.5 v) * 0.75 / (2u) = 0.75 (v = u/alpha = 2u).
  expectRgba(flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 0), sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 0)}), 0.75, 0, 0,
             0.75);
}

TEST(FlattenPixel, AdditiveSamplesSumOnlyWhereTheirMasksMeet) {
  // Left half: both cover it and sum to (1, alpha 1); right half: the full one alone (0.5, 0.5).
  // Pixel: R = A = (1 + 0.5)/2 = 0.75.
  const FlatPixel p =
      flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kLeftHalfMask, 32772), sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 32772)});
  expectRgba(p, 0.75, 0, 0, 0.75);
}

// ADDITIVE as partial coverage: the worked vectors of docs/deep-format.md section 5.
constexpr uint32_t kHalfAdd = 32772;  // weight 128/256 plus ADDITIVE

TEST(FlattenPixel, AdditiveSamplesAtTwoDepthsFillHalfTheSubpixelEach) {
  expectRgba(flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kHalfAdd), sample(2, 2, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd)}),
             0.5, 0, 0.5, 1);
  // Stored order changes nothing.
  expectRgba(flatten({sample(2, 2, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd), sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kHalfAdd)}),
             0.5, 0, 0.5, 1);
}

TEST(FlattenPixel, AdditiveGroupJustShortOfFullLetsItsRemainderThrough) {
  const float w = 85.0f / 256.0f;
  const uint32_t flags = (85u << 8) | 4u;
  const FlatPixel p = flatten({sample(1, 1, w, w, 0, 0, kFull, flags), sample(2, 2, w, 0, w, 0, kFull, flags),
                               sample(3, 3, w, 0, 0, w, kFull, flags), sample(4, 4, 1, 1, 1, 1, kFull, 1)});
  expectRgba(p, 86.0 / 256, 86.0 / 256, 86.0 / 256, 1);
}

TEST(FlattenPixel, AFullAdditiveGroupHidesWhatIsBehindIt) {
  expectRgba(flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kHalfAdd), sample(1.5f, 1.5f, 0.5f, 0, 0.5f, 0, kFull, kHalfAdd),
                      sample(3, 3, 1, 0, 0, 1, kFull, 1), sample(4, 4, 0.5f, 0.5f, 0.5f, 0.5f, kFull, kHalfAdd)}),
             0.5, 0.5, 0, 1);
  // A group closes at weight 1: a third half-weight sample starts the next group, behind the first.
  expectRgba(flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kHalfAdd), sample(2, 2, 0.5f, 0, 0.5f, 0, kFull, kHalfAdd),
                      sample(3, 3, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd)}),
             0.5, 0.5, 0, 1);
}

TEST(FlattenPixel, AdditiveSampleCrossingAGroupsEndIsSplit) {
  // Weights 0.75 + 0.5: a quarter of blue (alpha 0.25, colour 0.25) closes the first group,
  // which is then opaque; the rest of blue starts a second group behind it and is hidden.
  const uint32_t w75 = (192u << 8) | 4u;
  expectRgba(flatten({sample(1, 1, 0.75f, 0.75f, 0, 0, kFull, w75), sample(2, 2, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd)}),
             0.75, 0, 0.25, 1);
}

TEST(FlattenPixel, AdditiveGroupsFormPerSubpixel) {
  const FlatPixel p = flatten({sample(1, 1, 0.5f, 0.5f, 0, 0, kLeftHalfMask, kHalfAdd),
                               sample(2, 2, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd), sample(3, 3, 1, 0, 1, 0, kFull, 1)});
  expectRgba(p, 0.25, 0.25, 0.5, 1);
}

TEST(FlattenPixel, AdditiveVolumesOpaqueInTheirFractionsAreSteps) {
  expectRgba(flatten({sample(1, 3, 0.5f, 0.5f, 0, 0, kFull, kHalfAdd), sample(2, 4, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd)}),
             0.5, 0, 0.5, 1);
}

TEST(FlattenPixel, LoneAdditiveHardSampleIsAPlainOneOfItsStoredAlpha) {
  // Group factor 1 - 0.5 (z - 1)/2 = 0.75 at the blue point; red emitted in front: 0.5 * 0.5.
  expectRgba(flatten({sample(1, 3, 0.5f, 0.5f, 0, 0, kFull, kHalfAdd | 1u), sample(2, 2, 1, 0, 0, 1, kFull, 1)}), 0.25,
             0, 0.75, 1);
}

TEST(FlattenPixel, PartlyTransparentAdditiveVolumeBesideAPointOfItsGroup) {
  // Group: blue point (0, fraction alpha 1, w 0.5) and a red volume over [1,3] of fraction
  // alpha 0.5 (stored 0.25, w 0.5); an opaque white plain point at 2, half-way into the volume.
  // Red in front of 2: w (1 - 0.5^0.5) = 0.5 - 1/(2 sqrt 2). The group lets through
  // 1 - 0.5 - 0.5 (1 - 0.5^0.5) = 1/(2 sqrt 2) of the white.
  const double k = 1.0 / (2.0 * std::sqrt(2.0));
  expectRgba(flatten({sample(0, 0, 0.5f, 0, 0, 0.5f, kFull, kHalfAdd), sample(1, 3, 0.25f, 0.25f, 0, 0, kFull, kHalfAdd),
                      sample(2, 2, 1, 1, 1, 1, kFull, 1)}),
             0.5, k, 0.5 + k, 1);
}

TEST(FlattenPixel, PointInsideAnOpaqueVolumeIsHidden) {
  // The volume reaches alpha 1 just behind its front: nothing at z = 2 shows.
  expectRgba(flatten({sample(1, 3, 1, 0.4f, 0, 0, kFull, 0), sample(2, 2, 0.5f, 0, 0, 0.5f, kFull, 0)}), 0.4, 0, 0, 1);
}

TEST(FlattenPixel, PointAtTheFrontOfAnOpaqueVolumeIsInFrontOfIt) {
  // a_volume(1) = 0: the point shows whole, the volume behind it through 1 - 0.5.
  const std::vector<DeepSample> v = {sample(1, 3, 1, 0, 0, 1, kFull, 0), sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 0)};
  expectRgba(flatten(v), 0.5, 0, 0.5, 1);
  // And it is the limit of a nearly opaque volume (alpha = 1 - 2^-20).
  const float nearlyOne = 1.0f - 1.0f / (1 << 20);
  const FlatPixel limit =
      flatten({sample(1, 3, nearlyOne, 0, 0, nearlyOne, kFull, 0), sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, 0)});
  expectRgba(limit, 0.5, 0, 0.5, 1, 1e-5);
}

TEST(FlattenPixel, OpaqueVolumesStartingTogetherShareByDensity) {
  // Both opaque from z = 1: in the limit alpha -> 1 each takes its share of optical depth
  // per unit length, u/1 against u/2, so red gets 2/3 and blue 1/3.
  expectRgba(flatten({sample(1, 2, 1, 1, 0, 0, kFull, 0), sample(1, 3, 1, 0, 0, 1, kFull, 0)}), 2.0 / 3.0, 0,
             1.0 / 3.0, 1);
  const float nearlyOne = 1.0f - 1.0f / (1 << 20);
  expectRgba(flatten({sample(1, 2, nearlyOne, nearlyOne, 0, 0, kFull, 0),
                      sample(1, 3, nearlyOne, 0, 0, nearlyOne, kFull, 0)}),
             2.0 / 3.0, 0, 1.0 / 3.0, 1, 2e-5);
}

TEST(FlattenPixel, SanitisesNaNDepthAndOutOfRangeAlpha) {
  // The NaN-depth sample is dropped; alpha 1.5 is clamped to 1 (an opaque white point).
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const FlatPixel p = flatten({sample(nan, nan, 1, 1, 0, 0, kFull, 0), sample(2, 2, 1.5f, 1, 1, 1, kFull, 0)});
  expectRgba(p, 1, 1, 1, 1);
  EXPECT_EQ(p.z, 2.0f);
}

TEST(FlattenPixel, EmptyPixelIsTransparentAtInfinity) {
  const FlatPixel p = flattenPixel(nullptr, 0);
  expectRgba(p, 0, 0, 0, 0);
  EXPECT_TRUE(std::isinf(p.z));
}

}  // namespace
