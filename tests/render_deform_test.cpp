// Rendering skinned meshes: SimpleSkin's upper joint rotates over its animation, so
// pixels near the top of the strip change alpha between two times.
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/scene/gltf_loader.h"
#include "tests/render_scene_helpers.h"

namespace {

using namespace deepref;

TEST(RenderSkin, SimpleSkinAlphaChangesWhereTheJointMoves) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleSkin.gltf");
  const renderer::Scene scene = renderer::loadGltf(deepref::testing::testdata("gltf/SimpleSkin.gltf"));
  // The strip spans x in [0, 1], y in [0, 2] in its bind pose, facing +Z.
  renderer::Camera cam = deepref::testing::orthoCamera(1.5f, 1.5f);
  cam.transform[3] = glm::vec4(0.5f, 1.0f, 5.0f, 1.0f);
  const std::string dir = deepref::testing::scratchDir("render_simpleskin");
  renderer::RenderOptions o = deepref::testing::tinyOptions(12, 12);
  o.shutter = glm::vec2(0.0f);
  const auto still = deepref::testing::renderToFile(scene, cam, o, dir + "/t0.exr");
  o.shutter = glm::vec2(1.5f);  // key 3 of SimpleSkin's rotation (0.5 s apart)
  const auto bent = deepref::testing::renderToFile(scene, cam, o, dir + "/t1.exr");
  int changedTop = 0;
  float covered = 0.0f;
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) {
      const float a0 = still.beauty.at(x, y, 3), a1 = bent.beauty.at(x, y, 3);
      if (y < 4) changedTop += std::fabs(a0 - a1) > 1e-3f;  // world y above 1.5: the moving part
      covered += a0;
    }
  // The bind pose covers x in [0, 1], y in [0, 2]: 4 x 8 pixels of 0.25 units.
  EXPECT_NEAR(covered, 32.0f, 0.5f);
  EXPECT_GT(changedTop, 3) << "the upper joint's rotation should move the top of the strip";
}

}  // namespace
