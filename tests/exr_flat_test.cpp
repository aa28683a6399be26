// Flat EXR I/O: a real HALF file from the shared test data (values printed by
// `oiiotool --dumpdata`), a tiled file with HALF and UINT channels written with
// OpenEXR directly, and the errors of readFlat and writeFlat.
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/ImfTiledOutputFile.h>
#include <Imath/half.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

using deepref::Error;
using deepref::deep::Box2i;
using deepref::deep::FlatImage;
namespace exr = deepref::deep::exr;
using deepref::testing::scratchDir;
using deepref::testing::testdata;

TEST(ReadFlat, WetaCompositeHalfRgba) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/v2/LowResLeftView/composited.exr");
  const FlatImage image = exr::readFlat(testdata("openexr-images/v2/LowResLeftView/composited.exr"));
  EXPECT_EQ(image.dataWindow, (Box2i{1, 1, 1022, 574}));
  EXPECT_EQ(image.displayWindow, Box2i::fromSize(1024, 576));
  EXPECT_EQ(image.channels, (std::vector<std::string>{"A", "B", "G", "R"}));
  // oiiotool --dumpdata: pixel (500, 300) = 0.302978516 0.513183594 0.235229492 1 (R G B A).
  EXPECT_NEAR(image.at(500, 300, image.channelIndex("R")), 0.302978516, 1e-9);
  EXPECT_NEAR(image.at(500, 300, image.channelIndex("G")), 0.513183594, 1e-9);
  EXPECT_NEAR(image.at(500, 300, image.channelIndex("B")), 0.235229492, 1e-9);
  EXPECT_EQ(image.at(500, 300, image.channelIndex("A")), 1.0f);
  // Pixel (1, 1) = 0.021652222 0.051086426 0.019699097 1.
  EXPECT_NEAR(image.at(1, 1, image.channelIndex("R")), 0.021652222, 1e-9);
}

TEST(ReadFlat, TiledFileWithHalfAndUintChannels) {
  const std::string path = scratchDir("exr_flat_tiled") + "/tiled.exr";
  const Imath::Box2i dw(Imath::V2i(2, 3), Imath::V2i(11, 7));  // 10x5, tiles 4x4
  Imf::Header header(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(15, 15)), dw);
  header.setTileDescription(Imf::TileDescription(4, 4, Imf::ONE_LEVEL));
  header.channels().insert("Y", Imf::Channel(Imf::HALF));
  header.channels().insert("id", Imf::Channel(Imf::UINT));
  const int w = 10, h = 5;
  std::vector<half> y(size_t(w) * h);
  std::vector<unsigned> id(size_t(w) * h);
  for (int i = 0; i < w * h; ++i) {
    y[i] = half(0.1f * float(i % 7));
    id[i] = 4000000000u - unsigned(i) * 256u;  // exactly representable as float (24-bit mantissa, x 256)
  }
  {
    Imf::TiledOutputFile file(path.c_str(), header, 0);
    Imf::FrameBuffer fb;
    const ptrdiff_t origin = ptrdiff_t(dw.min.y) * w + dw.min.x;
    fb.insert("Y", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(y.data() - origin), sizeof(half), sizeof(half) * w));
    fb.insert("id", Imf::Slice(Imf::UINT, reinterpret_cast<char*>(id.data() - origin), 4, 4 * size_t(w)));
    file.setFrameBuffer(fb);
    file.writeTiles(0, file.numXTiles() - 1, 0, file.numYTiles() - 1);
  }
  const FlatImage image = exr::readFlat(path);
  ASSERT_EQ(image.dataWindow, (Box2i{2, 3, 11, 7}));
  ASSERT_EQ(image.channels, (std::vector<std::string>{"Y", "id"}));
  for (int yy = 3; yy <= 7; ++yy)
    for (int xx = 2; xx <= 11; ++xx) {
      const int i = (yy - 3) * w + (xx - 2);
      EXPECT_EQ(image.at(xx, yy, 0), float(y[i]));
      EXPECT_EQ(image.at(xx, yy, 1), float(id[i]));
    }
  EXPECT_EQ(image.at(2, 3, 1), 4000000000.0f);
  EXPECT_EQ(image.at(3, 3, 0), 0.0999755859375f);  // half(0.1) = 0x2E66
}

TEST(ReadFlat, SubsampledChannelsAreRefused) {
  const std::string path = scratchDir("exr_flat_subsampled") + "/sub.exr";
  Imf::Header header(4, 4);
  header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
  header.channels().insert("RY", Imf::Channel(Imf::FLOAT, 2, 2));
  {
    std::vector<float> full(16, 0.5f), sub(4, 0.25f);
    Imf::OutputFile file(path.c_str(), header, 0);
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(full.data()), 4, 16));
    fb.insert("RY", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(sub.data()), 4, 8, 2, 2));
    file.setFrameBuffer(fb);
    file.writePixels(4);
  }
  try {
    exr::readFlat(path);
    FAIL() << "no error for a subsampled channel";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("RY"), std::string::npos) << e.what();
  }
}

TEST(WriteFlat, RejectsInconsistentImagesAndLeavesNothing) {
  const std::string dir = scratchDir("exr_flat_bad");
  FlatImage image(Box2i::fromSize(2, 2), Box2i::fromSize(2, 2), {"R", "R"});
  EXPECT_THROW(exr::writeFlat(dir + "/dup.exr", image), Error);
  FlatImage wrongSize(Box2i::fromSize(2, 2), Box2i::fromSize(2, 2), {"R"});
  wrongSize.data.pop_back();
  EXPECT_THROW(exr::writeFlat(dir + "/size.exr", wrongSize), Error);
  EXPECT_THROW(exr::writeFlat(dir + "/empty.exr", FlatImage()), Error);
  FlatImage ok(Box2i::fromSize(2, 2), Box2i::fromSize(2, 2), {"R"});
  EXPECT_THROW(exr::writeFlat(dir + "/missing/ok.exr", ok), Error);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  exr::writeFlat(dir + "/ok.exr", ok, exr::Compression::kNone);
  EXPECT_EQ(exr::readFlat(dir + "/ok.exr").channels, std::vector<std::string>{"R"});
}

std::string fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(WriteFlat, BytesDoNotDependOnOpenExrThreads) {
  // writeFlat encodes on OpenEXR's thread pool; the same header written by OpenEXR with no
  // worker threads and with four must give the same bytes (zips and zip chunks, written in order).
  const std::string dir = scratchDir("exr_flat_threads");
  FlatImage image(Box2i{-3, 2, 97, 70}, Box2i::fromSize(100, 80), {"R", "G", "B", "A", "Z"});
  for (size_t i = 0; i < image.data.size(); ++i)
    image.data[i] = i % 5 == 4 && i % 3 == 0 ? INFINITY : std::sin(0.001f * static_cast<float>(i)) * 0.5f;
  const std::pair<exr::Compression, Imf::Compression> kinds[] = {{exr::Compression::kZips, Imf::ZIPS_COMPRESSION},
                                                                 {exr::Compression::kZip, Imf::ZIP_COMPRESSION}};
  for (const auto& [ours, imf] : kinds) {
    const std::string pool = dir + "/pool" + std::to_string(static_cast<int>(imf)) + ".exr";
    exr::writeFlat(pool, image, ours);
    for (int threads : {0, 4}) {
      if (threads > Imf::globalThreadCount()) Imf::setGlobalThreadCount(threads);
      const std::string path = dir + "/threads" + std::to_string(threads) + ".exr";
      Imf::Header header(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(99, 79)), Imath::Box2i(Imath::V2i(-3, 2), Imath::V2i(97, 70)));
      header.compression() = imf;
      if (imf == Imf::ZIP_COMPRESSION) header.zipCompressionLevel() = 1;  // kZip: zlib level 1 (docs/flattening.md)
      for (const std::string& name : image.channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      {
        Imf::OutputFile file(path.c_str(), header, threads);
        Imf::FrameBuffer fb;
        const size_t xs = 5 * sizeof(float), ys = xs * 101;
        for (size_t c = 0; c < 5; ++c) {
          char* base = reinterpret_cast<char*>(image.data.data() + c) - 2 * static_cast<ptrdiff_t>(ys) + 3 * static_cast<ptrdiff_t>(xs);
          fb.insert(image.channels[c], Imf::Slice(Imf::FLOAT, base, xs, ys));
        }
        file.setFrameBuffer(fb);
        file.writePixels(69);
      }
      EXPECT_EQ(fileBytes(path), fileBytes(pool)) << threads << " threads, compression " << imf;
    }
    const FlatImage back = exr::readFlat(pool);  // channels come back in name order
    for (size_t c = 0; c < 5; ++c)
      for (int y = 2; y <= 70; ++y)
        for (int x = -3; x <= 97; ++x)
          ASSERT_EQ(back.at(x, y, back.channelIndex(image.channels[c])), image.at(x, y, c)) << x << "," << y;
  }
}

}  // namespace
