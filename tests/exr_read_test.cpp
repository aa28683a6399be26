// Reading real deep files written by other tools (../shared/testdata). The
// expected figures (sample totals, windows, channel names, mask words, flags)
// are those stated in testdata/README.md and testdata/opendcx/README.md, which
// were established with other readers (exrheader, oiiotool, OpenDCX).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::SubpixelMask;
namespace exr = deepref::deep::exr;
using deepref::testing::testdata;

uint32_t maxCount(const DeepImage& image) {
  uint32_t m = 0;
  for (uint32_t c : image.sampleCounts()) m = std::max(m, c);
  return m;
}

std::vector<std::string> channelNames(const exr::DeepFileInfo& info) {
  std::vector<std::string> names;
  for (const auto& c : info.channels) names.push_back(c.name);
  return names;
}

exr::PixelType channelType(const exr::DeepFileInfo& info, const std::string& name) {
  for (const auto& c : info.channels)
    if (c.name == name) return c.type;
  ADD_FAILURE() << "no channel " << name;
  return exr::PixelType::kUint;
}

TEST(ReadDeep, WetaV2BallsTotalsAndWindows) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/v2/LowResLeftView/Balls.exr");
  exr::DeepFileInfo info;
  const DeepImage image = exr::readDeep(testdata("openexr-images/v2/LowResLeftView/Balls.exr"), {}, &info);
  EXPECT_EQ(image.totalSamples(), 162877u);
  EXPECT_EQ(maxCount(image), 2u);
  EXPECT_EQ(image.dataWindow(), (Box2i{131, 170, 894, 575}));
  EXPECT_EQ(image.displayWindow(), Box2i::fromSize(1024, 576));
  EXPECT_EQ(info.partType, "deepscanline");
  EXPECT_EQ(info.compression, "zips");
  EXPECT_EQ(channelType(info, "R"), exr::PixelType::kHalf);
  EXPECT_EQ(channelType(info, "Z"), exr::PixelType::kFloat);
  EXPECT_EQ(info.maskChannels, "");
  // Point samples only, no ZBack: ZBack reads as Z, masks and flags as 0.
  for (const DeepSample& s : image.allSamples()) {
    ASSERT_EQ(s.zBack, s.z);
    ASSERT_TRUE(s.mask.isEmpty());
    ASSERT_EQ(s.flags.bits(), 0u);
  }
}

TEST(ReadDeep, WetaV2LeavesAndTrunksTotals) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/v2/LowResLeftView/Leaves.exr");
  const DeepImage leaves = exr::readDeep(testdata("openexr-images/v2/LowResLeftView/Leaves.exr"));
  EXPECT_EQ(leaves.totalSamples(), 291861u);
  EXPECT_EQ(maxCount(leaves), 2u);
  EXPECT_EQ(leaves.dataWindow(), Box2i::fromSize(1024, 576));
  const DeepImage trunks = exr::readDeep(testdata("openexr-images/v2/LowResLeftView/Trunks.exr"));
  EXPECT_EQ(trunks.totalSamples(), 49152u);
  EXPECT_EQ(maxCount(trunks), 2u);
  EXPECT_EQ(trunks.dataWindow(), (Box2i{0, 141, 1023, 575}));
}

struct IdFile {
  const char* name;
  size_t samples;
  uint32_t maxPerPixel;
  std::vector<std::string> ids;
};

TEST(ReadDeep, OpenExrTestImagesWithHalfZAndIds) {
  DEEPREF_REQUIRE_TESTDATA("openexr/src/test/bin/test_images/11.deep.exr");
  const IdFile files[] = {
      {"11.deep.exr", 6056, 2, {"id", "particleid"}},
      {"42.deep.exr", 67605, 8, {"materialid", "modelid", "particleid"}},
      {"64.deep.exr", 64543, 6, {"material.id0", "material.id1", "model.id0", "model.id1", "particleid"}},
      {"objectid.deep.exr", 64543, 6, {"id", "particleid"}},
  };
  for (const IdFile& f : files) {
    SCOPED_TRACE(f.name);
    exr::DeepFileInfo info;
    const DeepImage image = exr::readDeep(testdata(std::string("openexr/src/test/bin/test_images/") + f.name), {}, &info);
    EXPECT_EQ(image.totalSamples(), f.samples);
    EXPECT_EQ(maxCount(image), f.maxPerPixel);
    EXPECT_EQ(image.dataWindow(), Box2i::fromSize(256, 256));
    EXPECT_EQ(channelType(info, "Z"), exr::PixelType::kHalf);
    EXPECT_EQ(image.layout().idChannels, f.ids);
    EXPECT_TRUE(image.layout().extraChannels.empty());
    EXPECT_EQ(info.deepImageState, "tidy");
    EXPECT_TRUE(image.tidy());
    // HALF Z converted to float: every sample has a finite positive depth.
    for (const DeepSample& s : image.allSamples()) {
      ASSERT_TRUE(std::isfinite(s.z));
      ASSERT_GT(s.z, 0.0f);
    }
    // Some sample carries a non-zero id in every id channel.
    for (size_t k = 0; k < f.ids.size(); ++k) {
      bool nonZero = false;
      for (size_t s = 0; s < image.totalSamples() && !nonZero; ++s) nonZero = image.allIds()[s * f.ids.size() + k] != 0;
      EXPECT_TRUE(nonZero) << f.ids[k];
    }
  }
}

// Manifest entries and pixel ids below were printed by `oiiotool --dumpdata` and
// by a separate dump of Imf::IDManifest (hash values are MurmurHash3 of the text).
TEST(ReadDeep, IdManifestIsRead) {
  DEEPREF_REQUIRE_TESTDATA("openexr/src/test/bin/test_images/42.deep.exr");
  const DeepImage image42 = exr::readDeep(testdata("openexr/src/test/bin/test_images/42.deep.exr"));
  const auto& m42 = image42.idManifest();
  ASSERT_EQ(m42.count("modelid"), 1u);
  EXPECT_EQ(m42.at("modelid").size(), 6u);
  EXPECT_EQ(m42.at("modelid").at(3411631724u), "blob/big");
  EXPECT_EQ(m42.at("materialid").at(4179825792u), "magenta");
  EXPECT_TRUE(m42.at("particleid").empty());
  // Pixel (136, 4) of 42.deep.exr: materialid 4179825792 (magenta), modelid 3411631724 (blob/big).
  const auto px = image42.pixel(136, 4);
  ASSERT_EQ(px.count, 1u);
  EXPECT_EQ(px.ids[0], 4179825792u);
  EXPECT_EQ(px.ids[1], 3411631724u);
  EXPECT_EQ(px.ids[2], 27u);

  // 11.deep.exr: one group "id" with two components (model, material).
  const DeepImage image11 = exr::readDeep(testdata("openexr/src/test/bin/test_images/11.deep.exr"));
  EXPECT_EQ(image11.idManifest().at("id").at(1552124883u), "model=blob/medium, material=yellow");

  // 64.deep.exr: "id2" groups; model.id0 = low word, model.id1 = high word of
  // 6650017402852611196 (blob/big) = 1548327832 * 2^32 + 926028924, pixel (0, 0).
  const DeepImage image64 = exr::readDeep(testdata("openexr/src/test/bin/test_images/64.deep.exr"));
  EXPECT_EQ(image64.idManifest().at("model.id0").at(926028924u), "blob/big");
  EXPECT_EQ(image64.idManifest().at("model.id1").at(1548327832u), "blob/big");
  const auto p0 = image64.pixel(0, 0);
  ASSERT_EQ(p0.count, 1u);
  EXPECT_EQ(p0.ids[2], 926028924u);   // idChannels: material.id0, material.id1, model.id0, model.id1, particleid
  EXPECT_EQ(p0.ids[3], 1548327832u);
  EXPECT_EQ(p0.ids[4], 50u);
}

TEST(ReadDeep, OpenImageIoEdgeCases) {
  DEEPREF_REQUIRE_TESTDATA("OpenImageIO/testsuite/iinfo/src/tinydeep.exr");
  const DeepImage tiny = exr::readDeep(testdata("OpenImageIO/testsuite/iinfo/src/tinydeep.exr"));
  EXPECT_EQ(tiny.dataWindow(), Box2i::fromSize(4, 4));
  EXPECT_EQ(tiny.totalSamples(), 1u);
  const DeepImage none = exr::readDeep(testdata("OpenImageIO/testsuite/oiiotool-deep/src/deep-nosamples.exr"));
  EXPECT_EQ(none.pixelCount(), 1u);
  EXPECT_EQ(none.totalSamples(), 0u);
  const DeepImage one = exr::readDeep(testdata("OpenImageIO/testsuite/oiiotool-deep/src/deep-onesample.exr"));
  EXPECT_EQ(one.pixelCount(), 1u);
  EXPECT_EQ(one.totalSamples(), 1u);
}

TEST(ReadDeep, DeepTiledFile) {
  DEEPREF_REQUIRE_TESTDATA("OpenImageIO/testsuite/oiiotool-deep/src/deepalpha.exr");
  exr::DeepFileInfo info;
  const DeepImage image = exr::readDeep(testdata("OpenImageIO/testsuite/oiiotool-deep/src/deepalpha.exr"), {}, &info);
  EXPECT_EQ(info.partType, "deeptile");
  EXPECT_EQ(info.tileWidth, 64);
  EXPECT_EQ(info.tileHeight, 64);
  EXPECT_EQ(info.lineOrder, "random_y");
  EXPECT_EQ(image.dataWindow(), Box2i::fromSize(160, 120));
  EXPECT_EQ(image.totalSamples(), 28846u);
  EXPECT_EQ(maxCount(image), 22u);
  EXPECT_EQ(channelNames(info), (std::vector<std::string>{"A", "Z"}));
  EXPECT_EQ(info.attributes.at("camerainfo"), "camera1");
  EXPECT_EQ(image.attributes().at("camerainfo"), "camera1");
  for (const DeepSample& s : image.allSamples()) {
    ASSERT_GE(s.a, 0.0f);
    ASSERT_LE(s.a, 1.0f);
  }
}

TEST(ReadDeepInfo, ReportsHeaderWithoutSamples) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/pattern.deep.exr");
  const exr::DeepFileInfo info = exr::readDeepInfo(testdata("opendcx/pattern.deep.exr"));
  EXPECT_EQ(info.partCount, 1);
  EXPECT_EQ(info.partIndex, 0);
  EXPECT_EQ(info.dataWindow, Box2i::fromSize(8, 1));
  EXPECT_EQ(info.lineOrder, "decreasing_y");
  EXPECT_EQ(info.compression, "zips");
  EXPECT_EQ(info.deepImageState, "");
  EXPECT_EQ(info.maskChannels, "deepabuf.sp1/sp2");
  EXPECT_EQ(info.flagsChannel, "deepmeta.flags");
  EXPECT_EQ(channelNames(info), (std::vector<std::string>{"A", "B", "G", "R", "Z", "ZBack", "deepabuf.sp1",
                                                          "deepabuf.sp2", "deepmeta.flags"}));
  EXPECT_EQ(info.attributes.at("version"), "1");
  EXPECT_EQ(info.attributes.at("dataWindow"), "(0 0) - (7 0)");
}

TEST(ReadDeep, SyntheticTrickyFile) {
  DEEPREF_REQUIRE_TESTDATA("synthetic/tricky_5x1.exr");
  const DeepImage image = exr::readDeep(testdata("synthetic/tricky_5x1.exr"));
  EXPECT_EQ(image.dataWindow(), Box2i::fromSize(5, 1));
  // Pixel 0 holds two point samples stored out of order; pixels 1..4 two volumes or mixes.
  for (int x = 0; x < 5; ++x) EXPECT_EQ(image.sampleCount(x, 0), 2u) << x;
  const auto p0 = image.pixel(0, 0);
  EXPECT_GT(p0.samples[0].z, p0.samples[1].z);
  EXPECT_TRUE(p0.samples[0].isPoint());
  EXPECT_FALSE(image.pixel(1, 0).samples[0].isPoint());
}

TEST(ReadDeep, SamplesDoNotDependOnOpenExrThreads) {
  // readDeep decodes a whole file's chunks on OpenEXR's thread pool; DeepRowReader decodes on
  // the calling thread. Every sample of Leaves (291861 points) must come out bit for bit alike.
  DEEPREF_REQUIRE_TESTDATA("openexr-images/v2/LowResLeftView/Leaves.exr");
  const std::string path = testdata("openexr-images/v2/LowResLeftView/Leaves.exr");
  const DeepImage whole = exr::readDeep(path);
  exr::DeepRowReader rows(path);
  const Box2i& w = whole.dataWindow();
  ASSERT_EQ(rows.info().dataWindow, w);
  size_t compared = 0;
  for (int y0 = w.minY; y0 <= w.maxY; y0 += 100) {
    const int y1 = std::min(w.maxY, y0 + 99);
    const DeepImage band = rows.readRows(y0, y1);
    for (int y = y0; y <= y1; ++y) {
      for (int x = w.minX; x <= w.maxX; ++x) {
        const auto a = whole.pixel(x, y), b = band.pixel(x, y);
        ASSERT_EQ(a.count, b.count) << "pixel " << x << "," << y;
        for (size_t i = 0; i < a.count; ++i, ++compared)
          ASSERT_TRUE(deepref::testing::sameSampleBits(a.samples[i], b.samples[i])) << "pixel " << x << "," << y;
      }
    }
  }
  EXPECT_EQ(compared, whole.totalSamples());
  EXPECT_EQ(compared, size_t{291861});
}

}  // namespace
