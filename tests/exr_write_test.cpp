// Writing deep and flat EXR files and reading them back: mask words bit for bit,
// HALF colour, the legacy (no mask) export, the streaming writer, header
// attributes, atomic output, and acceptance by independent tools (exrheader,
// oiiotool) when they are installed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

namespace fs = std::filesystem;
using deepref::Error;
using deepref::deep::Box2i;
using deepref::deep::ChannelLayout;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::FlatImage;
using deepref::deep::SampleFlags;
using deepref::deep::SubpixelMask;
namespace exr = deepref::deep::exr;
using deepref::testing::scratchDir;

uint32_t bitsOf(float f) { uint32_t u; std::memcpy(&u, &f, 4); return u; }
float floatOf(uint32_t u) { float f; std::memcpy(&f, &u, 4); return f; }

DeepSample sample(float z, float zBack, float a, float r, uint64_t mask, uint32_t flags) {
  DeepSample s;
  s.z = z; s.zBack = zBack; s.a = a; s.r = r; s.g = r * 0.5f; s.b = r * 0.25f;
  s.mask = SubpixelMask(mask);
  s.flags = SampleFlags(flags);
  return s;
}

/// A 3x2 image whose samples carry the awkward bit patterns of the contract:
/// mask words that read as a denormal, -0, NaN and a NaN with payload, and colours
/// that are denormal, -0 and NaN. One pixel is empty. One AOV, one id channel.
/// The data window starts at negative coordinates.
DeepImage awkwardImage() {
  std::vector<std::vector<DeepSample>> pixels(6);
  pixels[0] = {sample(1, 1, 1, 1, 0x0000000000000001ull, 1)};
  pixels[1] = {sample(1, 2, 0.5f, 0.5f, 0x0000000080000000ull, 0), sample(3, 3, 1, 1, 0xFFFFFFFFFFFFFFFFull, 3)};
  pixels[2] = {};
  pixels[3] = {sample(2, 2, 0.25f, 1e-40f, 0x7FC00001FFFFFFFFull, 32772)};
  pixels[4] = {sample(-0.0f, 5, 1, -0.0f, 0x800000007FC00001ull, 0xFF04)};
  pixels[5] = {sample(4, 4, 1, floatOf(0x7FC12345), 0x8000000000000000ull, 2), sample(5, 6, 0.1f, 0.1f, 0, 0)};
  ChannelLayout layout;
  layout.extraChannels = {"N.X"};
  layout.idChannels = {"objectid"};
  DeepImage image = DeepImage::fromPixels(Box2i{-2, -1, 0, 0}, Box2i::fromSize(16, 32), pixels, layout);
  for (size_t i = 0; i < image.totalSamples(); ++i) {
    image.allExtras()[i] = floatOf(0x00000003u + static_cast<uint32_t>(i));  // denormals
    image.allIds()[i] = 0xFFFFFFF0u + static_cast<uint32_t>(i);
  }
  image.idManifest()["objectid"] = {{0xFFFFFFF0u, "ground"}, {0xFFFFFFF1u, "tree/leaf"}};
  image.attributes()["deepref/scene"] = "awkward";
  return image;
}

void expectBitIdentical(const DeepImage& a, const DeepImage& b) {
  ASSERT_EQ(a.dataWindow(), b.dataWindow());
  ASSERT_EQ(a.displayWindow(), b.displayWindow());
  ASSERT_EQ(a.layout(), b.layout());
  ASSERT_EQ(a.sampleCounts(), b.sampleCounts());
  for (size_t i = 0; i < a.totalSamples(); ++i) {
    SCOPED_TRACE(i);
    const DeepSample &x = a.allSamples()[i], &y = b.allSamples()[i];
    EXPECT_EQ(bitsOf(x.z), bitsOf(y.z));
    EXPECT_EQ(bitsOf(x.zBack), bitsOf(y.zBack));
    EXPECT_EQ(bitsOf(x.r), bitsOf(y.r));
    EXPECT_EQ(bitsOf(x.g), bitsOf(y.g));
    EXPECT_EQ(bitsOf(x.b), bitsOf(y.b));
    EXPECT_EQ(bitsOf(x.a), bitsOf(y.a));
    EXPECT_EQ(x.mask.bits(), y.mask.bits()) << std::hex << x.mask.bits() << " vs " << y.mask.bits();
    EXPECT_EQ(x.flags.bits(), y.flags.bits());
  }
  ASSERT_EQ(a.allExtras().size(), b.allExtras().size());
  for (size_t i = 0; i < a.allExtras().size(); ++i) EXPECT_EQ(bitsOf(a.allExtras()[i]), bitsOf(b.allExtras()[i]));
  EXPECT_EQ(a.allIds(), b.allIds());
}

std::string fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Names of every entry in `dir` (to prove no temporary file stayed behind).
std::vector<std::string> listDir(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

TEST(WriteDeep, RoundTripIsBitForBit) {
  const std::string dir = scratchDir("exr_write_roundtrip");
  const DeepImage image = awkwardImage();
  for (exr::Compression c : {exr::Compression::kZips, exr::Compression::kRle, exr::Compression::kNone}) {
    exr::WriteOptions options;
    options.compression = c;
    const std::string path = dir + "/awkward.deep.exr";
    exr::writeDeep(path, image, options);
    exr::DeepFileInfo info;
    const DeepImage back = exr::readDeep(path, {}, &info);
    expectBitIdentical(image, back);
    EXPECT_EQ(back.idManifest(), image.idManifest());
    EXPECT_EQ(back.attributes().at("deepref/scene"), "awkward");
    EXPECT_EQ(info.compression, c == exr::Compression::kZips ? "zips" : c == exr::Compression::kRle ? "rle" : "none");
    EXPECT_EQ(info.lineOrder, "increasing_y");
    EXPECT_EQ(info.partType, "deepscanline");
    EXPECT_EQ(info.maskChannels, "deepabuf.sp1/sp2");
    for (const auto& ch : info.channels) {
      EXPECT_EQ(ch.type, ch.name == "objectid" ? exr::PixelType::kUint : exr::PixelType::kFloat) << ch.name;
    }
  }
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"awkward.deep.exr"});
}

TEST(WriteDeep, RefusesZipCompressionAndLeavesNothing) {
  // ZIP (16-scanline blocks) is for flat files; OpenEXR's deep files allow none, rle and zips.
  const std::string dir = scratchDir("exr_write_zip");
  exr::WriteOptions options;
  options.compression = exr::Compression::kZip;
  try {
    exr::writeDeep(dir + "/zip.deep.exr", awkwardImage(), options);
    FAIL() << "no error for a deep file with zip compression";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("zip.deep.exr"), std::string::npos) << what;
    EXPECT_NE(what.find("zip compression"), std::string::npos) << what;
  }
  EXPECT_TRUE(listDir(dir).empty());
}

TEST(WriteDeep, RealFileWithIdsAndManifestRoundTrips) {
  DEEPREF_REQUIRE_TESTDATA("openexr/src/test/bin/test_images/11.deep.exr");
  // HALF colour and Z widen exactly to FLOAT, so a re-write must read back identical.
  const DeepImage original = exr::readDeep(deepref::testing::testdata("openexr/src/test/bin/test_images/11.deep.exr"));
  const std::string path = scratchDir("exr_write_ids") + "/11.deep.exr";
  exr::writeDeep(path, original);
  const DeepImage back = exr::readDeep(path);
  expectBitIdentical(original, back);
  EXPECT_EQ(back.idManifest(), original.idManifest());
  EXPECT_TRUE(back.tidy());
}

TEST(WriteDeep, HalfColorKeepsAlphaDepthAndMasksFloat) {
  const std::string path = scratchDir("exr_write_half") + "/half.deep.exr";
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{sample(1, 1, 0.1f, 0.1f, 0x7FC00001FFFFFFFFull, 1)}});
  exr::WriteOptions options;
  options.halfColor = true;
  exr::writeDeep(path, image, options);
  exr::DeepFileInfo info;
  const DeepImage back = exr::readDeep(path, {}, &info);
  for (const auto& ch : info.channels) {
    const bool colour = ch.name == "R" || ch.name == "G" || ch.name == "B";
    EXPECT_EQ(ch.type, colour ? exr::PixelType::kHalf : exr::PixelType::kFloat) << ch.name;
  }
  const DeepSample& s = back.allSamples()[0];
  // 0.1 rounds to HALF 0x2E66 = 1638/16384 = 0.0999755859375; 0.05 to 0x2A66 = 0.04998779296875.
  EXPECT_EQ(s.r, 0.0999755859375f);
  EXPECT_EQ(s.g, 0.04998779296875f);
  EXPECT_EQ(s.a, 0.1f);  // alpha stays FLOAT
  EXPECT_EQ(s.mask.bits(), 0x7FC00001FFFFFFFFull);
}

TEST(WriteDeep, LegacyExportHasNoMaskOrFlagChannels) {
  const std::string path = scratchDir("exr_write_legacy") + "/legacy.deep.exr";
  const DeepImage image = awkwardImage();
  exr::WriteOptions options;
  options.writeMaskAndFlags = false;
  exr::writeDeep(path, image, options);
  exr::DeepFileInfo info;
  const DeepImage back = exr::readDeep(path, {}, &info);
  std::vector<std::string> names;
  for (const auto& ch : info.channels) names.push_back(ch.name);
  // OpenEXR stores channels sorted by name.
  EXPECT_EQ(names, (std::vector<std::string>{"A", "B", "G", "N.X", "R", "Z", "ZBack", "objectid"}));
  EXPECT_EQ(info.maskChannels, "");
  EXPECT_EQ(info.flagsChannel, "");
  for (const DeepSample& s : back.allSamples()) {
    EXPECT_TRUE(s.mask.isEmpty());
    EXPECT_EQ(s.flags.bits(), 0u);
  }
  EXPECT_EQ(back.allSamples()[0].z, 1.0f);
}

TEST(WriteDeep, WithoutZBackReadsZBackAsZ) {
  const std::string path = scratchDir("exr_write_nozback") + "/nozback.deep.exr";
  exr::WriteOptions options;
  options.writeZBack = false;
  exr::writeDeep(path, awkwardImage(), options);
  const DeepImage back = exr::readDeep(path);
  for (const DeepSample& s : back.allSamples()) EXPECT_EQ(bitsOf(s.zBack), bitsOf(s.z));
}

TEST(WriteDeep, TidyFlagControlsDeepImageState) {
  const std::string dir = scratchDir("exr_write_tidy");
  DeepImage image = awkwardImage();
  exr::writeDeep(dir + "/messy.exr", image);
  image.setTidy(true);
  exr::writeDeep(dir + "/tidy.exr", image);
  const exr::DeepFileInfo messy = exr::readDeepInfo(dir + "/messy.exr");
  const exr::DeepFileInfo tidy = exr::readDeepInfo(dir + "/tidy.exr");
  EXPECT_EQ(messy.deepImageState, "");
  EXPECT_EQ(messy.attributes.count("deepImageState"), 0u);
  EXPECT_EQ(tidy.deepImageState, "tidy");
  EXPECT_TRUE(exr::readDeep(dir + "/tidy.exr").tidy());
  EXPECT_FALSE(exr::readDeep(dir + "/messy.exr").tidy());
}

TEST(WriteDeep, HeaderCarriesVersionAndOptionAttributes) {
  const std::string path = scratchDir("exr_write_attrs") + "/attrs.exr";
  exr::WriteOptions options;
  options.attributes["deepref/settings"] = "spp=64 seed=7";
  exr::writeDeep(path, awkwardImage(), options);
  const exr::DeepFileInfo info = exr::readDeepInfo(path);
  EXPECT_EQ(info.attributes.at("deepref/settings"), "spp=64 seed=7");
  EXPECT_FALSE(info.attributes.at("deepref/version").empty());
  EXPECT_EQ(info.attributes.count("idManifest"), 1u);
  options.attributes = {{"dataWindow", "x"}};
  EXPECT_THROW(exr::writeDeep(path + ".bad", awkwardImage(), options), Error);
  EXPECT_FALSE(fs::exists(path + ".bad"));
}

DeepImage rowsOf(const DeepImage& image, int y0, int y1) {
  std::vector<std::vector<DeepSample>> pixels;
  const Box2i& dw = image.dataWindow();
  for (int y = y0; y <= y1; ++y)
    for (int x = dw.minX; x <= dw.maxX; ++x) {
      const auto p = image.pixel(x, y);
      pixels.emplace_back(p.samples, p.samples + p.count);
    }
  return DeepImage::fromPixels(Box2i{dw.minX, y0, dw.maxX, y1}, image.displayWindow(), pixels, image.layout());
}

DeepImage bandedImage() {
  // 4x5, pixel (x, y) holds (x + y) % 3 samples at depths y + 1, y + 2, ...
  std::vector<std::vector<DeepSample>> pixels;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 4; ++x) {
      std::vector<DeepSample> px;
      for (int s = 0; s < (x + y) % 3; ++s)
        px.push_back(sample(float(y + 1 + s), float(y + 1 + s), 0.5f, 0.25f * float(x), uint64_t{1} << (x + 8 * s), 1));
      pixels.push_back(px);
    }
  return DeepImage::fromPixels(Box2i::fromSize(4, 5), pixels);
}

TEST(DeepScanlineWriter, ThreeBandsEqualOneWrite) {
  const std::string dir = scratchDir("exr_stream");
  const DeepImage image = bandedImage();
  exr::writeDeep(dir + "/whole.exr", image);
  {
    exr::DeepScanlineWriter writer(dir + "/banded.exr", image.dataWindow(), image.displayWindow(), image.layout());
    writer.writeRows(rowsOf(image, 0, 1));
    EXPECT_FALSE(fs::exists(dir + "/banded.exr"));  // nothing at the final path before finish()
    writer.writeRows(rowsOf(image, 2, 2));
    writer.writeRows(rowsOf(image, 3, 4));
    writer.finish();
  }
  expectBitIdentical(exr::readDeep(dir + "/banded.exr"), image);
  // Same header, same per-scanline chunks: the two files are byte-identical.
  EXPECT_EQ(fileBytes(dir + "/banded.exr"), fileBytes(dir + "/whole.exr"));
}

TEST(DeepScanlineWriter, RejectsOutOfOrderBandsAndLeavesNothing) {
  const std::string dir = scratchDir("exr_stream_bad");
  const DeepImage image = bandedImage();
  {
    exr::DeepScanlineWriter writer(dir + "/out.exr", image.dataWindow(), image.displayWindow(), image.layout());
    EXPECT_THROW(writer.writeRows(rowsOf(image, 1, 2)), Error);  // skips row 0
    writer.writeRows(rowsOf(image, 0, 2));
    EXPECT_THROW(writer.finish(), Error);  // rows 3..4 missing
  }
  EXPECT_TRUE(listDir(dir).empty());
  {
    exr::DeepScanlineWriter writer(dir + "/out.exr", image.dataWindow(), image.displayWindow(), image.layout());
    writer.writeRows(rowsOf(image, 0, 1));
  }  // abandoned
  EXPECT_TRUE(listDir(dir).empty());
}

TEST(WriteDeep, UnwritablePathsThrowAndLeaveNothing) {
  const std::string dir = scratchDir("exr_write_unwritable");
  const DeepImage image = awkwardImage();
  try {
    exr::writeDeep(dir + "/missing/out.exr", image);
    FAIL() << "no error for a missing folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/missing/out.exr"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/plainfile") << "x";
  EXPECT_THROW(exr::writeDeep(dir + "/plainfile/out.exr", image), Error);
  EXPECT_THROW(exr::writeDeep(dir, image), Error);  // a folder
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"plainfile"});
}

TEST(WriteDeep, RejectsClashingChannelNamesAndEmptyImages) {
  const std::string dir = scratchDir("exr_write_clash");
  ChannelLayout layout;
  layout.extraChannels = {"Z"};
  const DeepImage clash = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{}}, layout);
  EXPECT_THROW(exr::writeDeep(dir + "/clash.exr", clash), Error);
  EXPECT_THROW(exr::writeDeep(dir + "/empty.exr", DeepImage()), Error);
  DeepImage unknownManifest = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{}});
  unknownManifest.idManifest()["nosuch"] = {{1u, "x"}};
  EXPECT_THROW(exr::writeDeep(dir + "/manifest.exr", unknownManifest), Error);
  EXPECT_TRUE(listDir(dir).empty());
}

TEST(WriteDeep, IndependentToolsAcceptOurFiles) {
  const std::string dir = scratchDir("exr_write_tools");
  // One opaque red point sample per pixel, full mask: any flattener gives R = 1, A = 1.
  std::vector<std::vector<DeepSample>> pixels(4, {sample(1, 1, 1, 1, ~uint64_t{0}, 1)});
  const DeepImage image = DeepImage::fromPixels(Box2i::fromSize(2, 2), pixels);
  const std::string path = dir + "/red.deep.exr";
  exr::writeDeep(path, image);
  bool ranAny = false;
  if (deepref::testing::haveProgram("exrheader")) {
    ranAny = true;
    const auto r = deepref::testing::runCommand("exrheader '" + path + "'");
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("deepabuf.sp1, 32-bit floating-point"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("deepscanline"), std::string::npos) << r.output;
  }
  if (deepref::testing::haveProgram("oiiotool")) {
    ranAny = true;
    const auto info = deepref::testing::runCommand("oiiotool --info -v '" + path + "'");
    EXPECT_EQ(info.exitCode, 0) << info.output;
    EXPECT_NE(info.output.find("deep"), std::string::npos) << info.output;
    const std::string flatPath = dir + "/red.flat.exr";
    const auto flat = deepref::testing::runCommand("oiiotool '" + path + "' --flatten -o '" + flatPath + "'");
    ASSERT_EQ(flat.exitCode, 0) << flat.output;
    const FlatImage f = exr::readFlat(flatPath);
    ASSERT_GE(f.channelIndex("R"), 0);
    EXPECT_FLOAT_EQ(f.at(1, 1, f.channelIndex("R")), 1.0f);
    EXPECT_FLOAT_EQ(f.at(1, 1, f.channelIndex("G")), 0.5f);
    EXPECT_FLOAT_EQ(f.at(1, 1, f.channelIndex("A")), 1.0f);
  }
  if (!ranAny) GTEST_SKIP() << "neither exrheader nor oiiotool is installed";
}

/// The "Pixel (x, y): ..." lines of `oiiotool --dumpdata`, without the header line.
std::vector<std::string> dumpedPixels(const std::string& path) {
  const auto r = deepref::testing::runCommand("oiiotool --dumpdata '" + path + "'");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < r.output.size()) {
    size_t end = r.output.find('\n', start);
    if (end == std::string::npos) end = r.output.size();
    const std::string line = r.output.substr(start, end - start);
    if (line.find("Pixel (") != std::string::npos) lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

TEST(WriteDeep, OiiotoolDecodesOurMaskWordsAsOpenDcxOnes) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/pattern.deep.exr");
  if (!deepref::testing::haveProgram("oiiotool")) GTEST_SKIP() << "oiiotool is not installed";
  // Re-write OpenDCX's mask-pattern file with our writer; an independent decoder
  // must then print the same values (mask words as 1e-45, -0, -nan, ...) for both.
  const std::string path = scratchDir("exr_write_pattern") + "/pattern.deep.exr";
  exr::WriteOptions options;
  options.halfColor = true;
  exr::writeDeep(path, exr::readDeep(deepref::testing::testdata("opendcx/pattern.deep.exr")), options);
  const std::vector<std::string> theirs = dumpedPixels(deepref::testing::testdata("opendcx/pattern.deep.exr"));
  const std::vector<std::string> ours = dumpedPixels(path);
  ASSERT_EQ(theirs.size(), 8u);
  EXPECT_EQ(ours, theirs);
  EXPECT_NE(ours[4].find("deepabuf.sp1=-nan"), std::string::npos) << ours[4];
}

TEST(WriteFlat, RoundTripWithOffsetWindow) {
  const std::string path = scratchDir("exr_flat") + "/flat.exr";
  FlatImage image(Box2i{3, 4, 5, 5}, Box2i::fromSize(8, 8), {"R", "G", "B", "A", "Z", "N.X"});
  for (size_t i = 0; i < image.data.size(); ++i) image.data[i] = floatOf(0x3F800000u + static_cast<uint32_t>(i * 977));
  image.data[1] = -0.0f;
  image.data[2] = std::numeric_limits<float>::infinity();
  exr::writeFlat(path, image, exr::Compression::kZips);
  const FlatImage back = exr::readFlat(path);
  EXPECT_EQ(back.dataWindow, image.dataWindow);
  EXPECT_EQ(back.displayWindow, image.displayWindow);
  ASSERT_EQ(back.channelCount(), image.channelCount());
  for (const std::string& name : image.channels) {
    const int a = image.channelIndex(name), b = back.channelIndex(name);
    ASSERT_GE(b, 0) << name;
    for (int y = 4; y <= 5; ++y)
      for (int x = 3; x <= 5; ++x) EXPECT_EQ(bitsOf(back.at(x, y, b)), bitsOf(image.at(x, y, a))) << name;
  }
  // A deep file is not a flat one.
  const std::string deepPath = scratchDir("exr_flat_deep") + "/deep.exr";
  exr::writeDeep(deepPath, awkwardImage());
  EXPECT_THROW(exr::readFlat(deepPath), Error);
}

}  // namespace
