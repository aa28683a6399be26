// Broken and hostile VDB volumes in a settings file: each must make `deepref
// render` exit 1 with exactly one error line naming the settings file, the
// volume item and (where there is one) the .vdb file and the grid, leave no
// output file and leave the inputs untouched. Every .vdb is made by
// `deepref makevdb` here (or damaged from one).
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "tests/child_process.h"
#include "tests/cli_test_support.h"

namespace fs = std::filesystem;
using namespace deepref::testing;

namespace {

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::set<std::string> listing(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) names.insert(e.path().string() + ":" +
                                                                          std::to_string(e.is_regular_file() ? fs::file_size(e.path()) : 0));
  return names;
}

/// A folder with an empty glTF and a good 16^3 box grid "density" (box.vdb).
std::string setUp(const std::string& name) {
  const std::string dir = scratchDir(name);
  writeText(dir + "/empty.gltf", R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}]})");
  const SplitResult r = runDeeprefSplit("makevdb box --resolution 16 -o " + q(dir + "/box.vdb"));
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  return dir;
}

/// Renders `dir`/s.json whose volumes[0] is `volume`; expects one error line with every `expected` part.
void expectRefused(const std::string& dir, const std::string& volume, const std::vector<std::string>& expected,
                   const std::string& flags = "") {
  writeText(dir + "/s.json", R"({"scene": "empty.gltf", "resolution": [8, 8],
    "camera": {"position": [0, 0, 3], "target": [0, 0, 0]}, "volumes": [)" + volume + "]}");
  const std::set<std::string> before = listing(dir);
  const SplitResult r = runDeeprefSplit("render " + q(dir + "/s.json") + " -o " + q(dir + "/out.deep.exr") + " " + flags);
  EXPECT_EQ(r.exitCode, 1) << r.err;
  const std::vector<std::string> errLines = lines(r.err);
  ASSERT_EQ(errLines.size(), 1u) << r.err;
  EXPECT_EQ(errLines[0].rfind("deepref: error: ", 0), 0u) << errLines[0];
  EXPECT_NE(errLines[0].find("s.json"), std::string::npos) << errLines[0];
  for (const std::string& e : expected) EXPECT_NE(errLines[0].find(e), std::string::npos) << errLines[0];
  EXPECT_EQ(listing(dir), before) << "a file was left, removed or changed";
}

}  // namespace

TEST(HostileVdb, MissingFileNamesTheFileAndTheItem) {
  const std::string dir = setUp("vdb_missing");
  expectRefused(dir, R"({"name": "fog", "vdb": "nothere.vdb"})", {"volumes[0]", "nothere.vdb", "no such VDB file"});
}

TEST(HostileVdb, MissingGridListsTheFilesGrids) {
  const std::string dir = setUp("vdb_nogrid");
  expectRefused(dir, R"({"name": "fog", "vdb": "box.vdb", "grid": "smoke"})",
                {"volumes[0]", "box.vdb", "no grid 'smoke'", "'density'"});
}

TEST(HostileVdb, Vec3AndIntGridsAreTheWrongType) {
  const std::string dir = setUp("vdb_types");
  for (const std::string type : {"vec3", "int"}) {
    const SplitResult r =
        runDeeprefSplit("makevdb box --resolution 8 --type " + type + " -o " + q(dir + "/" + type + ".vdb"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    expectRefused(dir, R"({"name": "fog", "vdb": ")" + type + R"(.vdb"})",
                  {"volumes[0]", type + ".vdb", "grid 'density'", "not a float grid"});
  }
}

TEST(HostileVdb, ZeroNegativeAndNonNumericStepsAreRefused) {
  const std::string dir = setUp("vdb_step");
  expectRefused(dir, R"({"name": "fog", "vdb": "box.vdb", "step": 0})", {"volumes[0].step", "must be in"});
  expectRefused(dir, R"({"name": "fog", "vdb": "box.vdb", "step": -0.1})", {"volumes[0].step", "must be in"});
  expectRefused(dir, R"({"name": "fog", "vdb": "box.vdb", "step": "nan"})", {"volumes[0].step", "must be a number"});
  expectRefused(dir, R"({"name": "fog", "vdb": "box.vdb", "step": 1e-6})", {"volumes[0].step", "too small"});
}

TEST(HostileVdb, CorruptAndTruncatedFilesAreRefused) {
  const std::string dir = setUp("vdb_corrupt");
  const std::string good = readText(dir + "/box.vdb");
  writeText(dir + "/half.vdb", good.substr(0, good.size() / 2));
  writeText(dir + "/head.vdb", good.substr(0, 40));
  std::string flipped = good;
  for (size_t i = good.size() / 3; i < good.size() / 3 + 64 && i < good.size(); ++i) flipped[i] = char(~flipped[i]);
  writeText(dir + "/flipped.vdb", flipped);
  writeText(dir + "/text.vdb", "this is not a VDB file\n");
  for (const std::string name : {"half", "head", "flipped", "text"})
    expectRefused(dir, R"({"name": "fog", "vdb": ")" + name + R"(.vdb"})", {"volumes[0]", name + ".vdb"});
}

TEST(HostileVdb, GridOverTheMemoryBudgetIsRefusedBeforeRendering) {
  const std::string dir = setUp("vdb_memory");
  const SplitResult r = runDeeprefSplit("makevdb box --resolution 128 -o " + q(dir + "/big.vdb"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectRefused(dir, R"({"name": "fog", "vdb": "big.vdb"})", {"volumes[0]", "big.vdb", "memory budget"},
                "--max-memory 4M");
}

TEST(HostileVdb, FileOutsideTheSettingsFolderNeedsAllowExternalPaths) {
  const std::string dir = setUp("vdb_outside");
  fs::create_directories(dir + "/sub");
  fs::copy_file(dir + "/empty.gltf", dir + "/sub/empty.gltf");
  writeText(dir + "/sub/s.json", R"({"scene": "empty.gltf", "resolution": [8, 8],
    "camera": {"position": [0, 0, 3], "target": [0, 0, 0]}, "volumes": [{"name": "fog", "vdb": "../box.vdb"}]})");
  const SplitResult r = runDeeprefSplit("render " + q(dir + "/sub/s.json") + " -o " + q(dir + "/sub/o.deep.exr"));
  EXPECT_EQ(r.exitCode, 1);
  ASSERT_EQ(lines(r.err).size(), 1u) << r.err;
  EXPECT_NE(r.err.find("outside the settings file's folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/sub/o.deep.exr"));
  const SplitResult ok = runDeeprefSplit("render " + q(dir + "/sub/s.json") + " -o " + q(dir + "/sub/o.deep.exr") +
                                         " --allow-external-paths");
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
}

TEST(HostileVdb, FuzzRegressionBloscChunkSizeTooBigIsRefused) {
  // fuzz_vdb's finding (tools/fuzz.sh vdb): a makevdb sphere of 8^3 voxels with two bytes
  // of its lower node's child mask changed (offsets 8982 and 8985: more leaves than the file
  // holds) made OpenVDB read a chunk size from the wrong place and allocate 0x300120200060200
  // bytes; the pre-check now finds the leaves' two masks disagree before OpenVDB reads it.
  const std::string dir = setUp("vdb_fuzz_blosc");
  const SplitResult r = runDeeprefSplit("makevdb sphere --resolution 8 -o " + q(dir + "/seed.vdb"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::string bytes = readText(dir + "/seed.vdb");
  ASSERT_EQ(bytes.size(), 10595u) << "the seed's layout changed; re-derive the reproducer";
  bytes[8982] = 1;
  bytes[8985] = 7;
  writeText(dir + "/chunk.vdb", bytes);
  fs::remove(dir + "/seed.vdb");
  expectRefused(dir, R"({"name": "fog", "vdb": "chunk.vdb"})",
                {"volumes[0]", "chunk.vdb", "grid 'density'", "a leaf's buffer mask at byte 10262",
                 "it differs from the leaf's topology (159 vs 280 active voxels)"});
}

// ---------------------------------------------------------------------------
// Damaged files that OpenVDB 10 would crash on or balloon with (fuzz_vdb's
// findings, tools/fuzz.sh vdb): each is a `deepref makevdb` file with bytes
// changed here, refused by the pre-check before OpenVDB reads it (vdb_precheck.h):
// exit 1, one escaped line naming the file and the grid, no signal, under 256 MB
// of peak memory, no file left. The offsets come from the file format
// (docs/volumes.md, "Damaged files"), found by the strings around them.

namespace {

template <typename T>
void put(std::string& bytes, size_t at, T value) {
  ASSERT_LE(at + sizeof(T), bytes.size());
  std::memcpy(&bytes[at], &value, sizeof(T));
}

template <typename T>
T get(const std::string& bytes, size_t at) {
  T v{};
  if (at + sizeof(T) <= bytes.size()) std::memcpy(&v, &bytes[at], sizeof(T));
  return v;
}

/// Where things are in a one-grid makevdb file (OpenVDB 10's layout).
struct Layout {
  size_t version = 8;         ///< uint32 after the int64 magic number
  size_t gridCount = 0;       ///< int32, after the header and the (empty) file metadata
  size_t gridPos = 0, blockPos = 0, endPos = 0;  ///< the descriptor's three int64 offsets
  size_t gridMetaCount = 0;   ///< uint32 after the grid's uint32 compression flags
  size_t tree = 0;            ///< the tree's int32 buffer count, after the transform
  size_t firstLeafBuffer = 0;  ///< the descriptor's block position: the first leaf's 64-byte mask
};

size_t after(const std::string& bytes, const std::string& text) {
  const size_t at = bytes.find(text);
  EXPECT_NE(at, std::string::npos) << text;
  return at == std::string::npos ? 0 : at + text.size();
}

Layout layout(const std::string& bytes) {
  Layout l;
  // Header: magic 8, version 4, library version 8, grid-offsets flag 1, uuid 36; file metadata count 4.
  l.gridCount = 8 + 4 + 8 + 1 + 36 + 4;
  const size_t type = after(bytes, "Tree_float_5_4_3");
  l.gridPos = type + 4;  // after the empty instance-parent name
  l.blockPos = l.gridPos + 8;
  l.endPos = l.gridPos + 16;
  l.gridMetaCount = size_t(get<int64_t>(bytes, l.gridPos)) + 4;
  l.tree = after(bytes, "UniformScaleTranslateMap") + 6 * 3 * 8;  // six Vec3d
  l.firstLeafBuffer = size_t(get<int64_t>(bytes, l.blockPos));
  return l;
}

class DamagedVdb : public ::testing::Test {
 protected:
  /// A folder with an empty glTF and `kind` made by makevdb; returns its bytes.
  std::string seed(const std::string& name, const std::string& makevdbArgs) {
    dir_ = setUp(name);
    const SplitResult r = runDeeprefSplit("makevdb " + makevdbArgs + " -o " + q(dir_ + "/seed.vdb"));
    EXPECT_EQ(r.exitCode, 0) << r.err;
    std::string bytes = readText(dir_ + "/seed.vdb");
    fs::remove(dir_ + "/seed.vdb");
    fs::remove(dir_ + "/box.vdb");
    return bytes;
  }
  /// Renders a settings file whose volume is `bytes`; expects one clean line with each of `expected`.
  void expectRefused(const std::string& bytes, const std::vector<std::string>& expected,
                     const std::vector<std::string>& flags = {}) {
    writeText(dir_ + "/damaged.vdb", bytes);
    writeText(dir_ + "/s.json", R"({"scene": "empty.gltf", "resolution": [8, 8],
      "camera": {"position": [0, 0, 3], "target": [0, 0, 0]}, "volumes": [{"name": "fog", "vdb": "damaged.vdb"}]})");
    const std::set<std::string> before = listing(dir_);
    std::vector<std::string> args = {"render", dir_ + "/s.json", "-o", dir_ + "/out.deep.exr"};
    args.insert(args.end(), flags.begin(), flags.end());
    const deepref::testing::ChildOutcome m = deepref::testing::runDeeprefChild(args, "/dev/null", dir_ + ".stderr");
    deepref::testing::expectOneCleanErrorLine(m, expected);
    for (const std::string& e : {std::string("volumes[0]"), std::string("damaged.vdb")})
      EXPECT_NE(m.err.find(e), std::string::npos) << m.err;
    EXPECT_EQ(listing(dir_), before) << "a file was left, removed or changed";
    EXPECT_EQ(readText(dir_ + "/damaged.vdb"), bytes) << "the input was changed";
  }
  std::string dir_;
};

}  // namespace

TEST_F(DamagedVdb, BloscChunkSizeFarBeyondTheFile) {
  // fuzz_vdb: "requested allocation size 0x3fa0000000000000" in openvdb::io::bloscFromStream.
  std::string bytes = seed("vdbd_blosc_size", "box --resolution 16");
  const Layout l = layout(bytes);
  put<int64_t>(bytes, l.firstLeafBuffer + 64 + 1, int64_t(0x3fa0000000000000));
  expectRefused(bytes, {"grid 'density'", "a blosc chunk", "needs 4584664420663164928 bytes"});
}

TEST_F(DamagedVdb, BloscChunkSizeJustBeyondTheFile) {
  // A size OpenVDB could allocate (about 1 MB) before finding the data missing.
  std::string bytes = seed("vdbd_blosc_near", "box --resolution 16");
  const Layout l = layout(bytes);
  put<int64_t>(bytes, l.firstLeafBuffer + 64 + 1, int64_t(1) << 20);
  expectRefused(bytes, {"a blosc chunk", "needs 1048576 bytes"});
}

TEST_F(DamagedVdb, UncompressedChunkLongerThanTheLeaf) {
  // fuzz_vdb's heap-buffer-overflow: a "negative" (raw) chunk of more bytes than the
  // leaf's 512 floats, which OpenVDB reads into the leaf's buffer before comparing.
  std::string bytes = seed("vdbd_raw_long", "box --resolution 16");
  const Layout l = layout(bytes);
  put<int64_t>(bytes, l.firstLeafBuffer + 64 + 1, -int64_t(2048 + 64));
  expectRefused(bytes, {"an uncompressed chunk of 2112 bytes where OpenVDB expects 2048"});
}

TEST_F(DamagedVdb, BloscHeaderClaimingMoreBytesThanItsChunk) {
  // blosc_decompress_ctx is not told the chunk's size: it trusts the header's.
  const std::string seedBytes = seed("vdbd_blosc_header", "box --resolution 16");
  std::string bytes = seedBytes;
  const Layout l = layout(bytes);
  const size_t chunk = l.firstLeafBuffer + 64 + 1;
  ASSERT_GT(get<int64_t>(bytes, chunk), 16) << "the constant leaf should be blosc-compressed";
  put<uint32_t>(bytes, chunk + 8 + 12, 1u << 30);
  expectRefused(bytes, {"a blosc chunk's header", "the header says 1073741824 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, chunk + 8 + 8, 0u);  // its block size
  expectRefused(bytes, {"a blosc chunk's header", "an empty block size"});
  bytes = seedBytes;
  put<uint32_t>(bytes, chunk + 8 + 16, 3u);  // its first block's start, inside the header
  expectRefused(bytes, {"a blosc block offset", "outside the chunk"});
  expectRefused("", {"the magic number at byte 0", "needs 8 bytes, the file has 0 left"});
}

TEST_F(DamagedVdb, MetadataNameAndStringLengthsBeyondTheFile) {
  // fuzz_vdb's out-of-memory inputs: uint32 string lengths OpenVDB allocates and fills.
  std::string seedBytes = seed("vdbd_strings", "box --resolution 8");
  std::string bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "density") - 7 - 4, 0xfffffff0u);  // the descriptor's grid name
  expectRefused(bytes, {"a grid name", "needs 4294967280 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "class") - 5 - 4, 0x7ffffff0u);  // a metadata name
  expectRefused(bytes, {"a metadata name", "needs 2147483632 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "fog volume") - 10 - 4, 0xfffffff0u);  // a string value's size
  expectRefused(bytes, {"metadata 'class' ('string')", "needs 4294967280 bytes"});
  bytes = seedBytes;
  const size_t type = after(bytes, "file_compression") + 4;  // its type name "string"
  bytes[type + 5] = 'X';                                     // "strinX": unknown, kept as raw bytes
  put<uint32_t>(bytes, type + 6, 0xfffffff0u);
  expectRefused(bytes, {"metadata 'file_compression' ('strinX')", "needs 4294967280 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "Tree_float_5_4_3") - 16 - 4, 0x65544c10u);  // the descriptor's type name
  expectRefused(bytes, {"a grid type name", "needs 1700023312 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "Tree_float_5_4_3"), 0x6f616c5fu);  // its instance parent's name
  expectRefused(bytes, {"a grid's instance parent name", "needs 1868655711 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "class"), 0x5f656c69u);  // a metadata type name
  expectRefused(bytes, {"a metadata type name", "needs 1600482409 bytes"});
  bytes = seedBytes;
  put<uint32_t>(bytes, after(bytes, "UniformScaleTranslateMap") - 24 - 4, 0x10000000u);  // the map type name
  expectRefused(bytes, {"the transform's map type", "needs 268435456 bytes"});
}

TEST_F(DamagedVdb, DelayedLoadMetadataCountsBeyondTheFile) {
  // DelayedLoadMetadata::readValue resizes its arrays to a uint32 count from the file.
  std::string bytes = seed("vdbd_delayed", "box --resolution 8");
  const size_t count = after(bytes, "__delayedload") + 4;
  put<uint32_t>(bytes, count, 0x7fffffffu);
  expectRefused(bytes, {"the delayed-load array", "needs 2147483647 bytes"});
}

TEST_F(DamagedVdb, CountsAndOffsetsBeyondTheFile) {
  const std::string seedBytes = seed("vdbd_counts", "sphere --resolution 8");
  const Layout l = layout(seedBytes);
  std::string bytes = seedBytes;
  put<uint32_t>(bytes, l.gridMetaCount, 0x40000000u);
  expectRefused(bytes, {"the metadata count", "1073741824 items cannot fit"});
  bytes = seedBytes;
  put<uint32_t>(bytes, l.gridCount - 4, 0x23000000u);  // the file's metadata count
  expectRefused(bytes, {"the metadata count at byte 57", "587202560 items cannot fit"});
  bytes = seedBytes;
  put<int32_t>(bytes, l.gridCount, 0x01000000);
  expectRefused(bytes, {"the grid count", "16777216 grids cannot fit"});
  bytes = seedBytes;
  put<int64_t>(bytes, l.endPos, int64_t(1) << 40);
  expectRefused(bytes, {"a grid's position", "outside the " + std::to_string(bytes.size()) + "-byte file"});
  bytes = seedBytes;
  put<int64_t>(bytes, l.gridPos, -5);
  expectRefused(bytes, {"a grid's position", "outside the"});
  bytes = seedBytes;
  put<int32_t>(bytes, l.tree, 2);  // the tree's buffer count (OpenVDB would warn on stderr)
  expectRefused(bytes, {"the tree's buffer count", "2, not 1"});
  bytes = seedBytes;
  put<uint32_t>(bytes, l.tree + 12, 0x40000000u);  // root children
  expectRefused(bytes, {"the root", "1073741824 children cannot fit"});
  bytes = seedBytes;
  put<uint32_t>(bytes, l.tree + 8, 0xffffffffu);  // root tiles
  expectRefused(bytes, {"the root", "4294967295 tiles"});
}

TEST_F(DamagedVdb, NodesAtUnalignedOrFarCoordinatesAndMasksThatDisagree) {
  const std::string seedBytes = seed("vdbd_nodes", "box --resolution 8");
  const Layout l = layout(seedBytes);
  std::string bytes = seedBytes;
  put<int32_t>(bytes, l.tree + 16, 3);  // the root child's x
  expectRefused(bytes, {"a root child", "not a multiple of 4096"});
  bytes = seedBytes;
  put<int32_t>(bytes, l.tree + 16, int32_t(0x7ffff000));
  expectRefused(bytes, {"a root child", "beyond index +-2^30"});
  bytes = seedBytes;
  bytes[l.tree + 28] = 1;         // the upper node's child mask, bit 0 (already set) ...
  bytes[l.tree + 28 + 4096] = 1;  // ... and its value mask: a child slot that is also an active tile
  expectRefused(bytes, {"an upper node's value mask", "a child slot marked as an active tile"});
  bytes = seedBytes;
  // The lower node follows the upper node's masks, its flag, its chunk's size and
  // the chunk (blosc's 16-byte header of no data).
  const size_t upperChunk = l.tree + 28 + 8192 + 1;
  const size_t lower = upperChunk + 8 + size_t(get<int64_t>(bytes, upperChunk));
  ASSERT_EQ(bytes[lower] & 1, 1) << "the lower node's child mask should hold the leaf at bit 0";
  bytes[lower + 512] = 1;
  expectRefused(bytes, {"a lower node's value mask", "a child slot marked as an active tile"});
  bytes = seedBytes;
  bytes[l.firstLeafBuffer] = char(bytes[l.firstLeafBuffer] ^ 1);  // the leaf's second copy of its mask
  expectRefused(bytes, {"a leaf's buffer mask", "differs from the leaf's topology (511 vs 512 active voxels)"});
}

TEST_F(DamagedVdb, VersionsAndTypesNotModelledAreRefusedByName) {
  const std::string seedBytes = seed("vdbd_versions", "box --resolution 8");
  std::string bytes = seedBytes;
  put<uint32_t>(bytes, 8, 221);
  expectRefused(bytes, {"the file version", "version 221 is not read here (only 222 to 224"});
  bytes = seedBytes;
  put<uint32_t>(bytes, 8, 300);
  expectRefused(bytes, {"version 300 is not read here"});
  bytes = seedBytes;
  bytes[after(bytes, "UniformScaleTranslateMap") - 1] = 'q';
  expectRefused(bytes, {"the transform's map type", "map type 'UniformScaleTranslateMaq' is not known here"});
  bytes = seedBytes;
  bytes[after(bytes, "file_bbox_max") + 4 + 4] = 'x';  // "vec3i" -> "vec3x": unregistered, read as raw bytes
  bytes[after(bytes, "file_bbox_min") + 4 + 3] = '\x1b';  // "vec3i" -> "vec\x1bi": escaped in the message
  put<uint32_t>(bytes, after(bytes, "file_bbox_min") + 4 + 5, 0xfffff000u);
  expectRefused(bytes, {"metadata 'file_bbox_min' ('vec\\x1bi')", "needs 4294963200 bytes"});
  bytes = seedBytes;
  const size_t name = after(bytes, "density") - 7;  // the descriptor's grid name
  bytes.replace(name, 7, "dens\x1b[2");
  expectRefused(bytes, {"no grid 'density'", "'dens\\x1b[2'"});
}

TEST_F(DamagedVdb, AnEmptyNodeBombIsRefusedBeforeAllocatingWithTheSizeItNeeds) {
  // 2,048 upper nodes with empty masks: 8,205 bytes each in the file (origin, two
  // 4 KB masks, a flag, an empty chunk) but about 270 KB each in OpenVDB
  // (sizeof(InternalNode<..., 5>): 32,768 8-byte slots and two masks), about 550 MB
  // in all from a 17 MB file. Under --max-memory 256M it is refused with its size
  // before OpenVDB reads it, so the process stays under 256 MB.
  std::string bytes = seed("vdbd_bomb", "box --resolution 8");
  const Layout l = layout(bytes);
  constexpr int kNodes = 2048;
  std::string tree;
  auto add = [&tree](auto v) { tree.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  add(int32_t(1));           // buffer count
  add(float(0));             // background
  add(uint32_t(0));          // root tiles
  add(uint32_t(kNodes));     // root children
  for (int i = 0; i < kNodes; ++i) {
    add(int32_t((i % 64) * 4096)), add(int32_t((i / 64) * 4096)), add(int32_t(0));
    tree.append(2 * 4096, '\0');  // child and value masks
    add(int8_t(0));               // no inactive values to restore
    add(int64_t(0));              // an empty (zero-byte) blosc chunk: no active values
  }
  bytes = bytes.substr(0, l.tree) + tree;  // no leaves: no buffers
  put<int64_t>(bytes, l.blockPos, int64_t(bytes.size()));
  put<int64_t>(bytes, l.endPos, int64_t(bytes.size()));
  expectRefused(bytes, {"grid 'density' needs", "more than the memory budget of 256 MiB"}, {"--max-memory", "256M"});
  // What it needs: at least the nodes themselves, 2,048 x 270,352 bytes (the size of
  // one such node, as ASan reported it leaked by OpenVDB), 528.0 MiB; at most twice that.
  const std::string err = readText(dir_ + ".stderr");
  const size_t at = err.find("needs ");
  ASSERT_NE(at, std::string::npos);
  const double mib = std::stod(err.substr(at + 6));
  EXPECT_EQ(err.compare(at + 6 + std::to_string(int(mib)).size(), 4, " MiB"), 0) << err;
  EXPECT_GE(mib, 528.0) << err;
  EXPECT_LE(mib, 1056.0) << err;
}

/// Sets DEEPREF_OPENVDB_PLUGIN (renderer/volume/vdb_plugin.h) for the children run in its scope.
class PluginOverride {
 public:
  explicit PluginOverride(const std::string& path) { setenv("DEEPREF_OPENVDB_PLUGIN", path.c_str(), 1); }
  ~PluginOverride() { unsetenv("DEEPREF_OPENVDB_PLUGIN"); }
};

TEST(HostileVdb, AMissingOrForeignOpenVdbPluginIsOneLineNamingIt) {
  const std::string dir = setUp("hostile_vdb_plugin");
  const std::string volume = R"({"name": "box", "vdb": "box.vdb", "grid": "density"})";
  writeText(dir + "/text.so", "not a shared object\n");
  {
    PluginOverride missing(dir + "/none\x1b.so");  // a control character in the path: escaped in the message
    expectRefused(dir, volume, {"volumes[0]", "box.vdb", "OpenVDB support is not available", "none\\x1b.so"});
  }
  {
    PluginOverride text(dir + "/text.so");
    expectRefused(dir, volume, {"OpenVDB support is not available", "cannot load", "text.so"});
  }
  {
    PluginOverride foreign("/lib/x86_64-linux-gnu/libz.so.1");  // loads, but has no plugin entry
    expectRefused(dir, volume, {"OpenVDB support is not available", "libz.so.1", "is not the plugin of this build"});
  }
  {
    PluginOverride missing(dir + "/none.so");  // makevdb too: one line, no file written
    const std::set<std::string> before = listing(dir);
    const SplitResult r = runDeeprefSplit("makevdb box --resolution 4 -o " + q(dir + "/new.vdb"));
    EXPECT_EQ(r.exitCode, 1) << r.err;
    ASSERT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_NE(r.err.find("makevdb: OpenVDB support is not available"), std::string::npos) << r.err;
    EXPECT_EQ(listing(dir), before) << "a file was left";
  }
  // Without the override the build's plugin loads and the same scene renders.
  writeText(dir + "/s.json", R"({"scene": "empty.gltf", "resolution": [8, 8],
    "camera": {"position": [0, 0, 3], "target": [0, 0, 0]}, "volumes": [)" + volume + "]}");
  const SplitResult ok = runDeeprefSplit("render " + q(dir + "/s.json") + " -o " + q(dir + "/out.deep.exr"));
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
}
