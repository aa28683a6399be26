// Tests of deep/defocus.h. Expected values are hand-derived (thin-lens formula,
// disc areas, energy conservation); the exact flattener turns samples into pixels.
#include "deep/defocus.h"

#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "common/error.h"
#include "deep/flatten.h"
#include "deep/merge.h"
#include "test_support.h"

namespace deepref::deep {
namespace {

DeepSample sample(float z, float a, float c, SubpixelMask mask = SubpixelMask::full(), uint32_t flags = 1) {
  DeepSample s;
  s.z = s.zBack = z;
  s.a = a, s.r = s.g = s.b = c, s.mask = mask, s.flags = SampleFlags(flags);
  return s;
}

using deepref::testing::sameSampleBits;

TEST(CocDiameterPixels, FollowsTheThinLensFormula) {
  // f = 50 mm, N = 2, S = 1 m, z = 2 m: c = 50^2 * 1000 / (2 * 2000 * 950) = 0.6578947 mm
  // on a 36 mm sensor 100 pixels wide (0.36 mm per pixel): 1.8274854 pixels.
  LensSettings lens;
  lens.fStop = 2, lens.focusDistance = 1, lens.focalLengthMm = 50;
  EXPECT_NEAR(cocDiameterPixels(lens, 2.0, 100), 2500.0 * 1000.0 / (2.0 * 2000.0 * 950.0) / 0.36, 1e-9);
  EXPECT_NEAR(cocDiameterPixels(lens, 2.0, 100), 1.8274854, 1e-6);
  EXPECT_EQ(cocDiameterPixels(lens, 1.0, 100), 0.0);
  lens.maxCocPixels = 1.0;
  EXPECT_EQ(cocDiameterPixels(lens, 2.0, 100), 1.0);
  EXPECT_THROW(cocDiameterPixels(lens, -1.0, 100), Error);
  lens.focusDistance = 0.01;  // 10 mm: inside the focal length
  EXPECT_THROW(cocDiameterPixels(lens, 2.0, 100), Error);
}

TEST(DefocusImage, AnInFocusImageIsTheIdentity) {
  // Samples at the focus distance (CoC 0) and 1 mm off it at 1 m (CoC = 2500 * 1 /
  // (2.8 * 1001 * 950) mm = 0.00094 mm = 0.026 px < 1/8 px): nothing moves.
  LensSettings lens;
  lens.focusDistance = 1.0;
  const DeepImage in = DeepImage::fromPixels(
      Box2i::fromSize(3, 1), Box2i::fromSize(100, 100),
      {{sample(1, 1, 1, kLeftHalfMask)}, {sample(1.001f, 0.5f, 0.25f, {}, 0), sample(1, 1, 0.5f)}, {}});
  DefocusStats stats;
  const DeepImage out = defocusImage(in, lens, &stats);
  DeepImage sorted = in;
  sortSamples(sorted);
  ASSERT_EQ(out.dataWindow(), in.dataWindow());
  ASSERT_EQ(out.sampleCounts(), sorted.sampleCounts());
  for (size_t i = 0; i < out.totalSamples(); ++i)
    EXPECT_TRUE(sameSampleBits(out.allSamples()[i], sorted.allSamples()[i])) << i;
  EXPECT_LT(stats.largestCocPixels, 0.125);
}

TEST(DefocusImage, APointSizedSampleSpreadsOverItsCircleOfConfusion) {
  // One sample covering one subpixel, far out of focus, CoC clamped to exactly 4 px:
  // radius 2 px = 16 subpixels, a disc of 797 lattice points (counted independently:
  // #{dx^2 + dy^2 <= 256} over [-16, 16]^2). Weights are whole 1/256 counts summing to 256
  // (docs/toolset.md "Defocus"), so exactly 256 of those points get 1/256 each: it covers
  // 256 subpixels, each with count 1, all within 16 subpixels of its own, spread over the
  // disc, and keeps its energy: sum of alpha x covered subpixels = 1 * 1.
  LensSettings lens;
  lens.focusDistance = 10.0;
  lens.fStop = 1.4;
  lens.maxCocPixels = 4.0;
  const DeepImage in = DeepImage::fromPixels(Box2i{5, 5, 5, 5}, Box2i::fromSize(100, 100),
                                             {{sample(1, 1, 1, SubpixelMask::cell(4, 3))}});
  DefocusStats stats;
  const DeepImage out = defocusImage(in, lens, &stats);
  EXPECT_EQ(stats.largestCocPixels, 4.0);
  EXPECT_EQ(out.dataWindow(), (Box2i{3, 3, 7, 7}));  // grows by ceil(16 / 8) = 2 pixels
  double covered = 0.0, energy = 0.0, maxDistance = 0.0;
  const double cx = 8.0 * 5 + 4 + 0.5, cy = 8.0 * 5 + (7 - 3) + 0.5;  // source subpixel centre, rows down
  for (int y = 3; y <= 7; ++y)
    for (int x = 3; x <= 7; ++x) {
      const ConstPixelRef p = out.pixel(x, y);
      for (size_t i = 0; i < p.count; ++i) {
        const DeepSample& s = p.samples[i];
        covered += s.mask.count();
        energy += static_cast<double>(s.a) * s.mask.count();
        EXPECT_TRUE(s.flags.additive());
        EXPECT_EQ(s.flags.coverageCount(), 1);
        EXPECT_FLOAT_EQ(s.a, 1.0f / 256.0f);
        EXPECT_FLOAT_EQ(s.r, s.a);  // colour stays proportional to alpha
        for (int bit = 0; bit < 64; ++bit)
          if (s.mask.test(bit)) {
            const double tx = 8.0 * x + bit % 8 + 0.5, ty = 8.0 * y + (7 - bit / 8) + 0.5;
            maxDistance = std::max(maxDistance, std::hypot(tx - cx, ty - cy));
          }
      }
    }
  EXPECT_EQ(covered, 256.0);
  EXPECT_NEAR(energy, 1.0, 1e-6);
  EXPECT_LE(maxDistance, 16.0 + 1e-9);
  EXPECT_GE(maxDistance, 15.0);
}

TEST(DefocusImage, AFrontoParallelOpaqueWallStaysOpaqueInside) {
  // A 9x9 opaque white wall at one depth blurred by a CoC of 2 px: every subpixel of
  // the centre pixel receives shares summing to exactly 1 from coincident ADDITIVE
  // splats, which the flattener sums: the centre pixel stays (1, 1, 1, 1).
  LensSettings lens;
  lens.focusDistance = 10.0;
  lens.fStop = 1.4;
  lens.maxCocPixels = 2.0;
  std::vector<std::vector<DeepSample>> pixels(81, {sample(1, 1, 1)});
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(9, 9), Box2i::fromSize(100, 100), pixels);
  const DeepImage out = defocusImage(in, lens);
  const ConstPixelRef centre = out.pixel(4, 4);
  const FlatPixel f = flattenPixel(centre.samples, centre.count);
  EXPECT_NEAR(f.a, 1.0, 1e-5);
  EXPECT_NEAR(f.r, 1.0, 1e-5);
  // A corner of the grown window sees only a little of the wall.
  const ConstPixelRef corner = out.pixel(-1, -1);
  EXPECT_LT(flattenPixel(corner.samples, corner.count).a, 0.2);
}

TEST(DefocusImage, CoverageCountsOfAFullyCoveredSubpixelSumToExactly256) {
  // The wall of the test above: every subpixel of the centre pixel is reached by splats of
  // the one depth from every subpixel within the CoC, so, per subpixel, the coverage counts
  // of the splats covering it must add up to exactly 256 (1 in 1/256 steps; docs/toolset.md
  // "Defocus"). Rounding each share alone gave 9 x 28 = 252 with a 3-subpixel radius. A CoC of
  // 4 px is a disc of 797 points (more than 256), which once had weights 1/797 and rounded counts.
  for (double coc : {0.75, 2.0, 4.0}) {
    LensSettings lens;
    lens.focusDistance = 10.0;
    lens.fStop = 1.4;
    lens.maxCocPixels = coc;
    std::vector<std::vector<DeepSample>> pixels(81, {sample(1, 1, 1)});
    const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(9, 9), Box2i::fromSize(100, 100), pixels);
    const DeepImage out = defocusImage(in, lens);
    const ConstPixelRef centre = out.pixel(4, 4);
    ASSERT_GT(centre.count, 1u) << coc;
    for (int bit = 0; bit < 64; ++bit) {
      int counts = 0;
      for (size_t i = 0; i < centre.count; ++i) {
        const DeepSample& s = centre.samples[i];
        if (!s.mask.covers(bit)) continue;
        ASSERT_TRUE(s.flags.additive());
        counts += s.flags.coverageCount() == 0 ? 256 : s.flags.coverageCount();
      }
      EXPECT_EQ(counts, 256) << "coc " << coc << " subpixel " << bit;
    }
  }
}

TEST(DefocusImage, ASlantedSurfaceStaysOpaqueWhenItsSplatsAreMadeCoincident) {
  // A 9x9 opaque wall whose depth rises 0.1% per column (1.000 ... 1.008), CoC 2 px.
  // With the default 1% surface tolerance its splats in the centre pixel share one
  // depth and sum to alpha 1. With tolerance 0 they stay at their own depths, where
  // they are ADDITIVE groups of partial coverage (docs/deep-format.md section 5):
  // side by side, not "over" each other. The splats' counts add up to exactly 256 per
  // subpixel (discWeights), so each group fills its subpixel and the wall stays opaque
  // (when each count was rounded alone, groups fell short of 256 and alpha was just under
  // 1). Under the old rule (additive samples summing only when coincident) this pixel
  // thinned to alpha 1 - prod(1 - share) < 0.9.
  LensSettings lens;
  lens.focusDistance = 10.0;
  lens.fStop = 1.4;
  lens.maxCocPixels = 2.0;
  std::vector<std::vector<DeepSample>> pixels;
  for (int y = 0; y < 9; ++y)
    for (int x = 0; x < 9; ++x) pixels.push_back({sample(1.0f + 0.001f * x, 1, 1)});
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(9, 9), Box2i::fromSize(100, 100), pixels);
  const DeepImage snapped = defocusImage(in, lens);
  const ConstPixelRef c = snapped.pixel(4, 4);
  EXPECT_NEAR(flattenPixel(c.samples, c.count).a, 1.0, 1e-5);
  lens.surfaceTolerance = 0.0;
  const DeepImage apart = defocusImage(in, lens);
  const ConstPixelRef d = apart.pixel(4, 4);
  const double apartAlpha = flattenPixel(d.samples, d.count).a;
  EXPECT_NEAR(apartAlpha, 1.0, 1e-6);
}

TEST(DefocusImage, KeepsAPartialCoverageGroupAtTwoDepthsAsOneGroup) {
  // A 9x9 wall whose every pixel is a partial-coverage group at two depths (docs/deep-format.md
  // section 5): red (z 1, alpha 0.5, weight 0.5) and blue (z 1.5, alpha 0.5, weight 0.5), side
  // by side: (0.5, 0, 0.5, 1). Blurred by a CoC of 2 px, the centre pixel is still all wall:
  // each of its subpixels receives red splats of weights 0.5 x share and blue ones alike, the
  // shares of each adding up to 1, so red and blue again fill the subpixel once, side by side:
  // (0.5, 0, 0.5, 1). Were a splat's weight its share alone (the source's 0.5 dropped), the red
  // splats would close a group by themselves and blue would be seen through them:
  // (0.5, 0, 0.25, 0.75). An additive source spreads its own count (128) over the disc in
  // whole counts, so per subpixel the red splats' counts add up to exactly 128 and the blue
  // ones' too: the group closes exactly at 256.
  LensSettings lens;
  lens.focusDistance = 10.0;
  lens.fStop = 1.4;
  lens.maxCocPixels = 2.0;
  lens.surfaceTolerance = 0.0;
  DeepSample red = sample(1, 0.5f, 0.5f), blue = sample(1.5f, 0.5f, 0.5f);
  red.g = red.b = 0.0f, blue.r = blue.g = 0.0f;
  red.flags = blue.flags = SampleFlags(32772);
  std::vector<std::vector<DeepSample>> pixels(81, {red, blue});
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(9, 9), Box2i::fromSize(100, 100), pixels);
  const ConstPixelRef source = in.pixel(4, 4);
  const FlatPixel before = flattenPixel(source.samples, source.count);
  EXPECT_NEAR(before.b, 0.5, 1e-6);
  const DeepImage out = defocusImage(in, lens);
  const ConstPixelRef c = out.pixel(4, 4);
  const FlatPixel f = flattenPixel(c.samples, c.count);
  EXPECT_NEAR(f.r, 0.5, 1e-6);
  EXPECT_NEAR(f.g, 0.0, 1e-6);
  EXPECT_NEAR(f.b, 0.5, 1e-6);
  EXPECT_NEAR(f.a, 1.0, 1e-6);
  for (int bit = 0; bit < 64; ++bit) {
    int red = 0, blue = 0;
    for (size_t i = 0; i < c.count; ++i)
      if (c.samples[i].mask.covers(bit)) (c.samples[i].z < 1.25f ? red : blue) += c.samples[i].flags.coverageCount();
    EXPECT_EQ(red, 128) << bit;
    EXPECT_EQ(blue, 128) << bit;
  }
}

TEST(DefocusImage, GivesBitIdenticalResultsWithOneOrManyThreads) {
  // A 12x12 image of mixed depths, masks and kinds defocused with 1 thread and with 8.
  LensSettings lens;
  lens.focusDistance = 2.0;
  lens.fStop = 1.4;
  lens.maxCocPixels = 3.0;
  std::vector<std::vector<DeepSample>> pixels;
  for (int i = 0; i < 144; ++i) {
    DeepSample v = sample(1.0f + 0.01f * (i % 13), 0.5f, 0.25f, SubpixelMask(0x9E3779B97F4A7C15ull * (i + 1)), 0);
    v.zBack = v.z + 0.5f;
    pixels.push_back({sample(3.0f - 0.005f * (i % 7), 1, 0.8f, SubpixelMask::full()), v});
  }
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(12, 12), Box2i::fromSize(100, 100), pixels);
  DeepImage one, many;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = defocusImage(in, lens);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 8);
    many = defocusImage(in, lens);
  }
  ASSERT_EQ(one.sampleCounts(), many.sampleCounts());
  ASSERT_GT(one.totalSamples(), in.totalSamples());
  for (size_t i = 0; i < one.totalSamples(); ++i)
    ASSERT_TRUE(sameSampleBits(one.allSamples()[i], many.allSamples()[i])) << "sample " << i;
}

TEST(DefocusImage, BandedSharesKeepEachPixelsEnergyWithFewerSamples) {
  // A 2x2-subpixel sample blurred by a CoC of 2 px (a disc of 197 points, weights of 1 or 2
  // counts, so many distinct shares per target pixel; a disc of more than 256 points has
  // weights of 0 or 1 and too few distinct shares to band) with 3 share bands: every output
  // pixel must hold the same energy (sum of alpha x covered subpixels) as with exact shares,
  // since a band carries its subpixels' mean share, in at most 3 samples per pixel.
  LensSettings lens;
  lens.focusDistance = 10.0;
  lens.fStop = 1.4;
  lens.maxCocPixels = 2.0;
  const DeepImage in = DeepImage::fromPixels(Box2i{5, 5, 5, 5}, Box2i::fromSize(100, 100),
                                             {{sample(1, 1, 1, SubpixelMask(0x0000001818000000ull))}});
  const DeepImage exact = defocusImage(in, lens);
  lens.shareLevels = 3;
  const DeepImage banded = defocusImage(in, lens);
  ASSERT_EQ(exact.dataWindow(), banded.dataWindow());
  EXPECT_LT(banded.totalSamples(), exact.totalSamples());
  for (size_t p = 0; p < exact.pixelCount(); ++p) {
    double e = 0.0, b = 0.0;
    uint64_t ce = 0, cb = 0;
    for (size_t i = 0; i < exact.pixel(p).count; ++i)
      e += double(exact.pixel(p).samples[i].a) * exact.pixel(p).samples[i].mask.count(), ce |= exact.pixel(p).samples[i].mask.bits();
    for (size_t i = 0; i < banded.pixel(p).count; ++i)
      b += double(banded.pixel(p).samples[i].a) * banded.pixel(p).samples[i].mask.count(), cb |= banded.pixel(p).samples[i].mask.bits();
    EXPECT_NEAR(e, b, 1e-6) << "pixel " << p;
    EXPECT_EQ(ce, cb) << "pixel " << p;  // the same subpixels are reached
    EXPECT_LE(banded.pixel(p).count, 3u);
  }
}

TEST(DefocusImage, RejectsSamplesBehindTheLens) {
  LensSettings lens;
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(-1, 1, 1)}});
  EXPECT_THROW(defocusImage(in, lens), Error);
}

}  // namespace
}  // namespace deepref::deep
