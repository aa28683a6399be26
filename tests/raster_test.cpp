// Tests of tools/deepref/raster.h: the built-in font's orientation and scale,
// clipping, and label number formatting. Expected pixels are read off the
// glyph shapes by eye (a "1" is a centre stem with a flag at the top left and
// a full-width foot; a "7" a full top bar and a right stem).
#include "tools/deepref/raster.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "test_support.h"

namespace deepref::cli {
namespace {

bool on(const Canvas& c, int x, int y) { return c.pixel(x, y)[0] == 255; }

TEST(Canvas, DrawsTheDigitOneUprightWithItsFlagOnTheLeft) {
  Canvas c(4, 5);
  c.text(0, 0, "1", 1, {255, 255, 255});
  const char* expected[5] = {".#..", "##..", ".#..", ".#..", "###."};
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(on(c, x, y), expected[y][x] == '#') << "(" << x << ", " << y << ")";
}

TEST(Canvas, ScalesGlyphsAndAdvancesFourColumnsPerCharacter) {
  Canvas c(16, 10);
  c.text(0, 0, "17", 2, {255, 0, 0});
  // "7" starts at column 4 * 2 = 8: its top bar covers x 8..13, rows 0..1; its stem x 12..13.
  for (int x = 8; x < 14; ++x) EXPECT_TRUE(on(c, x, 0)) << x;
  EXPECT_TRUE(on(c, 12, 9));
  EXPECT_TRUE(on(c, 13, 9));
  EXPECT_FALSE(on(c, 8, 9));
  EXPECT_FALSE(on(c, 14, 0));  // the gap column between characters
  EXPECT_EQ(Canvas::textWidth("17", 2), 16);
}

TEST(Canvas, ClipsAndRejectsImpossibleSizes) {
  Canvas c(3, 3, {1, 2, 3});
  c.fill(-5, -5, 100, 1, {9, 9, 9});  // entirely above the canvas
  c.fill(2, 2, 100, 100, {7, 7, 7});  // only the bottom-right pixel
  EXPECT_EQ(c.pixel(0, 0)[0], 1);
  EXPECT_EQ(c.pixel(2, 2)[0], 7);
  EXPECT_EQ(c.pixel(1, 2)[0], 1);
  EXPECT_THROW(Canvas(0, 10), Error);
  EXPECT_THROW(Canvas(10, 20000), Error);
}

TEST(ShortNumber, KeepsThreeSignificantDigits) {
  EXPECT_EQ(shortNumber(0.5), "0.5");
  EXPECT_EQ(shortNumber(2.0), "2");
  EXPECT_EQ(shortNumber(0.0144043), "0.0144");
  EXPECT_EQ(shortNumber(1234.5), "1.23e+03");
}

}  // namespace
}  // namespace deepref::cli
