// The PNG writer, checked by reading the files back with libpng (an
// independent decoder) and comparing with hand-derived sRGB codes:
// sRGB(0.5) = 1.055 * 0.5^(1/2.4) - 0.055 = 0.735357, * 255 = 187.5 -> 188;
// sRGB(0.25) = 0.537099 -> 136.96 -> 137; sRGB(1) = 255; sRGB(0) = 0.
#include <gtest/gtest.h>

#include <filesystem>

#include "common/error.h"
#include "tests/cli_test_support.h"
#include "tools/common/png.h"

namespace deepref::cli {
namespace {

using testing::DecodedPng;
using testing::readPng;

deep::FlatImage twoByOne() {
  // Pixel 0: premultiplied (0.25, 0.5, 0, 0.5) -> straight (0.5, 1, 0), alpha 0.5.
  // Pixel 1: opaque (0.5, 0.25, 1, 1).
  deep::FlatImage img(deep::Box2i::fromSize(2, 1), deep::Box2i::fromSize(2, 1), {"R", "G", "B", "A"});
  const float values[] = {0.25f, 0.5f, 0.0f, 0.5f, 0.5f, 0.25f, 1.0f, 1.0f};
  std::copy(std::begin(values), std::end(values), img.data.begin());
  return img;
}

TEST(PngWriter, SrgbOfHalfLinearIs188) {
  EXPECT_EQ(linearToSrgb8(0.5f), 188);
  EXPECT_EQ(linearToSrgb8(0.25f), 137);
  EXPECT_EQ(linearToSrgb8(0.0f), 0);
  EXPECT_EQ(linearToSrgb8(1.0f), 255);
  EXPECT_EQ(linearToSrgb8(2.0f), 255);
  EXPECT_EQ(linearToSrgb8(-1.0f), 0);
}

TEST(PngWriter, KeepsAlphaWithStraightColour) {
  const std::string dir = testing::scratchDir("png_keep");
  const std::string path = dir + "/keep.png";
  writePngSrgb(path, twoByOne());
  const DecodedPng png = readPng(path);
  ASSERT_EQ(png.width, 2);
  ASSERT_EQ(png.height, 1);
  ASSERT_EQ(png.channels, 4);
  const std::vector<uint8_t> expected = {188, 255, 0, 128, 188, 137, 255, 255};  // alpha 0.5*255 = 127.5 -> 128
  EXPECT_EQ(png.pixels, expected);
}

TEST(PngWriter, CompositesOverBackground) {
  const std::string dir = testing::scratchDir("png_over");
  const std::string path = dir + "/over.png";
  PngOptions options;
  options.alpha = PngAlpha::kOverBackground;
  options.background = {0.5f, 0.0f, 0.5f};
  writePngSrgb(path, twoByOne(), options);
  const DecodedPng png = readPng(path);
  ASSERT_EQ(png.channels, 3);
  // Pixel 0: (0.25 + 0.5*0.5, 0.5, 0 + 0.5*0.5) = (0.5, 0.5, 0.25); pixel 1 is opaque.
  const std::vector<uint8_t> expected = {188, 188, 137, 188, 137, 255};
  EXPECT_EQ(png.pixels, expected);
}

TEST(PngWriter, CoversTheDisplayWindowTransparentOutsideData) {
  const std::string dir = testing::scratchDir("png_display");
  const std::string path = dir + "/display.png";
  deep::FlatImage img(deep::Box2i{1, 1, 1, 1}, deep::Box2i::fromSize(3, 2), {"R", "G", "B", "A"});
  img.at(1, 1, 0) = 1.0f;
  img.at(1, 1, 3) = 1.0f;
  writePngSrgb(path, img);
  const DecodedPng png = readPng(path);
  ASSERT_EQ(png.width, 3);
  ASSERT_EQ(png.height, 2);
  std::vector<uint8_t> expected(3 * 2 * 4, 0);
  expected[(1 * 3 + 1) * 4 + 0] = 255;  // pixel (1,1): opaque red
  expected[(1 * 3 + 1) * 4 + 3] = 255;
  EXPECT_EQ(png.pixels, expected);
}

TEST(PngWriter, ZoomRepeatsEachPixelAsABlock) {
  const std::string dir = testing::scratchDir("png_zoom");
  PngOptions options;
  options.zoom = 3;
  writePngSrgb(dir + "/zoom.png", twoByOne(), options);
  const DecodedPng png = readPng(dir + "/zoom.png");
  ASSERT_EQ(png.width, 6);
  ASSERT_EQ(png.height, 3);
  // Columns 0..2 repeat pixel 0 (188,255,0,128), columns 3..5 pixel 1 (188,137,255,255), on every row.
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 6; ++x) {
      const uint8_t* p = &png.pixels[(y * 6 + x) * 4];
      EXPECT_EQ(p[1], x < 3 ? 255 : 137) << x << "," << y;
      EXPECT_EQ(p[3], x < 3 ? 128 : 255) << x << "," << y;
    }
  options.zoom = 0;
  EXPECT_THROW(writePngSrgb(dir + "/bad.png", twoByOne(), options), Error);
}

TEST(PngWriter, WritesRawBuffersUnchanged) {
  const std::string dir = testing::scratchDir("png_raw");
  const std::vector<uint8_t> rgb = {1, 2, 3, 250, 128, 7};
  writePngRgba8(dir + "/raw.png", 1, 2, rgb);
  const DecodedPng png = readPng(dir + "/raw.png");
  EXPECT_EQ(png.width, 1);
  EXPECT_EQ(png.height, 2);
  EXPECT_EQ(png.pixels, rgb);
}

TEST(PngWriter, WrongBufferSizeIsAnErrorAndWritesNothing) {
  const std::string dir = testing::scratchDir("png_badsize");
  EXPECT_THROW(writePngRgba8(dir + "/bad.png", 2, 2, std::vector<uint8_t>(5)), Error);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

TEST(PngWriter, MissingFolderIsAnErrorNamingThePath) {
  const std::string path = testing::scratchDir("png_missing") + "/no/such/dir/x.png";
  try {
    writePngSrgb(path, twoByOne());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(PngWriter, ImageWithoutColourIsAnError) {
  deep::FlatImage img(deep::Box2i::fromSize(1, 1), deep::Box2i::fromSize(1, 1), {"Z"});
  EXPECT_THROW(writePngSrgb(testing::scratchDir("png_nocolour") + "/z.png", img), Error);
}

TEST(HeatColor, RunsFromBlackToWhiteWithRisingBrightness) {
  EXPECT_EQ(heatColor(0.0f), (std::array<uint8_t, 3>{0, 0, 0}));
  EXPECT_EQ(heatColor(1.0f), (std::array<uint8_t, 3>{255, 255, 255}));
  // Cubehelix's lambda is its luminance: Rec.601 weights of the ramp should rise.
  double previous = -1.0;
  for (int i = 0; i <= 20; ++i) {
    const auto c = heatColor(i / 20.0f);
    const double y = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
    EXPECT_GT(y, previous) << "at step " << i;
    previous = y;
  }
}

}  // namespace
}  // namespace deepref::cli
