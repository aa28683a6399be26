// The statistics behind `deepref info`, on a hand-built image whose every
// count is known: 4 pixels holding 0, 1, 5 and 17 samples.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tools/deepref/image_stats.h"

namespace deepref::cli {
namespace {

TEST(ImageStats, BucketsFollowTheDocumentedRanges) {
  const std::pair<uint32_t, size_t> cases[] = {{0, 0}, {1, 1}, {4, 4}, {5, 5}, {8, 5}, {9, 6}, {16, 6}, {17, 7}, {1000, 7}};
  for (const auto& c : cases) EXPECT_EQ(histogramBucket(c.first), c.second) << c.first;
  EXPECT_STREQ(ImageStats::kBucketLabels[5], "5-8");
  EXPECT_STREQ(ImageStats::kBucketLabels[7], "17+");
}

TEST(ImageStats, CountsSamplesDepthsMasksAndFlags) {
  deep::DeepSample point;
  point.z = point.zBack = 2.0f;
  point.a = 1.0f;
  point.flags = deep::SampleFlags(deep::SampleFlags::kHardSurface);
  deep::DeepSample volume;  // volumetric, full mask, depth 1..7
  volume.z = 1.0f;
  volume.zBack = 7.0f;
  volume.mask = deep::SubpixelMask::full();
  deep::DeepSample partial = point;  // additive, weight 0.5, half mask, hard matte
  partial.flags = deep::SampleFlags(deep::SampleFlags::kHardSurface | deep::SampleFlags::kMatte).withCoverageCount(128);
  partial.mask = deep::kLeftHalfMask;
  deep::DeepSample nan = point;  // NaN depth: excluded from the range, counted apart
  nan.z = std::numeric_limits<float>::quiet_NaN();
  nan.flags = deep::SampleFlags(0x10000);  // an unknown bit

  std::vector<std::vector<deep::DeepSample>> pixels(4);
  pixels[1] = {point};
  pixels[2] = {volume, partial, point, point, nan};
  pixels[3] = std::vector<deep::DeepSample>(17, point);
  const deep::DeepImage image = deep::DeepImage::fromPixels(deep::Box2i::fromSize(2, 2), pixels);
  const ImageStats s = computeStats(image);

  EXPECT_EQ(s.pixels, 4u);
  EXPECT_EQ(s.totalSamples, 23u);  // 0 + 1 + 5 + 17
  EXPECT_EQ(s.minPerPixel, 0u);
  EXPECT_EQ(s.maxPerPixel, 17u);
  EXPECT_DOUBLE_EQ(s.meanPerPixel, 23.0 / 4.0);
  const std::array<size_t, ImageStats::kBuckets> histogram = {1, 1, 0, 0, 0, 1, 0, 1};
  EXPECT_EQ(s.histogram, histogram);
  ASSERT_TRUE(s.haveZ);
  EXPECT_EQ(s.zMin, 1.0f);
  EXPECT_EQ(s.zMax, 2.0f);
  EXPECT_EQ(s.zBackMax, 7.0f);
  EXPECT_EQ(s.nonFiniteDepths, 1u);
  EXPECT_EQ(s.volumeSamples, 1u);
  EXPECT_EQ(s.pointSamples, 22u);  // a NaN range counts as a point (DeepSample::isPoint)
  EXPECT_EQ(s.maskFull, 1u);
  EXPECT_EQ(s.maskNonEmpty, 2u);  // the full and the half mask
  EXPECT_EQ(s.maskEmpty, 21u);
  EXPECT_EQ(s.hardSurface, 21u);  // the NaN sample's flags 0x10000 lack the hard bit
  EXPECT_EQ(s.volumetric, 2u);   // the volume and the NaN sample
  EXPECT_EQ(s.matte, 1u);
  EXPECT_EQ(s.additive, 1u);
  EXPECT_EQ(s.partial, 1u);
  EXPECT_EQ(s.unknownFlags, 1u);
}

TEST(ImageStats, EmptyImageHasNoDepthRange) {
  const deep::DeepImage image = deep::DeepImage::fromPixels(deep::Box2i::fromSize(1, 1), {{}});
  const ImageStats s = computeStats(image);
  EXPECT_EQ(s.totalSamples, 0u);
  EXPECT_FALSE(s.haveZ);
  EXPECT_FALSE(s.haveZBack);
  EXPECT_EQ(s.histogram[0], 1u);
}

}  // namespace
}  // namespace deepref::cli
