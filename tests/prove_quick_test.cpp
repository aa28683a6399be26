// `deepref prove --quick` on small versions of the proof scenes: the command's
// claims hold (exit 0), the report has its three tables and pictures, and the
// files it leaves behind are re-checked here, flattened by this test, against
// the issue's thresholds and values derived by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tests/test_support.h"

namespace deepref::deep {
namespace {

namespace fs = std::filesystem;

/// Max and mean over R, G, B, A of |flatten(deep) - beauty|.
std::pair<double, double> flattenedError(const DeepImage& deep, const FlatImage& beauty, FlattenMode mode) {
  double maxAbs = 0, sum = 0;
  size_t n = 0;
  const Box2i& w = deep.dataWindow();
  const int c[4] = {beauty.channelIndex("R"), beauty.channelIndex("G"), beauty.channelIndex("B"),
                    beauty.channelIndex("A")};
  for (int y = w.minY; y <= w.maxY; ++y) {
    for (int x = w.minX; x <= w.maxX; ++x) {
      const ConstPixelRef p = deep.pixel(x, y);
      const FlatPixel f =
          mode == FlattenMode::kExact ? flattenPixel(p.samples, p.count) : flattenPixelLegacy(p.samples, p.count);
      const float got[4] = {f.r, f.g, f.b, f.a};
      for (int k = 0; k < 4; ++k) {
        const double d = std::fabs(got[k] - beauty.at(x, y, static_cast<size_t>(c[k])));
        maxAbs = std::max(maxAbs, d);
        sum += d;
        ++n;
      }
    }
  }
  return {maxAbs, sum / static_cast<double>(n)};
}

void checkReport(const std::string& dir_) {
  std::ifstream in(dir_ + "/report.md");
  std::stringstream text;
  text << in.rdbuf();
  const std::string report = text.str();
  for (const char* heading : {"## 1. Integrity", "## 2. Deep compositing", "## 3. Sample collapsing", "## Claims"})
    EXPECT_NE(report.find(heading), std::string::npos) << heading;
  EXPECT_EQ(report.find("FAILED"), std::string::npos);
  for (const char* png : {"abut/joint_unlit.png", "abut/merged_masked.png", "abut/merged_legacy.png",
                          "abut/diff_masked.png", "abut/diff_legacy.png", "motion/spp_clustered.png",
                          "transparent/beauty.png"})
    EXPECT_TRUE(fs::exists(dir_ + "/" + png)) << png;
}

void checkSeam(const std::string& dir_) {
  // Red covering a fraction f of a pixel in front of blue covering the rest:
  // legacy gives f red + (1 - f)(1 - f) blue, alpha f + (1 - f)^2, an error of
  // f (1 - f) in B and A: at most 0.25, reached where the edge halves a pixel
  // (f = 32/64 happens along a slanted edge). With masks the merge is exact.
  for (const char* scene : {"abut", "hide"}) {
    const std::string d = dir_ + "/" + scene;
    const FlatImage joint = exr::readFlat(d + "/AB_unlit.beauty.exr");
    const auto masked = flattenedError(exr::readDeep(d + "/A_plus_B.exr"), joint, FlattenMode::kExact);
    EXPECT_LE(masked.second, 1e-4) << scene;
    const auto legacy = flattenedError(exr::readDeep(d + "/A_plus_B_legacy.exr"), joint, FlattenMode::kLegacy);
    EXPECT_LE(legacy.first, 0.25 + 1e-5) << scene;
    EXPECT_GE(legacy.first, 0.24) << scene;
    EXPECT_GE(legacy.second, 10 * masked.second) << scene;
  }
}

void checkIntegrityAndCollapsing(const std::string& dir_) {
  for (const char* scene : {"abut", "intersect", "spheres", "transparent", "motion"}) {
    const std::string d = dir_ + "/" + scene;
    const FlatImage beauty = exr::readFlat(d + "/AB_unclustered.beauty.exr");
    const DeepImage naive = exr::readDeep(d + "/AB_unclustered.exr");
    const DeepImage clustered = exr::readDeep(d + "/AB.exr");
    EXPECT_LE(flattenedError(naive, beauty, FlattenMode::kExact).first, 1e-5) << scene;
    EXPECT_LE(flattenedError(clustered, beauty, FlattenMode::kExact).second, 1e-3) << scene;
    if (std::string(scene) != "transparent") {
      EXPECT_GE(static_cast<double>(naive.totalSamples()), 20.0 * static_cast<double>(clustered.totalSamples()))
          << scene;
    }
  }
}

// Particles (POINTS) and hair (LINES) in front of and over a surface rendered apart:
// flattened unclustered deep files reproduce the beauty, clustered ones within the default
// bound, and the masked merge with the background is closer to the joint render than the legacy one.
void checkParticlesAndHair(const std::string& dir_) {
  for (const char* scene : {"particles", "hair"}) {
    const std::string d = dir_ + "/" + scene;
    const FlatImage beauty = exr::readFlat(d + "/AB_unclustered.beauty.exr");
    EXPECT_LE(flattenedError(exr::readDeep(d + "/AB_unclustered.exr"), beauty, FlattenMode::kExact).first, 1e-5) << scene;
    const FlatImage clusteredBeauty = exr::readFlat(d + "/AB.beauty.exr");
    EXPECT_LE(flattenedError(exr::readDeep(d + "/AB.exr"), clusteredBeauty, FlattenMode::kExact).first, 1e-3 + 1e-6)
        << scene;
    const FlatImage joint = exr::readFlat(d + "/AB_unlit.beauty.exr");
    const auto masked = flattenedError(exr::readDeep(d + "/A_plus_B.exr"), joint, FlattenMode::kExact);
    const auto legacy = flattenedError(exr::readDeep(d + "/A_plus_B_legacy.exr"), joint, FlattenMode::kLegacy);
    EXPECT_LT(masked.second, legacy.second) << scene;
  }
}

void checkObjectIds(const std::string& dir_) {
  const DeepImage image = exr::readDeep(dir_ + "/abut/AB_unlit.exr");
  ASSERT_EQ(image.layout().idChannels, std::vector<std::string>{"objectid"});
  ASSERT_TRUE(image.idManifest().count("objectid"));
  std::vector<std::string> names;
  for (const auto& [id, name] : image.idManifest().at("objectid")) names.push_back(name);
  // The two nodes of abut.gltf (make_proof_scenes.py): nearLeft (red) and farRight (blue).
  EXPECT_NE(std::find(names.begin(), names.end(), "nearLeft"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "farRight"), names.end());
  // Every sample's id is one the manifest names, and red samples are nearLeft's.
  for (size_t i = 0; i < image.totalSamples(); ++i) {
    const uint32_t id = image.allIds()[i];
    ASSERT_TRUE(image.idManifest().at("objectid").count(id)) << id;
    const DeepSample& s = image.allSamples()[i];
    if (s.r > s.b) {
      EXPECT_EQ(image.idManifest().at("objectid").at(id), "nearLeft");
    }
  }
}

// One run of the command (ctest starts every TEST in its own process, so the
// checks share a single test rather than running the proofs four times).
TEST(ProveCommand, HoldsEveryClaimOnTheQuickScenes) {
  const std::string dir = deepref::testing::scratchDir("prove_quick");
  const std::string scenes = std::string(DEEPREF_SOURCE_DIR) + "/scenes/proofs";
  const deepref::testing::CommandResult r =
      deepref::testing::runDeepref("prove '" + dir + "' --quick --threads 2 --scenes '" + scenes + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  {
    SCOPED_TRACE("report: three tables, no failed claim, pictures");
    checkReport(dir);
  }
  {
    SCOPED_TRACE("abutting / hiding parts: exact with masks, the f(1-f) seam without");
    checkSeam(dir);
  }
  {
    SCOPED_TRACE("integrity and sample collapsing, re-measured from the files");
    checkIntegrityAndCollapsing(dir);
  }
  {
    SCOPED_TRACE("particles and hair: integrity, and masked merges closer than legacy ones");
    checkParticlesAndHair(dir);
  }
  {
    SCOPED_TRACE("objectid channel and idmanifest read back");
    checkObjectIds(dir);
  }
}

TEST(ProveCommand, RejectsAMissingSceneFolderWithOneErrorLine) {
  const std::string dir = deepref::testing::scratchDir("prove_missing");
  const deepref::testing::CommandResult r =
      deepref::testing::runDeepref("prove '" + dir + "' --quick --scenes '" + dir + "/nothing'");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("deepref: error: prove: scene settings"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir + "/report.md"));
}

}  // namespace
}  // namespace deepref::deep
