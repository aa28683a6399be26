#include "deep/mask.h"

#include <gtest/gtest.h>

#include <cmath>

using deepref::deep::SubpixelMask;

TEST(SubpixelMask, PacksBitZeroIntoLowWord) {
  const SubpixelMask m = SubpixelMask::cell(0, 0);
  EXPECT_EQ(m.lowWord(), 0x00000001u);
  EXPECT_EQ(m.highWord(), 0u);
}

TEST(SubpixelMask, PacksContractVectors) {
  // docs/deep-format.md section 2: (7,3) -> sp1 0x80000000; (7,7) -> sp2 0x80000000.
  EXPECT_EQ(SubpixelMask::cell(7, 3).lowWord(), 0x80000000u);
  EXPECT_EQ(SubpixelMask::cell(7, 3).highWord(), 0u);
  EXPECT_EQ(SubpixelMask::cell(7, 7).highWord(), 0x80000000u);
  EXPECT_EQ(SubpixelMask::cell(7, 7).lowWord(), 0u);
  EXPECT_EQ(SubpixelMask::full().lowWord(), 0xFFFFFFFFu);
  EXPECT_EQ(SubpixelMask::full().highWord(), 0xFFFFFFFFu);
}

TEST(SubpixelMask, RasterPositionCountsRowsFromTheBottom) {
  // Top-left of the pixel in raster space (y down) is the top row: sy = 7.
  EXPECT_EQ(SubpixelMask::fromRasterPosition(0.01f, 0.01f), SubpixelMask::cell(0, 7));
  // Bottom-left in raster space is bit 0.
  EXPECT_EQ(SubpixelMask::fromRasterPosition(0.01f, 0.99f).bits(), 1u);
  // Upper-right is bit 63.
  EXPECT_EQ(SubpixelMask::fromRasterPosition(0.99f, 0.01f).bits(), uint64_t{1} << 63);
}

TEST(SubpixelMask, FloatWordsKeepNanNegativeZeroAndDenormalBits) {
  for (uint32_t word : {0x00000001u, 0x80000000u, 0xFFFFFFFFu, 0x0F0F0F0Fu, 0xF0F0F0F0u, 0x7FC00001u}) {
    const SubpixelMask m = SubpixelMask::fromWords(word, ~word);
    const SubpixelMask back = SubpixelMask::fromFloats(m.sp1(), m.sp2());
    EXPECT_EQ(back.bits(), m.bits()) << std::hex << word;
  }
  EXPECT_TRUE(std::isnan(SubpixelMask::full().sp1()));
  EXPECT_TRUE(std::signbit(SubpixelMask::cell(7, 3).sp1()));
  EXPECT_EQ(SubpixelMask::cell(7, 3).sp1(), 0.0f);  // -0
}

TEST(SubpixelMask, EmptyMaskCoversEverySubpixel) {
  const SubpixelMask legacy;
  EXPECT_TRUE(legacy.isEmpty());
  EXPECT_TRUE(legacy.coversAll());
  EXPECT_FLOAT_EQ(legacy.coverage(), 1.0f);
  for (int b = 0; b < 64; ++b) EXPECT_TRUE(legacy.covers(b));
}

TEST(SubpixelMask, HalfMasksCoverThirtyTwoCells) {
  EXPECT_EQ(deepref::deep::kLeftHalfMask.count(), 32);
  EXPECT_EQ((deepref::deep::kLeftHalfMask | deepref::deep::kRightHalfMask), SubpixelMask::full());
  EXPECT_FLOAT_EQ(deepref::deep::kLeftHalfMask.coverage(), 0.5f);
  // Left half = columns 0..3 of every row.
  for (int sy = 0; sy < 8; ++sy)
    for (int sx = 0; sx < 8; ++sx) EXPECT_EQ(deepref::deep::kLeftHalfMask.test(sx, sy), sx < 4);
}
