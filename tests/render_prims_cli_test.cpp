// `deepref render` on glTF POINTS and LINES / LINE_STRIP / LINE_LOOP (issue 14):
// the shipped particle and hair scenes (motion blurred) give byte-identical files
// with 1 and 2 threads; broken points and curves (too few vertices, NaN, negative
// or huge radii and widths, bad extras, indices out of range, no POSITION) and bad
// `points` / `curves` settings fail with exit status 1 and one escaped error line
// naming the file and the mesh and primitive (or the settings key), leaving no file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli_test_support.h"

namespace fs = std::filesystem;

namespace deepref::testing {
namespace {

void writeText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::set<std::string> listing(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) names.insert(e.path().string());
  return names;
}

/// A glTF with one mesh 'm' of one primitive of `mode`: `positions` (xyz triples; none:
/// no POSITION), `indices` (none: not indexed), a float SCALAR attribute `attribute` with
/// `values` (none: absent), the mesh's `extras` JSON ("" = none). Data in prim.bin.
std::string writePrimitive(const std::string& dir, int mode, const std::vector<float>& positions,
                           const std::vector<uint32_t>& indices = {}, const std::string& attribute = "",
                           const std::vector<float>& values = {}, const std::string& extras = "") {
  std::string bin;
  auto append = [&bin](const void* data, size_t bytes) {
    const size_t offset = bin.size();
    bin.append(static_cast<const char*>(data), bytes);
    return offset;
  };
  std::ostringstream views, accessors, attributes;
  int count = 0;
  auto accessor = [&](size_t offset, size_t bytes, int component, const char* type, size_t n) {
    views << (count ? "," : "") << R"({"buffer":0,"byteOffset":)" << offset << R"(,"byteLength":)" << bytes << "}";
    accessors << (count ? "," : "") << R"({"bufferView":)" << count << R"(,"componentType":)" << component
              << R"(,"count":)" << n << R"(,"type":")" << type << R"("})";
    return count++;
  };
  const size_t vertices = positions.size() / 3;
  if (!positions.empty())
    attributes << R"("POSITION":)"
               << accessor(append(positions.data(), positions.size() * 4), positions.size() * 4, 5126, "VEC3", vertices);
  if (!attribute.empty())
    attributes << (positions.empty() ? "" : ",") << '"' << attribute << R"(":)"
               << accessor(append(values.data(), values.size() * 4), values.size() * 4, 5126, "SCALAR", values.size());
  std::string index;
  if (!indices.empty())
    index = R"(,"indices":)" + std::to_string(accessor(append(indices.data(), indices.size() * 4), indices.size() * 4,
                                                      5125, "SCALAR", indices.size()));
  writeText(dir + "/prim.bin", bin);
  std::ostringstream j;
  j << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],)"
    << R"("nodes":[{"mesh":0},{"camera":0,"translation":[0,0,3]}],)"
    << R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"znear":0.1}}],)"
    << R"("meshes":[{"name":"m",)" << (extras.empty() ? "" : R"("extras":)" + extras + ",")
    << R"("primitives":[{"mode":)" << mode << R"(,"attributes":{)" << attributes.str() << "}" << index << "}]}],"
    << R"("accessors":[)" << accessors.str() << R"(],"bufferViews":[)" << views.str() << "],"
    << R"("buffers":[{"uri":"prim.bin","byteLength":)" << bin.size() << "}]}";
  writeText(dir + "/scene.gltf", j.str());
  return dir + "/scene.gltf";
}

/// Renders `input`; expects exit 1, one "deepref: error:" line without raw control
/// characters containing every one of `expected`, and no new file in `dir`.
void expectRefused(const std::string& dir, const std::string& input, const std::vector<std::string>& expected) {
  const std::set<std::string> before = listing(dir);
  const SplitResult r = runDeeprefSplit("render " + q(input) + " -o " + q(dir + "/out.exr") + " --resolution 8x8 --quiet");
  EXPECT_EQ(r.exitCode, 1) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  EXPECT_EQ(r.err.rfind("deepref: error: ", 0), 0u) << r.err;
  for (size_t i = 0; i + 1 < r.err.size(); ++i)
    EXPECT_GE(static_cast<unsigned char>(r.err[i]), 0x20) << r.err;
  for (const std::string& e : expected) EXPECT_NE(r.err.find(e), std::string::npos) << "no '" << e << "' in: " << r.err;
  EXPECT_EQ(listing(dir), before) << "files changed in " << dir;
}

const std::vector<float> kThree = {-0.5f, 0, 0, 0, 0.3f, 0, 0.5f, 0, 0};  // three vertices

constexpr int kPoints = 0, kLines = 1, kLineLoop = 2, kLineStrip = 3;

TEST(RenderPrimsCli, ValidPointsAndCurvesRender) {  // the base the cases below damage
  for (int mode : {kPoints, kLines, kLineLoop, kLineStrip}) {
    const std::string dir = scratchDir("prims_valid_" + std::to_string(mode));
    const std::string gltf = mode == kLines ? writePrimitive(dir, mode, kThree, {0, 1, 1, 2})
                                            : writePrimitive(dir, mode, kThree, {}, "", {}, R"({"radius":0.1,"width":0.1})");
    const SplitResult r = runDeeprefSplit("render " + q(gltf) + " -o " + q(dir + "/out.exr") + " --resolution 8x8 --quiet");
    EXPECT_EQ(r.exitCode, 0) << mode << ": " << r.err;
    EXPECT_TRUE(fs::exists(dir + "/out.exr")) << mode;
  }
}

TEST(RenderPrimsCli, CurvesWithTooFewVerticesAreRefused) {
  const std::string dir = scratchDir("prims_few");
  const std::vector<float> one = {0, 0, 0};
  expectRefused(dir, writePrimitive(dir, kLineStrip, one), {dir + "/scene.gltf", "mesh 'm' primitive 0", "LINE_STRIP with 1 vertices"});
  expectRefused(dir, writePrimitive(dir, kLines, kThree), {"mesh 'm' primitive 0", "LINES with 3 vertices"});
  expectRefused(dir, writePrimitive(dir, kLineLoop, kThree, {0, 1}), {"mesh 'm' primitive 0", "LINE_LOOP with 2 vertices"});
}

TEST(RenderPrimsCli, PointsWithoutPositionAreRefused) {
  const std::string dir = scratchDir("prims_noposition");
  expectRefused(dir, writePrimitive(dir, kPoints, {}, {}, "_RADIUS", {0.1f, 0.1f}),
                {dir + "/scene.gltf", "mesh 'm' primitive 0", "no POSITION attribute"});
}

TEST(RenderPrimsCli, NanNegativeAndHugeRadiiAndWidthsAreRefused) {
  const std::string dir = scratchDir("prims_sizes");
  const float nan = std::nanf("");
  expectRefused(dir, writePrimitive(dir, kPoints, kThree, {}, "_RADIUS", {0.1f, nan, 0.1f}),
                {dir + "/scene.gltf", "_RADIUS is not finite", "mesh 'm' primitive 0"});
  expectRefused(dir, writePrimitive(dir, kPoints, kThree, {}, "_RADIUS", {0.1f, -0.2f, 0.1f}),
                {"mesh 'm' primitive 0", "_RADIUS of vertex 1 is -0.2"});
  expectRefused(dir, writePrimitive(dir, kLineStrip, kThree, {}, "_WIDTH", {0.1f, 0.1f, 1e30f}),
                {"mesh 'm' primitive 0", "_WIDTH of vertex 2 is"});
  expectRefused(dir, writePrimitive(dir, kPoints, kThree, {}, "", {}, R"({"radius":-1})"),
                {"mesh 'm'", "extras.radius must be a number in [0, 1e+09]"});
  expectRefused(dir, writePrimitive(dir, kLineStrip, kThree, {}, "", {}, R"({"width":"thick"})"),
                {"mesh 'm'", "extras.width must be a number"});
  expectRefused(dir, writePrimitive(dir, kLineStrip, kThree, {}, "", {}, R"({"width":1e300})"),
                {"mesh 'm'", "extras.width must be a number"});
  expectRefused(dir, writePrimitive(dir, kLines, kThree, {0, 1}, "", {}, R"({"taper":2})"),
                {"mesh 'm'", "extras.taper must be a number in [0, 1]"});
}

TEST(RenderPrimsCli, IndicesOutOfRangeAreRefused) {
  const std::string dir = scratchDir("prims_index");
  expectRefused(dir, writePrimitive(dir, kPoints, kThree, {0, 7}), {dir + "/scene.gltf", "mesh 'm' primitive 0", "7"});
  expectRefused(dir, writePrimitive(dir, kLines, kThree, {0, 1, 2, 3}), {"mesh 'm' primitive 0", "3"});
}

TEST(RenderPrimsCli, BadPointsAndCurvesSettingsAreRefused) {
  const std::string dir = scratchDir("prims_settings");
  writePrimitive(dir, kPoints, kThree);
  writeText(dir + "/neg.json", R"({"scene":"scene.gltf","points":{"m":{"radius":-1}}})");
  expectRefused(dir, dir + "/neg.json", {dir + "/neg.json", "'points.m.radius' must be in [0, 1e+09]"});
  writeText(dir + "/key.json", R"({"scene":"scene.gltf","curves":{"m":{"widht":0.1}}})");
  expectRefused(dir, dir + "/key.json", {dir + "/key.json", "unknown key 'curves.m.widht'"});
  writeText(dir + "/kind.json", R"({"scene":"scene.gltf","curves":{"m":{"width":0.1}}})");
  expectRefused(dir, dir + "/kind.json", {dir + "/kind.json", "curves.m", "LINES, LINE_STRIP or LINE_LOOP"});
  writeText(dir + "/taper.json", R"({"scene":"scene.gltf","curves":{"m":{"taper":1.5}}})");
  expectRefused(dir, dir + "/taper.json", {"'curves.m.taper' must be in [0, 1]"});
}

/// Every byte of two files.
bool sameBytes(const std::string& a, const std::string& b) { return readText(a) == readText(b) && !readText(a).empty(); }

TEST(RenderPrimsCli, ParticlesAndHairAreByteIdenticalWithOneAndTwoThreads) {
  for (const char* name : {"particles", "hair"}) {
    const std::string dir = scratchDir(std::string("prims_threads_") + name);
    const std::string settings = std::string(DEEPREF_SOURCE_DIR) + "/scenes/" + name + ".json";
    for (const char* threads : {"1", "2"}) {
      const SplitResult r = runDeeprefSplit("render " + q(settings) + " --resolution 48x36 --quiet --threads " +
                                            threads + " -o " + q(dir + "/t" + threads + ".exr"));
      ASSERT_EQ(r.exitCode, 0) << r.err;
    }
    EXPECT_TRUE(sameBytes(dir + "/t1.exr", dir + "/t2.exr")) << name;
    EXPECT_TRUE(sameBytes(dir + "/t1.beauty.exr", dir + "/t2.beauty.exr")) << name;
  }
}

}  // namespace
}  // namespace deepref::testing
