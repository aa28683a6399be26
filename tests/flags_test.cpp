#include "deep/flags.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using deepref::deep::SampleFlags;

TEST(SampleFlags, EncodesContractExamples) {
  EXPECT_EQ(SampleFlags().withHardSurface(true).toFloat(), 1.0f);
  EXPECT_EQ(SampleFlags().withMatte(true).toFloat(), 2.0f);
  EXPECT_EQ(SampleFlags().withHardSurface(true).withMatte(true).toFloat(), 3.0f);
  EXPECT_EQ(SampleFlags().withCoverageCount(128).toFloat(), 32772.0f);
}

TEST(SampleFlags, DecodesStoredValuesByFloor) {
  EXPECT_TRUE(SampleFlags::fromFloat(1.0f).hardSurface());
  EXPECT_TRUE(SampleFlags::fromFloat(1.9f).hardSurface());
  EXPECT_FALSE(SampleFlags::fromFloat(1.9f).matte());
  const SampleFlags w = SampleFlags::fromFloat(32772.0f);
  EXPECT_TRUE(w.additive());
  EXPECT_EQ(w.coverageCount(), 128);
  EXPECT_FLOAT_EQ(w.coverageWeight(), 0.5f);
}

TEST(SampleFlags, RejectsNanAndNegativeAsPlainSamples) {
  EXPECT_EQ(SampleFlags::fromFloat(std::numeric_limits<float>::quiet_NaN()).bits(), 0u);
  EXPECT_EQ(SampleFlags::fromFloat(-3.0f).bits(), 0u);
  EXPECT_EQ(SampleFlags::fromFloat(std::numeric_limits<float>::infinity()).bits(), 0u);
}

TEST(SampleFlags, CoverageCountClampsAndClears) {
  EXPECT_EQ(SampleFlags().withCoverageCount(999).coverageCount(), 255);
  const SampleFlags cleared = SampleFlags().withHardSurface(true).withCoverageCount(10).withCoverageCount(0);
  EXPECT_EQ(cleared.bits(), SampleFlags::kHardSurface);
  EXPECT_FLOAT_EQ(SampleFlags().coverageWeight(), 1.0f);
}
