// Deep tiled reading with an offset data window and partial edge tiles, and a
// deterministic mutation sweep: bytes of a valid scanline file and of a valid
// tiled file are corrupted a few at a time; every mutant must either read or
// throw deepref::Error (a crash or another exception type fails the test).
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepTiledOutputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfTileDescription.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

using deepref::Error;
using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
namespace exr = deepref::deep::exr;
using deepref::testing::scratchDir;

// The tiled file's content, as formulas of the pixel (x, y) and sample index s.
const Box2i kTiledWindow{3, 5, 22, 16};  // 20x12, tiles 8x8: 3x2 tiles, partial at the right and bottom
unsigned tiledCount(int x, int y) { return static_cast<unsigned>((x + 2 * y) % 4); }
float tiledZ(int x, int y, unsigned s) { return float(x) + 0.5f * float(y) + float(s); }
uint32_t tiledLow(int x, int y, unsigned s) { return 0x80000000u >> ((x + y + s) % 32); }
uint32_t tiledHigh(int x, int y, unsigned s) { return 0xFFFFFFFFu - static_cast<uint32_t>(x * 64 + y + s); }

/// Writes the tiled file with OpenEXR directly (our writer only writes scanlines).
void writeTiled(const std::string& path) {
  const int w = kTiledWindow.width(), h = kTiledWindow.height();
  Imf::Header header(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(31, 31)),
                     Imath::Box2i(Imath::V2i(kTiledWindow.minX, kTiledWindow.minY),
                                  Imath::V2i(kTiledWindow.maxX, kTiledWindow.maxY)));
  header.setType(Imf::DEEPTILE);
  header.setTileDescription(Imf::TileDescription(8, 8, Imf::ONE_LEVEL));
  header.compression() = Imf::ZIPS_COMPRESSION;
  for (const char* n : {"A", "Z", "deepabuf.sp1", "deepabuf.sp2", "deepmeta.flags"})
    header.channels().insert(n, Imf::Channel(Imf::FLOAT));
  std::vector<unsigned> counts(size_t(w) * h);
  std::vector<std::vector<float>> values(5 * counts.size());
  std::vector<char*> pointers(5 * counts.size());
  for (int y = kTiledWindow.minY; y <= kTiledWindow.maxY; ++y)
    for (int x = kTiledWindow.minX; x <= kTiledWindow.maxX; ++x) {
      const size_t i = size_t(y - kTiledWindow.minY) * w + (x - kTiledWindow.minX);
      counts[i] = tiledCount(x, y);
      for (int c = 0; c < 5; ++c) {
        std::vector<float>& v = values[c * counts.size() + i];
        for (unsigned s = 0; s < counts[i]; ++s) {
          uint32_t bits = 0;
          float f = 0;
          if (c == 0) f = 0.25f;
          if (c == 1) f = tiledZ(x, y, s);
          if (c == 2) { bits = tiledLow(x, y, s); std::memcpy(&f, &bits, 4); }
          if (c == 3) { bits = tiledHigh(x, y, s); std::memcpy(&f, &bits, 4); }
          if (c == 4) f = 1.0f;
          v.push_back(f);
        }
        pointers[c * counts.size() + i] = reinterpret_cast<char*>(v.data());
      }
    }
  Imf::DeepFrameBuffer fb;
  const ptrdiff_t origin = ptrdiff_t(kTiledWindow.minY) * w + kTiledWindow.minX;
  fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data() - origin), 4, 4 * size_t(w)));
  const char* names[5] = {"A", "Z", "deepabuf.sp1", "deepabuf.sp2", "deepmeta.flags"};
  for (int c = 0; c < 5; ++c) {
    char** base = pointers.data() + c * counts.size() - origin;
    fb.insert(names[c], Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(base), sizeof(char*), sizeof(char*) * w, 4));
  }
  Imf::DeepTiledOutputFile file(path.c_str(), header, 0);
  file.setFrameBuffer(fb);
  file.writeTiles(0, file.numXTiles() - 1, 0, file.numYTiles() - 1);
}

TEST(ReadDeepTiled, OffsetWindowAndEdgeTilesReadExactly) {
  const std::string path = scratchDir("exr_tiled") + "/tiled.exr";
  writeTiled(path);
  exr::DeepFileInfo info;
  const DeepImage image = exr::readDeep(path, {}, &info);
  EXPECT_EQ(info.partType, "deeptile");
  EXPECT_EQ(info.tileWidth, 8);
  ASSERT_EQ(image.dataWindow(), kTiledWindow);
  EXPECT_EQ(image.displayWindow(), Box2i::fromSize(32, 32));
  for (int y = kTiledWindow.minY; y <= kTiledWindow.maxY; ++y)
    for (int x = kTiledWindow.minX; x <= kTiledWindow.maxX; ++x) {
      const auto px = image.pixel(x, y);
      ASSERT_EQ(px.count, tiledCount(x, y)) << x << "," << y;
      for (unsigned s = 0; s < px.count; ++s) {
        const DeepSample& d = px.samples[s];
        EXPECT_EQ(d.z, tiledZ(x, y, s));
        EXPECT_EQ(d.zBack, d.z);
        EXPECT_EQ(d.a, 0.25f);
        EXPECT_EQ(d.mask.lowWord(), tiledLow(x, y, s));
        EXPECT_EQ(d.mask.highWord(), tiledHigh(x, y, s));
        EXPECT_EQ(d.flags.bits(), 1u);
      }
    }
}

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Reads `count` mutants of `original` (1..4 bytes replaced, sometimes cut short);
/// returns how many were rejected. Any exception other than deepref::Error fails.
int sweep(const std::string& original, const std::string& dir, unsigned seed, int count) {
  std::mt19937 rng(seed);
  int rejected = 0;
  const std::string path = dir + "/mutant.exr";
  for (int i = 0; i < count; ++i) {
    std::string bytes = original;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % bytes.size();
      const unsigned kind = rng() % 3;
      bytes[at] = kind == 0 ? char(0xFF) : kind == 1 ? char(0) : char(rng() & 0xFF);
    }
    if (rng() % 8 == 0) bytes.resize(rng() % bytes.size());
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
    try {
      exr::readDeep(path);
    } catch (const Error&) {
      ++rejected;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "mutant " << i << " (seed " << seed << ") threw a non-deepref exception: " << e.what();
    }
  }
  return rejected;
}

TEST(ReadDeepBroken, MutatedScanlineFilesReadOrThrowError) {
  const std::string dir = scratchDir("exr_fuzz_scanline");
  std::vector<std::vector<DeepSample>> pixels(16 * 4);
  for (size_t i = 0; i < pixels.size(); ++i)
    for (size_t s = 0; s < i % 3; ++s) {
      DeepSample d;
      d.z = d.zBack = float(s + 1);
      d.a = 0.5f;
      d.mask = deepref::deep::SubpixelMask(0x0F0F0F0F0F0F0F0Full << s);
      pixels[i].push_back(d);
    }
  exr::writeDeep(dir + "/valid.exr", DeepImage::fromPixels(Box2i::fromSize(16, 4), pixels));
  const int rejected = sweep(readBytes(dir + "/valid.exr"), dir, 20261213u, 200);
  EXPECT_GT(rejected, 0);  // the sweep did reach the error paths
}

TEST(ReadDeepBroken, MutatedTiledFilesReadOrThrowError) {
  const std::string dir = scratchDir("exr_fuzz_tiled");
  writeTiled(dir + "/valid.exr");
  const int rejected = sweep(readBytes(dir + "/valid.exr"), dir, 7u, 200);
  EXPECT_GT(rejected, 0);
}

}  // namespace
