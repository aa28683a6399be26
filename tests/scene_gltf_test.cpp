// The glTF loader against the Khronos sample models in ../shared/testdata/gltf.
// Expected numbers come from the files themselves: accessor counts and values
// decoded by hand (Python's json/base64/struct) and stated beside each check,
// and, for the texture, pixel bytes read with OpenImageIO's oiiotool.
#include <cmath>

#include <gtest/gtest.h>

#include "renderer/scene/gltf_loader.h"
#include "tests/test_support.h"

namespace {

using deepref::renderer::Camera;
using deepref::renderer::Material;
using deepref::renderer::Scene;
using deepref::renderer::loadGltf;

Scene loadSample(const std::string& name) { return loadGltf(deepref::testing::testdata("gltf/" + name)); }

TEST(GltfLoader, LoadsBoxWithCountsAndMaterial) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Box.gltf");
  const Scene s = loadSample("Box.gltf");
  // Box.gltf: accessors POSITION/NORMAL count 24, indices count 36; one material
  // with baseColorFactor [0.8, 0, 0, 1]; node 0 (matrix) is the parent of node 1 (mesh).
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].positions.size(), 24u);
  EXPECT_EQ(s.meshes[0].normals.size(), 24u);
  EXPECT_EQ(s.meshes[0].indices.size(), 36u);
  EXPECT_EQ(s.meshes[0].name, "Mesh");
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.meshes[0].material, 0);
  EXPECT_FLOAT_EQ(s.materials[0].baseColorFactor.r, 0.8f);
  EXPECT_FLOAT_EQ(s.materials[0].baseColorFactor.g, 0.0f);
  EXPECT_FLOAT_EQ(s.materials[0].baseColorFactor.b, 0.0f);
  EXPECT_FLOAT_EQ(s.materials[0].baseColorFactor.a, 1.0f);
  EXPECT_EQ(s.materials[0].alphaMode, Material::AlphaMode::kOpaque);
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.instances[0].node, 1);
  EXPECT_EQ(s.instances[0].objectId, 1u);
  EXPECT_EQ(s.instances[0].name, "node1");
  ASSERT_EQ(s.nodes.size(), 2u);
  EXPECT_EQ(s.nodes[1].parent, 0);
  EXPECT_TRUE(s.nodes[0].hasMatrix);
  // The matrix maps +Y to -Z (column 1 is (0,0,-1)) and +Z to +Y.
  const glm::vec4 y = s.worldTransform(1, 0.0f) * glm::vec4(0, 1, 0, 0);
  EXPECT_NEAR(y.z, -1.0f, 1e-6f);
  EXPECT_NEAR(y.y, 0.0f, 1e-6f);
  EXPECT_TRUE(s.warnings.empty());
  EXPECT_TRUE(s.cameras.empty());
}

TEST(GltfLoader, ReadsSparseAccessorSubstitution) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleSparseAccessor.gltf");
  const Scene s = loadSample("SimpleSparseAccessor.gltf");
  ASSERT_EQ(s.meshes.size(), 1u);
  const auto& p = s.meshes[0].positions;
  ASSERT_EQ(p.size(), 14u);
  EXPECT_EQ(s.meshes[0].indices.size(), 36u);
  // Dense: vertex i = (i % 7, i / 7, 0). Sparse indices (8, 10, 12) get values
  // (1,2,0), (3,3,0), (5,4,0) (bytes 240..283 of the buffer).
  EXPECT_EQ(p[7], glm::vec3(0, 1, 0));
  EXPECT_EQ(p[8], glm::vec3(1, 2, 0));
  EXPECT_EQ(p[9], glm::vec3(2, 1, 0));
  EXPECT_EQ(p[10], glm::vec3(3, 3, 0));
  EXPECT_EQ(p[12], glm::vec3(5, 4, 0));
  EXPECT_EQ(p[13], glm::vec3(6, 1, 0));
}

TEST(GltfLoader, GeneratesIndicesForNonIndexedTriangles) {
  DEEPREF_REQUIRE_TESTDATA("gltf/TriangleWithoutIndices.gltf");
  const Scene s = loadSample("TriangleWithoutIndices.gltf");
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].positions.size(), 3u);
  EXPECT_EQ(s.meshes[0].indices, (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(s.meshes[0].positions[1], glm::vec3(1, 0, 0));
}

TEST(GltfLoader, ReadsVertexColors) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxVertexColors.gltf");
  const Scene s = loadSample("BoxVertexColors.gltf");
  ASSERT_EQ(s.meshes.size(), 1u);
  const auto& c = s.meshes[0].colors;
  ASSERT_EQ(c.size(), 24u);
  // COLOR_0 is VEC3 float; the first four are black, red, yellow, green; alpha 1.
  EXPECT_EQ(c[0], glm::vec4(0, 0, 0, 1));
  EXPECT_EQ(c[1], glm::vec4(1, 0, 0, 1));
  EXPECT_EQ(c[2], glm::vec4(1, 1, 0, 1));
  EXPECT_EQ(c[3], glm::vec4(0, 1, 0, 1));
  EXPECT_EQ(s.meshes[0].material, -1);
}

TEST(GltfLoader, DecodesTextureToLinear) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxTextured.gltf");
  const Scene s = loadSample("BoxTextured.gltf");
  ASSERT_EQ(s.textures.size(), 1u);
  const auto& t = s.textures[0];
  // The embedded PNG is 211x211 RGB 8-bit (oiiotool --info).
  EXPECT_EQ(t.width, 211);
  EXPECT_EQ(t.height, 211);
  ASSERT_EQ(t.texelCount(), 211u * 211u);
  EXPECT_TRUE(t.srgb);
  EXPECT_EQ(t.wrapS, deepref::renderer::Texture::Wrap::kRepeat);
  EXPECT_FALSE(t.nearest);  // magFilter 9729 LINEAR
  // oiiotool --dumpdata: pixel (x=105, y=30) = (108, 173, 223). sRGB -> linear
  // ((v/255 + 0.055)/1.055)^2.4: 0.14996, 0.41789, 0.73791 (by hand).
  const glm::vec4 px = t.texel(30 * 211 + 105);
  EXPECT_NEAR(px.r, 0.14996f, 2e-4f);
  EXPECT_NEAR(px.g, 0.41789f, 2e-4f);
  EXPECT_NEAR(px.b, 0.73791f, 2e-4f);
  EXPECT_FLOAT_EQ(px.a, 1.0f);
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].baseColorTexture, 0);
  EXPECT_EQ(s.materials[0].baseColorTexCoord, 0);
  EXPECT_EQ(s.meshes[0].uv0.size(), 24u);
  EXPECT_FLOAT_EQ(s.meshes[0].uv0[0].x, 6.0f);  // TEXCOORD_0[0] = (6, 0)
}

TEST(GltfLoader, ReadsPerspectiveAndOrthographicCameras) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Cameras.gltf");
  const Scene s = loadSample("Cameras.gltf");
  ASSERT_EQ(s.cameras.size(), 2u);
  EXPECT_EQ(s.cameras[0].type, Camera::Type::kPerspective);
  EXPECT_FLOAT_EQ(s.cameras[0].yfov, 0.7f);
  EXPECT_FLOAT_EQ(s.cameras[0].aspectRatio, 1.0f);
  EXPECT_FLOAT_EQ(s.cameras[0].znear, 0.01f);
  EXPECT_FLOAT_EQ(s.cameras[0].zfar, 100.0f);
  EXPECT_EQ(s.cameras[0].node, 1);
  EXPECT_EQ(s.cameras[1].type, Camera::Type::kOrthographic);
  EXPECT_FLOAT_EQ(s.cameras[1].xmag, 1.0f);
  EXPECT_FLOAT_EQ(s.cameras[1].ymag, 1.0f);
  EXPECT_EQ(s.cameras[1].node, 2);
  // Both camera nodes are translated to (0.5, 0.5, 3).
  const glm::vec4 eye = s.worldTransform(s.cameras[0].node, 0.0f) * glm::vec4(0, 0, 0, 1);
  EXPECT_FLOAT_EQ(eye.x, 0.5f);
  EXPECT_FLOAT_EQ(eye.z, 3.0f);
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 6u);
}

TEST(GltfLoader, PicksTheDefaultSceneAndHonoursOverride) {
  DEEPREF_REQUIRE_TESTDATA("gltf/MultipleScenes.gltf");
  // "scene": 1 -> scenes[1] = node 1 -> mesh 1 (4 vertices, 6 indices).
  const Scene s = loadSample("MultipleScenes.gltf");
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.instances[0].node, 1);
  EXPECT_EQ(s.meshes[size_t(s.instances[0].mesh)].positions.size(), 4u);
  EXPECT_EQ(s.sceneName, "scene1");
  deepref::renderer::GltfLoadOptions options;
  options.scene = "0";
  const Scene s0 = loadGltf(deepref::testing::testdata("gltf/MultipleScenes.gltf"), options);
  ASSERT_EQ(s0.instances.size(), 1u);
  EXPECT_EQ(s0.instances[0].node, 0);
  EXPECT_EQ(s0.meshes[size_t(s0.instances[0].mesh)].positions.size(), 3u);
  options.scene = "7";
  EXPECT_THROW(loadGltf(deepref::testing::testdata("gltf/MultipleScenes.gltf"), options), deepref::Error);
}

TEST(GltfLoader, InstancesShareMeshesAndGetIdsInNodeOrder) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleMeshes.gltf");
  const Scene s = loadSample("SimpleMeshes.gltf");
  // Two nodes reference mesh 0; node 1 is translated by (1, 0, 0).
  ASSERT_EQ(s.meshes.size(), 1u);
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.instances[0].mesh, 0);
  EXPECT_EQ(s.instances[1].mesh, 0);
  EXPECT_EQ(s.instances[0].objectId, 1u);
  EXPECT_EQ(s.instances[1].objectId, 2u);
  const glm::vec4 o = s.worldTransform(s.instances[1].node, 0.0f) * glm::vec4(0, 0, 0, 1);
  EXPECT_FLOAT_EQ(o.x, 1.0f);
}

TEST(GltfLoader, LoadsBoxAnimatedHierarchy) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxAnimated.gltf");
  const Scene s = loadSample("BoxAnimated.gltf");
  // meshes: inner_box (96 vertices, 186 indices) on node 2 (child of 1, child of 0),
  // outer_box (224, 576) on node 3. Node order gives ids: node 2 -> 1, node 3 -> 2.
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.meshes[0].positions.size(), 96u);
  EXPECT_EQ(s.meshes[0].indices.size(), 186u);
  EXPECT_EQ(s.meshes[1].indices.size(), 576u);
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.instances[0].node, 2);
  EXPECT_EQ(s.instances[0].objectId, 1u);
  EXPECT_EQ(s.instances[1].node, 3);
  EXPECT_EQ(s.nodes[2].parent, 1);
  EXPECT_EQ(s.nodes[1].parent, 0);
  EXPECT_TRUE(s.isAnimated(2));   // node 2 rotates, node 0 translates
  EXPECT_FALSE(s.isAnimated(3));
  // Translation of node 0: keys t = 0, 1.25, 2.5, 3.7083; y = 0, 2.52, 2.52, 0.
  // At t = 0.625 (halfway to key 1) y = 1.26; the child inherits it.
  const glm::vec4 o = s.worldTransform(2, 0.625f) * glm::vec4(0, 0, 0, 1);
  EXPECT_NEAR(o.y, 1.26f, 1e-5f);
  const glm::vec2 range = s.animationRange();
  EXPECT_FLOAT_EQ(range.x, 0.0f);
  EXPECT_NEAR(range.y, 3.70833f, 1e-5f);
}

TEST(GltfLoader, AnimatedTriangleRotatesNinetyDegreesAtQuarterSecond) {
  DEEPREF_REQUIRE_TESTDATA("gltf/AnimatedTriangle.gltf");
  const Scene s = loadSample("AnimatedTriangle.gltf");
  // Keys t = 0, .25, .5, .75, 1 with rotations (xyzw) (0,0,0,1), (0,0,.707,.707),
  // (0,0,1,0), (0,0,.707,-.707), (0,0,0,1): at t = 0.25 a 90 degree turn about +Z,
  // which takes +X to +Y.
  const glm::vec4 x = s.worldTransform(0, 0.25f) * glm::vec4(1, 0, 0, 0);
  EXPECT_NEAR(x.x, 0.0f, 1e-5f);
  EXPECT_NEAR(x.y, 1.0f, 1e-5f);
  // At t = 0.125 the slerp is halfway between (0,0,0,1) and the stored key
  // (0,0,.707,.707): equal weights give (0,0,.707,1.707) normalised, a turn of
  // 2 atan(.707/1.707) = 0.785336 rad (45 degrees less 6e-5 rad, since .707 is
  // not quite sqrt(1/2)).
  const float angle = 2.0f * std::atan(0.707f / 1.707f);
  const glm::vec4 h = s.worldTransform(0, 0.125f) * glm::vec4(1, 0, 0, 0);
  EXPECT_NEAR(h.x, std::cos(angle), 2e-6f);
  EXPECT_NEAR(h.y, std::sin(angle), 2e-6f);
  // At t = 0.5: 180 degrees; before the first key and after the last: clamped.
  const glm::vec4 half = s.worldTransform(0, 0.5f) * glm::vec4(1, 0, 0, 0);
  EXPECT_NEAR(half.x, -1.0f, 1e-5f);
  const glm::vec4 late = s.worldTransform(0, 5.0f) * glm::vec4(1, 0, 0, 0);
  EXPECT_NEAR(late.x, 1.0f, 1e-5f);
  EXPECT_TRUE(s.isAnimated(0));
}

}  // namespace

namespace {

TEST(GltfLoader, TextureTransformFollowsTheExtensionsMatrix) {
  // KHR_texture_transform: uv' = T * R * S * (u, v, 1). Material 5 "All": offset (-0.2, -0.1),
  // rotation 0.3, scale 1.5: (1, 0) -> (-0.2 + 1.5 cos 0.3, -0.1 - 1.5 sin 0.3) = (1.233004, -0.543280);
  // (0, 1) -> (-0.2 + 1.5 sin 0.3, -0.1 + 1.5 cos 0.3) = (0.243280, 1.333004).
  DEEPREF_REQUIRE_TESTDATA("gltf/TextureTransformTest/TextureTransformTest.gltf");
  const deepref::renderer::Scene s =
      deepref::renderer::loadGltf(deepref::testing::testdata("gltf/TextureTransformTest/TextureTransformTest.gltf"));
  for (const std::string& w : s.warnings) EXPECT_EQ(w.find("KHR_texture_transform"), std::string::npos) << w;
  ASSERT_GE(s.materials.size(), 7u);
  const glm::mat3& m = s.materials[5].baseColorTransform;
  const glm::vec3 a = m * glm::vec3(1, 0, 1), b = m * glm::vec3(0, 1, 1);
  EXPECT_NEAR(a.x, 1.233004f, 1e-5f);
  EXPECT_NEAR(a.y, -0.543280f, 1e-5f);
  EXPECT_NEAR(b.x, 0.243280f, 1e-5f);
  EXPECT_NEAR(b.y, 1.333004f, 1e-5f);
  // "Offset U" moves u by 0.5 only; "Correct" (no extension) is the identity.
  const glm::vec3 o = s.materials[0].baseColorTransform * glm::vec3(0.25f, 0.75f, 1.0f);
  EXPECT_NEAR(o.x, 0.75f, 1e-6f);
  EXPECT_NEAR(o.y, 0.75f, 1e-6f);
  EXPECT_EQ(s.materials[6].baseColorTransform, glm::mat3(1.0f));
}

}  // namespace
