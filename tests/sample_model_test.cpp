// Tests of deep/sample_model.h against values worked out by hand (in the
// comments), never computed by the code under test.
#include "deep/sample_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace deepref::deep {
namespace {

constexpr double kTight = 1e-15;
const double kLn2 = std::log(2.0);

SampleShape volume(double z, double zBack, double alpha) { return {SampleKind::kVolume, z, zBack, alpha}; }
SampleShape hard(double z, double zBack, double alpha) { return {SampleKind::kHard, z, zBack, alpha}; }
SampleShape point(double z, double alpha) { return {SampleKind::kPoint, z, z, alpha}; }

TEST(SampleModel, KindIsAPointWhenTheRangeIsEmptyOrNaN) {
  EXPECT_EQ(kindOf(1.0f, 1.0f, SampleFlags(SampleFlags::kHardSurface)), SampleKind::kPoint);
  EXPECT_EQ(kindOf(2.0f, 1.0f, SampleFlags()), SampleKind::kPoint);
  EXPECT_EQ(kindOf(1.0f, std::nanf(""), SampleFlags()), SampleKind::kPoint);
  EXPECT_EQ(kindOf(1.0f, 2.0f, SampleFlags()), SampleKind::kVolume);
  EXPECT_EQ(kindOf(1.0f, 2.0f, SampleFlags(SampleFlags::kHardSurface)), SampleKind::kHard);
}

TEST(SampleModel, DepthFractionIsClampedToTheRange) {
  EXPECT_DOUBLE_EQ(depthFraction(2.0, 6.0, 3.0), 0.25);
  EXPECT_EQ(depthFraction(2.0, 6.0, 1.0), 0.0);
  EXPECT_EQ(depthFraction(2.0, 6.0, 9.0), 1.0);
}

TEST(SampleModel, VolumeCutAtItsMidpointHasOneMinusSqrtOfOneMinusAlpha) {
  // a(z) = 1 - (1 - a)^x: at x = 1/2, 1 - sqrt(1 - a). a = 0.75: 1 - 1/2 = 0.5.
  EXPECT_NEAR(alphaInFront(volume(1.0, 3.0, 0.75), 2.0, PointAtDepth::kBehind), 0.5, kTight);
  for (double a : {1e-9, 0.1, 0.5, 0.9, 0.999}) {
    // 1 - sqrt(1 - a) written without cancellation: a / (1 + sqrt(1 - a)).
    const double expected = a / (1.0 + std::sqrt(1.0 - a));
    EXPECT_NEAR(alphaInFront(volume(1.0, 3.0, a), 2.0, PointAtDepth::kBehind), expected, 1e-14 * expected) << a;
    const VolumePiece front = volumePiece(a, 1.0, 3.0, 1.0, 2.0);
    EXPECT_NEAR(front.alpha, expected, 1e-14 * expected) << a;
    EXPECT_NEAR(front.colourScale, 1.0 / (1.0 + std::sqrt(1.0 - a)), 1e-14) << a;
    EXPECT_TRUE(front.interpolated);
    // What gets through the front half: sqrt(1 - a).
    EXPECT_NEAR(transmissionInFront(volume(1.0, 3.0, a), 2.0, PointAtDepth::kBehind), std::sqrt(1.0 - a), 1e-15);
  }
}

TEST(SampleModel, VolumeAlphaKeepsPrecisionForTinyAlphas) {
  // 1 - (1 - a)^x ~ a x for tiny a: 1e-12 over a quarter is 2.5e-13, to 1e-12 relative.
  EXPECT_NEAR(alphaInFront(volume(0.0, 4.0, 1e-12), 1.0, PointAtDepth::kBehind), 2.5e-13, 2.5e-25);
}

TEST(SampleModel, VolumeTransmissionIsAPowerLaw) {
  // (1 - 0.96)^(1/2) = 0.2; at a quarter, 0.04^(1/4) = sqrt(0.2).
  EXPECT_NEAR(transmissionInFront(volume(0.0, 2.0, 0.96), 1.0, PointAtDepth::kBehind), 0.2, kTight);
  EXPECT_NEAR(transmissionInFront(volume(0.0, 4.0, 0.96), 1.0, PointAtDepth::kBehind), std::sqrt(0.2), kTight);
  EXPECT_EQ(transmissionInFront(volume(1.0, 2.0, 0.5), 0.5, PointAtDepth::kBehind), 1.0);
  EXPECT_NEAR(transmissionInFront(volume(1.0, 2.0, 0.5), 7.0, PointAtDepth::kBehind), 0.5, kTight);
}

TEST(SampleModel, OpaqueVolumeIsAStepAtItsFront) {
  EXPECT_EQ(alphaInFront(volume(1.0, 2.0, 1.0), 1.0, PointAtDepth::kBehind), 0.0);
  EXPECT_EQ(alphaInFront(volume(1.0, 2.0, 1.0), 1.001, PointAtDepth::kBehind), 1.0);
  EXPECT_EQ(transmissionInFront(volume(1.0, 2.0, 1.0), 1.001, PointAtDepth::kBehind), 0.0);
  const VolumePiece piece = volumePiece(1.0, 1.0, 2.0, 1.5, 2.0);
  EXPECT_EQ(piece.alpha, 1.0);
  EXPECT_EQ(piece.colourScale, 1.0);
  EXPECT_FALSE(piece.interpolated);
}

TEST(SampleModel, TransparentVolumePieceScalesItsColourByLength) {
  const VolumePiece piece = volumePiece(0.0, 0.0, 4.0, 1.0, 2.0);
  EXPECT_EQ(piece.alpha, 0.0);
  EXPECT_EQ(piece.colourScale, 0.25);
  EXPECT_FALSE(piece.interpolated);
}

TEST(SampleModel, HardSampleAlphaIsLinearInDepth) {
  // a(z) = a x: a = 0.6 over [1, 3] at 2.5 (x = 3/4) is 0.45; transmission 0.55.
  EXPECT_NEAR(alphaInFront(hard(1.0, 3.0, 0.6), 2.5, PointAtDepth::kBehind), 0.45, kTight);
  EXPECT_NEAR(transmissionInFront(hard(1.0, 3.0, 0.6), 2.5, PointAtDepth::kBehind), 0.55, kTight);
  EXPECT_NEAR(hardTransmissionAt(0.6, 0.75), 0.55, kTight);
  EXPECT_EQ(alphaInFront(hard(1.0, 3.0, 0.6), 0.0, PointAtDepth::kBehind), 0.0);
  EXPECT_NEAR(alphaInFront(hard(1.0, 3.0, 0.6), 5.0, PointAtDepth::kBehind), 0.6, kTight);
}

TEST(SampleModel, PointAtTheQueryDepthCountsOnlyWhenAsked) {
  EXPECT_EQ(alphaInFront(point(2.0, 0.3), 2.0, PointAtDepth::kBehind), 0.0);
  EXPECT_EQ(alphaInFront(point(2.0, 0.3), 2.0, PointAtDepth::kInFront), 0.3);
  EXPECT_EQ(alphaInFront(point(2.0, 0.3), 2.5, PointAtDepth::kBehind), 0.3);
  EXPECT_EQ(alphaInFront(point(2.0, 0.3), 1.5, PointAtDepth::kInFront), 0.0);
  EXPECT_EQ(transmissionInFront(point(2.0, 0.25), 2.0, PointAtDepth::kBehind), 1.0);
  EXPECT_EQ(transmissionInFront(point(2.0, 0.25), 2.0, PointAtDepth::kInFront), 0.75);
}

TEST(SampleModel, ColourComesWithTheAlpha) {
  // Volume: c(z) = c a(z)/alpha; a = 0.75 at its midpoint: a(z) = 0.5, so 2/3 of the colour.
  EXPECT_NEAR(colourInFront(volume(0.0, 2.0, 0.75), 0.6, 1.0, PointAtDepth::kBehind), 0.4, kTight);
  // Hard, and a volume of alpha 0: c x.
  EXPECT_NEAR(colourInFront(hard(0.0, 4.0, 0.5), 0.8, 1.0, PointAtDepth::kBehind), 0.2, kTight);
  EXPECT_NEAR(colourInFront(volume(0.0, 4.0, 0.0), 0.8, 3.0, PointAtDepth::kBehind), 0.6, kTight);
  EXPECT_EQ(colourInFront(point(1.0, 0.5), 0.8, 1.0, PointAtDepth::kInFront), 0.8);
  EXPECT_EQ(colourInFront(point(1.0, 0.5), 0.8, 1.0, PointAtDepth::kBehind), 0.0);
}

TEST(SampleModel, OpticalDepthAndItsInverse) {
  // u = -ln(1 - a): a = 1 - e^-2 has u = 2; a = 3/4 has u = 2 ln 2.
  EXPECT_NEAR(opticalDepth(1.0 - std::exp(-2.0)), 2.0, 1e-14);
  EXPECT_NEAR(opticalDepth(0.75), 2.0 * kLn2, kTight);
  EXPECT_NEAR(alphaOfOpticalDepth(2.0 * kLn2), 0.75, kTight);
  EXPECT_NEAR(transmissionOfOpticalDepth(2.0 * kLn2), 0.25, kTight);
  EXPECT_EQ(opticalDepth(0.0), 0.0);
  EXPECT_EQ(opticalDepth(1.0), std::numeric_limits<double>::infinity());
  EXPECT_NEAR(opticalDepth(0.5f), static_cast<float>(kLn2), 1e-7f);
  EXPECT_EQ(opticalDepth(1.0f), std::numeric_limits<float>::infinity());
  // v = u / a, 1 in the limit a -> 0.
  EXPECT_NEAR(opticalDepthPerAlpha(0.5, kLn2), 2.0 * kLn2, kTight);
  EXPECT_EQ(opticalDepthPerAlpha(0.0, 0.0), 1.0);
  // Tiny alphas keep their precision: u = a + a^2/2 + ...
  EXPECT_NEAR(opticalDepth(1e-10), 1e-10 + 5e-21, 5e-26);
}

TEST(SampleModel, CoincidentHalfSamplesMergeToThreeQuartersWithEqualShares) {
  // a = 0.5 + 0.5 - 0.25 = 0.75; u1 = u2 = ln 2, v = 2 ln 2, scale = 0.75/(2 ln 2):
  // each colour weighted by 0.75, so red 0.5 and blue 0.5 (premultiplied) give 0.375 each.
  EXPECT_EQ(mergedAlpha(0.5, 0.5), 0.75);
  const CoincidentWeights w = coincidentWeights(0.5, 0.5);
  EXPECT_EQ(w.alpha, 0.75);
  EXPECT_NEAR(w.first, 0.75, kTight);
  EXPECT_EQ(w.first, w.second);

  double alpha = 0.5, emit[4] = {0.5, 0.0, 0.0, 0.5};
  const double other[4] = {0.0, 0.0, 0.5, 0.5};
  mergeCoincident(alpha, emit, 0.5, other);
  EXPECT_EQ(alpha, 0.75);
  EXPECT_NEAR(emit[0], 0.375, kTight);
  EXPECT_NEAR(emit[2], 0.375, kTight);
  EXPECT_NEAR(emit[3], 0.75, kTight);

  double foldAlpha = 0.5, share = 1.0;
  foldCoincidentShare(foldAlpha, share, 0.5);
  EXPECT_EQ(foldAlpha, 0.75);
  EXPECT_NEAR(share, 0.75, kTight);
}

TEST(SampleModel, CoincidentMergeWeightsByOpticalDepth) {
  // a1 = 3/4 (u1 = 2 ln 2), a2 = 1/2 (u2 = ln 2): alpha 7/8, scale = (7/8)/(3 ln 2),
  // w1 = (2 ln 2 / (3/4)) scale = 7/9, w2 = (ln 2 / (1/2)) scale = 7/12.
  // Check: white emission 3/4 * 7/9 + 1/2 * 7/12 = 7/8 = alpha.
  const CoincidentWeights w = coincidentWeights(0.75, 0.5);
  EXPECT_EQ(w.alpha, 0.875);
  EXPECT_NEAR(w.first, 7.0 / 9.0, kTight);
  EXPECT_NEAR(w.second, 7.0 / 12.0, kTight);
  double alpha = 0.75, share = 1.0;
  foldCoincidentShare(alpha, share, 0.5);
  EXPECT_NEAR(share, 7.0 / 9.0, kTight);
}

TEST(SampleModel, CoincidentOpaqueSamples) {
  const CoincidentWeights both = coincidentWeights(1.0, 1.0);
  EXPECT_EQ(both.alpha, 1.0);
  EXPECT_EQ(both.first, 0.5);
  EXPECT_EQ(both.second, 0.5);
  const CoincidentWeights first = coincidentWeights(1.0, 0.3);
  EXPECT_EQ(first.first, 1.0);
  EXPECT_EQ(first.second, 0.0);
  const CoincidentWeights second = coincidentWeights(0.3, 1.0);
  EXPECT_EQ(second.first, 0.0);
  EXPECT_EQ(second.second, 1.0);
  // Both alphas 0: the colours add.
  const CoincidentWeights clear = coincidentWeights(0.0, 0.0);
  EXPECT_EQ(clear.first, 1.0);
  EXPECT_EQ(clear.second, 1.0);

  double alpha = 1.0, emit[4] = {1.0, 0.0, 0.0, 1.0};
  const double blue[4] = {0.0, 0.0, 1.0, 1.0};
  mergeCoincident(alpha, emit, 1.0, blue);
  EXPECT_EQ(emit[0], 0.5);
  EXPECT_EQ(emit[2], 0.5);

  double a = 0.4, share = 1.0;
  foldCoincidentShare(a, share, 1.0);
  EXPECT_EQ(share, 0.0);
  EXPECT_DOUBLE_EQ(a, 1.0);
  a = 1.0, share = 1.0;
  foldCoincidentShare(a, share, 1.0);
  EXPECT_EQ(share, 0.5);
  a = 1.0, share = 1.0;
  foldCoincidentShare(a, share, 0.4);
  EXPECT_EQ(share, 1.0);
}

TEST(SampleModel, CoincidentVolumePiecesShareByOpticalDepth) {
  // Two pieces of alpha 1/2: transmission 1/4, alpha 3/4, U = 2 ln 2, each emits half.
  CoincidentVolumes m;
  m.add(0.5, 0.0, 0.0, 0.5, false);
  m.add(0.0, 0.0, 0.5, 0.5, false);
  EXPECT_NEAR(m.transmission(), 0.25, kTight);
  EXPECT_NEAR(m.opticalDepth(), 2.0 * kLn2, kTight);
  EXPECT_NEAR(m.weighted(0) * m.share(), 0.375, kTight);
  EXPECT_NEAR(m.weighted(2) * m.share(), 0.375, kTight);
  EXPECT_NEAR(m.weighted(3) * m.share(), 0.75, kTight);
  // A matte piece absorbs but emits nothing: the visible piece's alpha is 3/8.
  CoincidentVolumes held;
  held.add(0.5, 0.5, 0.5, 0.5, false);
  held.add(0.0, 0.0, 0.0, 0.5, true);
  EXPECT_NEAR(held.transmission(), 0.25, kTight);
  EXPECT_NEAR(held.weighted(3) * held.share(), 0.375, kTight);
  // Alpha is clamped below 1 so that the optical depth stays finite.
  CoincidentVolumes opaque;
  opaque.add(1.0, 1.0, 1.0, 1.0, false);
  EXPECT_TRUE(std::isfinite(opaque.opticalDepth()));
  EXPECT_NEAR(opaque.weighted(0) * opaque.share(), 1.0, 1e-11);
}

TEST(GaussLegendreRule, WeightsSumToOneAndNodesAreSymmetric) {
  const GaussLegendreRule& rule = gaussLegendreRule();
  double sum = 0.0;
  for (int i = 0; i < kGaussLegendrePoints; ++i) {
    sum += rule.weight[i];
    EXPECT_GT(rule.node[i], 0.0);
    EXPECT_LT(rule.node[i], 1.0);
    if (i > 0) EXPECT_LT(rule.node[i], rule.node[i - 1]);  // decreasing
    EXPECT_NEAR(rule.node[i] + rule.node[kGaussLegendrePoints - 1 - i], 1.0, kTight);
    EXPECT_NEAR(rule.weight[i], rule.weight[kGaussLegendrePoints - 1 - i], kTight);
  }
  EXPECT_NEAR(sum, 1.0, 1e-14);
  // The largest root of P_8 is 0.9602898564975363 on [-1,1] (tables of Abramowitz
  // and Stegun 25.4.30), with weight 0.1012285362903763, i.e. half of that on [0,1].
  EXPECT_NEAR(rule.node[0], 0.5 * (1.0 + 0.9602898564975363), 1e-15);
  EXPECT_NEAR(rule.weight[0], 0.5 * 0.1012285362903763, 1e-15);
}

TEST(GaussLegendreRule, IntegratesDegreeFifteenExactly) {
  const GaussLegendreRule& rule = gaussLegendreRule();
  // integral_0^1 x^n dx = 1/(n + 1) for every n <= 2 * 8 - 1 = 15.
  for (int n = 0; n <= 15; ++n) {
    double sum = 0.0;
    for (int i = 0; i < kGaussLegendrePoints; ++i) sum += rule.weight[i] * std::pow(rule.node[i], n);
    EXPECT_NEAR(sum, 1.0 / (n + 1), 1e-14) << n;
  }
  // Not exact for degree 16: the n-point rule's error on [0,1] is
  // (n!)^4 / ((2n + 1) ((2n)!)^3) f^(2n), here (8!)^4 16! / (17 (16!)^3) = 3.55e-10.
  double sum = 0.0;
  for (int i = 0; i < kGaussLegendrePoints; ++i) sum += rule.weight[i] * std::pow(rule.node[i], 16);
  EXPECT_GT(std::fabs(sum - 1.0 / 17.0), 1e-10);
}

}  // namespace
}  // namespace deepref::deep
