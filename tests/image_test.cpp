#include "deep/image.h"

#include <gtest/gtest.h>

#include "common/error.h"

using namespace deepref::deep;

TEST(DeepImage, LaysOutSamplesContiguouslyPixelByPixel) {
  DeepImage image(Box2i{10, 20, 12, 21}, Box2i::fromSize(64, 64), ChannelLayout{{"N.X"}, {"objectid"}});
  ASSERT_EQ(image.pixelCount(), 6u);
  image.setSampleCounts({0, 2, 1, 0, 0, 3});
  EXPECT_EQ(image.totalSamples(), 6u);
  EXPECT_EQ(image.firstSample(1), 0u);
  EXPECT_EQ(image.firstSample(2), 2u);
  EXPECT_EQ(image.firstSample(5), 3u);
  EXPECT_EQ(image.sampleCount(11, 20), 2u);
  EXPECT_EQ(image.pixelIndex(12, 21), 5u);
  PixelRef p = image.pixel(12, 21);
  ASSERT_EQ(p.count, 3u);
  EXPECT_EQ(p.extraCount, 1u);
  EXPECT_EQ(p.idCount, 1u);
  p.ids[2] = 7;
  EXPECT_EQ(image.allIds()[5], 7u);
}

TEST(DeepImage, RejectsWrongNumberOfCounts) {
  DeepImage image(Box2i::fromSize(2, 2), Box2i::fromSize(2, 2));
  EXPECT_THROW(image.setSampleCounts({1, 2, 3}), deepref::Error);
}

TEST(DeepImage, FromPixelsCopiesSamples) {
  DeepSample s;
  s.z = 3.0f;
  s.a = 0.5f;
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(2, 1), {{s, s}, {}});
  EXPECT_EQ(image.sampleCount(0, 0), 2u);
  EXPECT_EQ(image.sampleCount(1, 0), 0u);
  EXPECT_FLOAT_EQ(image.pixel(0, 0).samples[1].z, 3.0f);
}
