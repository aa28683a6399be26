// Hostile and damaged inputs, each made by the test (issue 18): the deepref
// process must exit 1 with exactly one error line whose control characters are
// escaped, die of no signal, stay under 256 MB of peak memory (getrusage of the
// child, wait4) and leave no file behind; the valid but huge inputs either
// succeed under --max-memory 256M or are refused with one line giving the size
// they need.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "tests/child_process.h"
#include "tests/cli_test_support.h"

namespace fs = std::filesystem;
using namespace deepref;
using namespace deepref::testing;

namespace {

using deepref::testing::ChildOutcome;
using Outcome = ChildOutcome;
using deepref::testing::expectOneCleanErrorLine;
using deepref::testing::kMaxRefusalRssKb;

/// Runs deepref with `args` (stdout and stderr to files beside, not inside, `dir`).
Outcome run(const std::string& dir, const std::vector<std::string>& args) {
  return deepref::testing::runDeeprefChild(args, dir + ".stdout", dir + ".stderr");
}

std::set<std::string> listing(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) names.insert(e.path().string());
  return names;
}

/// Runs `args` and expects one clean error line and no new file in `dir`.
Outcome expectRefused(const std::string& dir, const std::vector<std::string>& args,
                      const std::vector<std::string>& expected) {
  const std::set<std::string> before = listing(dir);
  const Outcome o = run(dir, args);
  expectOneCleanErrorLine(o, expected);
  EXPECT_EQ(listing(dir), before) << "files changed in " << dir;
  return o;
}

void writeText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// A one-triangle glTF `dir`/scene.gltf: its positions in tri.bin (three
/// vertices, 36 bytes, then one spare byte), read from `byteOffset`; node 0
/// translated by `tx`; a camera at z = 3 on node 1; mesh named `meshName`.
std::string writeTriangle(const std::string& dir, double tx, int byteOffset, const std::string& meshName = "tri",
                          const std::string& bufferUri = "tri.bin", const std::string& extras = "") {
  // 1.000015f (0x3F80007E) and similar: read one byte late, the 0x7E becomes
  // the top byte of the next float, a finite value near 6e37.
  const uint32_t bits[9] = {0x3F80007Eu, 0x0000007Eu, 0x0000007Eu, 0xBF80007Eu, 0x0000007Eu,
                            0x0000007Eu, 0x0000007Eu, 0x3F80007Eu, 0x0000007Eu};
  std::string bin(reinterpret_cast<const char*>(bits), 36);
  bin += '\0';
  writeText(dir + "/tri.bin", bin);
  std::ostringstream j;
  j.precision(17);
  j << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],)"
    << R"("nodes":[{"mesh":0,"translation":[)" << tx << R"(,0,0]},{"camera":0,"translation":[0,0,3]}],)"
    << R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"znear":0.1}}],)"
    << R"("meshes":[{"name":")" << meshName << R"(","primitives":[{"attributes":{"POSITION":0}}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":)" << byteOffset << R"(,"byteLength":36}],)"
    << R"("buffers":[{"uri":")" << bufferUri << R"(","byteLength":37}])" << extras << "}";
  writeText(dir + "/scene.gltf", j.str());
  return dir + "/scene.gltf";
}

std::vector<std::string> render(const std::string& input, const std::string& dir) {
  return {"render", input, "-o", dir + "/out.exr", "--resolution", "8x8", "--quiet"};
}

}  // namespace

// A scene or settings file that is a FIFO (opening it would block until a writer
// came), a directory, or a settings file naming a FIFO as its scene: one line, before
// anything is opened. Should a regression block, a writer opens each FIFO after 20 s
// so the test fails on its line instead of hanging.
TEST(HostileScene, AFifoOrADirectoryAsTheSceneIsOneLineWithoutBlocking) {
  const std::string dir = scratchDir("fifo_scene");
  const std::string gltf = dir + "/in.gltf", json = dir + "/in.json", folder = dir + "/folder.gltf";
  ASSERT_EQ(::mkfifo(gltf.c_str(), 0600), 0);
  ASSERT_EQ(::mkfifo(json.c_str(), 0600), 0);
  fs::create_directory(folder);
  writeText(dir + "/names_fifo.json", R"({"scene": "in.gltf"})");
  for (const std::string& fifo : {gltf, json})
    std::thread([fifo] {
      std::this_thread::sleep_for(std::chrono::seconds(20));
      const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
      if (fd >= 0) ::close(fd);
    }).detach();
  expectRefused(dir, render(gltf, dir), {gltf + ": is a FIFO, not a regular file"});
  expectRefused(dir, render(json, dir), {json + ": is a FIFO, not a regular file"});
  expectRefused(dir, render(folder, dir), {folder + ": is a directory, not a file"});
  expectRefused(dir, render(dir + "/names_fifo.json", dir), {gltf + ": is a FIFO, not a regular file"});
  expectRefused(dir, render(dir + "/none.gltf", dir), {dir + "/none.gltf: no such file"});
}

TEST(HostileScene, ValidTriangleRenders) {  // the base the reproducers below damage
  const std::string dir = scratchDir("triangle");
  const Outcome o = run(dir, render(writeTriangle(dir, 0.0, 0), dir));
  EXPECT_EQ(o.status, 0) << o.err;
  EXPECT_TRUE(fs::is_regular_file(dir + "/out.exr"));
}

TEST(HostileScene, CameraPositionBeyondTheWorldSizeIsRefused) {
  const std::string dir = scratchDir("camera_position");
  writeTriangle(dir, 0.0, 0);
  writeText(dir + "/s.json", R"({"scene":"scene.gltf","camera":{"position":[1.8e18,0,4],"target":[0,0,0]}})");
  expectRefused(dir, render(dir + "/s.json", dir), {dir + "/s.json", "'camera.position[0]'", "1e+09"});
}

TEST(HostileScene, TinyFocusDistanceWithAnApertureIsRefused) {
  const std::string dir = scratchDir("focus");
  writeTriangle(dir, 0.0, 0);
  writeText(dir + "/s.json", R"({"scene":"scene.gltf","apertureRadius":0.1,"focusDistance":1e-20})");
  expectRefused(dir, render(dir + "/s.json", dir), {dir + "/s.json", "'focusDistance'"});
}

TEST(HostileScene, NodeTranslationBeyondTheWorldSizeIsRefused) {
  const std::string dir = scratchDir("translation");
  const std::string gltf = writeTriangle(dir, 9.2e18, 0);
  expectRefused(dir, render(gltf, dir), {gltf, "node 0", "world-size limit"});
}

TEST(HostileScene, BufferViewShiftedByOneByteIsRefusedNamingTheMesh) {
  const std::string dir = scratchDir("shifted");
  // The mesh name carries an escape sequence and a newline: shown escaped.
  const std::string gltf = writeTriangle(dir, 0.0, 1, "tri\\u001b[2J\\nX");
  expectRefused(dir, render(gltf, dir), {gltf, "mesh 'tri\\x1b[2J\\nX'", "vertex 0", "world-size limit"});
}

TEST(HostileScene, ExtrasNested20000ArraysDeepAreRefusedBeforeParsing) {
  const std::string dir = scratchDir("nested");
  const std::string deep = R"(,"extras":)" + std::string(20000, '[') + std::string(20000, ']');
  const std::string gltf = writeTriangle(dir, 0.0, 0, "tri", "tri.bin", deep);
  expectRefused(dir, render(gltf, dir), {gltf, "JSON nests more than 512"});
}

TEST(HostileScene, BufferUriNamingADirectoryIsRefusedClearly) {
  const std::string dir = scratchDir("uri_directory");
  fs::create_directories(dir + "/folder.bin");
  const std::string gltf = writeTriangle(dir, 0.0, 0, "tri", "folder.bin");
  expectRefused(dir, render(gltf, dir), {gltf, "buffer 0: uri 'folder.bin' names a directory"});
}

TEST(HostileScene, ExternalPathsAreRefusedWithoutRevealingTheFile) {
  const std::string base = scratchDir("external");
  const std::string dir = base + "/scene";
  fs::create_directories(dir);
  writeTriangle(dir, 0.0, 0);
  fs::rename(dir + "/tri.bin", base + "/outside.bin");  // 37 bytes, outside the glTF's folder
  const std::string secret = readAll(base + "/outside.bin");
  for (const std::string& uri : {std::string("../outside.bin"), base + "/outside.bin", std::string("link.bin")}) {
    SCOPED_TRACE(uri);
    fs::remove(dir + "/link.bin");
    fs::create_symlink(base + "/outside.bin", dir + "/link.bin");
    const std::string gltf = writeTriangle(dir, 0.0, 0, "tri", uri);
    fs::remove(dir + "/tri.bin");
    const Outcome o = expectRefused(dir, render(gltf, dir), {gltf, "buffer 0", "outside the glTF file's folder",
                                                             "--allow-external-paths"});
    EXPECT_EQ(o.err.find("37"), std::string::npos) << "the size is revealed: " << o.err;
    EXPECT_EQ(o.err.find(secret.substr(0, 4)), std::string::npos);
    // Allowed on request: the same scene renders (tinygltf itself joins an
    // absolute URI to the glTF's folder, so that one is not found either way).
    if (uri[0] == '/') continue;
    std::vector<std::string> args = render(gltf, dir);
    args.push_back("--allow-external-paths");
    const Outcome allowed = run(dir, args);
    EXPECT_EQ(allowed.status, 0) << allowed.err;
    fs::remove(dir + "/out.exr");
  }
}

TEST(HostileScene, ControlCharactersOfSettingsKeysAndCameraNamesAreEscaped) {
  const std::string dir = scratchDir("escape_settings");
  writeTriangle(dir, 0.0, 0);
  writeText(dir + "/key.json", R"({"scene":"scene.gltf","evil\u001b[2J\nkey":1})");
  expectRefused(dir, render(dir + "/key.json", dir), {"unknown key 'evil\\x1b[2J\\nkey'"});
  writeText(dir + "/camera.json", R"({"scene":"scene.gltf","camera":"no\u001b]0;title\u0007such"})");
  expectRefused(dir, render(dir + "/camera.json", dir), {"unknown camera 'no\\x1b]0;title\\x07such'"});
}

TEST(HostileScene, FourThousandStackedTransparentQuadsAtMaxLayers4096UnderA256MBudget) {
  const std::string dir = scratchDir("stacked");
  // 4096 quads (two triangles each) at z = -i/1000, half transparent, in front of a camera at z = 3.
  const int quads = 4096;
  std::vector<float> positions;
  std::vector<uint32_t> indices;
  for (int i = 0; i < quads; ++i) {
    const float z = -float(i) / 1000.0f;
    const float corners[4][3] = {{-1, -1, z}, {1, -1, z}, {1, 1, z}, {-1, 1, z}};
    for (const auto& c : corners) positions.insert(positions.end(), c, c + 3);
    const uint32_t b = uint32_t(4 * i);
    for (uint32_t k : {b, b + 1, b + 2, b, b + 2, b + 3}) indices.push_back(k);
  }
  std::string bin(reinterpret_cast<const char*>(positions.data()), positions.size() * 4);
  bin.append(reinterpret_cast<const char*>(indices.data()), indices.size() * 4);
  writeText(dir + "/quads.bin", bin);
  std::ostringstream j;
  j << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],)"
    << R"("nodes":[{"mesh":0},{"camera":0,"translation":[0,0,3]}],)"
    << R"("cameras":[{"type":"perspective","perspective":{"yfov":0.3,"znear":0.1}}],)"
    << R"("materials":[{"alphaMode":"BLEND","pbrMetallicRoughness":{"baseColorFactor":[1,1,1,0.5]}}],)"
    << R"("meshes":[{"name":"quads","primitives":[{"attributes":{"POSITION":0},"indices":1,"material":0}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":)" << 4 * quads
    << R"(,"type":"VEC3","min":[-1,-1,-4.095],"max":[1,1,0]},)"
    << R"({"bufferView":1,"componentType":5125,"count":)" << 6 * quads << R"(,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" << positions.size() * 4 << "},"
    << R"({"buffer":0,"byteOffset":)" << positions.size() * 4 << R"(,"byteLength":)" << indices.size() * 4 << "}],"
    << R"("buffers":[{"uri":"quads.bin","byteLength":)" << bin.size() << "}]}";
  writeText(dir + "/quads.gltf", j.str());
  const std::vector<std::string> args = {"render", dir + "/quads.gltf", "-o", dir + "/out.exr", "--resolution", "4x4",
                                         "--max-layers", "4096", "--no-cluster", "--threads", "1", "--quiet",
                                         "--max-memory", "256M"};
  const std::set<std::string> before = listing(dir);
  const Outcome o = run(dir, args);
  if (o.status == 0) {
    EXPECT_LT(o.maxRssKb, kMaxRefusalRssKb);
  } else {
    // Refused before any work, naming what it needs (more than the budget).
    expectOneCleanErrorLine(o, {"render of 4x4 at maxLayers 4096", "needs ", "more than the memory budget of 256 MiB"});
    EXPECT_EQ(listing(dir), before);
  }
}

namespace {

/// A 2x1 deep file of one sample a pixel (R G B A Z, float), ZIPS: the count
/// table of its one chunk is 8 bytes, stored raw (deflate cannot make it smaller).
std::string smallZipsDeep(const std::string& dir) {
  deep::DeepSample d;
  d.z = d.zBack = 1.0f;
  d.a = 1.0f;
  deep::exr::WriteOptions options;
  options.compression = deep::exr::Compression::kZips;  // one row a chunk
  options.writeMaskAndFlags = false;
  options.writeZBack = false;
  const std::string path = dir + "/small.exr";
  deep::exr::writeDeep(path, deep::DeepImage::fromPixels(deep::Box2i::fromSize(2, 1), {{d}, {d}}), options);
  return path;
}

}  // namespace

TEST(HostileDeepFile, CountsTheirChunkCannotHoldAreRefusedEvenWhenTheFileIsPadded) {
  const std::string dir = scratchDir("padded_counts");
  std::string bytes = readAll(smallZipsDeep(dir));
  // The chunk: y 0, count table size 8, packed size P, unpacked size 40, then
  // the cumulative counts 1, 2. Claim 42 M samples (840 MB of samples) with an
  // unpacked size to match, and pad the file to 800 KB so that the file as a
  // whole could hold them at deflate's best ratio.
  const uint64_t unpacked = 40;
  const int32_t cumulative[2] = {1, 2};
  std::string tail(reinterpret_cast<const char*>(&unpacked), 8);
  tail.append(reinterpret_cast<const char*>(cumulative), 8);
  const size_t at = bytes.find(tail);
  ASSERT_NE(at, std::string::npos);
  const int32_t claims[2] = {1, 42000000};
  const uint64_t claimedBytes = uint64_t(42000000) * 20;
  bytes.replace(at, 8, reinterpret_cast<const char*>(&claimedBytes), 8);
  bytes.replace(at + 8, 8, reinterpret_cast<const char*>(claims), 8);
  bytes.resize(800 * 1024, '\0');
  writeText(dir + "/bomb.exr", bytes);
  fs::remove(dir + "/small.exr");
  for (const char* command : {"info", "flatten", "stats"}) {
    SCOPED_TRACE(command);
    std::vector<std::string> args = {command, dir + "/bomb.exr"};
    if (std::string(command) == "flatten") args.insert(args.end(), {"-o", dir + "/flat.exr"});
    const Outcome o = run(dir, args);
    if (std::string(command) == "info" && o.status == 0) continue;  // info reads the header only
    expectOneCleanErrorLine(o, {dir + "/bomb.exr", "claim 42000000 samples", "bytes can hold as zips"});
    EXPECT_FALSE(fs::exists(dir + "/flat.exr"));
  }
}

TEST(HostileDeepFile, HeaderAttributeDeclaringTwoGigabytesIsRefusedBeforeOpenExrReadsIt) {
  const std::string dir = scratchDir("attribute");
  deep::DeepSample d;
  d.z = d.zBack = 1.0f;
  deep::DeepImage image = deep::DeepImage::fromPixels(deep::Box2i::fromSize(1, 1), {{d}});
  image.attributes()["note"] = "hello";
  deep::exr::writeDeep(dir + "/a.exr", image);
  std::string bytes = readAll(dir + "/a.exr");
  const std::string key = std::string("note\0string\0", 12);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  const int32_t size = 0x7FFFFFFF;
  bytes.replace(at + key.size(), 4, reinterpret_cast<const char*>(&size), 4);
  ASSERT_LT(bytes.size(), 2048u);
  writeText(dir + "/a.exr", bytes);
  for (const char* command : {"info", "stats"}) {
    SCOPED_TRACE(command);
    expectRefused(dir, {command, dir + "/a.exr"},
                  {dir + "/a.exr", "header attribute 'note' (string) declares 2147483647 bytes"});
  }
}

// An input that is a FIFO is refused when it is opened (deep/exr/exr_input.h), without
// waiting for a writer: before, OpenEXR's open of it blocked. A watchdog opens the FIFO for
// writing after 20 s, so a reader that blocks makes the test fail instead of hang.
TEST(HostileDeepFile, AFifoAsInputIsOneLineWithoutBlocking) {
  const std::string dir = scratchDir("fifo_input");
  const std::string out = scratchDir("fifo_input_out");
  const std::string fifo = dir + "/in.exr";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::thread([fifo] {
    std::this_thread::sleep_for(std::chrono::seconds(20));
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }).detach();
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"info", fifo}, {"stats", fifo}, {"flatten", fifo, "-o", out + "/f.exr"}}) {
    SCOPED_TRACE(args[0]);
    expectRefused(dir, args, {fifo + ": is a FIFO, not a regular file"});
    EXPECT_TRUE(fs::is_empty(out));
  }
}

TEST(HostileDeepFile, PartNamesAndTypesFromTheFileAreShownEscaped) {
  const std::string dir = scratchDir("part_name");
  Imf::Header h(2, 1);
  h.setName("evil\x1b[2J\nname");
  h.channels().insert("R", Imf::Channel(Imf::FLOAT));
  {
    float pixels[2] = {0.5f, 0.5f};
    Imf::OutputFile out((dir + "/flat.exr").c_str(), h);
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(pixels), sizeof(float), 2 * sizeof(float)));
    out.setFrameBuffer(fb);
    out.writePixels(1);
  }
  expectRefused(dir, {"stats", dir + "/flat.exr"}, {"not a deep image", "'evil\\x1b[2J\\nname'"});
}

namespace {

/// Replaces the 4-byte int at `at` of `bytes`.
void putInt(std::string& bytes, size_t at, int32_t v) { bytes.replace(at, 4, reinterpret_cast<const char*>(&v), 4); }

/// An empty deep file `side` x `side` (ZIPS, one Z channel): OpenEXR writes one
/// empty row of that width; the file is that header with the windows and the
/// chunk count made `side` rows, then `side` copies of the row's chunk, each
/// with its own y (writing 16384 rows through OpenEXR takes a minute here).
void writeEmptySquare(const std::string& path, int side) {
  {
    Imf::Header h(side, 1);
    h.setType(Imf::DEEPSCANLINE);
    h.compression() = Imf::ZIPS_COMPRESSION;
    h.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    Imf::DeepScanLineOutputFile out(path.c_str(), h);
    std::vector<uint32_t> counts(size_t(side), 0);
    std::vector<float*> z(size_t(side), nullptr);
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), 4, 0));
    fb.insert("Z", Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(z.data()), sizeof(float*), 0, 4));
    out.setFrameBuffer(fb);
    out.writePixels(1);
  }
  const std::string row = readAll(path);
  size_t table = 0;  // the one-entry offset table: the offset just after itself
  for (uint64_t v = 0; table + 8 < row.size(); ++table) {
    std::memcpy(&v, row.data() + table, 8);
    if (v == table + 8) break;
  }
  ASSERT_LT(table + 8, row.size());
  std::string header = row.substr(0, table);
  const std::string chunk = row.substr(table + 8);
  for (const char* window : {"dataWindow", "displayWindow"}) {
    const size_t at = header.find(std::string(window) + std::string("\0box2i\0", 7));
    ASSERT_NE(at, std::string::npos);
    putInt(header, at + std::strlen(window) + 7 + 4 + 12, side - 1);  // maxY
  }
  const size_t count = header.find(std::string("chunkCount\0int\0", 15));
  ASSERT_NE(count, std::string::npos);
  putInt(header, count + 15 + 4, side);
  std::string file = header;
  for (int y = 0; y < side; ++y) {
    const uint64_t offset = header.size() + uint64_t(side) * 8 + uint64_t(y) * chunk.size();
    file.append(reinterpret_cast<const char*>(&offset), 8);
  }
  for (int y = 0; y < side; ++y) {
    std::string c = chunk;
    putInt(c, 0, y);
    file += c;
  }
  writeText(path, file);
}

}  // namespace

TEST(HostileDeepFile, EmptySixteenThousandSquaredDeepFileUnderA256MBudget) {
  const std::string dir = scratchDir("empty_huge");
  const int side = 16384;
  writeEmptySquare(dir + "/empty.exr", side);
  // The file is valid: OpenEXR's own reader gives its size and rows.
  const deep::exr::DeepFileInfo info = deep::exr::readDeepInfo(dir + "/empty.exr");
  EXPECT_EQ(info.dataWindow.width(), side);
  EXPECT_EQ(info.dataWindow.height(), side);
  deep::exr::DeepRowReader rows(dir + "/empty.exr");
  EXPECT_EQ(rows.readRows(side - 1, side - 1).totalSamples(), 0u);
  ASSERT_LT(fs::file_size(dir + "/empty.exr"), 8u << 20);
  for (const char* command : {"stats", "flatten"}) {
    SCOPED_TRACE(command);
    std::vector<std::string> args = {command, dir + "/empty.exr", "--max-memory", "256M"};
    if (std::string(command) == "flatten") args.insert(args.end(), {"-o", dir + "/flat.exr"});
    const std::set<std::string> before = listing(dir);
    const Outcome o = run(dir, args);
    if (o.status == 0) {
      EXPECT_LT(o.maxRssKb, kMaxRefusalRssKb) << command;
      fs::remove(dir + "/flat.exr");
    } else {
      expectOneCleanErrorLine(o, {dir + "/empty.exr", "16384x16384", "needs 4.0 GiB",
                                  "more than the memory budget of 256 MiB"});
      EXPECT_EQ(listing(dir), before);
    }
  }
}

TEST(HostileCli, MaxMemoryValuesAreChecked) {
  const std::string dir = scratchDir("max_memory");
  for (const char* bad : {"12Q", "0", "-5M", "100"}) {
    SCOPED_TRACE(bad);
    const Outcome o = run(dir, {"stats", dir + "/none.exr", "--max-memory", bad});
    EXPECT_EQ(o.status, 2) << o.err;
    EXPECT_NE(o.err.find("--max-memory wants a size"), std::string::npos) << o.err;
  }
}
