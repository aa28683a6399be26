// tests/data/scenes/features.gltf: accessor layouts, primitive modes, material,
// light and animation features the Khronos samples leave out. The file's values
// were chosen by hand (see the README beside it); expected results below are
// derived from them in the comments.
#include <cmath>

#include <gtest/gtest.h>

#include "renderer/scene/gltf_loader.h"
#include "tests/test_support.h"

namespace {

using deepref::renderer::Light;
using deepref::renderer::Material;
using deepref::renderer::Scene;

Scene features() {
  return deepref::renderer::loadGltf(std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/features.gltf");
}

TEST(GltfLoaderFeatures, ConvertsStripAndFanToTriangles) {
  const Scene s = features();
  EXPECT_TRUE(s.warnings.empty()) << s.warnings.front();
  ASSERT_EQ(s.meshes.size(), 2u);
  // Strip 0,1,2,3 (ubyte indices): p_i = {v_i, v_i+(1+i%2), v_i+(2-i%2)} -> (0,1,2), (1,3,2).
  EXPECT_EQ(s.meshes[0].indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
  // Fan 0,1,2,3 (uint indices): p_i = {v_i+1, v_i+2, v_0} -> (1,2,0), (2,3,0).
  EXPECT_EQ(s.meshes[1].indices, (std::vector<uint32_t>{1, 2, 0, 2, 3, 0}));
  EXPECT_EQ(s.meshes[0].sourceMesh, 0);
  EXPECT_EQ(s.meshes[1].sourcePrimitive, 1);
  EXPECT_EQ(s.meshes[0].name, "quads");
  // Both primitives belong to one node: two instances, one object id.
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.instances[0].objectId, 1u);
  EXPECT_EQ(s.instances[1].objectId, 1u);
  EXPECT_EQ(s.instances[0].name, "mover");
  EXPECT_EQ(s.sceneName, "features");
}

TEST(GltfLoaderFeatures, ReadsInterleavedAndNormalizedAttributes) {
  const Scene s = features();
  const auto& m = s.meshes[0];
  // Positions at stride 20: (0,0,0), (1,0,0), (0,1,0), (1,1,0).
  ASSERT_EQ(m.positions.size(), 4u);
  EXPECT_EQ(m.positions[3], glm::vec3(1, 1, 0));
  // TEXCOORD_0 unsigned short normalized: (65535, 0) -> (1, 0); (0, 32768) -> (0, 32768/65535).
  ASSERT_EQ(m.uv0.size(), 4u);
  EXPECT_FLOAT_EQ(m.uv0[1].x, 1.0f);
  EXPECT_FLOAT_EQ(m.uv0[2].y, 32768.0f / 65535.0f);
  // COLOR_0 unsigned byte normalized VEC4: (255, 0, 51, 255) -> (1, 0, 0.2, 1); (0,255,0,128) -> alpha 128/255.
  ASSERT_EQ(m.colors.size(), 4u);
  EXPECT_FLOAT_EQ(m.colors[0].b, 0.2f);
  EXPECT_FLOAT_EQ(m.colors[0].a, 1.0f);
  EXPECT_FLOAT_EQ(m.colors[1].a, 128.0f / 255.0f);
}

TEST(GltfLoaderFeatures, ReadsMaterialWithEmissiveStrength) {
  const Scene s = features();
  ASSERT_EQ(s.materials.size(), 1u);
  const Material& m = s.materials[0];
  EXPECT_EQ(m.name, "glow");
  EXPECT_EQ(m.alphaMode, Material::AlphaMode::kMask);
  EXPECT_FLOAT_EQ(m.alphaCutoff, 0.3f);
  EXPECT_TRUE(m.doubleSided);
  EXPECT_FLOAT_EQ(m.baseColorFactor.a, 0.4f);
  // emissiveFactor (0.5, 0.25, 0) times emissiveStrength 4.
  EXPECT_FLOAT_EQ(m.emissiveFactor.r, 2.0f);
  EXPECT_FLOAT_EQ(m.emissiveFactor.g, 1.0f);
  EXPECT_EQ(m.baseColorTexture, -1);
}

TEST(GltfLoaderFeatures, ReadsSpotLightOnChildNode) {
  const Scene s = features();
  ASSERT_GE(s.lights.size(), 1u);
  const Light& l = s.lights[0];  // node 1 comes first
  EXPECT_EQ(l.type, Light::Type::kSpot);
  EXPECT_EQ(l.name, "spot");
  EXPECT_EQ(l.node, 1);
  EXPECT_FLOAT_EQ(l.intensity, 3.0f);
  EXPECT_EQ(l.color, glm::vec3(1.0f, 0.5f, 0.25f));
  EXPECT_FLOAT_EQ(l.innerConeAngle, 0.1f);
  EXPECT_FLOAT_EQ(l.outerConeAngle, 0.5f);
  EXPECT_TRUE(s.isAnimated(1));  // its parent moves
}

TEST(GltfLoaderFeatures, ReadsPointAndDirectionalLightsAndInfiniteCamera) {
  const Scene s = features();
  // Lights in node order: lamp (spot), sun (directional, light 2), bulbNode (point, light 1).
  ASSERT_EQ(s.lights.size(), 3u);
  EXPECT_EQ(s.lights[1].type, Light::Type::kDirectional);
  EXPECT_EQ(s.lights[1].name, "sun");  // the light has no name: its node's
  EXPECT_EQ(s.lights[1].color, glm::vec3(0.5f, 0.5f, 1.0f));
  EXPECT_FLOAT_EQ(s.lights[1].intensity, 1.0f);  // spec default
  // The sun's node turns -90 degrees about X: its -Z axis (the light direction) becomes -Y.
  const glm::vec4 dir = s.worldTransform(s.lights[1].node, 0.0f) * glm::vec4(0, 0, -1, 0);
  EXPECT_NEAR(dir.y, -1.0f, 1e-6f);
  EXPECT_EQ(s.lights[2].type, Light::Type::kPoint);
  EXPECT_EQ(s.lights[2].name, "bulb");
  EXPECT_FLOAT_EQ(s.lights[2].range, 5.0f);
  EXPECT_FLOAT_EQ(s.lights[2].intensity, 10.0f);
  ASSERT_EQ(s.cameras.size(), 1u);
  EXPECT_EQ(s.cameras[0].name, "cam");
  EXPECT_FLOAT_EQ(s.cameras[0].aspectRatio, 0.0f);  // absent: from the resolution
  EXPECT_TRUE(std::isinf(s.cameras[0].zfar));        // absent zfar: infinite projection
  EXPECT_FLOAT_EQ(s.cameras[0].znear, 0.1f);
}

TEST(GltfLoaderFeatures, EvaluatesCubicSplineWithIntervalScaledTangents) {
  const Scene s = features();
  // Translation, keys t = 0, 2 (td = 2): v0 = 0, out-tangent b0 = (3,0,0),
  // v1 = (1,0,0), in-tangent a1 = 0. At t = 1, u = 0.5:
  // p = (2u^3-3u^2+1) v0 + td (u^3-2u^2+u) b0 + (-2u^3+3u^2) v1 + td (u^3-u^2) a1
  //   = 0 + 2 * 0.125 * 3 + 0.5 * 1 + 0 = 1.25 (x). Scale is STEP: 1 until t = 2.
  // Child "lamp" sits at local (0,0,2): world (1.25, 0, 2) at t = 1.
  const glm::vec4 lamp = s.worldTransform(1, 1.0f) * glm::vec4(0, 0, 0, 1);
  EXPECT_NEAR(lamp.x, 1.25f, 1e-6f);
  EXPECT_NEAR(lamp.z, 2.0f, 1e-6f);
  // At t = 1.9 STEP still holds scale 1; at t = 2 scale 2 and translation v1:
  // lamp = (1,0,0) + 2 * (0,0,2) = (1, 0, 4).
  EXPECT_NEAR((s.worldTransform(1, 1.9f) * glm::vec4(0, 0, 0, 1)).z, 2.0f, 1e-6f);
  const glm::vec4 end = s.worldTransform(1, 2.0f) * glm::vec4(0, 0, 0, 1);
  EXPECT_NEAR(end.x, 1.0f, 1e-6f);
  EXPECT_NEAR(end.z, 4.0f, 1e-6f);
  // Before the first key: clamped to v0 and scale 1.
  const glm::vec4 early = s.worldTransform(1, -3.0f) * glm::vec4(0, 0, 0, 1);
  EXPECT_NEAR(early.x, 0.0f, 1e-6f);
  EXPECT_NEAR(early.z, 2.0f, 1e-6f);
  EXPECT_EQ(s.animationRange(), glm::vec2(0.0f, 2.0f));
}

}  // namespace
