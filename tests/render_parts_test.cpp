// The render job's parts and frames (renderer/render_job.h, docs/farm.md):
// --crop and --tile into RenderOptions::region (rows floor(I*H/N) as the docs
// say), --frames parsing and the frame patterns of output names, the frame's
// shutter (frame / fps seconds later), and the fingerprint: FNV-1a 64 against
// the published test vectors, the same for every part and thread count,
// different for another seed, another frame or another scene byte.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "renderer/render_job.h"
#include "tests/test_support.h"

namespace {

using namespace deepref::renderer;

std::string dataScene(const std::string& name) {
  return std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/" + name;
}

RenderJob job(const RenderOverrides& o, std::optional<int> frame = std::nullopt) {
  return prepareRenderJob(dataScene("camera_nodes.gltf"), o, frame);
}

TEST(RenderParts, CropIsHalfOpenAndTilesAreRowBands) {
  RenderOverrides o;
  o.resolution = Resolution{10, 7};
  o.crop = parseCrop("2,1,5,7");
  const deepref::deep::Box2i c = job(o).options.region;
  EXPECT_EQ(c.minX, 2); EXPECT_EQ(c.minY, 1); EXPECT_EQ(c.maxX, 4); EXPECT_EQ(c.maxY, 6);
  o.crop.reset();
  const int firstRows[] = {0, 2, 4, 7};  // floor(i * 7 / 3)
  for (int i = 0; i < 3; ++i) {
    o.tile = TileChoice{i, 3};
    const deepref::deep::Box2i t = job(o).options.region;
    EXPECT_EQ(t.minX, 0); EXPECT_EQ(t.maxX, 9);
    EXPECT_EQ(t.minY, firstRows[i]); EXPECT_EQ(t.maxY, firstRows[i + 1] - 1);
  }
  EXPECT_TRUE(job(RenderOverrides{}).options.region.isEmpty());
}

TEST(RenderParts, RefusesPartsOutsideTheImageOrMalformed) {
  RenderOverrides o;
  o.resolution = Resolution{10, 7};
  o.crop = PixelCrop{0, 0, 11, 7};
  EXPECT_THROW(job(o), BadOverride);
  o.tile = TileChoice{0, 2};
  o.crop = PixelCrop{0, 0, 2, 2};
  EXPECT_THROW(job(o), BadOverride);  // both
  o.crop.reset();
  o.tile = TileChoice{0, 8};
  EXPECT_THROW(job(o), BadOverride);  // more tiles than rows
  for (const char* bad : {"1,1,1,2", "0,0,4", "-1,0,2,2", "0,0,2,2,", "a,b,c,d"}) EXPECT_THROW(parseCrop(bad), BadOverride) << bad;
  for (const char* bad : {"2/2", "0/0", "-1/3", "1", "1/2/3"}) EXPECT_THROW(parseTile(bad), BadOverride) << bad;
}

TEST(RenderParts, FramesAndPatterns) {
  const FrameRange r = parseFrames("3-9:3");
  EXPECT_EQ(frameNumbers(r), (std::vector<int>{3, 6, 9}));
  EXPECT_EQ(frameNumbers(parseFrames("7")), (std::vector<int>{7}));
  EXPECT_EQ(frameNumbers(parseFrames("-2--1")), (std::vector<int>{-2, -1}));
  for (const char* bad : {"5-3", "1-2:0", "", "1-", "a-b"}) EXPECT_THROW(parseFrames(bad), BadOverride) << bad;
  std::string out;
  ASSERT_TRUE(substituteFrame("shot.####.exr", 42, out));
  EXPECT_EQ(out, "shot.0042.exr");
  ASSERT_TRUE(substituteFrame("shot.%04d.exr", 7, out));
  EXPECT_EQ(out, "shot.0007.exr");
  ASSERT_TRUE(substituteFrame("f%d.exr", 12, out));
  EXPECT_EQ(out, "f12.exr");
  ASSERT_TRUE(substituteFrame("a#b.exr", 123, out));
  EXPECT_EQ(out, "a123b.exr");
  EXPECT_FALSE(substituteFrame("plain.exr", 1, out));
  EXPECT_FALSE(substituteFrame("100%.exr", 1, out));
}

TEST(RenderParts, FrameMovesTheShutterAndNamesTheOutputs) {
  RenderOverrides o;
  o.shutter = ShutterInterval{0.0f, 0.5f};
  o.fps = 25.0;
  o.deepPath = "out.####.exr";
  const RenderJob j = job(o, 50);
  EXPECT_FLOAT_EQ(j.options.shutter.x, 2.0f);
  EXPECT_FLOAT_EQ(j.options.shutter.y, 2.5f);
  EXPECT_EQ(j.deepPath, "out.0050.exr");
  EXPECT_EQ(j.beautyPath, "out.0050.beauty.exr");
  EXPECT_EQ(j.reportPath, "out.0050.report.json");
  const RenderJob still = job(o);
  EXPECT_FLOAT_EQ(still.options.shutter.y, 0.5f);  // without a frame, nothing moves
  EXPECT_EQ(still.deepPath, "out.####.exr");
  o.deepPath = "out.exr";
  EXPECT_THROW(job(o, 1), BadOverride);
}

TEST(RenderParts, Fnv1a64MatchesPublishedVectors) {
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ull);
  // In pieces, continuing from the hash so far: "foo" then "bar" is "foobar".
  EXPECT_EQ(fnv1a64("bar", 3, fnv1a64("foo")), 0x85944171f73967e8ull);
}

// The fingerprint reads an input file in 1 MB pieces: a file of 2.5 MB (two piece
// boundaries and a partial last piece) gets the line of its bytes hashed whole.
TEST(RenderParts, FingerprintFileLineHashesAFileLargerThanOnePiece) {
  const std::string dir = deepref::testing::scratchDir("RenderParts.FingerprintLarge");
  std::string bytes(2621440 + 7, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 13);
  deepref::testing::writeFileText(dir + "/big.bin", bytes);
  char expected[64];
  std::snprintf(expected, sizeof expected, "file %zu %016llx\n", bytes.size(),
                static_cast<unsigned long long>(fnv1a64(bytes)));
  const std::string text = renderFingerprintText(job(RenderOverrides{}), {dir + "/big.bin"});
  EXPECT_NE(text.find(expected), std::string::npos) << text;
}

TEST(RenderParts, FingerprintIsOneImagesAndChangesWithWhatShapesPixels) {
  RenderOverrides o;
  const std::string whole = job(o).fingerprint;
  EXPECT_EQ(whole.rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(whole.size(), 8u + 16u);
  RenderOverrides part = o;
  part.tile = TileChoice{1, 4};
  part.threads = 3;
  part.deepPath = "elsewhere.exr";
  EXPECT_EQ(job(part).fingerprint, whole);
  RenderOverrides seed = o;
  seed.seed = 1;
  EXPECT_NE(job(seed).fingerprint, whole);
  EXPECT_NE(job(o, 1).fingerprint, job(o, 2).fingerprint);
  // One byte more in a copy of the scene file (trailing whitespace: the same scene).
  const std::string dir = deepref::testing::scratchDir("RenderParts.Fingerprint");
  std::ifstream in(dataScene("camera_nodes.gltf"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir + "/a.gltf", std::ios::binary) << bytes;
  std::ofstream(dir + "/b.gltf", std::ios::binary) << bytes << " ";
  EXPECT_EQ(prepareRenderJob(dir + "/a.gltf", o).fingerprint, whole);
  EXPECT_NE(prepareRenderJob(dir + "/b.gltf", o).fingerprint, whole);
}

}  // namespace
