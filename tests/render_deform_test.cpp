// Rendering skinned meshes: SimpleSkin's upper joint rotates over its animation, so
// pixels near the top of the strip change alpha between two times. Deformation motion
// blur: a skinned square carried by a joint that moves linearly across the shutter is
// blurred exactly as the time average of its coverage, computed here from the geometry,
// and as the mean of instantaneous renders at the segment times.
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"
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

/// A unit square [-0.5, 0.5]^2 at z = 0 skinned (four influences, one non-zero) to joint
/// node 0, whose translation goes linearly from (0, 0, 0) at t = 0 to (1, 0, 0) at t = 1.
renderer::Scene slidingSkinnedSquare() {
  renderer::Scene scene;
  renderer::Node joint;
  joint.name = "joint";
  renderer::AnimationChannel ch;
  ch.path = renderer::AnimationChannel::Path::kTranslation;
  ch.times = {0.0f, 1.0f};
  ch.values = {glm::vec4(0.0f), glm::vec4(1.0f, 0.0f, 0.0f, 0.0f)};
  joint.animation.push_back(ch);
  scene.nodes.push_back(joint);
  renderer::Node holder;
  holder.name = "square";
  holder.translation = glm::vec3(5.0f, 5.0f, 0.0f);  // ignored: a skinned mesh's node does not place it
  scene.nodes.push_back(holder);
  renderer::Material white;
  scene.materials.push_back(white);
  renderer::Mesh mesh;
  mesh.name = "square";
  mesh.positions = {{-0.5f, -0.5f, 0.0f}, {0.5f, -0.5f, 0.0f}, {0.5f, 0.5f, 0.0f}, {-0.5f, 0.5f, 0.0f}};
  mesh.indices = {0, 1, 2, 0, 2, 3};
  mesh.material = 0;
  mesh.influences = 4;
  mesh.skinJoints.assign(16, 0);
  for (int v = 0; v < 4; ++v) mesh.skinWeights.insert(mesh.skinWeights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
  scene.meshes.push_back(mesh);
  renderer::Skin skin;
  skin.name = "skin";
  skin.joints = {0};
  skin.inverseBindMatrices = {glm::mat4(1.0f)};
  scene.skins.push_back(skin);
  renderer::Instance inst;
  inst.name = "square";
  inst.mesh = 0;
  inst.node = 1;
  inst.objectId = 1;
  inst.skin = 0;
  scene.instances.push_back(inst);
  return scene;
}

/// Time-averaged coverage of pixel column [a, a + w] by [-0.5 + t, 0.5 + t], t uniform in [0, 1].
double averageCoverage(double a, double w) {
  const int steps = 20000;
  double sum = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double t = (i + 0.5) / steps;
    const double overlap = std::min(a + w, 0.5 + t) - std::max(a, -0.5 + t);
    sum += std::max(0.0, overlap) / w;
  }
  return sum / steps;
}

TEST(RenderSkin, MovingSkinIsMotionBlurredAsItsTimeAveragedCoverage) {
  const renderer::Scene scene = slidingSkinnedSquare();
  // Orthographic view of [-2, 2]^2 at 16x16: pixels 0.25 wide; the square spans rows 6..9.
  renderer::Camera cam = deepref::testing::orthoCamera(2.0f, 2.0f);
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  const std::string dir = deepref::testing::scratchDir("render_skin_blur");
  renderer::RenderOptions o = deepref::testing::tinyOptions(16, 16);
  o.shutter = glm::vec2(0.0f, 1.0f);
  const auto blurred = deepref::testing::renderToFile(scene, cam, o, dir + "/blur.exr");
  EXPECT_LT(blurred.stats.integrityMaxAbs, 1e-5) << "unclustered deep output flattens to the beauty";
  // The same moment by moment at the 9 times 0, 1/8, ..., 1 (trapezoid weights).
  std::vector<float> instants(16, 0.0f);
  for (int s = 0; s <= 8; ++s) {
    renderer::RenderOptions still = o;
    still.shutter = glm::vec2(float(s) / 8.0f);
    const auto r = deepref::testing::renderToFile(scene, cam, still, dir + "/t" + std::to_string(s) + ".exr");
    for (int x = 0; x < 16; ++x) instants[size_t(x)] += (s == 0 || s == 8 ? 0.5f : 1.0f) / 8.0f * r.beauty.at(x, 7, 3);
  }
  double total = 0.0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      const float a = blurred.beauty.at(x, y, 3);
      total += a;
      const double expected = (y >= 6 && y <= 9) ? averageCoverage(-2.0 + 0.25 * x, 0.25) : 0.0;
      EXPECT_NEAR(a, expected, 0.1) << "pixel " << x << "," << y;
      if (y == 7) {
        EXPECT_NEAR(a, instants[size_t(x)], 0.1) << "pixel " << x << " against the instantaneous renders";
      }
    }
  // The square's area (16 pixels) is the same at every moment, so the blurred alphas sum to it.
  EXPECT_NEAR(total, 16.0, 0.2);
  // Pixel column 12 (x in [1, 1.25]) is only reached after t = 0.5: 0.375 on average, 0 at shutter open.
  EXPECT_NEAR(averageCoverage(1.0, 0.25), 0.375, 1e-6);
  EXPECT_GT(blurred.beauty.at(12, 7, 3), 0.25f);
}

TEST(RenderSkin, BlurredSkinDeepOutputFlattensToTheBeautyWhenClustered) {
  const renderer::Scene scene = slidingSkinnedSquare();
  renderer::Camera cam = deepref::testing::orthoCamera(2.0f, 2.0f);
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  renderer::RenderOptions o = deepref::testing::tinyOptions(16, 16);
  o.shutter = glm::vec2(0.0f, 1.0f);
  o.cluster.enabled = true;
  o.shading = renderer::ShadingMode::kLambert;
  for (int segments : {1, 4}) {
    o.motionSegments = segments;
    const auto r = deepref::testing::renderToFile(
        scene, cam, o, deepref::testing::scratchDir("render_skin_blur_cluster") + "/s" + std::to_string(segments) + ".exr");
    EXPECT_LT(r.stats.integrityMeanAbs, 1e-3) << segments << " segments";
    EXPECT_LT(r.stats.integrityMaxAbs, 0.05) << segments << " segments";
    EXPECT_GT(r.beauty.at(12, 7, 3), 0.25f) << segments << " segments";
  }
}

TEST(RenderSkin, DeformingMeshesBecomeMultiSegmentMeshes) {
  // posedScene poses a moving skin at segments + 1 evenly spaced times, step 0 at shutter open.
  const renderer::Scene scene = slidingSkinnedSquare();
  const renderer::Scene posed = renderer::posedScene(scene, glm::vec2(0.0f, 1.0f), 4);
  const renderer::Mesh& m = posed.meshes[size_t(posed.instances[0].mesh)];
  ASSERT_EQ(m.motionPositions.size(), 5u);
  for (size_t s = 0; s < 5; ++s)
    for (size_t v = 0; v < 4; ++v) {
      const glm::vec3 expected = scene.meshes[0].positions[v] + glm::vec3(0.25f * float(s), 0.0f, 0.0f);
      EXPECT_NEAR(glm::length(m.motionPositions[s][v] - expected), 0.0f, 1e-6f) << s << "," << v;
    }
  EXPECT_EQ(posed.instances[0].node, -1);
  // A still shutter poses once (no time steps); the settings key is read and checked.
  EXPECT_TRUE(renderer::posedScene(scene, glm::vec2(0.5f, 0.5f), 4).meshes.back().motionPositions.empty());
  const auto settings = renderer::parseRenderSettings(R"({"motionSegments": 8, "cullBackFaces": false})", "s.json");
  EXPECT_EQ(settings.motionSegments, 8);
  EXPECT_FALSE(settings.cullBackFaces);
  EXPECT_THROW(renderer::parseRenderSettings(R"({"motionSegments": 0})", "s.json"), Error);
  EXPECT_THROW(renderer::parseRenderSettings(R"({"motionSegments": 129})", "s.json"), Error);
}

TEST(RenderSkin, ShippedCharacterAlphaChangesWhereItsJointsMove) {
  // scenes/character.gltf, the character alone (glTF scene "A") seen from the front: between
  // 0.5 s and 1.0 s the hips walk 0.35 units in x and the chain sways, so pixels along the
  // body change alpha; rows below the floor line (nothing there) stay empty.
  const std::string path = std::string(DEEPREF_SOURCE_DIR) + "/scenes/character.gltf";
  renderer::GltfLoadOptions lo;
  lo.scene = "A";
  const renderer::Scene scene = renderer::loadGltf(path, lo);
  renderer::Camera cam = deepref::testing::orthoCamera(1.2f, 1.2f);
  cam.transform[3] = glm::vec4(0.0f, 0.9f, 5.0f, 1.0f);
  const std::string dir = deepref::testing::scratchDir("render_character");
  renderer::RenderOptions o = deepref::testing::tinyOptions(24, 24);
  o.shutter = glm::vec2(0.5f);
  const auto early = deepref::testing::renderToFile(scene, cam, o, dir + "/t05.exr");
  o.shutter = glm::vec2(1.0f);
  const auto late = deepref::testing::renderToFile(scene, cam, o, dir + "/t10.exr");
  int changed = 0, changedTop = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x) {
      const bool differs = std::fabs(early.beauty.at(x, y, 3) - late.beauty.at(x, y, 3)) > 0.1f;
      changed += differs;
      changedTop += differs && y < 8;  // world y above 1.3: the neck joint's part
      if (y >= 22) {
        EXPECT_EQ(early.beauty.at(x, y, 3), 0.0f) << "below the feet: " << x << "," << y;
      }
    }
  EXPECT_GT(changed, 20);
  EXPECT_GT(changedTop, 3);
}

TEST(RenderMorph, MorphBlurCombinesWithTheNodesTransformBlur) {
  // A unit square morphed +1 in x (weight 0 -> 1) on a node translated +1 in y, both LINEAR
  // over the shutter [0, 1]: it slides along the diagonal. Pixel (12, 3) covers x and y in
  // [1, 1.25]; the square reaches it only after t = 0.5, by (4t - 2)^2 of it until t = 0.75,
  // then wholly: 0.25 / 3 + 0.25 = 1/3 on average. Without the morph blur (or without the
  // node's) the square would never get there.
  renderer::Scene scene;
  renderer::Node node;
  node.name = "slider";
  renderer::AnimationChannel up;
  up.path = renderer::AnimationChannel::Path::kTranslation;
  up.times = {0.0f, 1.0f};
  up.values = {glm::vec4(0.0f), glm::vec4(0.0f, 1.0f, 0.0f, 0.0f)};
  node.animation.push_back(up);
  node.weightAnimation.times = {0.0f, 1.0f};
  node.weightAnimation.count = 1;
  node.weightAnimation.values = {0.0f, 1.0f};
  scene.nodes.push_back(node);
  scene.materials.push_back(renderer::Material{});
  renderer::Mesh mesh;
  mesh.name = "square";
  mesh.positions = {{-0.5f, -0.5f, 0.0f}, {0.5f, -0.5f, 0.0f}, {0.5f, 0.5f, 0.0f}, {-0.5f, 0.5f, 0.0f}};
  mesh.indices = {0, 1, 2, 0, 2, 3};
  mesh.material = 0;
  renderer::MorphTarget right;
  right.positions.assign(4, glm::vec3(1.0f, 0.0f, 0.0f));
  mesh.morphTargets.push_back(right);
  scene.meshes.push_back(mesh);
  renderer::Instance inst;
  inst.name = "square";
  inst.mesh = 0;
  inst.node = 0;
  inst.objectId = 1;
  scene.instances.push_back(inst);
  renderer::Camera cam = deepref::testing::orthoCamera(2.0f, 2.0f);
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  renderer::RenderOptions o = deepref::testing::tinyOptions(16, 16);
  o.shutter = glm::vec2(0.0f, 1.0f);
  const auto r = deepref::testing::renderToFile(scene, cam, o,
                                                deepref::testing::scratchDir("render_morph_blur") + "/blur.exr");
  EXPECT_NEAR(r.beauty.at(12, 3, 3), 1.0f / 3.0f, 0.1f);
  EXPECT_NEAR(r.beauty.at(3, 12, 3), 0.0f, 1e-6f) << "x, y in [-1.25, -1]: never covered";
  double total = 0.0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) total += r.beauty.at(x, y, 3);
  EXPECT_NEAR(total, 16.0, 0.2);
  EXPECT_LT(r.stats.integrityMaxAbs, 1e-5);
}

}  // namespace
