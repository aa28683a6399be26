// Render tests on hand-built scenes with analytic answers: subpixel coverage of
// an edge, camera depth of a plane, BLEND alpha, volume absorption, surfaces
// inside volumes, motion-blurred coverage, depth of field, and determinism
// across thread counts. Every expected value is derived in the comment beside it.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <utility>

#include "deep/flatten.h"
#include "deep/mask.h"
#include "tests/render_scene_helpers.h"

namespace {

using namespace deepref;
using deepref::testing::addMaterial;
using deepref::testing::addRect;
using deepref::testing::orthoCamera;
using deepref::testing::renderToFile;
using deepref::testing::tinyOptions;
using renderer::Material;

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(Render, OpaqueSquareOverLeftHalfCoversThirtyTwoCells) {
  // One pixel seeing [-1,1]^2; the square covers x < 0: exactly sx = 0..3 of every row.
  renderer::Scene scene;
  addRect(scene, -5.0f, 0.0f, -5.0f, 5.0f, -5.0f, addMaterial(scene, glm::vec4(1.0f)));
  const std::string dir = deepref::testing::scratchDir("render_halfpixel");
  deep::DeepImage img;
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(1, 1), dir + "/half.exr", &img);
  ASSERT_EQ(img.sampleCount(0, 0), 32u);  // unclustered: one sample per fragment, one fragment per cell
  deep::SubpixelMask all;
  const deep::ConstPixelRef p = std::as_const(img).pixel(0, 0);
  for (size_t i = 0; i < p.count; ++i) {
    EXPECT_EQ(p.samples[i].mask.count(), 1);
    all |= p.samples[i].mask;
  }
  EXPECT_EQ(all, deep::kLeftHalfMask);
  EXPECT_FLOAT_EQ(result.beauty.at(0, 0, 3), 0.5f);  // 32 of 64 rays hit
  EXPECT_EQ(result.stats.fragments, 32u);

  // Clustered, the coverage is the same 32 cells.
  renderer::RenderOptions clustered = tinyOptions(1, 1);
  clustered.cluster.enabled = true;
  const auto r2 = renderToFile(scene, orthoCamera(), clustered, dir + "/half_clustered.exr", &img);
  deep::SubpixelMask union2;
  const deep::ConstPixelRef q = std::as_const(img).pixel(0, 0);
  for (size_t i = 0; i < q.count; ++i) union2 |= q.samples[i].mask;
  EXPECT_EQ(union2, deep::kLeftHalfMask);
  EXPECT_NEAR(r2.stats.integrityMaxAbs, 0.0, 1e-6);
}

TEST(Render, PrimitiveWithoutMaterialIsTheSpecificationsWhite) {
  // glTF 2.0 section 3.9.6: the default material has baseColorFactor (1, 1, 1, 1); unlit,
  // a fully covered pixel of it is exactly white.
  renderer::Scene scene;
  addRect(scene, -5.0f, 5.0f, -5.0f, 5.0f, -5.0f, -1);
  const std::string dir = deepref::testing::scratchDir("render_default_material");
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(1, 1), dir + "/white.exr");
  for (int c = 0; c < 4; ++c) EXPECT_FLOAT_EQ(result.beauty.at(0, 0, c), 1.0f) << "channel " << c;
}

TEST(Render, PlaneDepthIsDistanceAlongTheViewAxis) {
  // Camera at z = +2 looking down -Z; plane z = -1: depth 3 for every ray,
  // although off-axis rays travel farther (t * |dir| up to 3 * 1.13 at the corners).
  renderer::Scene scene;
  addRect(scene, -100.0f, 100.0f, -100.0f, 100.0f, -1.0f, addMaterial(scene, glm::vec4(1.0f)));
  const std::string dir = deepref::testing::scratchDir("render_depth");
  deep::DeepImage img;
  const auto result = renderToFile(scene, deepref::testing::perspectiveCamera({0, 0, 2}, 1.0f), tinyOptions(4, 4),
                                   dir + "/plane.exr", &img);
  for (const deep::DeepSample& s : img.allSamples()) {
    EXPECT_NEAR(s.z, 3.0f, 1e-5f);
    EXPECT_EQ(s.z, s.zBack);
    EXPECT_EQ(s.flags.bits(), deep::SampleFlags::kHardSurface);
  }
  EXPECT_EQ(img.totalSamples(), 16u * 64u);
  EXPECT_NEAR(result.beauty.at(2, 1, 4), 3.0f, 1e-5f);
}

TEST(Render, BlendSurfaceGivesItsAlpha) {
  renderer::Scene scene;
  addRect(scene, -5, 5, -5, 5, -2, addMaterial(scene, glm::vec4(1.0f, 0.5f, 0.25f, 0.3f), Material::AlphaMode::kBlend));
  const std::string dir = deepref::testing::scratchDir("render_blend");
  deep::DeepImage img;
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(2, 2), dir + "/blend.exr", &img);
  EXPECT_NEAR(result.beauty.at(1, 1, 3), 0.3f, 1e-6f);
  EXPECT_NEAR(result.beauty.at(1, 1, 0), 0.3f, 1e-6f);   // unlit colour (1, 0.5) premultiplied by 0.3
  EXPECT_NEAR(result.beauty.at(1, 1, 1), 0.15f, 1e-6f);
  for (const deep::DeepSample& s : img.allSamples()) EXPECT_NEAR(s.a, 0.3f, 1e-7f);
  const deep::FlatPixel f = deep::flattenPixel(img.pixel(0, 0).samples, img.pixel(0, 0).count);
  EXPECT_NEAR(f.a, 0.3f, 1e-6f);
}

TEST(Render, MaskBelowCutoffIsNoHit) {
  // MASK with alpha 0.4 < cutoff 0.5: invisible; the opaque square behind is seen whole.
  renderer::Scene scene;
  addRect(scene, -5, 5, -5, 5, -2, addMaterial(scene, glm::vec4(1, 0, 0, 0.4f), Material::AlphaMode::kMask));
  addRect(scene, -5, 5, -5, 5, -4, addMaterial(scene, glm::vec4(0, 1, 0, 1)));
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(1, 1),
                                   deepref::testing::scratchDir("render_mask") + "/mask.exr");
  EXPECT_FLOAT_EQ(result.beauty.at(0, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(result.beauty.at(0, 0, 1), 1.0f);
  EXPECT_FLOAT_EQ(result.beauty.at(0, 0, 4), 4.0f);
}

TEST(Render, MatteHoldsOutWithoutAddingColourOrAlpha) {
  // A matte square over the left half in front of a white opaque square over the whole
  // pixel: left half held out (0), right half white: beauty (0.5, 0.5, 0.5, 0.5).
  renderer::Scene scene;
  const size_t matte = addRect(scene, -5.0f, 0.0f, -5.0f, 5.0f, -2.0f, addMaterial(scene, glm::vec4(1, 0, 0, 1)));
  scene.instances[matte].matte = true;
  addRect(scene, -5.0f, 5.0f, -5.0f, 5.0f, -4.0f, addMaterial(scene, glm::vec4(1.0f)));
  deep::DeepImage img;
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(1, 1),
                                   deepref::testing::scratchDir("render_matte") + "/matte.exr", &img);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(result.beauty.at(0, 0, static_cast<size_t>(c)), 0.5f, 1e-6f) << c;
  EXPECT_FLOAT_EQ(result.beauty.at(0, 0, 4), 4.0f);  // the matte is not the visible depth
  size_t mattes = 0;
  const deep::ConstPixelRef p = std::as_const(img).pixel(0, 0);
  for (size_t i = 0; i < p.count; ++i)
    if (p.samples[i].flags.matte()) {
      ++mattes;
      EXPECT_EQ(p.samples[i].flags.bits(), deep::SampleFlags::kHardSurface | deep::SampleFlags::kMatte);
    }
  EXPECT_EQ(mattes, 32u);
  const deep::FlatPixel f = deep::flattenPixel(p.samples, p.count);
  EXPECT_NEAR(f.r, 0.5f, 1e-6f);
  EXPECT_NEAR(f.a, 0.5f, 1e-6f);
}

renderer::Volume slab(float zNear, float zFar, float density, glm::vec3 color) {
  renderer::Volume v;
  v.name = "slab";
  v.boxMin = glm::vec3(-10.0f, -10.0f, -zFar);
  v.boxMax = glm::vec3(10.0f, 10.0f, -zNear);
  v.density = density;
  v.color = color;
  v.objectId = 100;
  return v;
}

TEST(Render, VolumeSlabAbsorbsOneMinusExpOfDensityTimesThickness) {
  // Density 0.7 over depth 3..5 (L = 2): alpha = 1 - exp(-1.4) = 0.753403036.
  renderer::Scene scene;
  scene.volumes.push_back(slab(3.0f, 5.0f, 0.7f, glm::vec3(1.0f)));
  deep::DeepImage img;
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(2, 1),
                                   deepref::testing::scratchDir("render_slab") + "/slab.exr", &img);
  const double expected = 1.0 - std::exp(-1.4);
  EXPECT_NEAR(result.beauty.at(0, 0, 3), expected, 1e-5);
  const deep::ConstPixelRef p = std::as_const(img).pixel(1, 0);
  const deep::FlatPixel f = deep::flattenPixel(p.samples, p.count);
  EXPECT_NEAR(f.a, expected, 1e-5);
  EXPECT_NEAR(f.r, expected, 1e-5);  // colour 1 per unit alpha
  for (size_t i = 0; i < p.count; ++i) {
    EXPECT_LT(p.samples[i].a, 0.5f);  // pieces split below alpha 0.5
    EXPECT_LT(p.samples[i].z, p.samples[i].zBack);
    EXPECT_EQ(p.samples[i].flags.bits(), 0u);  // volumetric
    EXPECT_GE(p.samples[i].z, 3.0f - 1e-6f);
    EXPECT_LE(p.samples[i].zBack, 5.0f + 1e-6f);
  }
}

TEST(Render, SurfaceInsideVolumeInterleavesByDepth) {
  // Blue volume (density 0.7) over depth 3..5 and a red opaque square at depth 4:
  // the volume in front (L = 1) has alpha a = 1 - exp(-0.7); beauty = blue*a + red*(1 - a).
  renderer::Scene scene;
  scene.volumes.push_back(slab(3.0f, 5.0f, 0.7f, glm::vec3(0, 0, 1)));
  addRect(scene, -5, 5, -5, 5, -4, addMaterial(scene, glm::vec4(1, 0, 0, 1)));
  deep::DeepImage img;
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(1, 1),
                                   deepref::testing::scratchDir("render_inside") + "/inside.exr", &img);
  const double a = 1.0 - std::exp(-0.7);
  EXPECT_NEAR(result.beauty.at(0, 0, 0), 1.0 - a, 1e-5);
  EXPECT_NEAR(result.beauty.at(0, 0, 2), a, 1e-5);
  EXPECT_NEAR(result.beauty.at(0, 0, 3), 1.0, 1e-6);
  EXPECT_NEAR(result.beauty.at(0, 0, 4), 3.0, 1e-5);  // nearest visible depth: the volume's front
  const deep::FlatPixel f = deep::flattenPixel(img.pixel(0, 0).samples, img.pixel(0, 0).count);
  EXPECT_NEAR(f.r, 1.0 - a, 1e-5);
  EXPECT_NEAR(f.b, a, 1e-5);
  for (const deep::DeepSample& s : img.allSamples()) EXPECT_LE(s.zBack, 4.0f + 1e-5f);  // nothing behind the surface
}

TEST(Render, OverlappingVolumesMergeByOpticalDepth) {
  // Red volume density 0.5 over depth 3..5, blue density 1 over 4..6. Per unit-depth segment:
  // [3,4] red alone: a1 = 1 - e^-0.5; [4,5] both: a2 = 1 - e^-1.5, shared 1/3 red, 2/3 blue
  // (their optical depths); [5,6] blue alone: a3 = 1 - e^-1. Over front to back:
  // R = a1 + e^-0.5 a2 / 3, B = e^-0.5 (2 a2 / 3 + e^-1.5 a3), A = 1 - e^-3.
  renderer::Scene scene;
  scene.volumes.push_back(slab(3.0f, 5.0f, 0.5f, glm::vec3(1, 0, 0)));
  scene.volumes.push_back(slab(4.0f, 6.0f, 1.0f, glm::vec3(0, 0, 1)));
  scene.volumes[1].objectId = 101;
  deep::DeepImage img;
  const auto result = renderToFile(scene, orthoCamera(), tinyOptions(1, 1),
                                   deepref::testing::scratchDir("render_volumes") + "/two.exr", &img);
  const double a1 = 1 - std::exp(-0.5), a2 = 1 - std::exp(-1.5), a3 = 1 - std::exp(-1.0);
  const double r = a1 + std::exp(-0.5) * a2 / 3, b = std::exp(-0.5) * (2 * a2 / 3 + std::exp(-1.5) * a3);
  const double a = 1 - std::exp(-3.0);
  EXPECT_NEAR(result.beauty.at(0, 0, 0), r, 1e-5);
  EXPECT_NEAR(result.beauty.at(0, 0, 2), b, 1e-5);
  EXPECT_NEAR(result.beauty.at(0, 0, 3), a, 1e-5);
  const deep::FlatPixel f = deep::flattenPixel(std::as_const(img).pixel(0, 0).samples, img.sampleCount(0, 0));
  EXPECT_NEAR(f.r, r, 1e-5);
  EXPECT_NEAR(f.b, b, 1e-5);
  EXPECT_NEAR(f.a, a, 1e-5);
}

TEST(Render, MovingEdgeCoversWhatTheShutterPredicts) {
  // The square x < 0 (object space) translates from x = -1 to 0 over the shutter, so
  // its edge is at x = -1 + t. The pixel spans x in [-1, 1]: covered fraction at time t
  // is t/2, averaged over t in [0,1]: 1/4. Stratified times give it to about 1/64.
  renderer::Scene scene;
  renderer::Node node;
  node.name = "mover";
  renderer::AnimationChannel ch;
  ch.path = renderer::AnimationChannel::Path::kTranslation;
  ch.times = {0.0f, 1.0f};
  ch.values = {glm::vec4(-1, 0, 0, 0), glm::vec4(0, 0, 0, 0)};
  node.animation.push_back(ch);
  scene.nodes.push_back(node);
  addRect(scene, -5.0f, 0.0f, -5.0f, 5.0f, -5.0f, addMaterial(scene, glm::vec4(1.0f)), 0);
  renderer::RenderOptions o = tinyOptions(1, 1);
  o.shutter = glm::vec2(0.0f, 1.0f);
  o.raysPerCell = 4;
  const auto moving = renderToFile(scene, orthoCamera(), o, deepref::testing::scratchDir("render_motion") + "/m.exr");
  EXPECT_NEAR(moving.beauty.at(0, 0, 3), 0.25, 0.02);
  // Without a shutter interval the square sits at its time-0 place: edge at x = -1, nothing covered.
  o.shutter = glm::vec2(0.0f, 0.0f);
  const auto still = renderToFile(scene, orthoCamera(), o, deepref::testing::scratchDir("render_motion") + "/s.exr");
  EXPECT_NEAR(still.beauty.at(0, 0, 3), 0.0, 1e-6);
}

TEST(Render, FocusPlaneIsSharpAndOtherDepthsBlur) {
  // Perspective camera at the origin, 2x1 pixels; a square covering x < 0 at depth 5.
  // Its edge projects onto the border between the two pixels. In focus (focus 5) the
  // left pixel is fully covered and the right one empty, whatever the aperture.
  // Focused at 1, a lens point at offset d sees the depth-5 plane shifted by 4d
  // (similar triangles): a blur disk of radius 2 units against pixels 2.55 units wide
  // (tan(0.25) * 5 * 2). The left pixel loses about E[max(0, dx)] / 2.55 =
  // (4 * 2 / (3 pi)) / 2 / 2.55 = 0.17 of its coverage to the right pixel.
  renderer::Scene scene;
  addRect(scene, -50.0f, 0.0f, -50.0f, 50.0f, -5.0f, addMaterial(scene, glm::vec4(1.0f)));
  renderer::Camera cam = deepref::testing::perspectiveCamera({0, 0, 0}, 0.5f);
  cam.apertureRadius = 0.5f;
  cam.focusDistance = 5.0f;
  const std::string dir = deepref::testing::scratchDir("render_dof");
  const auto sharp = renderToFile(scene, cam, tinyOptions(2, 1), dir + "/sharp.exr");
  EXPECT_NEAR(sharp.beauty.at(0, 0, 3), 1.0, 1e-6);
  EXPECT_NEAR(sharp.beauty.at(1, 0, 3), 0.0, 1e-6);
  cam.focusDistance = 1.0f;
  const auto blurred = renderToFile(scene, cam, tinyOptions(2, 1), dir + "/blur.exr");
  EXPECT_NEAR(blurred.beauty.at(0, 0, 3), 0.83, 0.06);
  EXPECT_NEAR(blurred.beauty.at(1, 0, 3), 0.17, 0.06);
}

// 4-row bands of 13 rows: four bands through the render loop's three band slots, so a
// slot is reused while earlier bands may still be being written.
TEST(Render, OutputIsBitIdenticalForOneTwoAndThreeThreads) {
  renderer::Scene scene;
  addRect(scene, -0.6f, 0.3f, -0.7f, 0.2f, -3.0f, addMaterial(scene, glm::vec4(1, 0.2f, 0.1f, 1)));
  addRect(scene, -0.2f, 0.8f, -0.3f, 0.9f, -2.0f,
          addMaterial(scene, glm::vec4(0.1f, 0.3f, 1, 0.4f), Material::AlphaMode::kBlend));
  scene.volumes.push_back(slab(2.5f, 3.5f, 0.8f, glm::vec3(0.2f, 1.0f, 0.2f)));
  renderer::Light light;
  light.type = renderer::Light::Type::kPoint;
  light.transform[3] = glm::vec4(1.0f, 1.0f, 1.0f, 1.0f);
  light.intensity = 4.0f;
  scene.lights.push_back(light);
  renderer::RenderOptions o = tinyOptions(19, 13);
  o.shading = renderer::ShadingMode::kLambert;
  o.tileSize = 4;
  o.cluster.enabled = true;
  const std::string dir = deepref::testing::scratchDir("render_threads");
  o.threads = 1;
  const auto one = renderToFile(scene, orthoCamera(), o, dir + "/t1.exr");
  o.threads = 2;
  const auto two = renderToFile(scene, orthoCamera(), o, dir + "/t2.exr");
  o.threads = 3;  // more threads than cores: the tasks interleave differently again
  const auto three = renderToFile(scene, orthoCamera(), o, dir + "/t3.exr");
  EXPECT_EQ(one.beauty.data, two.beauty.data);
  EXPECT_EQ(one.beauty.data, three.beauty.data);
  const std::string a = readBytes(dir + "/t1.exr"), b = readBytes(dir + "/t2.exr"), c = readBytes(dir + "/t3.exr");
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "deep files differ between 1 and 2 threads";
  EXPECT_TRUE(a == c) << "deep files differ between 1 and 3 threads";
  EXPECT_GT(one.stats.shadowRays, 0u);
}

}  // namespace
