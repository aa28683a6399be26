// Tests of `deepref render` as a user runs it: every shipped scene's deep
// output, flattened by `deepref flatten` (an independent code path from the
// renderer's own compositing), reproduces its beauty; every Khronos sample in
// the shared test data renders; broken inputs fail with one error line and
// leave no file behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "deep/exr/deep_exr.h"
#include "tests/cli_test_support.h"

namespace {

namespace fs = std::filesystem;
using deepref::testing::q;
using deepref::testing::runDeeprefSplit;

std::vector<std::string> filesWithExtension(const std::string& dir, const std::string& ext) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ext) out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

double maxRgbaDifference(const deepref::deep::FlatImage& a, const deepref::deep::FlatImage& b) {
  EXPECT_EQ(a.width(), b.width());
  EXPECT_EQ(a.height(), b.height());
  double worst = 0.0;
  for (const char* name : {"R", "G", "B", "A"}) {
    const int ca = a.channelIndex(name), cb = b.channelIndex(name);
    EXPECT_GE(ca, 0);
    EXPECT_GE(cb, 0);
    if (ca < 0 || cb < 0) return 1e30;
    for (int y = a.dataWindow.minY; y <= a.dataWindow.maxY; ++y)
      for (int x = a.dataWindow.minX; x <= a.dataWindow.maxX; ++x)
        worst = std::max(worst, std::fabs(static_cast<double>(a.at(x, y, static_cast<size_t>(ca))) -
                                          b.at(x, y, static_cast<size_t>(cb))));
  }
  return worst;
}

TEST(RenderCommand, EveryShippedSceneFlattensToItsBeautyUnclustered) {
  const auto scenes = filesWithExtension(std::string(DEEPREF_SOURCE_DIR) + "/scenes", ".json");
  ASSERT_GE(scenes.size(), 8u);
  const std::string dir = deepref::testing::scratchDir("render_cli_scenes");
  for (const std::string& scene : scenes) {
    const std::string name = fs::path(scene).stem().string();
    const std::string deep = dir + "/" + name + ".exr";
    const auto r = runDeeprefSplit("render " + q(scene) + " -o " + q(deep) +
                                   " --resolution 24x16 --no-cluster --threads 2 --quiet");
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.err;
    const auto f = runDeeprefSplit("flatten " + q(deep) + " -o " + q(dir + "/" + name + ".flat.exr"));
    ASSERT_EQ(f.exitCode, 0) << name << ": " << f.err;
    const auto beauty = deepref::deep::exr::readFlat(dir + "/" + name + ".beauty.exr");
    const auto flat = deepref::deep::exr::readFlat(dir + "/" + name + ".flat.exr");
    EXPECT_LT(maxRgbaDifference(beauty, flat), 1e-5) << name;
    const auto report = nlohmann::json::parse(deepref::testing::readText(dir + "/" + name + ".report.json"));
    EXPECT_LT(report["integrity"]["maxAbs"].get<double>(), 1e-5) << name;
    EXPECT_EQ(report["fragments"], report["deepSamples"]) << name;  // unclustered: one sample per fragment
    EXPECT_TRUE(fs::exists(dir + "/" + name + ".png")) << name;
  }
}

TEST(RenderCommand, ClusteringReducesSamplesAndReportsItsError) {
  const std::string dir = deepref::testing::scratchDir("render_cli_cluster");
  const auto r = runDeeprefSplit("render " + q(std::string(DEEPREF_SOURCE_DIR) + "/scenes/demo.json") + " -o " +
                                 q(dir + "/demo.exr") + " --resolution 48x27 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto report = nlohmann::json::parse(deepref::testing::readText(dir + "/demo.report.json"));
  EXPECT_LT(report["deepSamples"].get<double>(), 0.5 * report["fragments"].get<double>());
  EXPECT_EQ(report["rays"]["primary"].get<uint64_t>(), 48u * 27u * 64u);
  EXPECT_LT(report["integrity"]["meanAbs"].get<double>(), 0.02);
  const auto& hist = report["samplesPerPixel"]["histogram"];
  uint64_t pixels = 0;
  for (const auto& h : hist) pixels += h.get<uint64_t>();
  EXPECT_EQ(pixels, 48u * 27u);
}

TEST(RenderCommand, RendersEveryKhronosSample) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Box.gltf");
  const std::string dir = deepref::testing::scratchDir("render_cli_khronos");
  for (const std::string& gltf : filesWithExtension(deepref::testing::testdata("gltf"), ".gltf")) {
    const std::string name = fs::path(gltf).stem().string();
    const auto r = runDeeprefSplit("render " + q(gltf) + " -o " + q(dir + "/" + name + ".exr") +
                                   " --resolution 16x12 --quiet");
    EXPECT_EQ(r.exitCode, 0) << name << ": " << r.err;
    for (const char* suffix : {".exr", ".beauty.exr", ".png", ".report.json"})
      EXPECT_TRUE(fs::exists(dir + "/" + name + suffix)) << name << suffix;
  }
}

void expectCleanFailure(const std::string& args, const std::string& dir, const std::string& mention);

TEST(RenderCommand, NoKhronosSampleIsEmptyWithAutomaticFraming) {
  // --camera auto frames every model from a three-quarter view above its front, so a
  // model lying in the XZ plane (TwoSidedPlane) or standing in XY is never seen edge-on.
  DEEPREF_REQUIRE_TESTDATA("gltf/Box.gltf");
  const std::string dir = deepref::testing::scratchDir("render_cli_auto");
  std::vector<std::string> models = filesWithExtension(deepref::testing::testdata("gltf"), ".gltf");
  for (const char* sub : {"TwoSidedPlane/TwoSidedPlane.gltf", "TextureTransformTest/TextureTransformTest.gltf"})
    if (fs::exists(deepref::testing::testdata(std::string("gltf/") + sub)))
      models.push_back(deepref::testing::testdata(std::string("gltf/") + sub));
  for (const std::string& gltf : models) {
    const std::string name = fs::path(gltf).stem().string();
    const auto r = runDeeprefSplit("render " + q(gltf) + " -o " + q(dir + "/" + name + ".exr") +
                                   " --camera auto --resolution 16x12 --spp-per-cell 1 --quiet");
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.err;
    EXPECT_EQ(r.err.find("no samples"), std::string::npos) << name << ": " << r.err;
    const auto report = nlohmann::json::parse(deepref::testing::readText(dir + "/" + name + ".report.json"));
    EXPECT_EQ(report["camera"], "auto") << name;
    EXPECT_GT(report["deepSamples"].get<uint64_t>(), 16u) << name << " renders (nearly) empty";
  }
}

TEST(RenderCommand, AnEmptyImageWarnsNamingTheCamera) {
  // Box.gltf (a unit cube at the origin) behind a camera override at z = 10 looking
  // away from it, towards +Z: nothing is seen, and one warning names the camera.
  DEEPREF_REQUIRE_TESTDATA("gltf/Box.gltf");
  const std::string dir = deepref::testing::scratchDir("render_cli_empty");
  const std::string settings = dir + "/away.json";
  std::ofstream(settings) << R"({"scene": ")" << deepref::testing::testdata("gltf/Box.gltf")
                          << R"(", "camera": {"position": [0, 0, 10], "target": [0, 0, 20]}})";
  const auto r = runDeeprefSplit("render " + q(settings) + " -o " + q(dir + "/empty.exr") +
                                 " --resolution 8x8 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("deepref: warning: the image has no samples at all: camera 'settings'"), std::string::npos)
      << r.err;
}

TEST(RenderCommand, DracoCompressedDuckFailsWithOneLineNamingTheExtension) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Duck-Draco/Duck.gltf");
  const std::string out = deepref::testing::scratchDir("render_cli_draco");
  expectCleanFailure("render " + q(deepref::testing::testdata("gltf/Duck-Draco/Duck.gltf")) + " -o " +
                         q(out + "/duck.exr") + " --resolution 8x8 --quiet",
                     out, "extension 'KHR_draco_mesh_compression' is required but not supported");
}

TEST(RenderCommand, GltfAloneWorksWithDefaultsAndNamesOutputsAfterIt) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxTextured.gltf");
  const std::string dir = deepref::testing::scratchDir("render_cli_defaults");
  const auto r = deepref::testing::runCommand("cd " + q(dir) + " && '" + DEEPREF_CLI + "' render " +
                                              q(deepref::testing::testdata("gltf/BoxTextured.gltf")) + " --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  for (const char* f : {"BoxTextured.deep.exr", "BoxTextured.beauty.exr", "BoxTextured.png", "BoxTextured.report.json"})
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  const auto info = deepref::deep::exr::readDeepInfo(dir + "/BoxTextured.deep.exr");
  EXPECT_EQ(info.dataWindow.width(), 320);  // the settings' default resolution
  EXPECT_EQ(info.dataWindow.height(), 240);
  EXPECT_EQ(info.maskChannels, "deepabuf.sp1/sp2");
}

void expectCleanFailure(const std::string& args, const std::string& dir, const std::string& mention) {
  const auto r = runDeeprefSplit(args);
  EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.err;
  const auto errLines = deepref::testing::lines(r.err);
  ASSERT_EQ(errLines.size(), 1u) << args << "\n" << r.err;
  EXPECT_EQ(errLines[0].rfind("deepref: error:", 0), 0u) << errLines[0];
  EXPECT_NE(errLines[0].find(mention), std::string::npos) << errLines[0];
  size_t leftovers = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ADD_FAILURE() << "left behind: " << e.path();
    ++leftovers;
  }
  EXPECT_EQ(leftovers, 0u);
}

TEST(RenderCommand, BrokenScenesGiveOneErrorLineAndNoFiles) {
  const std::string data = std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/";
  const std::string inputs = deepref::testing::scratchDir("render_cli_broken_inputs");
  const std::string out = deepref::testing::scratchDir("render_cli_broken_out");
  const std::string o = " -o " + q(out + "/x.exr") + " --resolution 8x8 --quiet";
  expectCleanFailure("render " + q(data + "bad_json.gltf") + o, out, "bad_json.gltf");
  expectCleanFailure("render " + q(data + "missing_buffer.gltf") + o, out, "missing_buffer.gltf");
  expectCleanFailure("render " + q(data + "index_out_of_range.gltf") + o, out, "index_out_of_range.gltf");
  expectCleanFailure("render " + q(data + "nan_vertex.gltf") + o, out, "nan_vertex.gltf");
  expectCleanFailure("render " + q(inputs + "/does_not_exist.gltf") + o, out, "does_not_exist.gltf");
  {
    std::ofstream bad(inputs + "/typo.json");
    bad << "{\"scene\": \"" << data << "triangle.gltf\", \"resolutoin\": [8, 8]}\n";
  }
  expectCleanFailure("render " + q(inputs + "/typo.json") + o, out, "resolutoin");
  {
    std::ofstream bad(inputs + "/truncated.json");
    bad << "{\"scene\": \"triangle.gltf\", \"resolution\": [8,";
  }
  expectCleanFailure("render " + q(inputs + "/truncated.json") + o, out, "truncated.json");
}

TEST(RenderCommand, UnknownCameraAndUnwritableOutputFailBeforeRendering) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Cameras.gltf");
  const std::string cams = deepref::testing::testdata("gltf/Cameras.gltf");
  const std::string out = deepref::testing::scratchDir("render_cli_unwritable");
  expectCleanFailure("render " + q(cams) + " --camera nosuch -o " + q(out + "/x.exr") + " --quiet", out,
                     "unknown camera 'nosuch'");
  expectCleanFailure("render " + q(cams) + " -o " + q(out + "/missing_folder/x.exr") + " --quiet", out,
                     "missing_folder");
  expectCleanFailure("render " + q(cams) + " -o " + q(out + "/x.exr") + " --preview " +
                         q(out + "/no/such/dir/p.png") + " --quiet",
                     out, "no/such/dir");
  const auto usage = runDeeprefSplit("render " + q(cams) + " --resolution 0x5 -o " + q(out + "/x.exr"));
  EXPECT_EQ(usage.exitCode, 2) << usage.err;
}

}  // namespace
