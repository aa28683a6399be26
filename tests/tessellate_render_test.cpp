// The render loop dices subdivision meshes: micropolygons reach Embree, the
// diced surface is what the rays see, and the deep output still flattens to
// the beauty.
#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "renderer/render.h"
#include "renderer/tessellate/scene_dicing.h"
#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref::renderer;

Scene cubeScene(bool subdivide) {
  Scene scene;
  scene.meshes = {deepref::testing::cubeMesh()};
  scene.meshes[0].subdivision.enabled = subdivide;
  scene.meshes[0].subdivision.shadingRate = 2.0f;
  scene.nodes.resize(1);
  scene.instances = {{"cube", 0, 0, 1, false}};
  return scene;
}

Camera frontCamera() {
  Camera camera;
  camera.yfov = 0.8f;
  camera.transform = glm::translate(glm::mat4(1.0f), {0, 0, 5});
  return camera;
}

RenderOptions smallImage() {
  RenderOptions o;
  o.width = o.height = 24;
  o.threads = 1;
  o.shading = ShadingMode::kUnlit;
  return o;
}

TEST(RenderDicing, SubdivisionMeshesAreDicedIntoMicropolygons) {
  const Scene scene = cubeScene(true);
  const RenderResult r = render(scene, frontCamera(), smallImage(), RenderOutputs{});
  EXPECT_GT(r.stats.micropolygons, 24u);
  EXPECT_EQ(r.stats.triangles, r.stats.micropolygons);  // the cube is the only mesh
  EXPECT_TRUE(r.stats.warnings.empty());
  // The same dicing as diceScene() with the render's camera and image.
  SceneDicingOptions o;
  o.width = o.height = 24;
  o.cameraToWorld = {frontCamera().transform};
  EXPECT_EQ(diceScene(scene, frontCamera(), o).micropolygons, r.stats.micropolygons);
  EXPECT_LT(r.stats.integrityMaxAbs, 1e-5);
}

// The limit surface of the cube [-1,1]^3 is smaller than the cage: its face centre is
// at x = 68/81 and its corners at 1/2 (tests/tessellate_limit_test.cpp), so it covers
// clearly fewer pixels than the cage does.
TEST(RenderDicing, RaysSeeTheLimitSurfaceNotTheCage) {
  auto coverage = [](const RenderResult& r) {
    double sum = 0;
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x) sum += r.beauty.at(x, y, 3);
    return sum;
  };
  const RenderResult cage = render(cubeScene(false), frontCamera(), smallImage(), RenderOutputs{});
  const RenderResult limit = render(cubeScene(true), frontCamera(), smallImage(), RenderOutputs{});
  EXPECT_EQ(cage.stats.micropolygons, 0u);
  // Cage: the front face (z = 1, 4 units from the eye) spans (1/4) / tan(0.4) = 0.591 of
  // the view height, a 14.2 px square: ~201 px^2 of alpha. The limit surface reaches at
  // most x = 68/81 at z = 0 (5 units away), 0.168 against the cage's 0.25 in tangent
  // units, so its rounded silhouette covers well under (0.168/0.25)^2 = 0.45 of that.
  EXPECT_NEAR(coverage(cage), 201.0, 12.0);
  EXPECT_LT(coverage(limit), 0.5 * coverage(cage));
  EXPECT_GT(coverage(limit), 0.2 * coverage(cage));
}

}  // namespace
