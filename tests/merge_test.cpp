// Tests of deep/merge.h: merging images of different windows and channel sets,
// order independence, the identity of merging with an empty image, and tidy.
// Expected values are hand-derived in the comments.
#include "deep/merge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "test_support.h"

namespace deepref::deep {
namespace {

DeepSample sample(float z, float zBack, float a, float r, float g, float b, SubpixelMask mask = {},
                  uint32_t flags = 0) {
  DeepSample s;
  s.z = z, s.zBack = zBack, s.a = a, s.r = r, s.g = g, s.b = b, s.mask = mask, s.flags = SampleFlags(flags);
  return s;
}

bool sameBits(float x, float y) { return std::memcmp(&x, &y, sizeof x) == 0; }

// Bit-exact equality of two images (windows, layout, every sample and channel value).
void expectSameImage(const DeepImage& x, const DeepImage& y) {
  ASSERT_EQ(x.dataWindow(), y.dataWindow());
  ASSERT_EQ(x.displayWindow(), y.displayWindow());
  ASSERT_EQ(x.layout(), y.layout());
  ASSERT_EQ(x.sampleCounts(), y.sampleCounts());
  for (size_t i = 0; i < x.totalSamples(); ++i) {
    const DeepSample &a = x.allSamples()[i], &b = y.allSamples()[i];
    EXPECT_TRUE(sameBits(a.z, b.z) && sameBits(a.zBack, b.zBack) && sameBits(a.r, b.r) && sameBits(a.g, b.g) &&
                sameBits(a.b, b.b) && sameBits(a.a, b.a))
        << "sample " << i;
    EXPECT_EQ(a.mask, b.mask) << "sample " << i;
    EXPECT_EQ(a.flags, b.flags) << "sample " << i;
  }
  EXPECT_EQ(x.allExtras(), y.allExtras());
  EXPECT_EQ(x.allIds(), y.allIds());
}

// A 2x1 image: pixel 0 holds three samples out of order, pixel 1 one sample.
DeepImage imageA() {
  return DeepImage::fromPixels(Box2i::fromSize(2, 1),
                               {{sample(3, 3, 1, 0, 0, 1, kLeftHalfMask, 1), sample(1, 2, 0.5f, 0.5f, 0, 0),
                                 sample(2, 2, 0.25f, 0, 0.25f, 0, kRightHalfMask, 3)},
                                {sample(5, 5, 1, 1, 1, 1, SubpixelMask::full(), 1)}});
}

TEST(MergeImages, MergingWithAnEmptyImageIsTheIdentityAfterSorting) {
  const DeepImage a = imageA();
  // An empty image with a different (bigger) data window but the same display window.
  const DeepImage empty(Box2i{-3, -3, 9, 9}, a.displayWindow());
  const DeepImage merged = mergeImages({&a, &empty});
  DeepImage sorted = a;
  sortSamples(sorted);
  expectSameImage(merged, sorted);
  // Sorted by z: pixel 0 is (1,2), (2,2), (3,3).
  EXPECT_EQ(merged.pixel(0, 0).samples[0].z, 1.0f);
  EXPECT_EQ(merged.pixel(0, 0).samples[1].z, 2.0f);
  EXPECT_EQ(merged.pixel(0, 0).samples[2].z, 3.0f);
  // The volume (1,2) ends where the point at 2 sits: no overlap, so the result is tidy.
  EXPECT_TRUE(merged.tidy());
  const DeepImage mergedOtherWay = mergeImages({&empty, &a});
  expectSameImage(mergedOtherWay, sorted);
}

TEST(MergeImages, IsIndependentOfInputOrder) {
  const DeepImage a = imageA();
  // b and c overlap a's pixel 1 with coincident samples that differ only in colour and mask.
  const DeepImage b = DeepImage::fromPixels(
      Box2i{1, 0, 2, 0}, {{sample(5, 5, 1, 0.5f, 0, 0, kLeftHalfMask, 1)}, {sample(1, 1, 1, 1, 0, 0)}});
  const DeepImage c = DeepImage::fromPixels(
      Box2i{1, 0, 1, 0}, {{sample(5, 5, 1, 0.5f, 0, 0, kRightHalfMask, 1), sample(5, 5, 1, 0.25f, 0, 0)}});
  const DeepImage abc = mergeImages({&a, &b, &c});
  const DeepImage cab = mergeImages({&c, &a, &b});
  const DeepImage bca = mergeImages({&b, &c, &a});
  expectSameImage(abc, cab);
  expectSameImage(abc, bca);
  // Pixel (1,0): one sample from a, one from b, two from c, all at z = 5.
  EXPECT_EQ(abc.sampleCount(1, 0), 4u);
  EXPECT_EQ(abc.dataWindow(), (Box2i{0, 0, 2, 0}));
  // Four coincident points: not tidy.
  EXPECT_FALSE(abc.tidy());
}

TEST(MergeImages, UnitesWindowsAndChannelSetsByFullName) {
  DeepImage a = DeepImage::fromPixels(Box2i{0, 0, 1, 0}, Box2i{0, 0, 3, 3},
                                      {{sample(1, 1, 1, 1, 0, 0)}, {sample(2, 2, 1, 0, 1, 0)}},
                                      ChannelLayout{{"N.X"}, {}});
  a.allExtras() = {0.25f, 0.5f};
  DeepImage b = DeepImage::fromPixels(Box2i{1, 0, 2, 1}, Box2i{2, 2, 5, 5},
                                      {{sample(1.5f, 1.5f, 1, 0, 0, 1)}, {}, {}, {sample(3, 3, 1, 1, 1, 1)}},
                                      ChannelLayout{{"X"}, {"objectid"}});
  b.allExtras() = {7.0f, 8.0f};
  b.allIds() = {42u, 43u};
  b.idManifest()["objectid"][42] = "teapot";
  const DeepImage m = mergeImages({&a, &b});
  EXPECT_EQ(m.dataWindow(), (Box2i{0, 0, 2, 1}));
  EXPECT_EQ(m.displayWindow(), (Box2i{0, 0, 5, 5}));
  // "N.X" and "X" are different channels (full-name match), sorted by name.
  EXPECT_EQ(m.layout().extraChannels, (std::vector<std::string>{"N.X", "X"}));
  EXPECT_EQ(m.layout().idChannels, (std::vector<std::string>{"objectid"}));
  // Pixel (1,0): a's z=2 sample (N.X 0.5, X 0, id 0) after b's z=1.5 sample (N.X 0, X 7, id 42).
  const ConstPixelRef p = m.pixel(1, 0);
  ASSERT_EQ(p.count, 2u);
  EXPECT_EQ(p.samples[0].z, 1.5f);
  EXPECT_EQ(p.extras[0], 0.0f);
  EXPECT_EQ(p.extras[1], 7.0f);
  EXPECT_EQ(p.ids[0], 42u);
  EXPECT_EQ(p.samples[1].z, 2.0f);
  EXPECT_EQ(p.extras[2], 0.5f);
  EXPECT_EQ(p.extras[3], 0.0f);
  EXPECT_EQ(p.ids[1], 0u);
  EXPECT_EQ(m.sampleCount(0, 1), 0u);  // outside both inputs' data
  EXPECT_EQ(m.sampleCount(2, 1), 1u);
  EXPECT_EQ(m.pixel(2, 1).ids[0], 43u);
  EXPECT_EQ(m.idManifest().at("objectid").at(42), "teapot");
}

TEST(MergeImages, RejectsNaNDepthNamingTheInput) {
  const DeepImage a = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(NAN, 1, 1, 1, 1, 1)}});
  try {
    mergeImages({&a}, {}, {"bad.exr"});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.exr: pixel (0, 0) sample 0"), std::string::npos) << e.what();
  }
}

TEST(MergeImages, RejectsAChannelThatIsFloatInOneInputAndIdInAnother) {
  const DeepImage a(Box2i::fromSize(1, 1), Box2i::fromSize(1, 1), ChannelLayout{{"id"}, {}});
  const DeepImage b(Box2i::fromSize(1, 1), Box2i::fromSize(1, 1), ChannelLayout{{}, {"id"}});
  EXPECT_THROW(mergeImages({&a, &b}), Error);
}

TEST(TidyImage, SplitsOverlappingVolumesAndCombinesCoincidentPieces) {
  // Red volume (1,3) alpha 0.75 and blue volume (2,4) alpha 0.75. Split at 2 and 3,
  // each half has alpha 1 - 0.25^0.5 = 0.5 and colour 0.75 * 0.5/0.75 = 0.5.
  // The coincident halves over [2,3) combine: alpha 0.5+0.5-0.25 = 0.75; u = ln 2 each,
  // v = 2 ln 2, weight v * 0.75/(2 ln 2) = 0.75, so colour (0.375, 0, 0.375).
  const DeepImage in = DeepImage::fromPixels(
      Box2i::fromSize(1, 1), {{sample(2, 4, 0.75f, 0, 0, 0.75f), sample(1, 3, 0.75f, 0.75f, 0, 0)}});
  MergeStats stats;
  const DeepImage out = tidyImage(in, &stats);
  const ConstPixelRef p = out.pixel(0, 0);
  ASSERT_EQ(p.count, 3u);
  EXPECT_EQ(p.samples[0].z, 1.0f);
  EXPECT_EQ(p.samples[0].zBack, 2.0f);
  EXPECT_NEAR(p.samples[0].a, 0.5, 1e-6);
  EXPECT_NEAR(p.samples[0].r, 0.5, 1e-6);
  EXPECT_EQ(p.samples[1].z, 2.0f);
  EXPECT_EQ(p.samples[1].zBack, 3.0f);
  EXPECT_NEAR(p.samples[1].a, 0.75, 1e-6);
  EXPECT_NEAR(p.samples[1].r, 0.375, 1e-6);
  EXPECT_NEAR(p.samples[1].b, 0.375, 1e-6);
  EXPECT_EQ(p.samples[2].z, 3.0f);
  EXPECT_NEAR(p.samples[2].a, 0.5, 1e-6);
  EXPECT_NEAR(p.samples[2].b, 0.5, 1e-6);
  EXPECT_TRUE(out.tidy());
  EXPECT_EQ(stats.splitSamples, 2u);
  EXPECT_EQ(stats.mergedPieces, 1u);
  EXPECT_EQ(stats.overlappingPixels, 0u);
}

TEST(TidyImage, SplitsOnlyWithinTheSubpixelsTwoSamplesShare) {
  // A full volume (1,2) alpha 0.5 and a point at 1.5 on the left half. Left subpixels:
  // the volume splits at 1.5 into two pieces of alpha 1 - 0.5^0.5 = 0.2928932 each;
  // right subpixels: the volume stays whole with the right-half mask. Four samples,
  // still overlapping at the pixel level (different subpixels), so not tidy.
  const DeepImage in = DeepImage::fromPixels(
      Box2i::fromSize(1, 1),
      {{sample(1, 2, 0.5f, 0.5f, 0.5f, 0.5f, SubpixelMask::full()), sample(1.5f, 1.5f, 1, 0, 0, 1, kLeftHalfMask, 1)}});
  MergeStats stats;
  const DeepImage out = tidyImage(in, &stats);
  const ConstPixelRef p = out.pixel(0, 0);
  ASSERT_EQ(p.count, 4u);
  EXPECT_EQ(p.samples[0].zBack, 1.5f);
  EXPECT_EQ(p.samples[0].mask, kLeftHalfMask);
  EXPECT_NEAR(p.samples[0].a, 0.2928932, 1e-6);
  EXPECT_EQ(p.samples[1].zBack, 2.0f);
  EXPECT_EQ(p.samples[1].mask, kRightHalfMask);
  EXPECT_EQ(p.samples[1].a, 0.5f);
  EXPECT_TRUE(p.samples[2].isPoint());
  EXPECT_EQ(p.samples[3].z, 1.5f);
  EXPECT_NEAR(p.samples[3].a, 0.2928932, 1e-6);
  EXPECT_EQ(stats.overlappingPixels, 1u);
  EXPECT_FALSE(out.tidy());
}

TEST(TidyImage, KeepsHardSurfacesWhole) {
  // The contract's hard/hard case: two overlapping hard surfaces; linear
  // interpolation cannot be split exactly, so both stay as they are.
  const DeepImage in = DeepImage::fromPixels(
      Box2i::fromSize(1, 1), {{sample(1, 3, 1, 1, 0, 0, {}, 1), sample(2, 4, 1, 0, 0, 1, {}, 1)}});
  MergeStats stats;
  const DeepImage out = tidyImage(in, &stats);
  ASSERT_EQ(out.sampleCount(0, 0), 2u);
  EXPECT_EQ(out.pixel(0, 0).samples[0].zBack, 3.0f);
  EXPECT_EQ(stats.splitSamples, 0u);
  EXPECT_EQ(stats.overlappingPixels, 1u);
  EXPECT_FALSE(out.tidy());
}

TEST(TidyImage, FlattensToTheSameResultAsTheInput) {
  // tricky_5x1-like pixels plus the contract's log split and mixed cases: tidy is exact
  // for volumes and points, so the exact flattener must give the same pixels (1e-6).
  const std::vector<std::vector<DeepSample>> pixels = {
      {sample(2, 2, 0.5f, 0.25f, 0.25f, 0.25f), sample(1, 1, 0.5f, 0.5f, 0.5f, 0.5f)},
      {sample(1, 3, 0.5f, 0.25f, 0.25f, 0.25f), sample(2, 4, 0.5f, 0.5f, 0.5f, 0.5f)},
      {sample(1, 3, 0.75f, 0.75f, 0, 0), sample(2, 2, 1, 0, 0, 1, {}, 1)},
      {sample(1, 3, 0.75f, 0.75f, 0, 0), sample(2, 4, 1, 0, 0, 1, {}, 1)},
      {sample(1, 2, 0.5f, 0.5f, 0, 0, kLeftHalfMask), sample(1.5f, 3, 0.5f, 0, 0.5f, 0, SubpixelMask::full())}};
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(5, 1), pixels);
  const DeepImage out = tidyImage(in);
  for (int x = 0; x < 5; ++x) {
    const ConstPixelRef a = in.pixel(x, 0), b = out.pixel(x, 0);
    const FlatPixel fa = flattenPixel(a.samples, a.count), fb = flattenPixel(b.samples, b.count);
    EXPECT_NEAR(fa.r, fb.r, 1e-6) << "pixel " << x;
    EXPECT_NEAR(fa.g, fb.g, 1e-6) << "pixel " << x;
    EXPECT_NEAR(fa.b, fb.b, 1e-6) << "pixel " << x;
    EXPECT_NEAR(fa.a, fb.a, 1e-6) << "pixel " << x;
  }
}

TEST(TidyImage, TrickyFileFlattensToTheValuesOfTheTestDataReadme) {
  // ../shared/testdata/README.md: after a correct tidy and flatten, pixels 0..4 of
  // tricky_5x1 give R = 0.5, 0.431802, 0.375, 0.4, 3e-8 and A = 0.75, 0.75, 0.75, 1, 2e-8
  // (checked there by hand, in double precision and by OpenImageIO's tidying merge).
  DEEPREF_REQUIRE_TESTDATA("synthetic/tricky_5x1.exr");
  const DeepImage in = exr::readDeep(deepref::testing::testdata("synthetic/tricky_5x1.exr"));
  MergeStats stats;
  const DeepImage out = mergeImages({&in}, MergeOptions{true}, {"tricky_5x1.exr"}, &stats);
  EXPECT_TRUE(out.tidy());  // no masks, no hard surfaces: every overlap can be split
  EXPECT_EQ(stats.overlappingPixels, 0u);
  const double r[] = {0.5, 0.431802, 0.375, 0.4, 3e-8}, a[] = {0.75, 0.75, 0.75, 1.0, 2e-8};
  for (int x = 0; x < 5; ++x) {
    const ConstPixelRef p = out.pixel(x, 0);
    const FlatPixel f = flattenPixel(p.samples, p.count);
    EXPECT_NEAR(f.r, r[x], 1e-6 + 1e-6 * r[x]) << "pixel " << x;
    EXPECT_NEAR(f.a, a[x], 1e-6 + 1e-6 * a[x]) << "pixel " << x;
    // And every pixel's samples are now non-overlapping: a plain in-order "over" agrees.
    const FlatPixel legacy = flattenPixelLegacy(p.samples, p.count);
    EXPECT_NEAR(legacy.r, r[x], 1e-6 + 1e-6 * r[x]) << "pixel " << x;
  }
}

DeepSample additive(float z, float a, float r, float g, float b) {
  return sample(z, z, a, r, g, b, {}, 32772);  // ADDITIVE, count 128: weight 0.5
}

void expectFlat(const DeepImage& image, double r, double g, double b, double a, const char* what) {
  const ConstPixelRef p = image.pixel(0, 0);
  const FlatPixel f = flattenPixel(p.samples, p.count);
  EXPECT_NEAR(f.r, r, 1e-6) << what;
  EXPECT_NEAR(f.g, g, 1e-6) << what;
  EXPECT_NEAR(f.b, b, 1e-6) << what;
  EXPECT_NEAR(f.a, a, 1e-6) << what;
}

TEST(MergeImages, KeepsEachInputsAdditiveGroupsApart) {
  // A: a partial-coverage group at two depths (docs/deep-format.md section 5), red (z 1) and
  // blue (z 3), alpha 0.5, weight 0.5 each; B: green (z 2) and white (z 4), the same. Each
  // group is one layer: A lets 1 through up to z 1, 0.5 up to z 3, then 0; B 1, 0.5 from z 2,
  // 0 from z 4. By hand: red 0.5 * 1, green 0.5 * 0.5, blue 0.5 * 0.5, white 0.5 * 0:
  // (0.5, 0.25, 0.25, 1). Merged as they are, red and green would form one group (opaque
  // from z 2): (0.5, 0.5, 0, 1).
  const DeepImage a = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{additive(1, 0.5f, 0.5f, 0, 0), additive(3, 0.5f, 0, 0, 0.5f)}});
  const DeepImage b = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{additive(2, 0.5f, 0, 0.5f, 0), additive(4, 0.5f, 0.5f, 0.5f, 0.5f)}});
  expectFlat(a, 0.5, 0, 0.5, 1, "A alone");
  expectFlat(mergeImages({&a, &b}), 0.5, 0.25, 0.25, 1, "merge");
  expectFlat(mergeImages({&b, &a}), 0.5, 0.25, 0.25, 1, "merge, other order");
  MergeOptions tidy;
  tidy.tidy = true;
  expectFlat(mergeImages({&a, &b}, tidy), 0.5, 0.25, 0.25, 1, "merge --tidy");
  // One input with additive samples is merged as it is.
  const DeepImage plain = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(2, 2, 0.5f, 0, 0.5f, 0, {}, 1)}});
  const DeepImage ab = mergeImages({&a, &plain});
  EXPECT_EQ(ab.totalSamples(), 3u);
  for (const DeepSample& s : ab.allSamples()) EXPECT_EQ(s.flags.additive(), s.z != 2.0f);
}

TEST(TidyImage, KeepsAnAdditiveGroupAroundAVolume) {
  // Red (z 1) and blue (z 2) additive points of alpha 0.5, weight 0.5 (one group), and a plain
  // volume over [1.5, 2.5] of alpha 0.5, green 0.5. Tidy cuts the volume at 2 and leaves the
  // group whole. By hand: red 0.5 (opaque in its half, nothing in front); the volume is seen
  // through the group's 1 - 0.5 from z 1 on and 0 from z 2 on: green 0.5 * (1 - 2^-1/2) =
  // 0.1464466; blue, behind half the volume: 0.5 * 2^-1/2 = 0.3535534; alpha 1.
  const DeepImage in = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{additive(1, 0.5f, 0.5f, 0, 0),
                                                                       sample(1.5f, 2.5f, 0.5f, 0, 0.5f, 0),
                                                                       additive(2, 0.5f, 0, 0, 0.5f)}});
  const double g = 0.5 * (1.0 - std::sqrt(0.5)), b = 0.5 * std::sqrt(0.5);
  expectFlat(in, 0.5, g, b, 1, "as given");
  MergeStats stats;
  const DeepImage out = tidyImage(in, &stats);
  EXPECT_EQ(stats.splitSamples, 1u);
  EXPECT_EQ(out.totalSamples(), 4u);
  expectFlat(out, 0.5, g, b, 1, "tidy");
}

}  // namespace
}  // namespace deepref::deep
