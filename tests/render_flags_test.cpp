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
