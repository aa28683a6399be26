// Tests of renderer/sampler: every ray lands in its own subpixel cell (in the
// mask's bit order, sy from the bottom), times and lens positions are
// stratified (one per stratum), and everything is a pure function of its inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "deep/mask.h"
#include "renderer/sampler.h"

namespace {

using deepref::deep::SubpixelMask;
using deepref::renderer::PixelSampler;
using deepref::renderer::SubpixelSample;

TEST(PixelSampler, EveryRayLiesInsideItsCell) {
  const PixelSampler sampler(3, 7, 4, 11);
  for (int cell = 0; cell < 64; ++cell)
    for (int r = 0; r < 4; ++r) {
      const SubpixelSample s = sampler.sample(cell, r);
      ASSERT_EQ(s.cell, cell);
      EXPECT_EQ(SubpixelMask::fromRasterPosition(s.fx, s.fy).bits(), uint64_t{1} << cell)
          << "cell " << cell << " ray " << r << " at (" << s.fx << ", " << s.fy << ")";
    }
}

TEST(PixelSampler, CellZeroIsTheLowerLeftInRasterSpace) {
  // Bit 0 = (sx 0, sy 0) = lower-left: raster x in [0, 1/8), raster y (down) in [7/8, 1).
  const SubpixelSample s = PixelSampler(0, 0, 1, 0).sample(0, 0);
  EXPECT_LT(s.fx, 0.125f);
  EXPECT_GE(s.fy, 0.875f);
  const SubpixelSample top = PixelSampler(0, 0, 1, 0).sample(63, 0);  // upper-right
  EXPECT_GE(top.fx, 0.875f);
  EXPECT_LT(top.fy, 0.125f);
}

TEST(PixelSampler, TimesAreStratifiedOverAllRaysOfThePixel) {
  for (int n : {1, 3}) {
    const PixelSampler sampler(5, 2, n, 99);
    std::vector<int> perStratum(static_cast<size_t>(64 * n), 0);
    for (int cell = 0; cell < 64; ++cell)
      for (int r = 0; r < n; ++r) {
        const float t = sampler.sample(cell, r).time;
        ASSERT_GE(t, 0.0f);
        ASSERT_LT(t, 1.0f);
        perStratum[static_cast<size_t>(std::floor(t * 64 * n))]++;
      }
    for (int count : perStratum) EXPECT_EQ(count, 1);
  }
}

TEST(PixelSampler, LensSamplesAreStratifiedOnAnEightByEightGrid) {
  const PixelSampler sampler(1, 1, 1, 5);
  std::vector<int> perStratum(64, 0);
  for (int cell = 0; cell < 64; ++cell) {
    const SubpixelSample s = sampler.sample(cell, 0);
    perStratum[static_cast<size_t>(std::floor(s.lensV * 8) * 8 + std::floor(s.lensU * 8))]++;
  }
  for (int count : perStratum) EXPECT_EQ(count, 1);
}

TEST(PixelSampler, TimeIsNotTiedToTheCell) {
  // The per-pixel permutation decorrelates time from position: with the
  // identity (cell k -> stratum k) the time would rise with the cell index.
  const PixelSampler a(0, 0, 1, 0), b(1, 0, 1, 0);
  int same = 0, ordered = 0;
  for (int cell = 0; cell < 64; ++cell) {
    same += std::floor(a.sample(cell, 0).time * 64) == std::floor(b.sample(cell, 0).time * 64);
    ordered += static_cast<int>(std::floor(a.sample(cell, 0).time * 64)) == cell;
  }
  EXPECT_LT(same, 16);
  EXPECT_LT(ordered, 16);
}

TEST(PixelSampler, IsAPureFunctionOfPixelIndexAndSeed) {
  const PixelSampler a(12, 34, 2, 7), b(12, 34, 2, 7), c(12, 34, 2, 8);
  int differ = 0;
  for (int cell = 0; cell < 64; ++cell)
    for (int r = 0; r < 2; ++r) {
      const SubpixelSample x = a.sample(cell, r), y = b.sample(cell, r), z = c.sample(cell, r);
      EXPECT_EQ(x.fx, y.fx);
      EXPECT_EQ(x.fy, y.fy);
      EXPECT_EQ(x.time, y.time);
      EXPECT_EQ(x.lensU, y.lensU);
      EXPECT_EQ(x.lensV, y.lensV);
      differ += x.fx != z.fx;
    }
  EXPECT_GT(differ, 100);  // another seed moves (almost) every ray
}

TEST(SquareToDisk, MapsTheSquareOntoTheUnitDisk) {
  float x, y;
  deepref::renderer::squareToDisk(0.5f, 0.5f, x, y);
  EXPECT_EQ(x, 0.0f);
  EXPECT_EQ(y, 0.0f);
  deepref::renderer::squareToDisk(1.0f, 0.5f, x, y);  // right edge middle -> (1, 0)
  EXPECT_NEAR(x, 1.0f, 1e-6f);
  EXPECT_NEAR(y, 0.0f, 1e-6f);
  for (int i = 0; i < 100; ++i) {
    deepref::renderer::squareToDisk(deepref::renderer::sampleHashFloat(i, 0, 0, 0, 1, 0),
                                    deepref::renderer::sampleHashFloat(i, 0, 0, 0, 2, 0), x, y);
    EXPECT_LE(x * x + y * y, 1.0f + 1e-6f);
  }
}

}  // namespace
