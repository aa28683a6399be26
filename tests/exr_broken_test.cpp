// Hostile and malformed inputs: every one must give a deepref::Error naming the
// file (never a crash, an abort or a hang). The fuzzed files come from
// openexr-images/Damaged; the others are made here at run time, either with
// OpenEXR itself (files that are valid EXR but break the deepref contract) or by
// cutting and patching the bytes of a valid file.
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputPart.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfMultiPartOutputFile.h>
#include <OpenEXR/ImfOutputPart.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfPartType.h>
#include <Imath/half.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

namespace fs = std::filesystem;
using deepref::Error;
using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
namespace exr = deepref::deep::exr;
using deepref::testing::scratchDir;
using deepref::testing::testdata;

struct RawChannel {
  std::string name;
  Imf::PixelType type;
  float value;  ///< stored in every sample (converted to the channel type)
};

struct RawPart {
  std::string name;
  std::string type = Imf::DEEPSCANLINE;
  std::vector<RawChannel> channels;
};

/// Writes a 1x1 multi-part file with OpenEXR directly, one sample per deep pixel,
/// so that tests control channel names and types beyond what writeDeep allows.
void writeRawFile(const std::string& path, const std::vector<RawPart>& parts) {
  std::vector<Imf::Header> headers;
  for (const RawPart& p : parts) {
    Imf::Header h(1, 1);
    h.setName(p.name);
    h.setType(p.type);
    h.compression() = Imf::ZIPS_COMPRESSION;
    for (const RawChannel& c : p.channels) h.channels().insert(c.name, Imf::Channel(c.type));
    headers.push_back(h);
  }
  Imf::MultiPartOutputFile file(path.c_str(), headers.data(), static_cast<int>(headers.size()));
  for (size_t i = 0; i < parts.size(); ++i) {
    if (parts[i].type == Imf::SCANLINEIMAGE) {  // a flat part: one pixel, every channel 0
      Imf::OutputPart flat(file, static_cast<int>(i));
      std::vector<float> zeros(parts[i].channels.size(), 0.0f);
      Imf::FrameBuffer fb;
      for (size_t c = 0; c < zeros.size(); ++c)
        fb.insert(parts[i].channels[c].name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(&zeros[c]), 4, 4));
      flat.setFrameBuffer(fb);
      flat.writePixels(1);
      continue;
    }
    Imf::DeepScanLineOutputPart part(file, static_cast<int>(i));
    unsigned count = 1;
    std::vector<float> floats;
    std::vector<half> halves;
    std::vector<unsigned> uints;
    floats.reserve(parts[i].channels.size());
    halves.reserve(parts[i].channels.size());
    uints.reserve(parts[i].channels.size());
    std::vector<char*> pointers(parts[i].channels.size());
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(&count), 0, 0));
    for (size_t c = 0; c < parts[i].channels.size(); ++c) {
      const RawChannel& ch = parts[i].channels[c];
      if (ch.type == Imf::FLOAT) { floats.push_back(ch.value); pointers[c] = reinterpret_cast<char*>(&floats.back()); }
      if (ch.type == Imf::HALF) { halves.push_back(half(ch.value)); pointers[c] = reinterpret_cast<char*>(&halves.back()); }
      if (ch.type == Imf::UINT) { uints.push_back(unsigned(ch.value)); pointers[c] = reinterpret_cast<char*>(&uints.back()); }
      const size_t size = ch.type == Imf::HALF ? 2 : 4;
      fb.insert(ch.name, Imf::DeepSlice(ch.type, reinterpret_cast<char*>(&pointers[c]), 0, 0, size));
    }
    part.setFrameBuffer(fb);
    part.writePixels(1);
  }
}

std::vector<RawChannel> validChannels(float z) {
  return {{"A", Imf::FLOAT, 1}, {"Z", Imf::FLOAT, z}};
}

/// Expects readDeep(path) to throw deepref::Error whose message names the file
/// and contains `needle`.
void expectRejected(const std::string& path, const std::string& needle = "", const exr::ReadOptions& options = {}) {
  try {
    exr::readDeep(path, options);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << "expected '" << needle << "' in: " << what;
  }
}

TEST(ReadDeepBroken, EveryDamagedFileIsRejected) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/Damaged");
  int files = 0;
  for (const auto& e : fs::directory_iterator(testdata("openexr-images/Damaged"))) {
    SCOPED_TRACE(e.path().string());
    expectRejected(e.path().string());
    EXPECT_THROW(exr::readDeepInfo(e.path().string()), Error);
    ++files;
  }
  EXPECT_EQ(files, 10);
}

TEST(ReadDeepBroken, NonExrEmptyMissingAndFolderPaths) {
  const std::string dir = scratchDir("exr_broken_misc");
  std::ofstream(dir + "/text.exr") << "this is not an OpenEXR file at all\n";
  std::ofstream(dir + "/empty.exr").flush();
  expectRejected(dir + "/text.exr");
  expectRejected(dir + "/empty.exr");
  expectRejected(dir + "/missing.exr");
  expectRejected(dir);
  EXPECT_THROW(exr::readFlat(dir + "/text.exr"), Error);
  EXPECT_THROW(exr::readFlat(dir + "/missing.exr"), Error);
}

TEST(ReadDeepBroken, FlatFileIsNotADeepImage) {
  const std::string path = scratchDir("exr_broken_flat") + "/flat.exr";
  deepref::deep::FlatImage flat(Box2i::fromSize(2, 2), Box2i::fromSize(2, 2), {"R", "G", "B", "A"});
  exr::writeFlat(path, flat);
  expectRejected(path, "not a deep image");
}

TEST(ReadDeepBroken, MissingZAndWrongChannelTypes) {
  const std::string dir = scratchDir("exr_broken_types");
  writeRawFile(dir + "/noz.exr", {{"", Imf::DEEPSCANLINE, {{"A", Imf::FLOAT, 1}, {"R", Imf::HALF, 1}}}});
  expectRejected(dir + "/noz.exr", "no Z channel");
  writeRawFile(dir + "/halfmask.exr", {{"", Imf::DEEPSCANLINE,
                                        {{"A", Imf::FLOAT, 1}, {"Z", Imf::FLOAT, 1},
                                         {"deepabuf.sp1", Imf::HALF, 1}, {"deepabuf.sp2", Imf::HALF, 1}}}});
  expectRejected(dir + "/halfmask.exr", "deepabuf.sp1");
  writeRawFile(dir + "/uintmask.exr", {{"", Imf::DEEPSCANLINE,
                                        {{"A", Imf::FLOAT, 1}, {"Z", Imf::FLOAT, 1},
                                         {"spmask.1", Imf::UINT, 1}, {"spmask.2", Imf::UINT, 1}}}});
  expectRejected(dir + "/uintmask.exr", "must be FLOAT");
  writeRawFile(dir + "/onemask.exr", {{"", Imf::DEEPSCANLINE,
                                       {{"A", Imf::FLOAT, 1}, {"Z", Imf::FLOAT, 1}, {"deepabuf.sp1", Imf::FLOAT, 1}}}});
  expectRejected(dir + "/onemask.exr", "deepabuf.sp2");
  writeRawFile(dir + "/uintz.exr", {{"", Imf::DEEPSCANLINE, {{"A", Imf::FLOAT, 1}, {"Z", Imf::UINT, 3}}}});
  expectRejected(dir + "/uintz.exr", "UINT");
}

TEST(ReadDeepBroken, OldestOpenDcxFlagsNameSpmask3IsReadAsFlags) {
  const std::string dir = scratchDir("exr_broken_spmask3");
  // OpenDCX 2.2.2 reads spmask.3 as its flags channel, FLOAT or HALF: 3.0 = hard matte.
  for (Imf::PixelType type : {Imf::FLOAT, Imf::HALF}) {
    const std::string path = dir + (type == Imf::FLOAT ? "/float.exr" : "/half.exr");
    writeRawFile(path, {{"", Imf::DEEPSCANLINE,
                         {{"A", Imf::FLOAT, 1}, {"Z", Imf::FLOAT, 2}, {"spmask.1", Imf::FLOAT, 1},
                          {"spmask.2", Imf::FLOAT, 0}, {"spmask.3", type, 3}}}});
    exr::DeepFileInfo info;
    const DeepImage image = exr::readDeep(path, {}, &info);
    EXPECT_EQ(info.flagsChannel, "spmask.3");
    ASSERT_EQ(image.totalSamples(), 1u);
    EXPECT_EQ(image.allSamples()[0].flags.bits(), 3u);
    EXPECT_TRUE(image.layout().extraChannels.empty());
  }
}

TEST(ReadDeepBroken, OlderOpenDcxNamesAndLayerChannels) {
  const std::string path = scratchDir("exr_broken_names") + "/olddcx.exr";
  // spmask.1 = 1.0f has bits 0x3F800000; "rgba.R" is an AOV, not colour.
  writeRawFile(path, {{"", Imf::DEEPSCANLINE,
                       {{"A", Imf::FLOAT, 1}, {"Z", Imf::FLOAT, 2}, {"spmask.1", Imf::FLOAT, 1},
                        {"spmask.2", Imf::FLOAT, 0}, {"spmask.flags", Imf::FLOAT, 3}, {"rgba.R", Imf::HALF, 0.5f},
                        {"objectid", Imf::UINT, 7}}}});
  exr::DeepFileInfo info;
  const DeepImage image = exr::readDeep(path, {}, &info);
  EXPECT_EQ(info.maskChannels, "spmask.1/2");
  EXPECT_EQ(info.flagsChannel, "spmask.flags");
  ASSERT_EQ(image.totalSamples(), 1u);
  const DeepSample& s = image.allSamples()[0];
  EXPECT_EQ(s.mask.bits(), 0x3F800000ull);
  EXPECT_EQ(s.flags.bits(), 3u);
  EXPECT_EQ(s.r, 0.0f);
  EXPECT_EQ(s.zBack, 2.0f);
  EXPECT_EQ(image.layout().extraChannels, std::vector<std::string>{"rgba.R"});
  EXPECT_EQ(image.allExtras()[0], 0.5f);
  EXPECT_EQ(image.layout().idChannels, std::vector<std::string>{"objectid"});
  EXPECT_EQ(image.allIds()[0], 7u);
}

TEST(ReadDeepBroken, MultiPartChoice) {
  const std::string dir = scratchDir("exr_broken_multipart");
  writeRawFile(dir + "/two.exr", {{"left", Imf::DEEPSCANLINE, validChannels(1)},
                                  {"right", Imf::DEEPSCANLINE, validChannels(2)}});
  try {
    exr::readDeep(dir + "/two.exr");
    ADD_FAILURE() << "no error for an ambiguous multi-part file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'left'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'right'"), std::string::npos) << e.what();
  }
  exr::ReadOptions byName;
  byName.part = "right";
  exr::DeepFileInfo info;
  EXPECT_EQ(exr::readDeep(dir + "/two.exr", byName, &info).allSamples()[0].z, 2.0f);
  EXPECT_EQ(info.partIndex, 1);
  EXPECT_EQ(info.partCount, 2);
  EXPECT_EQ(info.partNames, (std::vector<std::string>{"left", "right"}));
  exr::ReadOptions byIndex;
  byIndex.part = "0";
  EXPECT_EQ(exr::readDeep(dir + "/two.exr", byIndex).allSamples()[0].z, 1.0f);
  exr::ReadOptions missing;
  missing.part = "centre";
  expectRejected(dir + "/two.exr", "no part 'centre'", missing);

  writeRawFile(dir + "/mixed.exr", {{"beauty", Imf::SCANLINEIMAGE, {{"R", Imf::FLOAT, 0}}},
                                    {"deep", Imf::DEEPSCANLINE, validChannels(5)}});
  EXPECT_EQ(exr::readDeep(dir + "/mixed.exr").allSamples()[0].z, 5.0f);
  exr::ReadOptions flatPart;
  flatPart.part = "beauty";
  expectRejected(dir + "/mixed.exr", "not a deep image", flatPart);
}

/// A valid 32x8 file with 0..3 samples per pixel, written by us.
std::string validFile(const std::string& dir) {
  std::vector<std::vector<DeepSample>> pixels(32 * 8);
  for (size_t i = 0; i < pixels.size(); ++i)
    for (size_t s = 0; s < i % 4; ++s) {
      DeepSample d;
      d.z = d.zBack = float(s + 1);
      d.a = 0.5f;
      d.r = float(i) / 256.0f;
      pixels[i].push_back(d);
    }
  const std::string path = dir + "/valid.exr";
  exr::writeDeep(path, DeepImage::fromPixels(Box2i::fromSize(32, 8), pixels));
  return path;
}

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(ReadDeepBroken, TruncatedCopiesAreRejected) {
  const std::string dir = scratchDir("exr_broken_truncated");
  const std::string bytes = readBytes(validFile(dir));
  ASSERT_GT(bytes.size(), 400u);
  EXPECT_EQ(exr::readDeep(dir + "/valid.exr").totalSamples(), 384u);  // 64 runs of 0+1+2+3 samples
  for (size_t cut : {size_t{1}, size_t{4}, size_t{8}, size_t{60}, size_t{200}, bytes.size() / 2, bytes.size() - 40,
                     bytes.size() - 1}) {
    SCOPED_TRACE(cut);
    const std::string path = dir + "/cut" + std::to_string(cut) + ".exr";
    writeBytes(path, bytes.substr(0, cut));
    expectRejected(path);
  }
}

TEST(ReadDeepBroken, HugeDataWindowIsRefusedBeforeAllocating) {
  const std::string dir = scratchDir("exr_broken_window");
  std::string bytes = readBytes(validFile(dir));
  // Patch the dataWindow box2i (name, type, size 16, then xMin yMin xMax yMax).
  const std::string key = std::string("dataWindow\0box2i\0", 17);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  const size_t values = at + key.size() + 4;
  // OpenEXR itself refuses this one ("Invalid data window").
  const int32_t huge[4] = {0, 0, 1999999999, 1999999999};
  bytes.replace(values, 16, reinterpret_cast<const char*>(huge), 16);
  writeBytes(dir + "/huge.exr", bytes);
  expectRejected(dir + "/huge.exr");
  // 2000000001 x 8 pixels keeps the 8 rows (and chunks) of the file, so OpenEXR
  // opens it; our pixel limit must refuse it before any count is allocated.
  const int32_t wide[4] = {-1000000000, 0, 1000000000, 7};
  bytes.replace(values, 16, reinterpret_cast<const char*>(wide), 16);
  writeBytes(dir + "/wide.exr", bytes);
  expectRejected(dir + "/wide.exr", "more than the limit");
}

TEST(ReadDeepBroken, CountsClaimingMoreThanTheFileHoldsAreRefused) {
  const std::string dir = scratchDir("exr_broken_counts");
  // 2x2, one sample per pixel, uncompressed, channels R G B A Z: 20 bytes a sample.
  DeepSample d;
  d.z = d.zBack = 1.0f;
  d.a = 1.0f;
  exr::WriteOptions options;
  options.compression = exr::Compression::kNone;
  options.writeMaskAndFlags = false;
  options.writeZBack = false;
  exr::writeDeep(dir + "/small.exr", DeepImage::fromPixels(Box2i::fromSize(2, 2), {{d}, {d}, {d}, {d}}), options);
  std::string bytes = readBytes(dir + "/small.exr");
  // Chunk of row 0: y, count table size 8, packed size 40, unpacked size 40, then
  // the cumulative counts (1, 2). Claim 107374176 samples in pixel 1 and an
  // unpacked size to match (2^31 - 128 bytes, just under OpenEXR's own cap).
  const int32_t y = 0;
  const uint64_t sizes[3] = {8, 40, 40};
  std::string key(reinterpret_cast<const char*>(&y), 4);
  key.append(reinterpret_cast<const char*>(sizes), 24);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  const uint64_t unpacked = 0x7FFFFF80u;
  const int32_t cumulative[2] = {1, 0x06666660};
  bytes.replace(at + 20, 8, reinterpret_cast<const char*>(&unpacked), 8);
  bytes.replace(at + 28, 8, reinterpret_cast<const char*>(cumulative), 8);
  writeBytes(dir + "/claims.exr", bytes);
  expectRejected(dir + "/claims.exr", "more than a");

  // Same small uncompressed file, data window widened to 10000x2: the two rows
  // (two chunks) still match, but 20000 raw 4-byte counts cannot fit in it.
  std::string wide = readBytes(dir + "/small.exr");
  const std::string windowKey = std::string("dataWindow\0box2i\0", 17);
  const size_t w = wide.find(windowKey);
  ASSERT_NE(w, std::string::npos);
  const int32_t box[4] = {0, 0, 9999, 1};
  wide.replace(w + windowKey.size() + 4, 16, reinterpret_cast<const char*>(box), 16);
  writeBytes(dir + "/wide.exr", wide);
  expectRejected(dir + "/wide.exr", "10000x2 data window");
}

TEST(ReadDeepBroken, SampleLimitIsEnforced) {
  const std::string dir = scratchDir("exr_broken_limit");
  const std::string path = validFile(dir);
  exr::ReadOptions options;
  options.maxTotalSamples = 383;  // the file holds 64 * (0 + 1 + 2 + 3) = 384
  expectRejected(path, "more than 383 samples", options);
  options.maxTotalSamples = 384;
  EXPECT_EQ(exr::readDeep(path, options).totalSamples(), 384u);
}

}  // namespace
