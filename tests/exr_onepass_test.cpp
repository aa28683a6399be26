// readDeep reads each band in one pass (one frame buffer set before the counts
// are read, so every chunk is inflated once) into arrays of the band's own, then
// places the bands on TBB tasks. The reference is DeepRowReader, which reads
// through OpenEXR's frame buffers the older way (counts, then a new frame buffer,
// counts again, samples). FlatRowWriter encodes on OpenEXR's thread pool; the
// reference is OpenEXR's own writer on one thread (Imf::OutputFile, no workers)
// with the same header and pixels.
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <filesystem>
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
using deepref::deep::ChannelLayout;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::FlatImage;
namespace exr = deepref::deep::exr;
using deepref::testing::scratchDir;

std::string fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// 23x19 pixels, 0 to 4 samples each (rows 5..7 empty), with masks, flags, an AOV and an id.
DeepImage variedImage() {
  const Box2i window{-4, 3, 18, 21};
  std::mt19937 rng(12);
  std::vector<std::vector<DeepSample>> pixels;
  for (int y = window.minY; y <= window.maxY; ++y) {
    for (int x = window.minX; x <= window.maxX; ++x) {
      std::vector<DeepSample> px(y >= 5 && y <= 7 ? 0 : rng() % 5);
      for (size_t i = 0; i < px.size(); ++i) {
        DeepSample& s = px[i];
        s.z = 1.0f + static_cast<float>(i) + 0.001f * static_cast<float>(rng() % 1000);
        s.zBack = s.z + (rng() % 2 ? 0.5f : 0.0f);
        s.r = 0.001f * static_cast<float>(rng() % 1000);
        s.g = 0.25f;
        s.b = 0.001f * static_cast<float>(rng() % 500);
        s.a = 0.5f;
        s.mask = deepref::deep::SubpixelMask::fromWords(rng(), rng());
        s.flags = deepref::deep::SampleFlags(rng() % 8);
      }
      pixels.push_back(px);
    }
  }
  ChannelLayout layout;
  layout.extraChannels = {"N.X"};
  layout.idChannels = {"objectid"};
  DeepImage image = DeepImage::fromPixels(window, Box2i::fromSize(30, 30), pixels, layout);
  for (size_t i = 0; i < image.allExtras().size(); ++i) image.allExtras()[i] = std::sin(static_cast<float>(i));
  for (size_t i = 0; i < image.allIds().size(); ++i) image.allIds()[i] = static_cast<uint32_t>(rng());
  return image;
}

void expectSameImage(const DeepImage& a, const DeepImage& b) {
  ASSERT_EQ(a.dataWindow(), b.dataWindow());
  ASSERT_EQ(a.layout(), b.layout());
  ASSERT_EQ(a.sampleCounts(), b.sampleCounts());
  for (size_t i = 0; i < a.totalSamples(); ++i)
    ASSERT_TRUE(deepref::testing::sameSampleBits(a.allSamples()[i], b.allSamples()[i])) << "sample " << i;
  ASSERT_EQ(0, std::memcmp(a.allExtras().data(), b.allExtras().data(), a.allExtras().size() * sizeof(float)));
  ASSERT_EQ(a.allIds(), b.allIds());
}

TEST(ReadDeepOnePass, EveryChannelKindMatchesTheRowReaderForAnyThreadCount) {
  const std::string dir = scratchDir("onepass_channels");
  const DeepImage image = variedImage();
  for (exr::Compression c : {exr::Compression::kNone, exr::Compression::kZips}) {
    for (bool half : {false, true}) {
      SCOPED_TRACE(std::to_string(static_cast<int>(c)) + (half ? " half" : " float"));
      exr::WriteOptions options;
      options.compression = c;
      options.halfColor = half;
      const std::string path = dir + "/varied.exr";
      exr::writeDeep(path, image, options);
      const DeepImage ours = exr::readDeep(path);
      exr::DeepRowReader rows(path);
      const DeepImage openexr = rows.readRows(image.dataWindow().minY, image.dataWindow().maxY);
      expectSameImage(ours, openexr);
      if (!half) expectSameImage(ours, image);
      tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
      expectSameImage(exr::readDeep(path), ours);
    }
  }
}

TEST(ReadDeepOnePass, DamagedDeflateStreamIsOneErrorNamingTheFile) {
  const std::string dir = scratchDir("onepass_damaged");
  const DeepImage image = variedImage();
  const std::string path = dir + "/good.exr";
  exr::writeDeep(path, image);  // ZIPS
  const std::string good = fileBytes(path);
  // Overwrite 40 bytes in the middle of the file: the deflate stream of some chunk.
  std::string bad = good;
  for (size_t i = 0; i < 40; ++i) bad[good.size() / 2 + i] = static_cast<char>(0xA5 ^ i);
  const std::string badPath = dir + "/bad.exr";
  std::ofstream(badPath, std::ios::binary) << bad;
  try {
    exr::readDeep(badPath);
    ADD_FAILURE() << "accepted a damaged file";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(badPath + ": ", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  EXPECT_EQ(fileBytes(badPath), bad);  // input untouched
}

/// The same header and pixels written by OpenEXR itself.
std::string openExrBytes(const std::string& path, const FlatImage& image, Imf::Compression compression, int level) {
  const Box2i& w = image.dataWindow;
  Imf::Header header(Imath::Box2i(Imath::V2i(image.displayWindow.minX, image.displayWindow.minY),
                                  Imath::V2i(image.displayWindow.maxX, image.displayWindow.maxY)),
                     Imath::Box2i(Imath::V2i(w.minX, w.minY), Imath::V2i(w.maxX, w.maxY)));
  header.compression() = compression;
  if (level >= 0) header.zipCompressionLevel() = level;
  for (const std::string& name : image.channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
  {
    Imf::OutputFile file(path.c_str(), header, 0);
    Imf::FrameBuffer fb;
    const size_t nc = image.channels.size(), xs = nc * sizeof(float), ys = xs * static_cast<size_t>(w.width());
    for (size_t c = 0; c < nc; ++c) {
      char* base = reinterpret_cast<char*>(const_cast<float*>(image.data.data()) + c) -
                   static_cast<ptrdiff_t>(w.minY) * static_cast<ptrdiff_t>(ys) - static_cast<ptrdiff_t>(w.minX) * static_cast<ptrdiff_t>(xs);
      fb.insert(image.channels[c], Imf::Slice(Imf::FLOAT, base, xs, ys));
    }
    file.setFrameBuffer(fb);
    file.writePixels(w.height());
  }
  return fileBytes(path);
}

FlatImage testFlat(bool noise) {
  FlatImage image(Box2i{-3, 2, 97, 74}, Box2i::fromSize(100, 80), {"Z", "R", "G", "B", "A"});
  std::mt19937 rng(5);
  for (size_t i = 0; i < image.data.size(); ++i) {
    uint32_t bits = rng();
    float f;
    std::memcpy(&f, &bits, 4);
    image.data[i] = noise ? (std::isfinite(f) ? f : 0.0f) : std::sin(0.001f * static_cast<float>(i)) * 0.5f;
  }
  return image;
}

/// Rows y0..y1 of `image` as a band.
FlatImage rowsOf(const FlatImage& image, int y0, int y1) {
  FlatImage band(Box2i{image.dataWindow.minX, y0, image.dataWindow.maxX, y1}, image.displayWindow, image.channels);
  const size_t row = static_cast<size_t>(image.width()) * image.channelCount();
  std::copy(image.data.begin() + static_cast<ptrdiff_t>((y0 - image.dataWindow.minY) * row),
            image.data.begin() + static_cast<ptrdiff_t>((y1 + 1 - image.dataWindow.minY) * row), band.data.begin());
  return band;
}

TEST(FlatRowWriter, BytesAreOpenExrsOnOneThreadForEveryCompressionAndBandSize) {
  const std::string dir = scratchDir("chunks_flat");
  struct Kind { exr::Compression ours; Imf::Compression imf; int level; };
  const Kind kinds[] = {{exr::Compression::kNone, Imf::NO_COMPRESSION, -1},
                        {exr::Compression::kZips, Imf::ZIPS_COMPRESSION, -1},
                        {exr::Compression::kZip, Imf::ZIP_COMPRESSION, 1}};
  for (bool noise : {false, true}) {  // noise: chunks deflate cannot shrink, which OpenEXR stores as they are
    const FlatImage image = testFlat(noise);
    for (const Kind& k : kinds) {
      SCOPED_TRACE(std::string(noise ? "noise " : "smooth ") + std::to_string(static_cast<int>(k.imf)));
      const std::string want = openExrBytes(dir + "/openexr.exr", image, k.imf, k.level);
      exr::writeFlat(dir + "/whole.exr", image, k.ours);
      EXPECT_EQ(fileBytes(dir + "/whole.exr"), want);
      for (int bandRows : {1, 5, 16, 40}) {
        exr::FlatRowWriter writer(dir + "/bands.exr", image.dataWindow, image.displayWindow, image.channels, k.ours);
        for (int y = image.dataWindow.minY; y <= image.dataWindow.maxY; y += bandRows)
          writer.writeRows(rowsOf(image, y, std::min(image.dataWindow.maxY, y + bandRows - 1)));
        writer.finish();
        EXPECT_EQ(fileBytes(dir + "/bands.exr"), want) << bandRows << " rows a band";
      }
    }
  }
}

TEST(FlatRowWriter, AbandonedWriterLeavesNothing) {
  const std::string dir = scratchDir("chunks_abandoned");
  const FlatImage image = testFlat(false);
  {
    exr::FlatRowWriter writer(dir + "/part.exr", image.dataWindow, image.displayWindow, image.channels,
                              exr::Compression::kZip);
    writer.writeRows(rowsOf(image, image.dataWindow.minY, image.dataWindow.minY + 20));
    EXPECT_THROW(writer.finish(), Error);
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
