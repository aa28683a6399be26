// Every finding of the fuzz targets (tools/fuzz.sh, docs/robustness.md), as a
// test that builds its reproducer in code (no committed binaries). A parser
// must reject bad input with deepref::Error naming the file, nothing else.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "renderer/scene/settings.h"
#include "tests/test_support.h"

namespace {

/// The message of the deepref::Error that `text` must raise; test failure for
/// success or any other exception.
std::string settingsError(const std::string& text, const std::string& path) {
  try {
    deepref::renderer::parseRenderSettings(text, path);
  } catch (const deepref::Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a deepref::Error: " << e.what();
    return "";
  }
  ADD_FAILURE() << "accepted: " << text;
  return "";
}

/// The bytes of a valid 1x1 deep file with one sample (written to DIR/ok.exr):
/// the base every crafted reproducer below changes.
std::string validDeepFileBytes(const std::string& dir,
                               const deepref::deep::exr::WriteOptions& options = deepref::deep::exr::WriteOptions{}) {
  deepref::deep::DeepSample d;
  d.z = d.zBack = 1.0f;
  deepref::deep::exr::writeDeep(dir + "/ok.exr",
                                deepref::deep::DeepImage::fromPixels(deepref::deep::Box2i::fromSize(1, 1), {{d}}),
                                options);
  std::ifstream in(dir + "/ok.exr", std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

// fuzz_settings, first minute: a number too large for a double. nlohmann::json
// throws json::out_of_range (406, "number overflow"), which parseRenderSettings
// does not convert (it catches json::parse_error only): std::terminate in the
// fuzz target, and `deepref render` printed nlohmann's bare message without the
// file. Fixed in renderer/scene/settings.cpp (it catches json::exception).
TEST(FuzzRegression, SettingsNumberOverflowIsAnErrorNamingTheFile) {
  const std::string path = "/nonexistent/overflow.json";
  for (const std::string number : {"0.1e999", "-1e400", "1e999999999"}) {
    const std::string message = settingsError("{\n  \"apertureRadius\": " + number + "\n}", path);
    EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << number << ": " << message;
  }
}

// Exponents a double holds stay accepted (in range) or are range errors naming the key.
TEST(FuzzRegression, SettingsExponentsADoubleHoldsStillParse) {
  EXPECT_NO_THROW(deepref::renderer::parseRenderSettings("{\"apertureRadius\": 0.1e1}", "/nonexistent/ok.json"));
  EXPECT_NE(settingsError("{\"apertureRadius\": 1e300}", "/nonexistent/big.json").find("apertureRadius"),
            std::string::npos);
}

// fuzz_deep_exr, 2026-12-17 (timeout after 10 s in OpenEXR's header reader):
// a header attribute named with 35 bytes in a file without the long-names
// flag, declaring 926365095 bytes. The pre-check parsed it as a long name and
// left it to OpenEXR, which reads names of at most 31 bytes, so it saw
// different fields, allocated 926 MB and spent seconds freeing it under ASan.
// Now refused before OpenEXR opens the file.
TEST(FuzzRegression, OverlongAttributeNameWithoutTheLongNamesFlagIsRefused) {
  namespace fs = std::filesystem;
  const std::string dir = deepref::testing::scratchDir("fuzz_long_name");
  std::string bytes = validDeepFileBytes(dir);
  ASSERT_EQ(bytes.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));
  ASSERT_EQ(bytes[5] & 0x04, 0);  // no long-names flag (0x400 of the version)
  const int32_t size = 926365095;
  std::string attribute = std::string(35, 'x') + std::string("\0string\0", 8);
  attribute.append(reinterpret_cast<const char*>(&size), 4);
  bytes.insert(8, attribute);  // the first attribute of the header
  const std::string path = dir + "/long.exr";
  std::ofstream(path, std::ios::binary) << bytes;
  try {
    deepref::deep::exr::readDeep(path);
    ADD_FAILURE() << "accepted";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": header attribute name 'xxxxxxxxxxxxxxxx'... is longer than 31 bytes"),
              std::string::npos)
        << e.what();
  }
}

// fuzz_deep_exr, 2026-12-17 (UBSan: "applying non-zero offset 8 to null
// pointer" in readBand): a band of rows without a single sample. The reader
// built slice pointers by offsetting the sample arrays, which are null when
// the image holds no samples. Now a band without samples is not read at all.
// (Under the normal build this passes either way; tools/sanitize.sh, in CI,
// is where it fails without the fix.)
TEST(FuzzRegression, DeepFileWithoutSamplesReadsAsEmpty) {
  const std::string dir = deepref::testing::scratchDir("fuzz_no_samples");
  const std::string path = dir + "/empty.exr";
  deepref::deep::exr::writeDeep(path,
                                deepref::deep::DeepImage::fromPixels(deepref::deep::Box2i::fromSize(3, 2), {{}, {}, {}, {}, {}, {}}));
  const deepref::deep::DeepImage image = deepref::deep::exr::readDeep(path);
  EXPECT_EQ(image.totalSamples(), 0u);
  EXPECT_EQ(image.dataWindow().width(), 3);
  EXPECT_EQ(image.dataWindow().height(), 2);
  deepref::deep::exr::DeepRowReader rows(path);
  EXPECT_EQ(rows.readRows(1, 1).totalSamples(), 0u);
}

// fuzz_deep_exr, 2026-12-17 (out-of-memory, malloc(1946157069) in OpenEXR's
// string attribute reader): OpenEXR reads a channel list by its own structure,
// not by its declared size; a 767-byte file whose chlist's declared size did
// not match its channels made OpenEXR read the next "attribute" out of step,
// with a 1.9 GB size the pre-check (skipping by the declared size) never saw.
// Now a channel list whose channels do not fill exactly its declared size is refused.
TEST(FuzzRegression, ChannelListNotMatchingItsDeclaredSizeIsRefused) {
  const std::string dir = deepref::testing::scratchDir("fuzz_chlist");
  std::string bytes = validDeepFileBytes(dir);
  const std::string key = std::string("channels\0chlist\0", 16);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  int32_t size = 0;
  std::memcpy(&size, bytes.data() + at + key.size(), 4);
  const int32_t shorter = size - 17;  // one channel entry and its terminator's worth less
  bytes.replace(at + key.size(), 4, reinterpret_cast<const char*>(&shorter), 4);
  const std::string path = dir + "/chlist.exr";
  std::ofstream(path, std::ios::binary) << bytes;
  try {
    deepref::deep::exr::readDeep(path);
    ADD_FAILURE() << "accepted";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": header attribute 'channels' (chlist) holds " + std::to_string(size) +
                                         " bytes of channels but declares " + std::to_string(shorter)),
              std::string::npos)
        << e.what();
  }
}

// fuzz_deep_exr, 2026-12-17, the fourth 10-minute run (ASan: negative-size
// allocation in OpenEXR's DeepTiledInputFile::initialize): a 527-byte deep tiled
// header whose "tiles" attribute gives 64x16775744-pixel tiles; OpenEXR sizes a
// tile's buffers from that in 32-bit arithmetic. The pre-check now refuses a
// tile description with a side outside 1..16384 or unknown modes, before OpenEXR
// reads the header. The reproducer: a valid 1x1 deep file with such an
// attribute put first in its header.
TEST(FuzzRegression, TileDescriptionWithAHugeSideIsRefused) {
  const std::string dir = deepref::testing::scratchDir("fuzz_tiledesc");
  const std::string bytes = validDeepFileBytes(dir);
  struct Case { uint32_t x, y; unsigned char mode; const char* says; };
  for (const Case& c : {Case{64, 16775744, 0, "gives tiles of 64x16775744 pixels; each side must be 1..16384"},
                        Case{0, 64, 0, "gives tiles of 0x64 pixels"},
                        Case{64, 64, 3, "has an unknown level or rounding mode (3)"}}) {
    std::string attribute = std::string("tiles\0tiledesc\0", 15);
    const int32_t size = 9;
    attribute.append(reinterpret_cast<const char*>(&size), 4);
    attribute.append(reinterpret_cast<const char*>(&c.x), 4);
    attribute.append(reinterpret_cast<const char*>(&c.y), 4);
    attribute.push_back(static_cast<char>(c.mode));
    const std::string path = dir + "/tiles.exr";
    std::ofstream(path, std::ios::binary) << bytes.substr(0, 8) + attribute + bytes.substr(8);
    try {
      deepref::deep::exr::readDeep(path);
      ADD_FAILURE() << "accepted " << c.x << "x" << c.y;
    } catch (const deepref::Error& e) {
      EXPECT_NE(std::string(e.what()).find(path + ": header attribute 'tiles' (tiledesc) " + c.says), std::string::npos)
          << e.what();
    }
  }
}

// fuzz_deep_exr, 2026-12-17, the run after the tile fix (libFuzzer out-of-memory,
// malloc(1073742025) in OpenEXR's DeepScanLineInputFile::readPixels): a 58 KB deep
// scanline file whose chunk header declares a packed data size of about 1 GiB.
// OpenEXR allocates a chunk's declared size before reading it (a normal build then
// failed with "Early end of file", after taking the memory). Now a chunk declaring
// more bytes than the whole file is refused before OpenEXR reads it. The
// reproducer: a valid 1x1 deep file whose one chunk's packed data size is 2^30.
TEST(FuzzRegression, ChunkDeclaringMoreThanTheFileIsRefused) {
  const std::string dir = deepref::testing::scratchDir("fuzz_chunk");
  deepref::deep::exr::WriteOptions none;
  none.compression = deepref::deep::exr::Compression::kNone;
  std::string bytes = validDeepFileBytes(dir, none);
  // The header ends with a NUL after the last attribute; then the one-entry offset
  // table (uint64), then the chunk: int32 y, uint64 packed table size, uint64 packed
  // data size, uint64 unpacked data size, the data.
  ASSERT_GT(bytes.size(), 8u);
  const size_t tableAt = [&] {  // the offset table: the first 8 bytes that point at a plausible chunk start
    for (size_t at = 8; at + 8 <= bytes.size(); ++at) {
      uint64_t v = 0;
      std::memcpy(&v, bytes.data() + at, 8);
      if (v == at + 8 && bytes[at - 1] == '\0') return at;
    }
    return size_t{0};
  }();
  ASSERT_NE(tableAt, 0u) << "no offset table found";
  const size_t chunk = tableAt + 8;
  const uint64_t huge = uint64_t{1} << 30;
  bytes.replace(chunk + 4 + 8, 8, reinterpret_cast<const char*>(&huge), 8);
  const std::string path = dir + "/chunk.exr";
  std::ofstream(path, std::ios::binary) << bytes;
  const std::string want = path + ": the chunk of row 0 declares ";
  try {
    deepref::deep::exr::readDeep(path);
    ADD_FAILURE() << "accepted";
  } catch (const deepref::Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(want, 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("-byte file holds"), std::string::npos) << e.what();
  }
}

// fuzz_deep_exr, 2026-12-17, the same run (libFuzzer out-of-memory, malloc(1879113728)
// in OpenEXR's OpaqueAttribute::readValueFrom): a 904-byte header whose "chunkCount"
// (int) declares 2 bytes. OpenEXR reads an int's 4 bytes whatever the declared size,
// so it read the rest of the header out of step with the pre-check and met an
// "attribute" declaring 1.9 GB. Now a fixed-size type declaring another size is
// refused, and so is a preview whose width and height do not fill its size (OpenEXR
// allocates 4 bytes a pixel from them before reading).
TEST(FuzzRegression, FixedSizeAttributeDeclaringAnotherSizeIsRefused) {
  const std::string dir = deepref::testing::scratchDir("fuzz_fixed");
  const std::string bytes = validDeepFileBytes(dir);
  auto attribute = [](const std::string& name, const std::string& type, const std::string& value, int32_t size) {
    std::string a = name + std::string(1, '\0') + type + std::string(1, '\0');
    a.append(reinterpret_cast<const char*>(&size), 4);
    return a + value;
  };
  const int32_t w = 1000, h = 1000;
  std::string preview(reinterpret_cast<const char*>(&w), 4);
  preview.append(reinterpret_cast<const char*>(&h), 4);
  struct Case { std::string attribute, says; };
  for (const Case& c : {Case{attribute("chunkCount", "int", std::string("\0\0", 2), 2),
                             "header attribute 'chunkCount' (int) declares 2 bytes, but the type int is 4 bytes"},
                        Case{attribute("thumb", "preview", preview + std::string(8, '\0'), 16),
                             "header attribute 'thumb' (preview) of 1000x1000 pixels declares 16 bytes, not 4000008"}}) {
    const std::string path = dir + "/fixed.exr";
    std::ofstream(path, std::ios::binary) << bytes.substr(0, 8) + c.attribute + bytes.substr(8);
    try {
      deepref::deep::exr::readDeep(path);
      ADD_FAILURE() << "accepted: " << c.says;
    } catch (const deepref::Error& e) {
      EXPECT_NE(std::string(e.what()).find(path + ": " + c.says), std::string::npos) << e.what();
    }
  }
}
