// Broken and hostile VDB volumes in a settings file: each must make `deepref
// render` exit 1 with exactly one error line naming the settings file, the
// volume item and (where there is one) the .vdb file and the grid, leave no
// output file and leave the inputs untouched. Every .vdb is made by
// `deepref makevdb` here (or damaged from one).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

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
  // of a compressed chunk's size changed (offsets 8982 and 8985) makes OpenVDB allocate
  // 0x300120200060200 bytes; std::bad_alloc is caught at the module boundary.
  const std::string dir = setUp("vdb_fuzz_blosc");
  const SplitResult r = runDeeprefSplit("makevdb sphere --resolution 8 -o " + q(dir + "/seed.vdb"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::string bytes = readText(dir + "/seed.vdb");
  ASSERT_EQ(bytes.size(), 10595u) << "the seed's layout changed; re-derive the reproducer";
  bytes[8982] = 1;
  bytes[8985] = 7;
  writeText(dir + "/chunk.vdb", bytes);
  fs::remove(dir + "/seed.vdb");
  expectRefused(dir, R"({"name": "fog", "vdb": "chunk.vdb"})", {"volumes[0]", "chunk.vdb", "grid 'density'"});
}
