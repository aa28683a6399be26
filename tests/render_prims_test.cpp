// Points (Embree spheres) and curves (Embree round linear curves) rendered
// (issue 14): coverage, depth, normals, taper, one layer per sphere or strand
// for transparent materials (no exit hits, no double hits at strand joints or
// where a LINE_LOOP closes), object ids and matte flags. Every expected value
// follows from the geometry by hand: an orthographic camera at the origin
// looks down -Z at [-1, 1] x [-1, 1], 64 x 64 pixels, so a pixel is 1/32 of a
// scene unit across and pixel (i, j) has its centre at
// x = -1 + (i + 0.5) / 32, y = 1 - (j + 0.5) / 32.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tests/render_scene_helpers.h"

namespace deepref::testing {
namespace {

using renderer::Material;
using renderer::Mesh;
using renderer::PrimitiveKind;
using renderer::Scene;

constexpr int kSize = 64;
constexpr double kPixel = 2.0 / kSize;  // scene units per pixel

size_t addInstance(Scene& scene, Mesh mesh) {
  scene.meshes.push_back(std::move(mesh));
  renderer::Instance inst;
  inst.name = scene.meshes.back().name;
  inst.mesh = static_cast<int>(scene.meshes.size() - 1);
  inst.objectId = static_cast<uint32_t>(scene.instances.size() + 1);
  scene.instances.push_back(inst);
  return scene.instances.size() - 1;
}

/// One sphere of radius `r` centred at `c`.
size_t addSphere(Scene& scene, glm::vec3 c, float r, int material) {
  Mesh m;
  m.name = "sphere" + std::to_string(scene.meshes.size());
  m.kind = PrimitiveKind::kPoints;
  m.positions = {c};
  m.indices = {0};
  m.size = r;
  m.material = material;
  return addInstance(scene, m);
}

/// One strand through `points` (a loop when `closed`) of width `width`, tapering to `taper`.
size_t addStrand(Scene& scene, const std::vector<glm::vec3>& points, float width, int material, bool closed = false,
                 float taper = 1.0f) {
  Mesh m;
  m.name = "strand" + std::to_string(scene.meshes.size());
  m.kind = PrimitiveKind::kCurves;
  m.positions = points;
  for (uint32_t i = 0; i < points.size(); ++i) m.indices.push_back(i);
  m.faceSizes = {static_cast<uint32_t>(points.size())};
  m.closedCurves = closed;
  m.size = width;
  m.taper = taper;
  m.material = material;
  return addInstance(scene, m);
}

renderer::RenderResult renderScene(const Scene& scene, const std::string& name, renderer::ShadingMode mode,
                                   deep::DeepImage* deepOut = nullptr) {
  renderer::RenderOptions o = tinyOptions(kSize, kSize);
  o.shading = mode;
  return renderToFile(scene, orthoCamera(), o, scratchDir("render_prims") + "/" + name + ".exr", deepOut);
}

float channel(const renderer::RenderResult& r, int x, int y, const char* name) {
  return r.beauty.at(x, y, static_cast<size_t>(r.beauty.channelIndex(name)));
}

double alphaSum(const renderer::RenderResult& r, int x0, int x1, int y0, int y1) {
  double sum = 0.0;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) sum += channel(r, x, y, "A");
  return sum;
}

TEST(RenderPoints, ASphereCoversItsDiscAndIsSeenAtItsFront) {
  Scene scene;
  addSphere(scene, {0, 0, -2}, 0.3f, addMaterial(scene, glm::vec4(1.0f)));
  const renderer::RenderResult r = renderScene(scene, "sphere", renderer::ShadingMode::kUnlit);
  // pi r^2 / pixel area, sampled by 64 stratified rays a pixel.
  const double disc = M_PI * 0.3 * 0.3 / (kPixel * kPixel);
  EXPECT_NEAR(alphaSum(r, 0, kSize - 1, 0, kSize - 1), disc, 0.005 * disc);
  // Pixel (32, 32) centred at (1/64, -1/64): the front at depth 2 - sqrt(r^2 - x^2 - y^2) ~ 1.7008,
  // varying by under 0.002 over the pixel.
  EXPECT_NEAR(channel(r, 32, 32, "Z"), 2.0 - std::sqrt(0.09 - 2.0 / 4096.0), 2e-3);
  EXPECT_FLOAT_EQ(channel(r, 32, 32, "A"), 1.0f);
}

TEST(RenderPoints, TheShadingNormalIsTheSpheresOutwardNormal) {
  Scene scene;
  addSphere(scene, {0, 0, -2}, 0.3f, addMaterial(scene, glm::vec4(1.0f)));
  const renderer::RenderResult r = renderScene(scene, "sphere_normals", renderer::ShadingMode::kNormals);
  // Centre pixel: n ~ (0.05, -0.05, 1); pixel (40, 32), x in [0.25, 0.28]: nx in [0.83, 0.94].
  EXPECT_NEAR(channel(r, 32, 32, "B"), 1.0, 0.01);
  EXPECT_NEAR(channel(r, 32, 32, "R"), 0.5, 0.05);
  EXPECT_GT(channel(r, 40, 32, "R"), 0.5 + 0.5 * 0.83);
  EXPECT_LT(channel(r, 40, 32, "R"), 0.5 + 0.5 * 0.94);
  EXPECT_NEAR(channel(r, 40, 32, "G"), 0.5, 0.05);
}

TEST(RenderPoints, ATransparentSphereIsOneLayerNotItsFrontAndBack) {
  Scene scene;
  addSphere(scene, {0, 0, -2}, 0.3f, addMaterial(scene, glm::vec4(1, 1, 1, 0.5f), Material::AlphaMode::kBlend));
  addRect(scene, -1, 1, -1, 1, -3, addMaterial(scene, glm::vec4(1, 0, 0, 1)));
  deep::DeepImage deep;
  const renderer::RenderResult r = renderScene(scene, "sphere_blend", renderer::ShadingMode::kUnlit, &deep);
  // 0.5 white over red: (1, 0.5, 0.5); the exit hit counted too would give green 0.75.
  EXPECT_NEAR(channel(r, 32, 32, "G"), 0.5, 1e-5);
  EXPECT_NEAR(channel(r, 32, 32, "R"), 1.0, 1e-5);
  // Unclustered: one sphere fragment and one rect fragment per ray, 64 rays.
  EXPECT_EQ(deep.pixel(32, 32).count, 128u);
}

TEST(RenderPoints, SamplesCarryTheInstancesObjectIdAndTheHardSurfaceFlag) {
  Scene scene;
  const size_t sphere = addSphere(scene, {0, 0, -2}, 0.3f, addMaterial(scene, glm::vec4(1.0f)));
  deep::DeepImage deep;
  renderScene(scene, "sphere_ids", renderer::ShadingMode::kUnlit, &deep);
  const std::vector<std::string>& channels = deep.layout().idChannels;
  const auto oid = static_cast<size_t>(std::find(channels.begin(), channels.end(), "objectid") - channels.begin());
  ASSERT_LT(oid, channels.size());
  const auto p = deep.pixel(32, 32);
  ASSERT_EQ(p.count, 64u);
  for (size_t i = 0; i < p.count; ++i) {
    EXPECT_EQ(p.ids[i * p.idCount + oid], scene.instances[sphere].objectId);
    EXPECT_TRUE(p.samples[i].flags.hardSurface());
  }
}

TEST(RenderCurves, AStrandCoversItsWidthAcrossAColumn) {
  Scene scene;
  addStrand(scene, {{-0.8f, 0, -2}, {0, 0, -2}, {0.8f, 0, -2}}, 0.1f, addMaterial(scene, glm::vec4(1.0f)));
  const renderer::RenderResult r = renderScene(scene, "strand", renderer::ShadingMode::kUnlit);
  // Column 16 (x in [-0.5, -0.47]) crosses the strand square on: width / pixel = 3.2 pixels of alpha.
  EXPECT_NEAR(alphaSum(r, 16, 16, 0, kSize - 1), 0.1 / kPixel, 0.02 * 0.1 / kPixel);
  EXPECT_NEAR(alphaSum(r, 47, 47, 0, kSize - 1), 0.1 / kPixel, 0.02 * 0.1 / kPixel);
  // Rows 31 and 32 (|y| < 1/32) lie inside the strand (radius 0.05): full alpha along it.
  EXPECT_FLOAT_EQ(channel(r, 20, 31, "A"), 1.0f);
  EXPECT_FLOAT_EQ(channel(r, 44, 32, "A"), 1.0f);
}

TEST(RenderCurves, TaperNarrowsTheWidthAlongTheStrand) {
  Scene scene;
  addStrand(scene, {{-0.8f, 0, -2}, {0, 0, -2}, {0.8f, 0, -2}}, 0.1f, addMaterial(scene, glm::vec4(1.0f)), false, 0.5f);
  const renderer::RenderResult r = renderScene(scene, "taper", renderer::ShadingMode::kUnlit);
  // Width at arc fraction f is 0.1 (1 - 0.5 f); column i has its centre at x = -1 + (i + 0.5) / 32.
  for (int column : {16, 32, 47}) {
    const double x = -1.0 + (column + 0.5) * kPixel;
    const double width = 0.1 * (1.0 - 0.5 * (x + 0.8) / 1.6);
    EXPECT_NEAR(alphaSum(r, column, column, 0, kSize - 1), width / kPixel, 0.025 * width / kPixel) << column;
  }
}

TEST(RenderCurves, ATransparentStrandIsOneLayerAlsoAtItsJoint) {
  Scene scene;
  addStrand(scene, {{-0.8f, 0, -2}, {0, 0, -2}, {0.8f, 0, -2}}, 0.1f,
            addMaterial(scene, glm::vec4(1, 1, 1, 0.5f), Material::AlphaMode::kBlend));
  addRect(scene, -1, 1, -1, 1, -3, addMaterial(scene, glm::vec4(1, 0, 0, 1)));
  const renderer::RenderResult r = renderScene(scene, "strand_blend", renderer::ShadingMode::kUnlit);
  // Pixels (31, 31) and (32, 32) touch the joint at x = 0; (20, 31) is inside the first segment.
  for (auto [x, y] : {std::pair{31, 31}, std::pair{32, 32}, std::pair{20, 31}}) {
    EXPECT_NEAR(channel(r, x, y, "G"), 0.5, 1e-5) << x << "," << y;
    EXPECT_NEAR(channel(r, x, y, "A"), 1.0, 1e-5) << x << "," << y;
  }
}

TEST(RenderCurves, ALineLoopClosesAndIsOneLayerAtItsCorners) {
  Scene scene;
  const std::vector<glm::vec3> square = {{-0.5f, -0.5f, -2}, {0.5f, -0.5f, -2}, {0.5f, 0.5f, -2}, {-0.5f, 0.5f, -2}};
  addStrand(scene, square, 0.1f, addMaterial(scene, glm::vec4(1, 1, 1, 0.5f), Material::AlphaMode::kBlend), true);
  addRect(scene, -1, 1, -1, 1, -3, addMaterial(scene, glm::vec4(1, 0, 0, 1)));
  const renderer::RenderResult r = renderScene(scene, "loop", renderer::ShadingMode::kUnlit);
  // The closing edge x = -0.5 across row 32: alpha 0.5 over 3.2 pixels' width of the strand, on alpha 1.
  double white = 0.0;  // G is the strand's share: 0.5 where it covers a pixel
  for (int x = 0; x < 32; ++x) white += channel(r, x, 32, "G");
  EXPECT_NEAR(white, 0.5 * 0.1 / kPixel, 0.02 * 0.5 * 0.1 / kPixel);
  // Pixel (16, 47) (x in [-0.5, -0.47], y in [-0.5, -0.47]) lies in the corner where the loop
  // closes at its first vertex; pixel (47, 16) at the corner of vertex 2.
  EXPECT_NEAR(channel(r, 16, 47, "G"), 0.5, 1e-5);
  EXPECT_NEAR(channel(r, 47, 16, "G"), 0.5, 1e-5);
}

TEST(RenderCurves, TheShadingNormalIsTheTubesNormal) {
  Scene scene;
  addStrand(scene, {{-0.8f, 0, -2}, {0.8f, 0, -2}}, 0.2f, addMaterial(scene, glm::vec4(1.0f)));
  const renderer::RenderResult r = renderScene(scene, "strand_normals", renderer::ShadingMode::kNormals);
  // Row 32 (y in [-1/32, 0]): n ~ (0, -0.08, 1); row 29 (y in [0.0625, 0.094]): ny in [0.62, 0.94].
  EXPECT_NEAR(channel(r, 20, 32, "B"), 1.0, 0.01);
  EXPECT_NEAR(channel(r, 20, 32, "R"), 0.5, 1e-3);
  EXPECT_GT(channel(r, 20, 29, "G"), 0.5 + 0.5 * 0.62);
  EXPECT_LT(channel(r, 20, 29, "G"), 0.5 + 0.5 * 0.94);
}

TEST(RenderPrims, MattePointsHoldOutWithoutColour) {
  Scene scene;
  const size_t sphere = addSphere(scene, {0, 0, -2}, 0.3f, addMaterial(scene, glm::vec4(1.0f)));
  scene.instances[sphere].matte = true;
  addRect(scene, -1, 1, -1, 1, -3, addMaterial(scene, glm::vec4(1, 0, 0, 1)));
  deep::DeepImage deep;
  const renderer::RenderResult r = renderScene(scene, "matte", renderer::ShadingMode::kUnlit, &deep);
  EXPECT_NEAR(channel(r, 32, 32, "R"), 0.0, 1e-6);
  EXPECT_NEAR(channel(r, 2, 2, "R"), 1.0, 1e-6);
  const auto p = deep.pixel(32, 32);
  size_t mattes = 0;
  for (size_t i = 0; i < p.count; ++i) mattes += p.samples[i].flags.matte() ? 1 : 0;
  EXPECT_EQ(mattes, 64u);
}

/// Node 0 of `scene` translating from `from` at t = 0 to `to` at t = 1 (LINEAR).
void addMovingNode(Scene& scene, glm::vec3 from, glm::vec3 to) {
  renderer::Node node;
  node.name = "mover";
  renderer::AnimationChannel ch;
  ch.path = renderer::AnimationChannel::Path::kTranslation;
  ch.times = {0.0f, 1.0f};
  ch.values = {glm::vec4(from, 0), glm::vec4(to, 0)};
  node.animation.push_back(ch);
  scene.nodes.push_back(node);
}

TEST(RenderPrims, MovingPointsAndCurvesBlurAsTheShutterPredicts) {
  // A sphere of radius 0.2 moving from x = -0.5 to 0.5 over the shutter: a column of width
  // dx crossed by the whole disc sees, averaged over time, pi r^2 dx / 1 of coverage, i.e.
  // pi r^2 / (1 * pixel) pixels of alpha (the disc still at x = 0 would give 2 r / pixel = 12.8).
  Scene scene;
  addMovingNode(scene, {-0.5f, 0, 0}, {0.5f, 0, 0});
  const size_t sphere = addSphere(scene, {0, 0.4f, -2}, 0.2f, addMaterial(scene, glm::vec4(1.0f)));
  scene.instances[sphere].node = 0;
  // A horizontal strand of width 0.1 and length 1.2 moving from y = -0.6 to -0.2: a row
  // crossed by it sees width / 0.4 of coverage along its length (1.2 / pixel columns).
  addMovingNode(scene, {0, -0.6f, 0}, {0, -0.2f, 0});
  const size_t strand = addStrand(scene, {{-0.6f, 0, -2}, {0.6f, 0, -2}}, 0.1f, addMaterial(scene, glm::vec4(1.0f)));
  scene.instances[strand].node = 1;
  renderer::RenderOptions o = tinyOptions(kSize, kSize);
  o.shutter = glm::vec2(0.0f, 1.0f);
  o.raysPerCell = 2;
  const renderer::RenderResult r =
      renderToFile(scene, orthoCamera(), o, scratchDir("render_prims") + "/moving.exr");
  // Column 32 (x in [0, 1/32]), rows 0..31 (y > 0): the sphere only.
  const double column = M_PI * 0.04 / kPixel;
  EXPECT_NEAR(alphaSum(r, 32, 32, 0, 31), column, 0.03 * column);
  // Row 44 (y in [-0.406, -0.375]), columns 0..63: the strand only, 0.1 / 0.4 of the time,
  // over 1.2 / pixel columns (the end caps add a little: 2 * 0.05 at most).
  const double row = 0.1 / 0.4 * 1.2 / kPixel;
  EXPECT_GT(alphaSum(r, 0, kSize - 1, 44, 44), 0.97 * row);
  EXPECT_LT(alphaSum(r, 0, kSize - 1, 44, 44), 1.03 * 0.1 / 0.4 * 1.3 / kPixel);
}

TEST(RenderPrims, MorphedPointsAndCurvesBlurThroughVertexTimeSteps) {
  // The moving test's sphere and strand, moved by a morph target (delta (1, 0, 0) for the
  // sphere, (0, 0.4, 0) for the strand) whose weight goes 0 -> 1 over the shutter on a still
  // node: the posed vertices at motionSegments + 1 times become Embree vertex time steps.
  Scene scene;
  renderer::Node node;
  node.name = "morpher";
  node.weightAnimation.times = {0.0f, 1.0f};
  node.weightAnimation.count = 1;
  node.weightAnimation.values = {0.0f, 1.0f};
  scene.nodes.push_back(node);
  const int white = addMaterial(scene, glm::vec4(1.0f));
  const size_t sphere = addSphere(scene, {-0.5f, 0.4f, -2}, 0.2f, white);
  const size_t strand = addStrand(scene, {{-0.6f, -0.6f, -2}, {0.6f, -0.6f, -2}}, 0.1f, white);
  renderer::MorphTarget right, up;
  right.positions = {glm::vec3(1, 0, 0)};
  up.positions.assign(2, glm::vec3(0, 0.4f, 0));
  scene.meshes[scene.instances[sphere].mesh].morphTargets = {right};
  scene.meshes[scene.instances[strand].mesh].morphTargets = {up};
  scene.instances[sphere].node = scene.instances[strand].node = 0;
  renderer::RenderOptions o = tinyOptions(kSize, kSize);
  o.shutter = glm::vec2(0.0f, 1.0f);
  o.raysPerCell = 2;
  const renderer::RenderResult r = renderToFile(scene, orthoCamera(), o, scratchDir("render_prims") + "/morph.exr");
  const double column = M_PI * 0.04 / kPixel;
  EXPECT_NEAR(alphaSum(r, 32, 32, 0, 31), column, 0.03 * column);
  const double row = 0.1 / 0.4 * 1.2 / kPixel;
  EXPECT_GT(alphaSum(r, 0, kSize - 1, 44, 44), 0.97 * row);
  EXPECT_LT(alphaSum(r, 0, kSize - 1, 44, 44), 1.03 * 0.1 / 0.4 * 1.3 / kPixel);
  EXPECT_LT(r.stats.integrityMaxAbs, 1e-5);
}

}  // namespace
}  // namespace deepref::testing
