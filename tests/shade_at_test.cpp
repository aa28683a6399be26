// --shade-at vertices (renderer/vertex_shading.h): diced meshes shaded once per
// micropolygon vertex, colours interpolated at hits. Scene: the quad [-1,1]^2 at
// z = 0 (one Catmark face, fixed level 4: 16 x 16 micropolygons, flat, limit
// normals (0,0,1)), vertex colours red = (x+1)/2, seen from (0,0,3) down -Z.
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "renderer/camera.h"
#include "renderer/ray_fragments.h"
#include "renderer/render.h"
#include "renderer/tessellate/scene_dicing.h"

namespace {

using namespace deepref::renderer;

constexpr int kSize = 20;

Scene quadScene(bool withLight, bool texture) {
  Scene scene;
  Mesh m;
  m.name = "quad";
  m.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  m.indices = {0, 1, 2, 3};
  m.faceSizes = {4};
  m.colors = {{0, 1, 1, 1}, {1, 1, 1, 1}, {1, 1, 1, 1}, {0, 1, 1, 1}};
  m.uv0 = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.subdivision.enabled = true;
  m.subdivision.level = 4;
  if (texture) {
    // 4x1 texels 0,1,0,1 (bilinear, clamp): a zigzag in u with slopes of +-8 per unit u
    // between texel centres (kinks at u = 1/8, 3/8, 5/8, 7/8: slope changes of 16).
    Texture t;
    t.width = 4;
    t.height = 1;
    t.texels = {glm::vec4(0, 0, 0, 1), glm::vec4(1, 1, 1, 1), glm::vec4(0, 0, 0, 1), glm::vec4(1, 1, 1, 1)};
    t.wrapS = t.wrapT = Texture::Wrap::kClamp;
    scene.textures = {t};
    Material mat;
    mat.baseColorTexture = 0;
    scene.materials = {mat};
    m.material = 0;
    m.colors.clear();
  }
  scene.meshes = {m};
  scene.nodes.resize(1);
  scene.instances = {{"quad", 0, 0, 1, false}};
  if (withLight) {
    // Directional light pointing down its -Z, turned 60 degrees about X: N.L = cos 60 = 1/2.
    Light l;
    l.type = Light::Type::kDirectional;
    l.transform = glm::rotate(glm::mat4(1.0f), float(M_PI / 3), glm::vec3(1, 0, 0));
    scene.lights = {l};
  }
  return scene;
}

Camera eyeCamera() {
  Camera c;
  c.yfov = 0.8f;
  c.transform = glm::translate(glm::mat4(1.0f), {0, 0, 3});
  return c;
}

RenderResult renderQuad(const Scene& scene, ShadingMode mode, ShadeAt at, int threads = 1) {
  RenderOptions o;
  o.width = o.height = kSize;
  o.threads = threads;
  o.shading = mode;
  o.shadeAt = at;
  return render(scene, eyeCamera(), o, RenderOutputs{});
}

double maxDiff(const RenderResult& a, const RenderResult& b, int channel, double scaleB = 1.0) {
  double d = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      d = std::max(d, std::fabs(a.beauty.at(x, y, channel) - scaleB * b.beauty.at(x, y, channel)));
  return d;
}

TEST(RenderShadeAt, VertexColoursUnlitAgreeWithHits) {
  // Unlit shade = base colour, linear in the interpolated vertex colour: interpolating
  // shaded vertices equals shading the interpolated colour, up to float rounding
  // (a handful of operations on values <= 1: well under 1e-5).
  const Scene s = quadScene(false, false);
  const RenderResult hits = renderQuad(s, ShadingMode::kUnlit, ShadeAt::kHits);
  const RenderResult verts = renderQuad(s, ShadingMode::kUnlit, ShadeAt::kVertices);
  EXPECT_GT(verts.stats.micropolygons, 0u);
  for (int c = 0; c < 4; ++c) EXPECT_LT(maxDiff(hits, verts, c), 1e-5) << "channel " << c;
  EXPECT_GT(hits.beauty.at(kSize / 2, kSize / 2, 0), 0.2f);  // the gradient is there
}

TEST(RenderShadeAt, TextureGradientUnlitAgreesWithinTheInterpolationBound) {
  // Hits sample the texture at the hit's UV; vertices interpolate samples taken at the
  // micropolygon corners, which (the texture varying in u only) is linear interpolation
  // of T(u) over one micropolygon's u extent h = 1/16. For piecewise linear T with a
  // slope change of 16 at a kink, that error is at most 16 * h / 4 = 0.25 per ray, and
  // zero away from kinks, so no pixel (an average of 64 rays) can differ by more.
  const Scene s = quadScene(false, true);
  const RenderResult hits = renderQuad(s, ShadingMode::kUnlit, ShadeAt::kHits);
  const RenderResult verts = renderQuad(s, ShadingMode::kUnlit, ShadeAt::kVertices);
  const double d = maxDiff(hits, verts, 0);
  EXPECT_LT(d, 0.25);
  EXPECT_GT(d, 0.0);  // the modes really differ: vertices do not see the kinks inside micropolygons
  EXPECT_LT(maxDiff(hits, verts, 3), 1e-6);  // coverage comes from the hits in both modes
}

TEST(RenderShadeAt, LambertVerticesAreTheInterpolatedVertexShades) {
  // Each vertex (normal (0,0,1), no occluder) shades to colour * (0.1 + 1 * cos 60) =
  // 0.6 * colour, so the interpolated shade is 0.6 times the interpolated colour: the
  // unlit render's pixel values times 0.6 (alpha unchanged).
  const Scene s = quadScene(true, false);
  const RenderResult verts = renderQuad(s, ShadingMode::kLambert, ShadeAt::kVertices);
  const RenderResult unlit = renderQuad(s, ShadingMode::kUnlit, ShadeAt::kHits);
  for (int c = 0; c < 3; ++c) EXPECT_LT(maxDiff(verts, unlit, c, 0.6), 1e-5) << "channel " << c;
  EXPECT_LT(maxDiff(verts, unlit, 3), 1e-6);
  // One vertex shadow ray per vertex ((16+1)^2 = 289) instead of one per hit.
  const RenderResult hits = renderQuad(s, ShadingMode::kLambert, ShadeAt::kHits);
  EXPECT_EQ(verts.stats.shadowRays, 289u);
  EXPECT_GT(hits.stats.shadowRays, 10u * 289u);
}

TEST(RenderShadeAt, MatteMeshesAreNotShadedAtVertices) {
  // A holdout carries no colour, so neither its vertices nor its hits are shaded: no
  // shadow rays at all (the lit, non-matte quad traces 289), and black in the beauty.
  Scene s = quadScene(true, false);
  s.instances[0].matte = true;
  const RenderResult verts = renderQuad(s, ShadingMode::kLambert, ShadeAt::kVertices);
  EXPECT_EQ(verts.stats.shadowRays, 0u);
  EXPECT_GT(verts.stats.micropolygons, 0u);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) ASSERT_EQ(verts.beauty.at(x, y, 0), 0.0f);
}

TEST(RenderShadeAt, VerticesModeIsBitIdenticalForAnyThreadCount) {
  const Scene s = quadScene(true, true);
  const RenderResult one = renderQuad(s, ShadingMode::kLambert, ShadeAt::kVertices, 1);
  const RenderResult two = renderQuad(s, ShadingMode::kLambert, ShadeAt::kVertices, 2);
  for (int c = 0; c < 5; ++c)
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) ASSERT_EQ(one.beauty.at(x, y, c), two.beauty.at(x, y, c));
}

TEST(RenderShadeAt, FragmentsKeepMicropolygonIdsAndInterpolatedShades) {
  // Below the render loop: one ray through world (0.3, -0.2, 0). Its fragment's primId
  // must name the micropolygon containing that point, and its colour must be the hit's
  // u, v interpolation (Embree quad convention, as in trace_scene.cpp) of the vertex
  // shades, which for this lit flat quad are 0.6 * the base colours.
  const Scene s = quadScene(true, false);
  const Camera camera = eyeCamera();
  SceneDicingOptions dicing;
  dicing.width = dicing.height = kSize;
  dicing.cameraToWorld = {camera.transform};
  const DicedScene diced = diceScene(s, camera, dicing);
  ASSERT_TRUE(diced.diced[0]);
  const Mesh& mp = diced.meshes[0];
  ASSERT_EQ(mp.faceSizes.size(), 256u);
  TraceScene ts(s, {0, 0}, 1);
  const int index = ts.addMesh(mp);
  ts.markVertexShaded(index);
  ts.addInstance(index, s.instances[0]);
  ts.commit();
  const Shader shader(ts, ShadingMode::kLambert, {0, 0});
  const CameraModel cm(s, camera, kSize, kSize, {0, 0});
  EXPECT_EQ(shadeVertices(ts, shader, cm), 289u);

  CameraRay ray;
  ray.origin = {0, 0, 3};
  ray.direction = glm::vec3(0.3f, -0.2f, -3.0f) / 3.0f;  // camera z component -1
  ray.depthPerT = 1.0f;
  const std::vector<Volume> noVolumes;
  const RayFragmentTracer tracer(ts, shader, noVolumes, RayTraceSettings{});
  RayScratch scratch;
  std::vector<deepref::deep::Fragment> out;
  RayCounters counters;
  ASSERT_EQ(tracer.trace(ray, 0.0f, 0, 0, scratch, out, counters), 1u);
  EXPECT_EQ(counters.shadowRays, 0u);  // shading came from the vertices
  const deepref::deep::Fragment& f = out[0];
  ASSERT_LT(f.primId, 256u);
  const uint32_t* q = &mp.indices[4 * size_t(f.primId)];
  glm::vec3 lo(1e9f), hi(-1e9f);
  for (int k = 0; k < 4; ++k) {
    lo = glm::min(lo, mp.positions[q[k]]);
    hi = glm::max(hi, mp.positions[q[k]]);
  }
  EXPECT_TRUE(lo.x <= 0.3f && 0.3f <= hi.x && lo.y <= -0.2f && -0.2f <= hi.y)
      << "micropolygon " << f.primId << " spans x " << lo.x << ".." << hi.x << ", y " << lo.y << ".." << hi.y;
  EXPECT_NEAR(hi.x - lo.x, 0.125f, 1e-4f);  // 2 / 16
  // The mesh has no material: glTF's default material (baseColorFactor 1) leaves the
  // vertex colour as it is. Red is linear in x, so any interpolation over the
  // micropolygon gives 0.6 * (x + 1) / 2 at x = 0.3: 0.39; green and blue are 0.6.
  EXPECT_NEAR(f.r, 0.39f, 1e-4f);
  EXPECT_NEAR(f.g, 0.6f, 1e-5f);
  EXPECT_NEAR(f.b, 0.6f, 1e-5f);
  EXPECT_FLOAT_EQ(f.a, 1.0f);
}

TEST(RenderShadeAt, MovingMeshesAreShadedAtEachTimeStep) {
  // The quad turns about +Y from 0 to 60 degrees over the shutter [0, 1] (its node's rotation,
  // LINEAR) under a light shining straight down -Z: N.L = cos(angle(t)) changes across the
  // shutter. Shaded at its 9 transform time steps and blended between the two around each
  // ray's time, the vertex shades follow the hits' shading (same rays, same times) within the
  // interpolation error of cos over 7.5 degree steps (1 - cos 3.75 degrees < 0.0022, times a
  // base colour of at most 1); shaded at shutter open only they would be cos 0 = 1 throughout,
  // up to 0.5 brighter.
  Scene s = quadScene(false, false);
  Light l;
  l.type = Light::Type::kDirectional;
  s.lights = {l};
  AnimationChannel turn;
  turn.path = AnimationChannel::Path::kRotation;
  turn.times = {0.0f, 1.0f};
  turn.values = {glm::vec4(0, 0, 0, 1), glm::vec4(0.0f, std::sin(float(M_PI) / 6), 0.0f, std::cos(float(M_PI) / 6))};
  s.nodes[0].animation = {turn};
  RenderOptions o;
  o.width = o.height = kSize;
  o.threads = 1;
  o.shading = ShadingMode::kLambert;
  o.shutter = glm::vec2(0.0f, 1.0f);
  o.shadeAt = ShadeAt::kVertices;
  const RenderResult verts = render(s, eyeCamera(), o, RenderOutputs{});
  o.shadeAt = ShadeAt::kHits;
  const RenderResult hits = render(s, eyeCamera(), o, RenderOutputs{});
  for (int c = 0; c < 3; ++c) EXPECT_LT(maxDiff(verts, hits, c), 0.0025) << "channel " << c;
  EXPECT_LT(maxDiff(verts, hits, 3), 1e-6);
  EXPECT_EQ(verts.stats.shadowRays, 9u * 289u) << "every vertex shaded at each of the 9 time steps";
  // The shading does change over the shutter: the open-only (still) render is brighter.
  o.shutter = glm::vec2(0.0f, 0.0f);
  const RenderResult still = render(s, eyeCamera(), o, RenderOutputs{});
  EXPECT_GT(maxDiff(still, hits, 0), 0.05);
}

}  // namespace
