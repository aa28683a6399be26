// Tests of `deepref render`'s legacy export (--legacy) and clustering flags
// (--depth-tolerance, --normal-angle, --color-tolerance), run through the CLI as
// a user runs them. Expectations come from the file contract and from what the
// flags mean, never from the renderer's own numbers: a legacy file carries no
// mask or flag channels; where every pixel is one opaque full-coverage sample,
// folding coverage changes nothing, so the legacy "over" of the legacy file is
// the beauty; a tighter tolerance never joins more fragments.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "deep/exr/deep_exr.h"
#include "tests/cli_test_support.h"

namespace {

namespace fs = std::filesystem;
using deepref::testing::q;
using deepref::testing::runDeeprefSplit;

std::string scene(const std::string& name) { return std::string(DEEPREF_SOURCE_DIR) + "/scenes/" + name; }

uint64_t deepSamples(const std::string& reportPath) {
  const auto report = nlohmann::json::parse(deepref::testing::readText(reportPath));
  return report["deepSamples"].get<uint64_t>();
}

TEST(RenderLegacyFlag, WritesAPlainOpenExr2FileBesideTheMaskedOne) {
  const std::string dir = deepref::testing::scratchDir("render_flags_legacy_channels");
  const auto r = runDeeprefSplit("render " + q(scene("overlap_b.json")) + " -o " + q(dir + "/b.exr") + " --legacy " +
                                 q(dir + "/b.legacy.exr") + " --resolution 16x12 --threads 2 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto masked = deepref::deep::exr::readDeepInfo(dir + "/b.exr");
  EXPECT_EQ(masked.maskChannels, "deepabuf.sp1/sp2");
  const auto legacy = deepref::deep::exr::readDeepInfo(dir + "/b.legacy.exr");
  EXPECT_EQ(legacy.maskChannels, "");
  EXPECT_EQ(legacy.flagsChannel, "");
  for (const auto& c : legacy.channels) {
    EXPECT_EQ(c.name.rfind("deepabuf", 0), std::string::npos) << c.name;
    EXPECT_EQ(c.name.rfind("deepmeta", 0), std::string::npos) << c.name;
    EXPECT_EQ(c.name.rfind("spmask", 0), std::string::npos) << c.name;
  }
  EXPECT_EQ(legacy.dataWindow.width(), 16);
  EXPECT_EQ(legacy.dataWindow.height(), 12);
  const auto report = nlohmann::json::parse(deepref::testing::readText(dir + "/b.report.json"));
  EXPECT_EQ(report["outputs"]["legacy"], dir + "/b.legacy.exr");
  // Both deep files flatten (masked one exactly, legacy one with "over"): the legacy path is readable.
  const auto f = runDeeprefSplit("flatten --legacy " + q(dir + "/b.legacy.exr") + " -o " + q(dir + "/l.flat.exr"));
  EXPECT_EQ(f.exitCode, 0) << f.err;
}

TEST(RenderLegacyFlag, OneOpaqueFullCoverageObjectFlattensLegacyToTheBeauty) {
  // overlap_b's red square spans x in [-3, 0] + 0.03, y in [-3, 3] at z = 0.5, tilted
  // 12 degrees about Z (scenes/make_scenes.py). An orthographic view of half height
  // 0.4 centred on (-1.5, 0) sees x in about [-2.03, -0.97] (4:3), all inside it, far
  // from every edge: each pixel is 64 identical unlit red hits, clustered into one
  // sample with a full mask, so folding coverage (x 64/64) changes nothing and a
  // plain "over" of the single sample is the beauty bit for bit.
  const std::string dir = deepref::testing::scratchDir("render_flags_legacy_flat");
  {
    std::ofstream settings(dir + "/inside.json");
    settings << "{\"scene\": \"" << scene("overlap_b.gltf") << "\", \"shading\": \"unlit\", \"camera\": {"
             << "\"type\": \"orthographic\", \"position\": [-1.5, 0, 5], \"target\": [-1.5, 0, 0], \"ymag\": 0.4}}\n";
  }
  const auto r = runDeeprefSplit("render " + q(dir + "/inside.json") + " -o " + q(dir + "/in.exr") + " --legacy " +
                                 q(dir + "/in.legacy.exr") + " --resolution 16x12 --threads 2 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(deepSamples(dir + "/in.report.json"), 16u * 12u);  // one sample a pixel, as argued above
  const auto f = runDeeprefSplit("flatten --legacy " + q(dir + "/in.legacy.exr") + " -o " + q(dir + "/in.flat.exr"));
  ASSERT_EQ(f.exitCode, 0) << f.err;
  const auto beauty = deepref::deep::exr::readFlat(dir + "/in.beauty.exr");
  const auto flat = deepref::deep::exr::readFlat(dir + "/in.flat.exr");
  ASSERT_EQ(beauty.width(), flat.width());
  ASSERT_EQ(beauty.height(), flat.height());
  double worst = 0.0, alphaSum = 0.0;
  for (const char* name : {"R", "G", "B", "A"}) {
    const int cb = beauty.channelIndex(name), cf = flat.channelIndex(name);
    ASSERT_GE(cb, 0) << name;
    ASSERT_GE(cf, 0) << name;
    for (int y = beauty.dataWindow.minY; y <= beauty.dataWindow.maxY; ++y)
      for (int x = beauty.dataWindow.minX; x <= beauty.dataWindow.maxX; ++x) {
        const double b = beauty.at(x, y, static_cast<size_t>(cb));
        worst = std::max(worst, std::fabs(b - flat.at(x, y, static_cast<size_t>(cf))));
        if (std::string(name) == "A") alphaSum += b;
      }
  }
  EXPECT_EQ(alphaSum, 16.0 * 12.0);  // the view really is covered: alpha 1 everywhere
  EXPECT_LT(worst, 1e-6);
}

TEST(RenderLegacyFlag, UnwritableLegacyOutputFailsBeforeRenderingAndLeavesNothing) {
  const std::string dir = deepref::testing::scratchDir("render_flags_legacy_unwritable");
  const auto r = runDeeprefSplit("render " + q(scene("overlap_b.json")) + " -o " + q(dir + "/b.exr") + " --legacy " +
                                 q(dir + "/no/such/dir/l.exr") + " --resolution 16x12 --quiet");
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("no/such/dir"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_empty(dir));
  const auto same = runDeeprefSplit("render " + q(scene("overlap_b.json")) + " -o " + q(dir + "/b.exr") +
                                    " --legacy " + q(dir + "/b.exr") + " --resolution 16x12 --quiet");
  EXPECT_EQ(same.exitCode, 2) << same.err;  // one path for two outputs is a usage error
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(RenderClusterFlags, TighterTolerancesGiveAtLeastAsManySamples) {
  // transparent_sphere: a lambert-shaded sphere over a box. Within a pixel the
  // sphere's hits differ in depth, normal and shade, so a zero tolerance on any one
  // of them must split what the defaults (0.05, 30 degrees, 0.05) join: strictly
  // more samples. Very loose tolerances can only join more: at most the default count.
  const std::string dir = deepref::testing::scratchDir("render_flags_tolerances");
  auto samplesWith = [&](const std::string& name, const std::string& flags) {
    const auto r = runDeeprefSplit("render " + q(scene("transparent_sphere.json")) + " -o " +
                                   q(dir + "/" + name + ".exr") + " --resolution 16x12 --threads 2 --quiet " + flags);
    EXPECT_EQ(r.exitCode, 0) << flags << ": " << r.err;
    return deepSamples(dir + "/" + name + ".report.json");
  };
  const uint64_t defaults = samplesWith("defaults", "");
  const uint64_t depth0 = samplesWith("depth0", "--depth-tolerance 0");
  const uint64_t angle0 = samplesWith("angle0", "--normal-angle 0");
  const uint64_t color0 = samplesWith("color0", "--color-tolerance 0");
  const uint64_t loose = samplesWith("loose", "--depth-tolerance 10 --normal-angle 180 --color-tolerance 10");
  EXPECT_GT(depth0, defaults);
  EXPECT_GT(angle0, defaults);
  EXPECT_GT(color0, defaults);
  EXPECT_LE(loose, defaults);
  const auto report = nlohmann::json::parse(deepref::testing::readText(dir + "/loose.report.json"));
  EXPECT_EQ(report["clustering"]["depthTolerance"].get<double>(), 10.0);
  EXPECT_EQ(report["clustering"]["normalAngleDegrees"].get<double>(), 180.0);
  EXPECT_EQ(report["clustering"]["colorTolerance"].get<double>(), 10.0);
}

TEST(RenderClusterFlags, OutOfRangeOrMalformedValuesAreUsageErrors) {
  const std::string dir = deepref::testing::scratchDir("render_flags_bad_values");
  for (const char* flags : {"--depth-tolerance -0.1", "--normal-angle 181", "--normal-angle -1",
                            "--color-tolerance abc", "--depth-tolerance nan", "--color-tolerance inf"}) {
    const auto r = runDeeprefSplit("render " + q(scene("overlap_b.json")) + " -o " + q(dir + "/x.exr") +
                                   " --resolution 16x12 --quiet " + flags);
    EXPECT_EQ(r.exitCode, 2) << flags << ": " << r.err;
    const std::string option = std::string(flags).substr(0, std::string(flags).find(' '));
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
  }
  EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace

namespace {

std::string dataScene(const std::string& name) {
  return std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/" + name;
}

nlohmann::json reportOf(const std::string& path) { return nlohmann::json::parse(deepref::testing::readText(path)); }

/// camera_nodes.gltf (a triangle, two cameras) rendered with `flags` into `dir`/r.exr.
deepref::testing::SplitResult renderTriangle(const std::string& dir, const std::string& flags) {
  return runDeeprefSplit("render " + q(dataScene("camera_nodes.gltf")) + " -o " + q(dir + "/r.exr") +
                         " --threads 2 --quiet " + flags);
}

/// A settings file naming camera_nodes.gltf with `keys`, rendered into `dir`/s.exr.
deepref::testing::SplitResult renderSettings(const std::string& dir, const std::string& keys,
                                             const std::string& flags = "") {
  {
    std::ofstream settings(dir + "/s.json");
    settings << "{\"scene\": \"" << dataScene("camera_nodes.gltf") << "\", " << keys << "}\n";
  }
  return runDeeprefSplit("render " + q(dir + "/s.json") + " -o " + q(dir + "/s.exr") + " --threads 2 --quiet " +
                         flags);
}

// The limits of docs/render-settings.md, the same through the flags and the
// settings file: raysPerCell 1..255, maxLayers 1..4096, each side 1..16384.
// Accepted values render one pixel (or one row) so the test stays small.
TEST(RenderLimits, FlagsAcceptEachLimitAndRefuseOneBeyondAsUsageErrors) {
  const std::string dir = deepref::testing::scratchDir("render_limits_flags");
  const auto ok = renderTriangle(dir, "--resolution 1x1 --spp-per-cell 255 --max-layers 4096");
  ASSERT_EQ(ok.exitCode, 0) << ok.err;
  const auto report = reportOf(dir + "/r.report.json");
  EXPECT_EQ(report["raysPerCell"], 255);
  EXPECT_EQ(report["raysPerPixel"], 64 * 255);
  EXPECT_EQ(report["rays"]["primary"], 64 * 255);
  const auto row = renderTriangle(dir, "--resolution 16384x1");
  ASSERT_EQ(row.exitCode, 0) << row.err;
  EXPECT_EQ(reportOf(dir + "/r.report.json")["resolution"], nlohmann::json::array({16384, 1}));
  const std::string empty = deepref::testing::scratchDir("render_limits_flags_refused");
  for (const char* flags : {"--spp-per-cell 256", "--spp-per-cell 0", "--max-layers 4097", "--max-layers 0",
                            "--resolution 16385x1", "--resolution 1x16385", "--resolution 0x1"}) {
    const auto r = renderTriangle(empty, std::string("--resolution 1x1 ") + flags);
    EXPECT_EQ(r.exitCode, 2) << flags << ": " << r.err;
    const std::string option = std::string(flags).substr(0, std::string(flags).find(' '));
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
  }
  EXPECT_TRUE(fs::is_empty(empty));
}

TEST(RenderLimits, TheSettingsFileAcceptsEachLimitAndRefusesOneBeyond) {
  const std::string dir = deepref::testing::scratchDir("render_limits_settings");
  const auto ok = renderSettings(dir, R"("resolution": [1, 1], "raysPerCell": 255, "maxLayers": 4096)");
  ASSERT_EQ(ok.exitCode, 0) << ok.err;
  EXPECT_EQ(reportOf(dir + "/s.report.json")["raysPerCell"], 255);
  const auto row = renderSettings(dir, R"("resolution": [16384, 1])");
  ASSERT_EQ(row.exitCode, 0) << row.err;
  EXPECT_EQ(reportOf(dir + "/s.report.json")["resolution"], nlohmann::json::array({16384, 1}));
  const std::string bad = deepref::testing::scratchDir("render_limits_settings_refused");
  const std::pair<const char*, const char*> cases[] = {
      {R"("raysPerCell": 256)", "'raysPerCell' must be in 1..255 (got 256)"},
      {R"("raysPerCell": 0)", "'raysPerCell' must be in 1..255 (got 0)"},
      {R"("maxLayers": 4097)", "'maxLayers' must be in 1..4096 (got 4097)"},
      {R"("resolution": [16385, 1])", "'resolution[0]' must be in 1..16384 (got 16385)"}};
  for (const auto& [keys, message] : cases) {
    const auto r = renderSettings(bad, keys);
    EXPECT_EQ(r.exitCode, 1) << keys << ": " << r.err;  // a bad settings file, not a usage error
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
  fs::remove(bad + "/s.json");
  EXPECT_TRUE(fs::is_empty(bad));
}

// camera_nodes.gltf: camera 0 "wide" on node "main", camera 1 "lens" on node
// "cam" (tests/data/scenes/README.md): "cam" names the camera by its node.
TEST(RenderCamera, ACameraOnANodeNamedCamIsChosenByFlagAndBySettingsFile) {
  const std::string dir = deepref::testing::scratchDir("render_camera_node");
  const auto flag = renderTriangle(dir, "--resolution 4x4 --camera cam");
  ASSERT_EQ(flag.exitCode, 0) << flag.err;
  EXPECT_EQ(reportOf(dir + "/r.report.json")["camera"], "lens");
  const auto file = renderSettings(dir, R"("resolution": [4, 4], "camera": "cam")");
  ASSERT_EQ(file.exitCode, 0) << file.err;
  EXPECT_EQ(reportOf(dir + "/s.report.json")["camera"], "lens");
  const auto over = renderSettings(dir, R"("resolution": [4, 4], "camera": "cam")", "--camera main");
  ASSERT_EQ(over.exitCode, 0) << over.err;
  EXPECT_EQ(reportOf(dir + "/s.report.json")["camera"], "wide");  // --camera overrides the file's choice
  const auto index = renderTriangle(dir, "--resolution 4x4 --camera 1");
  ASSERT_EQ(index.exitCode, 0) << index.err;
  EXPECT_EQ(reportOf(dir + "/r.report.json")["camera"], "lens");
  const auto unknown = renderTriangle(dir, "--resolution 4x4 --camera nosuch");
  EXPECT_EQ(unknown.exitCode, 1) << unknown.err;
  EXPECT_NE(unknown.err.find("unknown camera 'nosuch'"), std::string::npos) << unknown.err;
  EXPECT_NE(unknown.err.find("0 'wide' on node 'main', 1 'lens' on node 'cam'"), std::string::npos) << unknown.err;
}

}  // namespace
