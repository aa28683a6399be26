// Screen-space dicing: every diced edge within the shading rate on screen, for
// several camera distances and with motion; the micropolygon caps and their warning.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref::renderer;
using deepref::testing::cubeMesh;
using deepref::testing::lookAtSample;

/// The test's own measure: longest diced edge over the samples, projecting with the
/// sample matrices directly (every vertex here is in front of the camera).
float longestEdgePixels(const DicedMesh& d, const std::vector<ShutterSample>& samples) {
  float longest = 0;
  for (const ShutterSample& s : samples) {
    std::vector<glm::vec2> raster;
    for (const glm::vec3& p : d.positions) {
      const glm::vec4 c = s.worldToRaster * s.objectToWorld * glm::vec4(p, 1.0f);
      EXPECT_GT(c.w, 0.0f);
      raster.emplace_back(c.x / c.w, c.y / c.w);
    }
    for (size_t q = 0; q < d.quads.size(); q += 4)
      for (int i = 0; i < 4; ++i)
        longest = std::max(longest, glm::length(raster[d.quads[q + i]] - raster[d.quads[q + (i + 1) % 4]]));
  }
  return longest;
}

class ShadingRate : public ::testing::TestWithParam<DicingParams::Mode> {};

TEST_P(ShadingRate, KeepsEveryDicedEdgeWithinRateAtThreeDistances) {
  size_t previous = SIZE_MAX;
  for (float distance : {4.0f, 8.0f, 16.0f}) {
    for (float rate : {1.0f, 2.5f}) {
      Mesh cube = cubeMesh();
      cube.subdivision.shadingRate = rate;
      DicingParams params;
      params.mode = GetParam();
      params.shutter = {lookAtSample({0.3f * distance, 0.4f * distance, distance}, 64, 48)};
      DicingBudget budget;
      const DicedMesh d = dice(cube, params, budget);
      const float measured = longestEdgePixels(d, params.shutter);
      EXPECT_LE(measured, rate) << "distance " << distance << " rate " << rate;
      EXPECT_FLOAT_EQ(d.maxEdgePixels, measured);
      EXPECT_TRUE(budget.warnings.empty());
      // Not wildly over-diced either: one level less would have been enough only if
      // the longest edge were under half the rate; allow the chord estimate a margin.
      EXPECT_GT(measured, rate / 4.0f) << "distance " << distance;
      if (rate == 1.0f) {
        EXPECT_LT(d.micropolygonCount(), previous) << "farther should be coarser";
        previous = d.micropolygonCount();
      }
    }
  }
}

TEST_P(ShadingRate, CoversMotionOverTheShutter) {
  // The cube moves towards the camera over the shutter: the closest time decides.
  Mesh cube = cubeMesh();
  DicingParams params;
  params.mode = GetParam();
  const glm::vec3 eye(0.0f, 1.0f, 10.0f);
  params.shutter = {lookAtSample(eye, 64, 64, glm::mat4(1.0f)),
                    lookAtSample(eye, 64, 64, glm::translate(glm::mat4(1.0f), {0, 0, 7}))};
  DicingBudget budget;
  const DicedMesh moving = dice(cube, params, budget);
  EXPECT_LE(longestEdgePixels(moving, params.shutter), 1.0f);
  DicingParams still = params;
  still.shutter.resize(1);
  const DicedMesh atStart = dice(cube, still, budget);
  EXPECT_GT(longestEdgePixels(atStart, params.shutter), 1.0f) << "the start alone is too coarse";
  EXPECT_GT(moving.micropolygonCount(), atStart.micropolygonCount());
}

INSTANTIATE_TEST_SUITE_P(Dice, ShadingRate,
                         ::testing::Values(DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive));

TEST(Dice, PerMeshCapLowersTheRateAndWarnsNamingTheMesh) {
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    Mesh cube = cubeMesh();
    cube.name = "bigCube";
    DicingParams params;
    params.mode = mode;
    params.shutter = {lookAtSample({0, 0, 5}, 256, 256)};
    params.maxMicropolygonsPerMesh = 500;
    DicingBudget budget;
    const DicedMesh d = dice(cube, params, budget);
    EXPECT_LE(d.micropolygonCount(), 500u);
    ASSERT_EQ(budget.warnings.size(), 1u);
    EXPECT_NE(budget.warnings[0].find("mesh 'bigCube'"), std::string::npos) << budget.warnings[0];
    EXPECT_GT(d.maxEdgePixels, 1.0f);  // the cap costs resolution
  }
}

TEST(Dice, WarnsWhenTheRateIsNotReachedWithoutACap) {
  Mesh cube = cubeMesh();
  DicingParams params;
  params.shutter = {lookAtSample({0, 0, 5}, 256, 256)};
  params.maxEdgeRate = 2;  // far too few segments per edge for 256 pixels
  DicingBudget budget;
  const DicedMesh d = dice(cube, params, budget);
  EXPECT_GT(d.maxEdgePixels, 1.0f);
  ASSERT_EQ(budget.warnings.size(), 1u);
  EXPECT_NE(budget.warnings[0].find("mesh 'cube': longest diced edge"), std::string::npos) << budget.warnings[0];
}

// A strip of 40 unit quads along x, only the first few in view: with the image size
// given, the off-screen part is diced 8x coarser, the visible part still within the rate.
TEST(Dice, OffscreenPartsAreDicedCoarser) {
  Mesh strip;
  strip.name = "strip";
  for (int x = 0; x <= 40; ++x) {
    strip.positions.emplace_back(float(x) - 2.0f, -0.5f, 0.0f);
    strip.positions.emplace_back(float(x) - 2.0f, 0.5f, 0.0f);
  }
  for (uint32_t x = 0; x < 40; ++x) {
    strip.indices.insert(strip.indices.end(), {2 * x, 2 * x + 2, 2 * x + 3, 2 * x + 1});
    strip.faceSizes.push_back(4);
  }
  strip.subdivision.enabled = true;
  DicingParams params;
  params.shutter = {lookAtSample({0, 0, 6}, 64, 64)};
  DicingBudget budget;
  const DicedMesh all = dice(strip, params, budget);
  params.rasterSize = {64, 64};
  const DicedMesh culled = dice(strip, params, budget);
  EXPECT_LT(culled.micropolygonCount() * 3, all.micropolygonCount());
  EXPECT_TRUE(budget.warnings.empty());
  // Every micropolygon with a vertex inside the image: edges within the rate.
  const ShutterSample& s = params.shutter[0];
  auto raster = [&](const glm::vec3& p) {
    const glm::vec4 c = s.worldToRaster * glm::vec4(p, 1.0f);
    return glm::vec2(c.x / c.w, c.y / c.w);
  };
  size_t visible = 0;
  for (size_t q = 0; q < culled.quads.size(); q += 4) {
    bool inside = false;
    for (int i = 0; i < 4; ++i) {
      const glm::vec2 r = raster(culled.positions[culled.quads[q + i]]);
      inside = inside || (r.x >= 0 && r.x <= 64 && r.y >= 0 && r.y <= 64);
    }
    if (!inside) continue;
    ++visible;
    for (int i = 0; i < 4; ++i)
      EXPECT_LE(glm::length(raster(culled.positions[culled.quads[q + i]]) -
                            raster(culled.positions[culled.quads[q + (i + 1) % 4]])), 1.0f);
  }
  EXPECT_GT(visible, 100u);
}

TEST(Dice, SceneBudgetIsSharedAcrossMeshes) {
  DicingParams params;
  params.mode = DicingParams::Mode::kUniform;
  params.shutter = {lookAtSample({0, 0, 5}, 64, 64)};
  DicingBudget budget;
  Mesh first = cubeMesh();
  first.name = "first";
  const size_t used = dice(first, params, budget).micropolygonCount();
  EXPECT_TRUE(budget.warnings.empty());
  // Leave the second mesh less than the first needed: it must be capped and named.
  budget.sceneRemaining = used / 2;
  Mesh second = cubeMesh();
  second.name = "second";
  const DicedMesh d = dice(second, params, budget);
  EXPECT_LE(d.micropolygonCount(), used / 2);
  ASSERT_EQ(budget.warnings.size(), 1u);
  EXPECT_NE(budget.warnings[0].find("mesh 'second'"), std::string::npos) << budget.warnings[0];
  EXPECT_EQ(budget.sceneRemaining, used / 2 - d.micropolygonCount());
}

TEST(Dice, IsDeterministic) {
  DicingParams params;
  params.shutter = {lookAtSample({1, 2, 5}, 64, 64)};
  DicingBudget budget;
  const DicedMesh a = dice(cubeMesh(), params, budget);
  const DicedMesh b = dice(cubeMesh(), params, budget);
  EXPECT_EQ(a.quads, b.quads);
  ASSERT_EQ(a.positions.size(), b.positions.size());
  EXPECT_EQ(0, std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * 12));
}

// Face-varying UVs: on a flat grid with uv linear in (x, y), Catmull-Clark reproduces
// the linear function, so each limit UV equals the limit position's (x, y) / 3.
TEST(Dice, InterpolatesFaceVaryingUVs) {
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    Mesh grid = deepref::testing::gridMesh();
    DicingParams params;
    params.mode = mode;
    params.shutter = {lookAtSample({1.5f, 1.5f, 8.0f}, 32, 32)};
    DicingBudget budget;
    const DicedMesh d = dice(grid, params, budget);
    ASSERT_EQ(d.uvs.size(), d.positions.size());
    for (size_t i = 0; i < d.positions.size(); ++i) {
      EXPECT_NEAR(d.uvs[i].x, d.positions[i].x / 3.0f, 1e-5f);
      EXPECT_NEAR(d.uvs[i].y, d.positions[i].y / 3.0f, 1e-5f);
      EXPECT_NEAR(d.normals[i].z, 1.0f, 1e-5f);
    }
  }
}

// rasterFromCamera against glm::lookAt/perspective and a viewport, computed here.
TEST(RasterFromCamera, MatchesGlmPerspective) {
  Camera camera;
  camera.yfov = 0.7f;
  const glm::vec3 eye(1, 2, 6);
  const glm::mat4 cameraToWorld = glm::inverse(glm::lookAt(eye, glm::vec3(0), glm::vec3(0, 1, 0)));
  const glm::mat4 mine = rasterFromCamera(camera, cameraToWorld, 80, 60);
  const ShutterSample reference = lookAtSample(eye, 80, 60, glm::mat4(1.0f), 0.7f);
  for (const glm::vec3 p : {glm::vec3(0), glm::vec3(1, -1, 0.5f), glm::vec3(-2, 0.3f, -1)}) {
    const glm::vec4 a = mine * glm::vec4(p, 1), b = reference.worldToRaster * glm::vec4(p, 1);
    EXPECT_NEAR(a.x / a.w, b.x / b.w, 1e-3f);
    EXPECT_NEAR(a.y / a.w, b.y / b.w, 1e-3f);
    EXPECT_NEAR(a.w, b.w, 1e-4f);  // both: the depth in front of the eye
  }
}

}  // namespace
