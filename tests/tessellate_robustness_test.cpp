// Odd but legal cages dice without crashing; broken inputs are errors that name
// the mesh; nothing is left half-done.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/error.h"
#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref::renderer;
using deepref::testing::lookAtSample;

DicedMesh diceBoth(const Mesh& m, DicingParams::Mode mode) {
  DicingParams params;
  params.mode = mode;
  params.shutter = {lookAtSample({0.5f, 0.5f, 6.0f}, 32, 32)};
  DicingBudget budget;
  return dice(m, params, budget);
}

TEST(DiceRobustness, NonManifoldEdgeUnusedVertexAndOpenBoundary) {
  Mesh m;
  m.name = "fin";
  // Three quads sharing the edge (0,1) (non-manifold), plus an unused vertex 8.
  m.positions = {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}, {-1, 1, 0}, {-1, 0, 0},
                 {0, 1, 1}, {0, 0, 1}, {5, 5, 5}};
  m.indices = {0, 3, 2, 1,  1, 4, 5, 0,  0, 1, 6, 7};
  m.faceSizes = {4, 4, 4};
  m.subdivision.enabled = true;
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    const DicedMesh d = diceBoth(m, mode);
    EXPECT_GT(d.micropolygonCount(), 3u);
    for (const glm::vec3& p : d.positions) EXPECT_TRUE(std::isfinite(p.x + p.y + p.z));
    for (const glm::vec3& n : d.normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-4f);
    for (uint32_t i : d.quads) EXPECT_LT(i, d.positions.size());
  }
}

TEST(DiceRobustness, WarnsAboutInconsistentWinding) {
  Mesh cube = deepref::testing::cubeMesh();
  cube.name = "flipped";
  std::swap(cube.indices[1], cube.indices[3]);  // face 0 now runs the other way round
  cube.subdivision.level = 1;
  DicingParams params;
  DicingBudget budget;
  const DicedMesh d = dice(cube, params, budget);
  EXPECT_EQ(d.micropolygonCount(), 24u);
  ASSERT_EQ(budget.warnings.size(), 1u);
  EXPECT_NE(budget.warnings[0].find("mesh 'flipped': faces are not consistently oriented (4 edges"),
            std::string::npos) << budget.warnings[0];
  Mesh good = deepref::testing::cubeMesh();
  good.subdivision.level = 1;
  DicingBudget clean;
  dice(good, params, clean);
  EXPECT_TRUE(clean.warnings.empty());
}

// COLOR_0 and TEXCOORD_1 ride in the face-varying channel with the UVs: on the flat
// grid, linear values are reproduced exactly by the limit (as in InterpolatesFaceVaryingUVs).
TEST(DiceRobustness, CarriesVertexColoursAndSecondUVs) {
  Mesh grid = deepref::testing::gridMesh();
  for (const glm::vec3& p : grid.positions) {
    grid.colors.emplace_back(p.x / 3.0f, p.y / 3.0f, 0.5f, 1.0f);
    grid.uv1.emplace_back(p.y / 3.0f, p.x / 3.0f);
  }
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    const DicedMesh d = diceBoth(grid, mode);
    ASSERT_EQ(d.colors.size(), d.positions.size());
    ASSERT_EQ(d.uv1s.size(), d.positions.size());
    ASSERT_EQ(d.uvs.size(), d.positions.size());
    for (size_t i = 0; i < d.positions.size(); ++i) {
      const glm::vec3 p = d.positions[i];
      EXPECT_NEAR(d.colors[i].r, p.x / 3.0f, 1e-5f);
      EXPECT_NEAR(d.colors[i].g, p.y / 3.0f, 1e-5f);
      EXPECT_NEAR(d.colors[i].b, 0.5f, 1e-6f);
      EXPECT_NEAR(d.colors[i].a, 1.0f, 1e-6f);
      EXPECT_NEAR(d.uv1s[i].x, p.y / 3.0f, 1e-5f);
      EXPECT_NEAR(d.uv1s[i].y, p.x / 3.0f, 1e-5f);
    }
  }
}

TEST(DiceRobustness, EdgeOnlyBoundaryAndInfinitelySharpCrease) {
  Mesh grid = deepref::testing::gridMesh();
  grid.subdivision.boundary = SubdivisionSettings::Boundary::kEdgeOnly;
  grid.creaseEdges = {5, 6};
  grid.creaseWeights = {10.0f};
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    const DicedMesh d = diceBoth(grid, mode);
    EXPECT_GT(d.micropolygonCount(), 9u);
    // Flat input stays flat whatever the rules.
    for (const glm::vec3& p : d.positions) EXPECT_NEAR(p.z, 0.0f, 1e-6f);
  }
}

TEST(DiceRobustness, CameraBehindOrBrokenTransforms) {
  Mesh cube = deepref::testing::cubeMesh();
  DicingParams params;
  DicingBudget budget;
  // The camera inside the cube looking out: edges cross the eye plane and are clipped.
  params.shutter = {lookAtSample({0.0f, 0.0f, 0.2f}, 32, 32)};
  params.maxMicropolygonsPerMesh = 20000;
  const DicedMesh d = dice(cube, params, budget);
  EXPECT_GT(d.micropolygonCount(), 0u);
  EXPECT_LE(d.micropolygonCount(), 20000u);
  params.shutter[0].worldToRaster[0][0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(dice(cube, params, budget), deepref::Error);
}

TEST(DiceRobustness, MeshWithoutFacesOrWithBadSizes) {
  Mesh empty;
  empty.name = "empty";
  empty.subdivision.level = 1;
  DicingParams params;
  DicingBudget budget;
  EXPECT_THROW(dice(empty, params, budget), deepref::Error);
  Mesh bad = deepref::testing::cubeMesh();
  bad.subdivision.level = 1;
  bad.faceSizes[0] = 2;
  EXPECT_THROW(dice(bad, params, budget), deepref::Error);
  Mesh nan = deepref::testing::cubeMesh();
  nan.subdivision.level = 1;
  nan.positions[3].y = std::numeric_limits<float>::infinity();
  EXPECT_THROW(dice(nan, params, budget), deepref::Error);
  Mesh uvs = deepref::testing::cubeMesh();
  uvs.subdivision.level = 1;
  uvs.uv0.resize(3);
  EXPECT_THROW(dice(uvs, params, budget), deepref::Error);
}

}  // namespace
