// `deepref render --shade-at` run as a user runs it, on tests/data/scenes/
// subdivision_extras.gltf (its meshes subdivided through glTF extras, no lights:
// the headlight, so no shadow rays in either mode). Expectations: the report says
// which mode ran, the micropolygon count does not depend on it, coverage (alpha)
// comes from the hits in both modes, and a bad value is a usage error (exit 2)
// that leaves no output.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "deep/exr/deep_exr.h"
#include "tests/cli_test_support.h"

namespace {

namespace fs = std::filesystem;
using deepref::testing::q;
using deepref::testing::runDeeprefSplit;

const std::string kScene = std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/subdivision_extras.gltf";

nlohmann::json report(const std::string& path) { return nlohmann::json::parse(deepref::testing::readText(path)); }

TEST(RenderShadeAtFlag, VerticesAndHitsDifferOnlyInWhereTheyShade) {
  const std::string dir = deepref::testing::scratchDir("shade_at_cli");
  for (const char* mode : {"hits", "vertices"}) {
    const auto r = runDeeprefSplit("render " + q(kScene) + " -o " + q(dir + "/" + mode + ".exr") +
                                   " --resolution 32x24 --threads 2 --quiet --shade-at " + mode);
    ASSERT_EQ(r.exitCode, 0) << r.err;
  }
  const auto hits = report(dir + "/hits.report.json"), verts = report(dir + "/vertices.report.json");
  EXPECT_EQ(hits["shadeAt"], "hits");
  EXPECT_EQ(verts["shadeAt"], "vertices");
  EXPECT_GT(verts["micropolygons"].get<uint64_t>(), 0u);
  EXPECT_EQ(verts["micropolygons"], hits["micropolygons"]);
  const auto a = deepref::deep::exr::readFlat(dir + "/hits.beauty.exr");
  const auto b = deepref::deep::exr::readFlat(dir + "/vertices.beauty.exr");
  ASSERT_EQ(a.width(), 32);
  ASSERT_EQ(b.width(), 32);
  const int ia = a.channelIndex("A"), ib = b.channelIndex("A");  // files list channels A, B, G, R, Z
  ASSERT_GE(ia, 0);
  ASSERT_GE(ib, 0);
  double alpha = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 32; ++x) {
      EXPECT_FLOAT_EQ(a.at(x, y, size_t(ia)), b.at(x, y, size_t(ib))) << x << "," << y;
      alpha += a.at(x, y, size_t(ia));
    }
  EXPECT_GT(alpha, 10.0);  // the quads are in view
}

TEST(RenderShadeAtFlag, UnknownValueIsAUsageErrorWithNoOutput) {
  const std::string dir = deepref::testing::scratchDir("shade_at_cli_bad");
  const auto r = runDeeprefSplit("render " + q(kScene) + " -o " + q(dir + "/x.exr") + " --shade-at corners --quiet");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("--shade-at"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("corners"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/x.exr"));
}

}  // namespace
