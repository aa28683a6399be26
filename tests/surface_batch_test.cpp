// TraceScene::surfaces() (the shading normals of a run of hits four at a time) against
// TraceScene::surface() hit by hit, bit for bit, on random and adversarial hits: faces of
// still, scaled and rotated and animated instances, quads, meshes without normals, zero,
// tiny and huge normals (whose squares underflow or overflow), degenerate faces, back
// faces, vertex colours, spheres; runs of every length with repeated faces, next to each
// other and apart (the query's face slots), and one query moved between two scenes.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "renderer/film.h"
#include "renderer/ray_fragments.h"
#include "renderer/shade.h"
#include "renderer/trace_scene.h"

namespace deepref::renderer {
namespace {

bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

::testing::AssertionResult samePoint(const SurfacePoint& a, const SurfacePoint& b) {
  const float fa[] = {a.position.x, a.position.y, a.position.z, a.geometricNormal.x, a.geometricNormal.y,
                      a.geometricNormal.z, a.shadingNormal.x, a.shadingNormal.y, a.shadingNormal.z, a.baseColor.r,
                      a.baseColor.g, a.baseColor.b, a.baseColor.a, a.emission.r, a.emission.g, a.emission.b};
  const float fb[] = {b.position.x, b.position.y, b.position.z, b.geometricNormal.x, b.geometricNormal.y,
                      b.geometricNormal.z, b.shadingNormal.x, b.shadingNormal.y, b.shadingNormal.z, b.baseColor.r,
                      b.baseColor.g, b.baseColor.b, b.baseColor.a, b.emission.r, b.emission.g, b.emission.b};
  for (size_t i = 0; i < sizeof fa / sizeof fa[0]; ++i)
    if (!sameBits(fa[i], fb[i]))
      return ::testing::AssertionFailure() << "float " << i << ": " << fa[i] << " against " << fb[i];
  if (a.objectId != b.objectId || a.primId != b.primId || a.matte != b.matte || a.backFace != b.backFace)
    return ::testing::AssertionFailure() << "ids or flags differ";
  return ::testing::AssertionSuccess();
}

/// A normal that is often adversarial: zero, tiny (its square underflows), huge (overflows), or random.
glm::vec3 oddNormal(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  switch (rng() % 8) {
    case 0: return glm::vec3(0.0f);
    case 1: return glm::vec3(u(rng), u(rng), u(rng)) * 1e-23f;
    case 2: return glm::vec3(u(rng), u(rng), u(rng)) * 1e19f;  // accepted (|n|^2 finite), overflows once scaled
    case 3: return glm::vec3(-0.0f, 0.0f, -1.0f);
    default: return glm::vec3(u(rng), u(rng), u(rng)) * (rng() % 2 ? 1.0f : 7.5f);
  }
}

Mesh randomMesh(std::mt19937& rng, const std::string& name, int faces, int perFace, bool normals, bool colours) {
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  Mesh m;
  m.name = name;
  const int vertices = faces + 3;  // shared vertices, so faces repeat some
  for (int i = 0; i < vertices; ++i) {
    m.positions.push_back(glm::vec3(u(rng), u(rng), u(rng)));
    if (normals) m.normals.push_back(oddNormal(rng));
    if (colours) m.colors.push_back(glm::vec4(u(rng), u(rng), u(rng), u(rng)) * 0.5f + 0.5f);
  }
  for (int f = 0; f < faces; ++f) {
    const bool degenerate = rng() % 10 == 0;  // a repeated vertex: no face normal
    for (int k = 0; k < perFace; ++k)
      m.indices.push_back(degenerate && k == 1 ? m.indices.back() : static_cast<uint32_t>(rng() % vertices));
    if (perFace == 4) m.faceSizes.push_back(4);
  }
  return m;
}

struct TestScene {
  Scene scene;
  std::vector<int> faces;  ///< per instance: the faces of its mesh
};

TestScene makeScene(std::mt19937& rng) {
  TestScene t;
  Scene& s = t.scene;
  Material plain, glass, glow;
  plain.name = "plain";
  glass.name = "glass";
  glass.alphaMode = Material::AlphaMode::kBlend;
  glass.doubleSided = true;
  glass.baseColorFactor = glm::vec4(0.3f, 0.6f, 0.9f, 0.4f);
  glow.name = "glow";
  glow.emissiveFactor = glm::vec3(0.7f, 0.2f, 0.1f);
  s.materials = {plain, glass, glow};
  Node still, skewed, moving;
  skewed.rotation = glm::normalize(glm::quat(0.9f, 0.2f, -0.3f, 0.1f));
  skewed.scale = glm::vec3(0.3f, 2.5f, -1.7f);
  skewed.translation = glm::vec3(1.0f, -2.0f, 0.5f);
  AnimationChannel channel;
  channel.times = {0.0f, 1.0f};
  channel.values = {glm::vec4(0.0f), glm::vec4(0.5f, 1.0f, -2.0f, 0.0f)};
  moving.animation.push_back(channel);
  s.nodes = {still, skewed, moving};
  s.meshes.push_back(randomMesh(rng, "tris", 60, 3, true, false));
  s.meshes.push_back(randomMesh(rng, "quads", 40, 4, true, false));
  s.meshes.push_back(randomMesh(rng, "bare", 30, 3, false, false));
  s.meshes.push_back(randomMesh(rng, "coloured", 30, 3, true, true));
  s.meshes[1].material = 1;
  s.meshes[2].material = 2;
  s.meshes[3].material = 1;
  Mesh points;
  points.name = "points";
  points.kind = PrimitiveKind::kPoints;
  points.positions = {glm::vec3(0.0f), glm::vec3(1.0f, 2.0f, 3.0f)};
  points.normals = {glm::vec3(0.0f, 0.0f, 1.0f), glm::vec3(1.0f, 0.0f, 0.0f)};
  points.indices = {0, 1};
  points.size = 0.25f;
  s.meshes.push_back(points);
  const int placement[][2] = {{0, 0}, {0, 1}, {1, 1}, {2, -1}, {3, 0}, {4, -1}, {0, 2}, {1, 2}, {1, 0}};
  for (const auto& [mesh, node] : placement) {
    Instance inst;
    inst.name = "i" + std::to_string(s.instances.size());
    inst.mesh = mesh;
    inst.node = node;
    inst.objectId = static_cast<uint32_t>(s.instances.size() + 1);
    inst.matte = s.instances.size() == 4;
    s.instances.push_back(inst);
    const Mesh& m = s.meshes[static_cast<size_t>(mesh)];
    t.faces.push_back(static_cast<int>(m.faceSizes.empty() ? m.indices.size() / (m.kind == PrimitiveKind::kPoints ? 1 : 3)
                                                           : m.faceSizes.size()));
  }
  return t;
}

AccelRay randomRay(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-3.0f, 3.0f), time(0.0f, 1.0f);
  AccelRay r;
  r.origin = glm::vec3(u(rng), u(rng), u(rng));
  r.direction = glm::vec3(u(rng), u(rng), u(rng));
  if (rng() % 16 == 0) r.direction = glm::vec3(0.0f, 0.0f, -1e-3f);
  r.time = time(rng);
  return r;
}

/// A random hit; often on the face of `previous` (the same face again: the run's face and the
/// query's face normal reused), or on one of `recent` (a face met before, other faces between:
/// the query's face slot reused, or another face's found in it).
AccelHit randomHit(std::mt19937& rng, const TestScene& t, const AccelHit* previous,
                   const std::vector<AccelHit>* recent = nullptr) {
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), u(-1.0f, 1.0f);
  AccelHit h;
  if (previous && rng() % 2 == 0) {
    h = *previous;
  } else if (recent && !recent->empty() && rng() % 2 == 0) {
    h = (*recent)[rng() % recent->size()];
  } else {
    h.instance = static_cast<uint32_t>(rng() % t.faces.size());
    h.prim = static_cast<uint32_t>(rng() % static_cast<uint32_t>(t.faces[h.instance]));
  }
  h.u = unit(rng), h.v = unit(rng);
  if (rng() % 3 != 0 && h.u + h.v > 1.0f) h.u = 1.0f - h.u, h.v = 1.0f - h.v;  // mostly inside a triangle
  if (rng() % 20 == 0) h.u = 0.0f, h.v = rng() % 2 ? 1.0f : 0.0f;
  h.t = 0.5f + 4.0f * unit(rng);
  h.ng = glm::vec3(u(rng), u(rng), u(rng));
  return h;
}

TEST(SurfaceBatch, GivesSurfacesBitsOnRandomAndAdversarialHits) {
  std::mt19937 rng(12345);
  const TestScene t = makeScene(rng);
  TraceScene scene(t.scene, glm::vec2(0.0f, 1.0f), 1);
  scene.addSceneInstances();
  scene.commit();
  SurfaceQuery batchQuery, oneQuery;
  size_t compared = 0, unitNormals = 0, backFaces = 0;
  std::vector<AccelHit> recent;  // the last hits, of this run and the runs before (the query keeps faces between runs)
  for (int run = 0; run < 3000; ++run) {
    const size_t n = rng() % 5 == 0 ? rng() % 4 : 1 + rng() % 70;
    std::vector<AccelRay> rays(1 + rng() % 8);
    for (AccelRay& r : rays) r = randomRay(rng);
    std::vector<AccelHit> hits(n);
    for (size_t k = 0; k < n; ++k) {
      hits[k] = randomHit(rng, t, k > 0 ? &hits[k - 1] : nullptr, &recent);
      recent.push_back(hits[k]);
      if (recent.size() > 24) recent.erase(recent.begin());
    }
    std::vector<SurfaceRef> refs(n);
    for (size_t k = 0; k < n; ++k) refs[k] = SurfaceRef{&hits[k], static_cast<uint32_t>(rng() % rays.size())};
    const bool position = rng() % 2 == 0;
    batchQuery.position = oneQuery.position = position;
    std::vector<SurfacePoint> batch(n);
    scene.surfaces(rays.data(), refs.data(), n, batchQuery, batch.data());
    for (size_t k = 0; k < n; ++k) {
      const AccelRay& ray = rays[refs[k].ray];
      const SurfacePoint one = scene.surface(ray, hits[k], oneQuery);
      ASSERT_TRUE(samePoint(batch[k], one)) << "run " << run << " hit " << k << " instance " << hits[k].instance
                                            << " prim " << hits[k].prim;
      if (position) {
        ASSERT_TRUE(samePoint(one, scene.surface(ray, hits[k]))) << "run " << run << " hit " << k;
      }
      ++compared;
      unitNormals += one.shadingNormal != one.geometricNormal;
      backFaces += one.backFace;
    }
  }
  EXPECT_GT(compared, 50000u);
  EXPECT_GT(unitNormals, compared / 4);  // most hits had an interpolated shading normal
  EXPECT_GT(backFaces, compared / 8);
}

/// The classifier on instances whose hit kind is one for all their hits (OPAQUE, and MASK or
/// BLEND with a constant alpha: known at load) and on one whose kind depends on the hit (vertex
/// colours with alpha 0, 1, 1 at the triangle's corners: alpha = u + v), against the glTF rules
/// worked out here: MASK opaque at alpha >= cutoff else cut out; BLEND cut out at 0, opaque at 1.
TEST(SurfaceBatch, ClassifierGivesTheMaterialsHitKinds) {
  Scene s;
  const auto material = [&](Material::AlphaMode mode, float alpha) {
    Material m;
    m.name = "m" + std::to_string(s.materials.size());
    m.alphaMode = mode;
    m.baseColorFactor.a = alpha;
    s.materials.push_back(m);
  };
  using Mode = Material::AlphaMode;
  material(Mode::kOpaque, 0.2f);  // OPAQUE ignores alpha
  material(Mode::kMask, 0.3f);
  material(Mode::kMask, 0.5f);    // at the cutoff: kept
  material(Mode::kBlend, 0.0f);
  material(Mode::kBlend, 0.5f);
  material(Mode::kBlend, 1.0f);
  material(Mode::kBlend, 1.0f);   // with vertex colours
  const HitKind expected[] = {HitKind::kOpaque, HitKind::kIgnore, HitKind::kOpaque, HitKind::kIgnore,
                              HitKind::kTransparent, HitKind::kOpaque};
  for (size_t m = 0; m < s.materials.size(); ++m) {
    Mesh mesh;
    mesh.name = "tri" + std::to_string(m);
    mesh.positions = {glm::vec3(0.0f), glm::vec3(1.0f, 0.0f, 0.0f), glm::vec3(0.0f, 1.0f, 0.0f)};
    mesh.indices = {0, 1, 2};
    mesh.material = static_cast<int>(m);
    if (m == 6) mesh.colors = {glm::vec4(1.0f, 1.0f, 1.0f, 0.0f), glm::vec4(1.0f), glm::vec4(1.0f)};
    s.meshes.push_back(mesh);
    Instance inst;
    inst.name = "i" + std::to_string(m);
    inst.mesh = static_cast<int>(m);
    s.instances.push_back(inst);
  }
  TraceScene scene(s, glm::vec2(0.0f, 1.0f), 1);
  scene.addSceneInstances();
  scene.commit();
  const HitClassifier& classifier = scene.classifier();
  const float uvs[][2] = {{0.0f, 0.0f}, {0.25f, 0.25f}, {0.5f, 0.5f}, {0.1f, 0.0f}};
  for (uint32_t i = 0; i < s.instances.size(); ++i)
    for (const auto& uv : uvs) {
      AccelHit hit;
      hit.instance = i, hit.prim = 0, hit.u = uv[0], hit.v = uv[1];
      const float a = uv[0] + uv[1];  // the vertex-coloured triangle's alpha
      const HitKind want = i < 6 ? expected[i] : a <= 0.0f ? HitKind::kIgnore : a >= 1.0f ? HitKind::kOpaque
                                                                                         : HitKind::kTransparent;
      EXPECT_EQ(classifier.classify(hit), want) << "instance " << i << " at u " << uv[0] << " v " << uv[1];
    }
}

/// One query used on two scenes of the same instances and face counts but other vertices,
/// turn about: each scene's surfaces() gives its own surface() bits (the query's face slots
/// of the other scene are not used).
TEST(SurfaceBatch, QueryMovedToAnotherSceneGivesThatScenesSurfaces) {
  std::mt19937 rng(4242);
  const TestScene ta = makeScene(rng), tb = makeScene(rng);
  TraceScene a(ta.scene, glm::vec2(0.0f, 1.0f), 1), b(tb.scene, glm::vec2(0.0f, 1.0f), 1);
  a.addSceneInstances();
  a.commit();
  b.addSceneInstances();
  b.commit();
  ASSERT_EQ(ta.faces, tb.faces);
  SurfaceQuery batchQuery;
  std::vector<AccelHit> hits;
  for (int k = 0; k < 200; ++k) hits.push_back(randomHit(rng, ta, hits.empty() ? nullptr : &hits.back(), &hits));
  std::vector<SurfaceRef> refs(hits.size());
  const AccelRay ray = randomRay(rng);
  for (size_t k = 0; k < hits.size(); ++k) refs[k] = SurfaceRef{&hits[k], 0};
  size_t differing = 0;
  for (int round = 0; round < 6; ++round) {
    const TraceScene& scene = round % 2 ? b : a;
    std::vector<SurfacePoint> batch(hits.size());
    scene.surfaces(&ray, refs.data(), hits.size(), batchQuery, batch.data());
    for (size_t k = 0; k < hits.size(); ++k) {
      ASSERT_TRUE(samePoint(batch[k], scene.surface(ray, hits[k]))) << "round " << round << " hit " << k;
      differing += !samePoint(a.surface(ray, hits[k]), b.surface(ray, hits[k]));
    }
  }
  EXPECT_GT(differing, 600u);  // the scenes' surfaces differ: a slot of the other scene would show
}

/// fragmentsFromHitsBatch() against fragmentsFromHits() ray by ray: the same fragments in the
/// same order, with volumes between the hits, transparent layers, mattes and the layer cap.
TEST(SurfaceBatch, PixelBatchGivesTheFragmentsOfEachRay) {
  std::mt19937 rng(777);
  TestScene t = makeScene(rng);
  for (int k = 0; k < 2; ++k) {
    Volume fog;
    fog.name = "fog" + std::to_string(k);
    fog.shape = k ? Volume::Shape::kSphere : Volume::Shape::kBox;
    fog.density = k ? 0.7f : 0.2f;
    fog.color = glm::vec3(0.5f, 0.4f, 0.3f);
    fog.objectId = 100 + static_cast<uint32_t>(k);
    t.scene.volumes.push_back(fog);
  }
  TraceScene scene(t.scene, glm::vec2(0.0f, 1.0f), 1);
  scene.addSceneInstances();
  scene.commit();
  const Shader shader(scene, ShadingMode::kLambert, glm::vec2(0.0f, 1.0f));
  for (bool volumes : {false, true}) {
    const std::vector<Volume> none;
    RayTraceSettings settings;
    settings.maxLayers = 5;
    const RayFragmentTracer tracer(scene, shader, volumes ? t.scene.volumes : none, settings);
    RayScratch batchScratch, oneScratch;
    RayCounters batchCounters, oneCounters;
    std::vector<AccelHit> recent;  // the last hits: faces met again in later rays and pixels
    for (int pixel = 0; pixel < 300; ++pixel) {
      const size_t count = 1 + rng() % 64;
      std::vector<CameraRay> rays(count);
      std::vector<AccelRay> accelRays(count);
      std::vector<SubpixelSample> samples(count);
      std::vector<std::vector<AccelHit>> hits(count);
      std::vector<uint8_t> opaque(count);
      for (size_t i = 0; i < count; ++i) {
        const AccelRay r = randomRay(rng);
        rays[i].origin = r.origin, rays[i].direction = r.direction;
        rays[i].depthPerT = 0.5f + static_cast<float>(rng() % 100) / 50.0f;
        samples[i].time = r.time, samples[i].cell = static_cast<int>(i), samples[i].ray = 0;
        accelRays[i] = toAccelRay(rays[i], r.time);
        float depth = 0.1f;
        for (size_t h = rng() % 8; h > 0; --h) {
          hits[i].push_back(randomHit(rng, t, hits[i].empty() ? nullptr : &hits[i].back(), &recent));
          recent.push_back(hits[i].back());
          if (recent.size() > 24) recent.erase(recent.begin());
          depth += static_cast<float>(rng() % 100) / 40.0f;
          hits[i].back().t = depth;
        }
        opaque[i] = !hits[i].empty() && rng() % 2;
      }
      std::vector<std::vector<AccelHit>> oneHits = hits;
      std::vector<deep::Fragment> batch, one;
      std::vector<size_t> ends(count), oneEnds(count);
      std::vector<RayComposite> composites(count);
      const bool composited =
          tracer.fragmentsFromHitsBatch(rays.data(), accelRays.data(), samples.data(), hits.data(), opaque.data(),
                                        count, batchScratch, batch, ends.data(), composites.data(), batchCounters);
      ASSERT_EQ(composited, !volumes);
      for (size_t i = 0; i < count; ++i) {
        tracer.fragmentsFromHits(rays[i], samples[i].time, samples[i].cell, 0, oneHits[i], opaque[i] != 0, oneScratch,
                                 one, oneCounters);
        oneEnds[i] = one.size();
      }
      ASSERT_EQ(ends, oneEnds) << "pixel " << pixel;
      ASSERT_EQ(batch.size(), one.size());
      if (!batch.empty()) {  // memcmp of an empty vector's null data is undefined (UBSan's nonnull check)
        ASSERT_EQ(0, std::memcmp(batch.data(), one.data(), batch.size() * sizeof(deep::Fragment))) << "pixel " << pixel;
      }
      for (size_t i = 0, first = 0; composited && i < count; first = ends[i++]) {
        const RayComposite c = compositeRay(one.data() + first, ends[i] - first);  // the film's own composite
        const std::string where = "pixel " + std::to_string(pixel) + " ray " + std::to_string(i);
        ASSERT_EQ(0, std::memcmp(&c.r, &composites[i].r, 4 * sizeof(double))) << where;
        ASSERT_EQ(c.hasZ, composites[i].hasZ) << where;
        if (c.hasZ) {
          ASSERT_EQ(0, std::memcmp(&c.z, &composites[i].z, sizeof(float))) << where;
        }
      }
    }
    EXPECT_EQ(batchCounters.primaryRays, oneCounters.primaryRays);
    EXPECT_EQ(batchCounters.fragments, oneCounters.fragments);
    EXPECT_GT(batchCounters.fragments, batchCounters.primaryRays);
  }
}

}  // namespace
}  // namespace deepref::renderer
