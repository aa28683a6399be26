// Reading the deep files OpenDCX 2.2.2 wrote (testdata/opendcx): HALF colour,
// DECREASING_Y line order, unsorted samples and raw mask words. Every expected
// sample, mask word and flag word below is copied from testdata/opendcx/README.md,
// whose values were read back with a plain OpenEXR reader and an independent
// ZIPS decoder.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::SubpixelMask;
namespace exr = deepref::deep::exr;
using deepref::testing::testdata;

constexpr uint64_t kLeft = 0x0F0F0F0F0F0F0F0Full;
constexpr uint64_t kRight = 0xF0F0F0F0F0F0F0F0ull;
constexpr uint64_t kFull = ~uint64_t{0};

struct Expected {
  float z, zBack, a, r, g, b;
  uint64_t mask;
  uint32_t flags;
};

void expectSample(const DeepSample& s, const Expected& e) {
  EXPECT_EQ(s.z, e.z);
  EXPECT_EQ(s.zBack, e.zBack);
  EXPECT_EQ(s.a, e.a);
  EXPECT_EQ(s.r, e.r);
  EXPECT_EQ(s.g, e.g);
  EXPECT_EQ(s.b, e.b);
  EXPECT_EQ(s.mask.bits(), e.mask) << std::hex << s.mask.bits();
  EXPECT_EQ(s.flags.bits(), e.flags);
}

/// Every one of the 16 pixels of a 4x4 OpenDCX file holds `samples`, in that order.
void expectUniformFile(const std::string& name, const std::vector<Expected>& samples, bool legacy = false) {
  SCOPED_TRACE(name);
  exr::DeepFileInfo info;
  const DeepImage image = exr::readDeep(testdata("opendcx/" + name + ".deep.exr"), {}, &info);
  ASSERT_EQ(image.width(), 4);
  ASSERT_EQ(image.height(), 4);
  EXPECT_EQ(info.lineOrder, "decreasing_y");
  EXPECT_EQ(info.maskChannels, legacy ? "" : "deepabuf.sp1/sp2");
  EXPECT_EQ(info.flagsChannel, legacy ? "" : "deepmeta.flags");
  for (const auto& c : info.channels) {
    const bool colour = c.name == "R" || c.name == "G" || c.name == "B" || c.name == "A";
    EXPECT_EQ(c.type, colour ? exr::PixelType::kHalf : exr::PixelType::kFloat) << c.name;
  }
  EXPECT_FALSE(image.tidy());
  EXPECT_TRUE(image.layout().extraChannels.empty());
  EXPECT_TRUE(image.layout().idChannels.empty());
  for (size_t p = 0; p < image.pixelCount(); ++p) {
    const auto px = image.pixel(p);
    ASSERT_EQ(px.count, samples.size()) << "pixel " << p;
    for (size_t s = 0; s < px.count; ++s) expectSample(px.samples[s], samples[s]);
  }
}

TEST(ReadDeepOpenDcx, OverlapFiles) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/overlapA.deep.exr");
  expectUniformFile("overlapA", {{1, 1, 1, 1, 0, 0, kLeft, 1}, {2, 2, 1, 0, 0, 1, kLeft, 1}});
  expectUniformFile("overlapB", {{1, 1, 1, 1, 0, 0, kLeft, 1}, {2, 2, 1, 0, 0, 1, kRight, 1}});
}

TEST(ReadDeepOpenDcx, PartialAndMatteFiles) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/partial.deep.exr");
  expectUniformFile("partial", {{1, 1, 0.5f, 0.5f, 0.5f, 0.5f, kLeft, 1}});
  expectUniformFile("matte", {{1, 1, 1, 0, 0, 0, kFull, 3}, {2, 2, 1, 1, 1, 1, kFull, 1}});
  expectUniformFile("matteleft", {{1, 1, 1, 0, 0, 0, kLeft, 3}, {2, 2, 1, 1, 1, 1, kFull, 1}});
}

TEST(ReadDeepOpenDcx, VolumeAndSplitFiles) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/volumes.deep.exr");
  expectUniformFile("volumes", {{1, 2, 0.5f, 0.5f, 0, 0, kFull, 0}, {1, 2, 0.5f, 0, 0.5f, 0, kFull, 0}});
  expectUniformFile("logsplit", {{1, 3, 0.75f, 0.75f, 0, 0, kFull, 0}, {2, 2, 1, 0, 0, 1, kFull, 1}});
  // The HALF channel stores 0x3A66 = 0.7998046875 for the requested 0.8.
  expectUniformFile("linsplit",
                    {{1, 3, 0.7998046875f, 0.7998046875f, 0, 0, kFull, 1}, {2, 2, 1, 0, 0, 1, kFull, 1}});
  expectUniformFile("hardhard", {{1, 3, 1, 1, 0, 0, kFull, 1}, {2, 4, 1, 0, 0, 1, kFull, 1}});
  expectUniformFile("mixed", {{1, 3, 0.75f, 0.75f, 0, 0, kFull, 0}, {2, 4, 1, 0, 0, 1, kFull, 1}});
}

TEST(ReadDeepOpenDcx, AdditiveAndLegacyFiles) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/additive.deep.exr");
  // 32772 = 0x8004: coverage count 128 (weight 0.5) plus ADDITIVE.
  const Expected add{1, 1, 0.5f, 0.5f, 0, 0, kFull, 0x8004};
  expectUniformFile("additive", {add, add});
  const Expected add0{1, 1, 0.5f, 0.5f, 0, 0, kFull, 0};
  expectUniformFile("additiveflags0", {add0, add0});
  expectUniformFile("legacy", {{1, 1, 0.5f, 0.5f, 0, 0, 0, 0}, {2, 2, 0.5f, 0, 0, 0.5f, 0, 0}}, true);
}

TEST(ReadDeepOpenDcx, PatternFileMaskWordsBitForBit) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/pattern.deep.exr");
  const DeepImage image = exr::readDeep(testdata("opendcx/pattern.deep.exr"));
  ASSERT_EQ(image.width(), 8);
  ASSERT_EQ(image.height(), 1);
  // (sp1, sp2) per pixel, from the README's table.
  const uint32_t words[8][2] = {{0x00000001, 0x00000000}, {0x80000000, 0x00000000}, {0x00000000, 0x00000001},
                                {0x00000000, 0x80000000}, {0xFFFFFFFF, 0xFFFFFFFF}, {0x55555555, 0x55555555},
                                {0x00000000, 0x00000000}, {0x00000001, 0x80000000}};
  for (int x = 0; x < 8; ++x) {
    SCOPED_TRACE(x);
    const auto px = image.pixel(x, 0);
    ASSERT_EQ(px.count, 1u);
    const DeepSample& s = px.samples[0];
    EXPECT_EQ(s.mask.lowWord(), words[x][0]) << std::hex << s.mask.lowWord();
    EXPECT_EQ(s.mask.highWord(), words[x][1]) << std::hex << s.mask.highWord();
    EXPECT_EQ(s.flags.bits(), 1u);
    EXPECT_EQ(s.z, 1.0f);
    EXPECT_EQ(s.zBack, 1.0f);
    EXPECT_EQ(s.a, 1.0f);
    EXPECT_EQ(s.r, 1.0f);
  }
  EXPECT_EQ(image.pixel(0, 0).samples[0].mask, SubpixelMask::cell(0, 0));
  EXPECT_EQ(image.pixel(3, 0).samples[0].mask, SubpixelMask::cell(7, 7));
}

TEST(ReadFlat, OpenDcxFlatResults) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/overlapB.flat.exr");
  const auto flat = exr::readFlat(testdata("opendcx/overlapB.flat.exr"));
  ASSERT_EQ(flat.width(), 4);
  ASSERT_EQ(flat.height(), 4);
  // OpenDCX's flattened overlapB is (0.5, 0, 0.5, 1), Z 1, ZBack +inf (README table).
  const int r = flat.channelIndex("R"), g = flat.channelIndex("G"), b = flat.channelIndex("B"),
            a = flat.channelIndex("A"), z = flat.channelIndex("Z"), zb = flat.channelIndex("ZBack");
  ASSERT_TRUE(r >= 0 && g >= 0 && b >= 0 && a >= 0 && z >= 0 && zb >= 0);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) {
      EXPECT_EQ(flat.at(x, y, r), 0.5f);
      EXPECT_EQ(flat.at(x, y, g), 0.0f);
      EXPECT_EQ(flat.at(x, y, b), 0.5f);
      EXPECT_EQ(flat.at(x, y, a), 1.0f);
      EXPECT_EQ(flat.at(x, y, z), 1.0f);
      EXPECT_TRUE(std::isinf(flat.at(x, y, zb)));
    }
  const auto pattern = exr::readFlat(testdata("opendcx/pattern.flat.exr"));
  ASSERT_EQ(pattern.width(), 8);
  const float expectedA[8] = {0.015625f, 0.015625f, 0.015625f, 0.015625f, 1.0f, 0.5f, 1.0f, 0.03125f};
  for (int x = 0; x < 8; ++x) EXPECT_EQ(pattern.at(x, 0, pattern.channelIndex("A")), expectedA[x]) << x;
}

}  // namespace
