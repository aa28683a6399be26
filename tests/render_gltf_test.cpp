// Khronos samples rendered as ../shared/testdata/gltf/SOURCES.md says (TwoSidedPlane shows
// its texture from both sides; TextureTransformTest applies KHR_texture_transform), and
// back-face culling of single-sided materials (glTF doubleSided false): camera rays do
// not see a face from behind, in the beauty or in the deep output; shadow rays do (a
// single-sided surface still blocks light). Expected coverage follows from the geometry:
// an orthographic 8x8 view of [-1, 1]^2 has pixels 0.25 units wide, so the square
// [-0.5, 0.5]^2 covers 4x4 pixels exactly.
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/scene/gltf_loader.h"
#include "tests/render_scene_helpers.h"

namespace {

using namespace deepref;
using deepref::testing::addMaterial;
using deepref::testing::addRect;
using deepref::testing::orthoCamera;
using deepref::testing::renderToFile;
using deepref::testing::tinyOptions;

float alphaSum(const renderer::RenderResult& r, int w, int h) {
  float sum = 0.0f;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) sum += r.beauty.at(x, y, 3);
  return sum;
}

size_t deepSamples(const deep::DeepImage& image) {
  size_t n = 0;
  for (int y = image.dataWindow().minY; y <= image.dataWindow().maxY; ++y)
    for (int x = image.dataWindow().minX; x <= image.dataWindow().maxX; ++x) n += image.sampleCount(x, y);
  return n;
}

/// A square facing -Z (clockwise as the camera at +Z sees it): its back is towards the camera.
renderer::Scene backFacingSquare(bool doubleSided) {
  renderer::Scene scene;
  const int m = addMaterial(scene, glm::vec4(1.0f, 0.5f, 0.25f, 1.0f));
  scene.materials[size_t(m)].doubleSided = doubleSided;
  addRect(scene, -0.5f, 0.5f, -0.5f, 0.5f, 0.0f, m);
  scene.meshes[0].indices = {0, 2, 1, 0, 3, 2};
  return scene;
}

TEST(RenderCull, SingleSidedSquareSeenFromBehindGivesNoSamples) {
  const std::string dir = deepref::testing::scratchDir("render_cull_back");
  renderer::Camera cam = orthoCamera();
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  const renderer::RenderOptions o = tinyOptions(8, 8);
  deep::DeepImage deep;
  const auto culled = renderToFile(backFacingSquare(false), cam, o, dir + "/culled.exr", &deep);
  EXPECT_EQ(deepSamples(deep), 0u);
  EXPECT_EQ(alphaSum(culled, 8, 8), 0.0f);
  // The same square double-sided, or with culling off, covers its 16 pixels.
  const auto twoSided = renderToFile(backFacingSquare(true), cam, o, dir + "/twosided.exr", &deep);
  EXPECT_GT(deepSamples(deep), 0u);
  EXPECT_NEAR(alphaSum(twoSided, 8, 8), 16.0f, 1e-4f);
  renderer::RenderOptions off = o;
  off.cullBackFaces = false;
  const auto debug = renderToFile(backFacingSquare(false), cam, off, dir + "/off.exr", &deep);
  EXPECT_NEAR(alphaSum(debug, 8, 8), 16.0f, 1e-4f);
}

TEST(RenderCull, FrontFacesAreSeenAndRotatedInstancesCullTheirOwnBack) {
  // A counter-clockwise square (front towards +Z) is seen from +Z; the same square placed
  // by a node turned half round the Y axis shows its back to the camera and is culled.
  const std::string dir = deepref::testing::scratchDir("render_cull_rotated");
  renderer::Camera cam = orthoCamera();
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  const renderer::RenderOptions o = tinyOptions(8, 8);
  renderer::Scene front;
  addRect(front, -0.5f, 0.5f, -0.5f, 0.5f, 0.0f, addMaterial(front, glm::vec4(1.0f)));
  EXPECT_NEAR(alphaSum(renderToFile(front, cam, o, dir + "/front.exr"), 8, 8), 16.0f, 1e-4f);
  renderer::Scene turned = front;
  renderer::Node node;
  node.name = "turn";
  node.rotation = glm::quat(0.0f, 0.0f, 1.0f, 0.0f);  // w, x, y, z: pi about +Y
  turned.nodes.push_back(node);
  turned.instances[0].node = 0;
  EXPECT_EQ(alphaSum(renderToFile(turned, cam, o, dir + "/turned.exr"), 8, 8), 0.0f);
  // Seen from -Z (camera turned round too) the turned square's front faces the camera.
  renderer::Camera behind = cam;
  behind.transform = glm::mat4(glm::mat3(glm::vec3(-1, 0, 0), glm::vec3(0, 1, 0), glm::vec3(0, 0, -1)));
  behind.transform[3] = glm::vec4(0.0f, 0.0f, -5.0f, 1.0f);
  EXPECT_NEAR(alphaSum(renderToFile(turned, behind, o, dir + "/behind.exr"), 8, 8), 16.0f, 1e-4f);
}

TEST(RenderCull, TransparentBackFacesAreNotGathered) {
  // A BLEND square (alpha 0.5) seen from behind in front of an opaque one: the deep
  // output holds only the opaque square's samples and the beauty is its colour alone.
  const std::string dir = deepref::testing::scratchDir("render_cull_blend");
  renderer::Scene scene;
  const int glass = addMaterial(scene, glm::vec4(0.0f, 1.0f, 0.0f, 0.5f), renderer::Material::AlphaMode::kBlend);
  const int wall = addMaterial(scene, glm::vec4(1.0f, 0.0f, 0.0f, 1.0f));
  addRect(scene, -0.5f, 0.5f, -0.5f, 0.5f, 1.0f, glass);
  scene.meshes[0].indices = {0, 2, 1, 0, 3, 2};
  addRect(scene, -1.0f, 1.0f, -1.0f, 1.0f, 0.0f, wall);
  renderer::Camera cam = orthoCamera();
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  deep::DeepImage deep;
  const auto r = renderToFile(scene, cam, tinyOptions(8, 8), dir + "/blend.exr", &deep);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      EXPECT_NEAR(r.beauty.at(x, y, 0), 1.0f, 1e-5f) << x << "," << y;
      EXPECT_NEAR(r.beauty.at(x, y, 1), 0.0f, 1e-5f) << x << "," << y;
      EXPECT_NEAR(r.beauty.at(x, y, 3), 1.0f, 1e-5f) << x << "," << y;
    }
  // Unclustered: one sample per ray, 64 per pixel, all on the wall.
  EXPECT_EQ(deepSamples(deep), 64u * 64u);
}

TEST(RenderCull, MeshesOfOtherKindsAreSeenBehindAnOpaqueBackFace) {
  // An OPAQUE single-sided square seen from behind (culled: camera rays pass it) in front of
  // a double-sided OPAQUE square or a BLEND one (alpha 0.5), each covering the same 4x4
  // pixels: the far square is all that is seen. The culled near square makes the tracer
  // trace those rays again with the culling test as Embree's context filter, through the
  // far square's BVH; that aborted the process before the far square's scene allowed it.
  const std::string dir = deepref::testing::scratchDir("render_cull_kinds");
  renderer::Camera cam = orthoCamera();
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  for (const bool blend : {false, true}) {
    renderer::Scene scene = backFacingSquare(false);
    const int far = addMaterial(scene, glm::vec4(0.0f, 1.0f, 0.0f, blend ? 0.5f : 1.0f),
                                blend ? renderer::Material::AlphaMode::kBlend : renderer::Material::AlphaMode::kOpaque);
    scene.materials[size_t(far)].doubleSided = true;
    addRect(scene, -0.5f, 0.5f, -0.5f, 0.5f, -1.0f, far);
    const auto r = renderToFile(scene, cam, tinyOptions(8, 8), dir + (blend ? "/blend.exr" : "/opaque.exr"));
    EXPECT_NEAR(alphaSum(r, 8, 8), blend ? 8.0f : 16.0f, 1e-4f) << blend;
    EXPECT_NEAR(r.beauty.at(3, 3, 0), 0.0f, 1e-6f) << blend;  // none of the near square's red
  }
}

TEST(RenderCull, ShadowRaysSeeSingleSidedBackFaces) {
  // A directional light travelling along (1, 0, -1)/sqrt(2) onto a floor at z = 0 (seen
  // through [-1, 1]^2 from +Z); outside the view, at z = 1 and x in [-2.5, -1.5], a
  // single-sided square facing +Z. Shadow rays leave the floor towards the light, (-1, 0, 1),
  // and meet the square from behind; it still shadows x in [-1.5, -0.5], y in [-0.5, 0.5].
  // Lambert: 0.5 * 0.1 = 0.05 in the shadow, 0.5 * (0.1 + cos 45 degrees) = 0.403553 in the light.
  const std::string dir = deepref::testing::scratchDir("render_cull_shadow");
  renderer::Scene scene;
  const int grey = addMaterial(scene, glm::vec4(0.5f, 0.5f, 0.5f, 1.0f));
  addRect(scene, -2.5f, -1.5f, -0.5f, 0.5f, 1.0f, grey);
  addRect(scene, -1.0f, 1.0f, -1.0f, 1.0f, 0.0f, grey);
  renderer::Light light;
  light.type = renderer::Light::Type::kDirectional;  // shines down its -Z axis
  const float c = std::sqrt(0.5f);
  light.transform = glm::mat4(glm::mat3(glm::vec3(c, 0, c), glm::vec3(0, 1, 0), glm::vec3(-c, 0, c)));
  scene.lights.push_back(light);
  renderer::Camera cam = orthoCamera();
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  renderer::RenderOptions o = tinyOptions(8, 8);
  o.shading = renderer::ShadingMode::kLambert;
  const auto r = renderToFile(scene, cam, o, dir + "/shadow.exr");
  for (int x : {0, 1}) EXPECT_NEAR(r.beauty.at(x, 3, 0), 0.05f, 1e-4f) << "pixel " << x << ",3 is in the shadow";
  EXPECT_NEAR(r.beauty.at(6, 3, 0), 0.5f * (0.1f + c), 1e-4f) << "lit";
  EXPECT_NEAR(r.beauty.at(1, 0, 0), 0.5f * (0.1f + c), 1e-4f) << "lit (above the shadow)";
}

TEST(RenderCull, TwoSidedPlaneShowsItsTextureFromBothSides) {
  // SOURCES.md: TwoSidedPlane is double-sided, so its back shows the texture too. The
  // plane lies in y = 0, x and z in [-1, 1]; seen from above and from below it covers the
  // same pixels with the same (texture) colours mirrored, never black.
  DEEPREF_REQUIRE_TESTDATA("gltf/TwoSidedPlane/TwoSidedPlane.gltf");
  const renderer::Scene scene = renderer::loadGltf(deepref::testing::testdata("gltf/TwoSidedPlane/TwoSidedPlane.gltf"));
  ASSERT_EQ(scene.materials.size(), 1u);
  EXPECT_TRUE(scene.materials[0].doubleSided);
  const std::string dir = deepref::testing::scratchDir("render_cull_twosided");
  renderer::Camera above = orthoCamera(1.5f, 1.5f);  // looks down -Y: camera -Z along world -Y
  above.transform = glm::mat4(glm::mat3(glm::vec3(1, 0, 0), glm::vec3(0, 0, -1), glm::vec3(0, 1, 0)));
  above.transform[3] = glm::vec4(0.0f, 5.0f, 0.0f, 1.0f);
  renderer::Camera below = orthoCamera(1.5f, 1.5f);  // looks up +Y
  below.transform = glm::mat4(glm::mat3(glm::vec3(1, 0, 0), glm::vec3(0, 0, 1), glm::vec3(0, -1, 0)));
  below.transform[3] = glm::vec4(0.0f, -5.0f, 0.0f, 1.0f);
  const renderer::RenderOptions o = tinyOptions(12, 12);
  const auto top = renderToFile(scene, above, o, dir + "/above.exr");
  const auto bottom = renderToFile(scene, below, o, dir + "/below.exr");
  // [-1, 1]^2 of a 3 x 3 view at 12 pixels: 8 x 8 pixels.
  EXPECT_NEAR(alphaSum(top, 12, 12), 64.0f, 0.5f);
  EXPECT_NEAR(alphaSum(bottom, 12, 12), 64.0f, 0.5f);
  // The two views sample each pixel at mirrored subpixel positions, so single pixels of the
  // varying texture differ by sampling noise; their mean agrees closely.
  double meanDiff = 0.0;
  for (int y = 3; y < 9; ++y)
    for (int x = 3; x < 9; ++x) {
      // Below, the camera's up is world -Z: image row y shows world z of row 11 - y from above.
      const float up = top.beauty.at(x, y, 0) + top.beauty.at(x, y, 1) + top.beauty.at(x, y, 2);
      const float down = bottom.beauty.at(x, 11 - y, 0) + bottom.beauty.at(x, 11 - y, 1) + bottom.beauty.at(x, 11 - y, 2);
      EXPECT_GT(up, 0.05f) << x << "," << y;
      EXPECT_NEAR(up, down, 0.03f) << x << "," << y;
      meanDiff += std::fabs(up - down) / 36.0;
    }
  EXPECT_LT(meanDiff, 0.005);
}

/// KHR_texture_transform's matrix T * R * S as the extension's README defines it (column-major 3x3).
glm::mat3 textureTransform(glm::vec2 offset, float rotation, glm::vec2 scale) {
  const glm::mat3 t(glm::vec3(1, 0, 0), glm::vec3(0, 1, 0), glm::vec3(offset, 1));
  const float c = std::cos(rotation), s = std::sin(rotation);
  const glm::mat3 r(glm::vec3(c, -s, 0), glm::vec3(s, c, 0), glm::vec3(0, 0, 1));
  const glm::mat3 sc(glm::vec3(scale.x, 0, 0), glm::vec3(0, scale.y, 0), glm::vec3(0, 0, 1));
  return t * r * sc;
}

TEST(RenderGltf, TextureTransformTestAppliesEachTransformAsSpecified) {
  // TextureTransformTest's six planes carry KHR_texture_transform on their base colour
  // textures (values as in the file: materials 0..5). Rendering the file must give the same
  // image as the same scene with each transform applied by this test to the plane's UVs and
  // the extension dropped, and a different image from the extension ignored (the arrows then
  // miss the "Correct" markers).
  DEEPREF_REQUIRE_TESTDATA("gltf/TextureTransformTest/TextureTransformTest.gltf");
  const renderer::Scene scene =
      renderer::loadGltf(deepref::testing::testdata("gltf/TextureTransformTest/TextureTransformTest.gltf"));
  ASSERT_GE(scene.materials.size(), 9u);
  const glm::mat3 expected[6] = {textureTransform({0.5f, 0.0f}, 0.0f, {1, 1}),
                                 textureTransform({0.0f, 0.5f}, 0.0f, {1, 1}),
                                 textureTransform({0.5f, 0.5f}, 0.0f, {1, 1}),
                                 textureTransform({0.0f, 0.0f}, 0.39269908169872414f, {1, 1}),
                                 textureTransform({0.0f, 0.0f}, 0.0f, {1.5f, 1.5f}),
                                 textureTransform({-0.2f, -0.1f}, 0.3f, {1.5f, 1.5f})};
  renderer::Scene baked = scene, ignored = scene;
  for (renderer::Material& m : baked.materials) m.baseColorTransform = glm::mat3(1.0f);
  for (renderer::Material& m : ignored.materials) m.baseColorTransform = glm::mat3(1.0f);
  int transformed = 0;
  for (renderer::Mesh& mesh : baked.meshes) {
    if (mesh.material < 0 || mesh.material >= 6) continue;
    for (glm::vec2& uv : mesh.uv0) uv = glm::vec2(expected[mesh.material] * glm::vec3(uv, 1.0f));
    ++transformed;
  }
  EXPECT_EQ(transformed, 6);
  renderer::Camera cam = orthoCamera(1.6f, 1.2f);
  cam.transform[3] = glm::vec4(0.0f, 0.0f, 5.0f, 1.0f);
  const std::string dir = deepref::testing::scratchDir("render_texture_transform");
  const renderer::RenderOptions o = tinyOptions(64, 48);
  const auto got = renderToFile(scene, cam, o, dir + "/file.exr");
  const auto want = renderToFile(baked, cam, o, dir + "/baked.exr");
  const auto without = renderToFile(ignored, cam, o, dir + "/ignored.exr");
  double maxDiff = 0.0, ignoredDiff = 0.0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
      for (size_t c = 0; c < 4; ++c) {
        maxDiff = std::max(maxDiff, double(std::fabs(got.beauty.at(x, y, c) - want.beauty.at(x, y, c))));
        ignoredDiff += std::fabs(got.beauty.at(x, y, c) - without.beauty.at(x, y, c));
      }
  EXPECT_LT(maxDiff, 1e-4);
  EXPECT_GT(ignoredDiff, 50.0) << "ignoring the extension must change the picture";
}

}  // namespace
