// Loop subdivision (analytic limit of the octahedron) and whole-scene dicing.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "renderer/tessellate/scene_dicing.h"
#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref::renderer;
using deepref::testing::cubeMesh;
using deepref::testing::octahedronMesh;

// Loop's limit of a valence-n vertex is (1 - n chi) v + chi sum(neighbours) with
// chi = 1 / (n + 3 / (8 beta)), beta = (5/8 - (3/8 + cos(2 pi / n) / 4)^2) / n (Loop 1987;
// Hoppe et al. 1994). Octahedron, n = 4: beta = 31/256, 3/(8 beta) = 96/31, chi = 31/220;
// the neighbours of (1,0,0) sum to 0, so its limit is (1 - 124/220) = 24/55 along x.
TEST(DiceLoop, OctahedronVertexLimitIs24Over55) {
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    Mesh m = octahedronMesh();
    DicingParams params;
    params.mode = mode;
    params.shutter = {deepref::testing::lookAtSample({0.5f, 0.7f, 6.0f}, 24, 24)};
    DicingBudget budget;
    const DicedMesh d = dice(m, params, budget);
    int found = 0;
    for (size_t i = 0; i < d.positions.size(); ++i) {
      const glm::vec3 p = d.positions[i];
      if (p.x > 0.3f && std::fabs(p.y) < 1e-6f && std::fabs(p.z) < 1e-6f) {
        ++found;
        EXPECT_NEAR(p.x, 24.0f / 55.0f, 1e-5f);
        EXPECT_NEAR(d.normals[i].x, 1.0f, 1e-5f);  // by symmetry
      }
    }
    EXPECT_EQ(found, 1);
    EXPECT_LE(d.maxEdgePixels, 1.0f);
    // Loop makes triangles: every micropolygon repeats its third vertex.
    for (size_t q = 0; q < d.micropolygonCount(); ++q) EXPECT_EQ(d.quads[4 * q + 2], d.quads[4 * q + 3]);
  }
}

Scene twoCubeScene() {
  Scene scene;
  scene.meshes = {cubeMesh(), cubeMesh()};
  scene.meshes[0].name = "smooth";
  scene.meshes[1].name = "plain";
  scene.meshes[1].subdivision.enabled = false;
  scene.nodes.resize(3);
  scene.nodes[0].translation = {0, 0, 0};
  scene.nodes[1].translation = {0, 0, -20};
  scene.nodes[2].translation = {3, 0, 0};
  scene.instances = {{"near", 0, 0, 1, false}, {"far", 0, 1, 2, false}, {"other", 1, 2, 3, false}};
  return scene;
}

SceneDicingOptions cameraAtZ(float z) {
  SceneDicingOptions o;
  o.width = o.height = 64;
  o.cameraToWorld = {glm::translate(glm::mat4(1.0f), {0, 0, z})};
  return o;
}

TEST(DiceScene, DicesMarkedMeshesForTheirClosestInstance) {
  const Scene scene = twoCubeScene();
  Camera camera;
  const DicedScene both = diceScene(scene, camera, cameraAtZ(6));
  ASSERT_EQ(both.diced.size(), 2u);
  EXPECT_TRUE(both.diced[0]);
  EXPECT_FALSE(both.diced[1]);
  EXPECT_TRUE(both.meshes[1].positions.empty());
  EXPECT_EQ(both.micropolygons, both.meshes[0].faceSizes.size());
  for (uint32_t n : both.meshes[0].faceSizes) EXPECT_EQ(n, 4u);
  // The near instance alone asks for exactly as much as both together.
  Scene nearOnly = scene;
  nearOnly.instances.erase(nearOnly.instances.begin() + 1);
  EXPECT_EQ(diceScene(nearOnly, camera, cameraAtZ(6)).micropolygons, both.micropolygons);
  Scene farOnly = scene;
  farOnly.instances.erase(farOnly.instances.begin());
  EXPECT_LT(diceScene(farOnly, camera, cameraAtZ(6)).micropolygons, both.micropolygons);
  EXPECT_TRUE(both.warnings.empty());
}

TEST(DiceScene, SceneCapWarnsNamingTheMesh) {
  const Scene scene = twoCubeScene();
  Camera camera;
  SceneDicingOptions o = cameraAtZ(4);
  o.budget.sceneRemaining = 100;
  const DicedScene d = diceScene(scene, camera, o);
  EXPECT_LE(d.micropolygons, 100u);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_NE(d.warnings[0].find("mesh 'smooth'"), std::string::npos) << d.warnings[0];
}

TEST(DiceScene, MotionBlurDicesForTheWholeShutter) {
  Scene scene = twoCubeScene();
  scene.instances.resize(1);
  AnimationChannel towards;  // the cube comes from z = 0 to z = 4, 2 units from the eye
  towards.times = {0.0f, 1.0f};
  towards.values = {glm::vec4(0, 0, 0, 0), glm::vec4(0, 0, 4, 0)};
  scene.nodes[0].animation = {towards};
  Camera camera;
  SceneDicingOptions still = cameraAtZ(6);
  SceneDicingOptions blurred = still;
  blurred.shutter = {0.0f, 1.0f};
  const DicedScene a = diceScene(scene, camera, still), b = diceScene(scene, camera, blurred);
  EXPECT_GT(b.micropolygons, a.micropolygons);
}

}  // namespace
