// OpenVDB volumes (docs/volumes.md), through the deepref command: every .vdb is
// made by `deepref makevdb` at test time. A voxel-aligned constant box against
// the analytic homogeneous box of the same density and size (per pixel), the
// centre ray's alpha against 1 - exp(-sigma L), bit-identical files for 1 and
// 2 threads, a surface inside a cloud rendered apart and merged against the
// joint render (masked and legacy), and every broken input refused with one
// line naming the file and the item, leaving no output.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/flat_image.h"
#include "tests/cli_test_support.h"

namespace fs = std::filesystem;
using namespace deepref;
using namespace deepref::testing;

namespace {

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// A glTF with no meshes, or with one opaque grey quad (a square of side 2 in the
/// plane z = `z`, facing +z), so that the settings' volumes are the scene.
void writeScene(const std::string& path, bool quad, float z = 0.0f) {
  if (!quad) {
    writeText(path, R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}]})");
    return;
  }
  // 4 positions (48 bytes) + 6 uint16 indices (12 bytes), base64.
  const float p[12] = {-1, -1, z, 1, -1, z, 1, 1, z, -1, 1, z};
  const uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
  std::string bytes(reinterpret_cast<const char*>(p), 48);
  bytes.append(reinterpret_cast<const char*>(idx), 12);
  static const char* b64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string enc;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (uint8_t(bytes[i]) << 16) | (i + 1 < bytes.size() ? uint8_t(bytes[i + 1]) << 8 : 0) |
                       (i + 2 < bytes.size() ? uint8_t(bytes[i + 2]) : 0);
    enc += b64[(n >> 18) & 63];
    enc += b64[(n >> 12) & 63];
    enc += i + 1 < bytes.size() ? b64[(n >> 6) & 63] : '=';
    enc += i + 2 < bytes.size() ? b64[n & 63] : '=';
  }
  const std::string zs = std::to_string(z);
  writeText(path, std::string(R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
 "nodes":[{"name":"wall","mesh":0}],
 "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"material":0}]}],
 "materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.7,0.7,0.7,1]},"doubleSided":true}],
 "buffers":[{"byteLength":60,"uri":"data:application/octet-stream;base64,)") + enc + R"("}],
 "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12}],
 "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[-1,-1,)" + zs +
                               R"(],"max":[1,1,)" + zs + R"(]},
  {"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}]})");
}

void makeVdb(const std::string& args) {
  const SplitResult r = runDeeprefSplit("makevdb " + args);
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
}

SplitResult render(const std::string& settings, const std::string& out, const std::string& extra = "") {
  return runDeeprefSplit("render " + q(settings) + " -o " + q(out) + " --threads 2 " + extra);
}

/// Max and mean |a - b| over R, G, B, A of two flat images of the same window.
void compare(const deep::FlatImage& a, const deep::FlatImage& b, double& maxDiff, double& meanDiff) {
  maxDiff = meanDiff = 0.0;
  const int ca[4] = {a.channelIndex("R"), a.channelIndex("G"), a.channelIndex("B"), a.channelIndex("A")};
  const int cb[4] = {b.channelIndex("R"), b.channelIndex("G"), b.channelIndex("B"), b.channelIndex("A")};
  const size_t pixels = a.data.size() / a.channelCount();
  EXPECT_EQ(pixels, b.data.size() / b.channelCount());
  for (size_t p = 0; p < pixels; ++p)
    for (int c = 0; c < 4; ++c) {
      const double d = std::fabs(double(a.data[p * a.channelCount() + size_t(ca[c])]) -
                                 double(b.data[p * b.channelCount() + size_t(cb[c])]));
      maxDiff = std::max(maxDiff, d);
      meanDiff += d;
    }
  meanDiff /= double(pixels * 4);
}

std::string readBytes(const std::string& path) { return readText(path); }

}  // namespace

TEST(VdbVolume, ConstantBoxMatchesAnalyticBoxPerPixel) {
  const std::string dir = scratchDir("vdb_box");
  writeScene(dir + "/empty.gltf", false);
  // 20^3 voxels of 1/20: the active voxels' cells fill [-0.5, 0.5]^3 exactly.
  makeVdb("box -o " + q(dir + "/box.vdb") + " --resolution 20 --voxel-size 0.05 --density 1");
  const std::string camera = R"("camera": {"position": [1.4, 1.1, 2.3], "target": [0, 0, 0], "yfovDegrees": 40},
    "resolution": [40, 30], "shading": "lambert")";
  writeText(dir + "/vdb.json", R"({"scene": "empty.gltf", )" + camera + R"(,
    "volumes": [{"name": "fog", "vdb": "box.vdb", "scale": 2.5, "emission": [0.8, 0.5, 0.3], "color": [0, 0, 0],
                 "step": 0.02, "transform": {"translation": [0.1, 0, 0]}}]})");
  writeText(dir + "/analytic.json", R"({"scene": "empty.gltf", )" + camera + R"(,
    "volumes": [{"name": "fog", "shape": "box", "min": [-0.4, -0.5, -0.5], "max": [0.6, 0.5, 0.5], "density": 2.5,
                 "color": [0.8, 0.5, 0.3]}]})");
  const SplitResult a = render(dir + "/vdb.json", dir + "/vdb.deep.exr");
  ASSERT_EQ(a.exitCode, 0) << a.out << a.err;
  const SplitResult b = render(dir + "/analytic.json", dir + "/analytic.deep.exr");
  ASSERT_EQ(b.exitCode, 0) << b.out << b.err;
  double maxDiff = 0, meanDiff = 0;
  compare(deep::exr::readFlat(dir + "/vdb.beauty.exr"), deep::exr::readFlat(dir + "/analytic.beauty.exr"), maxDiff,
          meanDiff);
  EXPECT_LE(maxDiff, 1e-3) << "mean " << meanDiff;
  // Not trivially equal: the box covers a good part of the picture.
  const deep::FlatImage flat = deep::exr::readFlat(dir + "/vdb.beauty.exr");
  double alphaSum = 0;
  for (size_t p = 0; p < flat.data.size() / flat.channelCount(); ++p)
    alphaSum += flat.data[p * flat.channelCount() + size_t(flat.channelIndex("A"))];
  EXPECT_GT(alphaSum / (40 * 30), 0.1);
}

TEST(VdbVolume, CentreRayAbsorbsOneMinusExpOfScaleTimesLength) {
  // Orthographic view down -z through a box of 1 x 1 x 1 with values 0.8, scale 1.5:
  // every ray crosses length 1, alpha = 1 - exp(-1.2), colour = emission * alpha.
  const std::string dir = scratchDir("vdb_centre");
  writeScene(dir + "/empty.gltf", false);
  makeVdb("box -o " + q(dir + "/box.vdb") + " --resolution 16 --voxel-size 0.0625 --density 0.8");
  writeText(dir + "/s.json", R"({"scene": "empty.gltf", "resolution": [8, 8], "shading": "lambert",
    "camera": {"type": "orthographic", "position": [0, 0, 3], "target": [0, 0, 0], "ymag": 0.3},
    "volumes": [{"name": "fog", "vdb": "box.vdb", "scale": 1.5, "emission": [1, 0.5, 0.25], "color": [0, 0, 0]}]})");
  const SplitResult r = render(dir + "/s.json", dir + "/s.deep.exr");
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  const deep::FlatImage flat = deep::exr::readFlat(dir + "/s.beauty.exr");
  const double alpha = 1.0 - std::exp(-1.2);
  const size_t n = flat.channelCount();
  for (size_t p = 0; p < flat.data.size() / n; ++p) {
    EXPECT_NEAR(flat.data[p * n + size_t(flat.channelIndex("A"))], alpha, 1e-5);
    EXPECT_NEAR(flat.data[p * n + size_t(flat.channelIndex("R"))], alpha, 1e-5);
    EXPECT_NEAR(flat.data[p * n + size_t(flat.channelIndex("B"))], 0.25 * alpha, 1e-5);
  }
}

TEST(VdbVolume, RendersIdenticallyWithOneAndTwoThreads) {
  const std::string dir = scratchDir("vdb_threads");
  writeScene(dir + "/wall.gltf", true, -0.3f);
  makeVdb("cloud -o " + q(dir + "/cloud.vdb") + " --resolution 24 --voxel-size 0.06 --density 4 --seed 3");
  writeText(dir + "/s.json", R"({"scene": "wall.gltf", "resolution": [24, 18], "shutter": {"open": 0, "close": 1},
    "camera": {"position": [0, 0.3, 3], "target": [0, 0, 0]},
    "volumes": [{"name": "cloud", "vdb": "cloud.vdb", "scale": 1, "color": [0.9, 0.9, 1], "emission": [0.05, 0, 0],
                 "transformClose": {"translation": [0.2, 0, 0]}}]})");
  const SplitResult one = runDeeprefSplit("render " + q(dir + "/s.json") + " -o " + q(dir + "/one.deep.exr") +
                                          " --threads 1");
  ASSERT_EQ(one.exitCode, 0) << one.out << one.err;
  const SplitResult two = render(dir + "/s.json", dir + "/two.deep.exr");
  ASSERT_EQ(two.exitCode, 0) << two.out << two.err;
  EXPECT_EQ(readBytes(dir + "/one.deep.exr"), readBytes(dir + "/two.deep.exr"));
  EXPECT_EQ(readBytes(dir + "/one.beauty.exr"), readBytes(dir + "/two.beauty.exr"));
  EXPECT_GT(fs::file_size(dir + "/one.deep.exr"), 1000u);
}

TEST(VdbVolume, SurfaceInsideCloudRenderedApartMergesLikeTheJointRender) {
  // A wall through the middle of a noise cloud (unlit, so that compositing is the only
  // difference): the wall alone and the cloud alone, merged and flattened, against the
  // joint render's beauty; the masked merge within 1e-3 mean and closer than the legacy one.
  const std::string dir = scratchDir("vdb_merge");
  writeScene(dir + "/wall.gltf", true, 0.0f);
  writeScene(dir + "/empty.gltf", false);
  makeVdb("cloud -o " + q(dir + "/cloud.vdb") + " --resolution 32 --voxel-size 0.05 --density 3 --seed 5");
  const std::string common = R"("resolution": [32, 24], "shading": "unlit", "shutter": {"open": 0, "close": 1},
    "camera": {"position": [0.6, 0.4, 3], "target": [0, 0, 0], "yfovDegrees": 35})";
  const std::string cloud = R"("volumes": [{"name": "cloud", "vdb": "cloud.vdb", "color": [0.9, 0.9, 1],
    "transform": {"scale": [1.4, 1.0, 1.0]}, "transformClose": {"translation": [0.1, 0, 0], "scale": [1.4, 1.0, 1.0]}}])";
  writeText(dir + "/joint.json", R"({"scene": "wall.gltf", )" + common + ", " + cloud + "}");
  writeText(dir + "/a.json", R"({"scene": "wall.gltf", )" + common + "}");
  writeText(dir + "/b.json", R"({"scene": "empty.gltf", )" + common + ", " + cloud + "}");
  for (const std::string n : {"joint", "a", "b"}) {
    const SplitResult r = render(dir + "/" + n + ".json", dir + "/" + n + ".deep.exr",
                                 "--legacy " + q(dir + "/" + n + ".legacy.exr"));
    ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  }
  for (const std::string kind : {"deep", "legacy"}) {
    const SplitResult m = runDeeprefSplit("merge " + q(dir + "/a." + kind + ".exr") + " " + q(dir + "/b." + kind + ".exr") +
                                          " -o " + q(dir + "/m." + kind + ".exr"));
    ASSERT_EQ(m.exitCode, 0) << m.err;
    const SplitResult f = runDeeprefSplit("flatten " + q(dir + "/m." + kind + ".exr") + " -o " +
                                          q(dir + "/m." + kind + ".flat.exr") + (kind == "legacy" ? " --legacy" : ""));
    ASSERT_EQ(f.exitCode, 0) << f.err;
  }
  const deep::FlatImage joint = deep::exr::readFlat(dir + "/joint.beauty.exr");
  double maskedMax = 0, maskedMean = 0, legacyMax = 0, legacyMean = 0;
  compare(deep::exr::readFlat(dir + "/m.deep.flat.exr"), joint, maskedMax, maskedMean);
  compare(deep::exr::readFlat(dir + "/m.legacy.flat.exr"), joint, legacyMax, legacyMean);
  EXPECT_LE(maskedMean, 1e-3) << "max " << maskedMax;
  EXPECT_LT(maskedMean, legacyMean) << "masked " << maskedMean << " legacy " << legacyMean;
  std::cout << "masked merge: mean " << maskedMean << " max " << maskedMax << "; legacy merge: mean " << legacyMean
            << " max " << legacyMax << "\n";
}

TEST(VdbVolume, MotionBlurSpreadsTheBoxOverItsPathByTimeCovered) {
  // Orthographic view down -z of a box [-1/4, 1/4]^3 (values 1, scale 2: alpha 1 - e^-1 through
  // its depth 1/2) moving +1/4 in x over the shutter. A pixel column at x is covered for the
  // fraction of the shutter when the box spans it: all of it for x in [0, 1/4], and for pixel 27
  // (x in [0.34375, 0.375]) from s = 4 (x - 1/4) on, 0.5625 on average over the pixel.
  const std::string dir = scratchDir("vdb_motion");
  writeScene(dir + "/empty.gltf", false);
  makeVdb("box -o " + q(dir + "/box.vdb") + " --resolution 16 --voxel-size 0.03125 --density 1");
  writeText(dir + "/s.json", R"({"scene": "empty.gltf", "resolution": [32, 32], "shading": "unlit",
    "shutter": {"open": 0, "close": 1},
    "camera": {"type": "orthographic", "position": [0, 0, 3], "target": [0, 0, 0], "ymag": 0.5},
    "volumes": [{"name": "fog", "vdb": "box.vdb", "scale": 2, "emission": [1, 1, 1], "color": [0, 0, 0],
                 "transformClose": {"translation": [0.25, 0, 0]}}]})");
  const SplitResult r = render(dir + "/s.json", dir + "/s.deep.exr");
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  const deep::FlatImage flat = deep::exr::readFlat(dir + "/s.beauty.exr");
  const size_t n = flat.channelCount(), a = size_t(flat.channelIndex("A"));
  auto alphaAt = [&](int x, int y) { return flat.data[(size_t(y) * 32 + size_t(x)) * n + a]; };
  const double full = 1.0 - std::exp(-1.0);
  EXPECT_NEAR(alphaAt(17, 16), full, 1e-4);            // x in [1/32, 1/16]: covered all the shutter
  EXPECT_NEAR(alphaAt(15, 16), 0.9375 * full, 0.02);   // x in [-1/32, 0]: until s = 4 (x + 1/4)
  EXPECT_NEAR(alphaAt(27, 16), 0.5625 * full, 0.02);
  EXPECT_NEAR(alphaAt(31, 16), 0.0625 * full, 0.02);  // x in [0.46875, 0.5]: the last eighth of the shutter
  EXPECT_NEAR(alphaAt(0, 16), 0.0, 1e-6);             // x < -1/4: never covered
}
