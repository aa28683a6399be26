// Tests of renderer/accel: Embree closest-hit and classified all-hits queries,
// instances with transform motion, and input validation. Expected distances are
// hand-derived from the geometry stated in each test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "common/error.h"
#include "renderer/accel/accel.h"

namespace {

using deepref::renderer::Accel;
using deepref::renderer::AccelHit;
using deepref::renderer::AccelMesh;
using deepref::renderer::AccelRay;
using deepref::renderer::HitClassifier;
using deepref::renderer::HitKind;

/// Floats in [-1, 1) from a 32-bit linear congruential generator seeded by `state`: the same
/// random rays on every run.
struct SignedUnitStream {
  uint32_t state;
  float operator()() {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / 16777216.0f * 2.0f - 1.0f;
  }
};

// The square [-1,1]^2 in the plane z = 0, as two triangles.
const std::vector<glm::vec3> kSquare = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
const std::vector<uint32_t> kSquareTriangles = {0, 1, 2, 0, 2, 3};
const std::vector<uint32_t> kSquareQuad = {0, 1, 2, 3};

AccelMesh squareMesh(bool quad) {
  AccelMesh m;
  m.name = quad ? "quad" : "square";
  m.positions = kSquare.data();
  m.vertexCount = kSquare.size();
  m.indices = quad ? kSquareQuad.data() : kSquareTriangles.data();
  m.faceCount = quad ? 1 : 2;
  m.verticesPerFace = quad ? 4 : 3;
  return m;
}

glm::mat4 translate(float x, float y, float z) {
  glm::mat4 m(1.0f);
  m[3] = glm::vec4(x, y, z, 1.0f);
  return m;
}

AccelRay downZ(float x, float y, float time = 0.0f) {
  AccelRay r;
  r.origin = glm::vec3(x, y, 0.0f);
  r.direction = glm::vec3(0.0f, 0.0f, -1.0f);
  r.time = time;
  return r;
}

// Classifies by instance: a fixed kind per instance index.
struct ByInstance : HitClassifier {
  std::vector<HitKind> kinds;
  HitKind classify(const AccelHit& hit) const override { return kinds.at(hit.instance); }
};

/// allHitsBatch() over `count` rays, after checking its output: one list and one flag per ray.
void streamLists(const Accel& accel, const AccelRay* rays, size_t count, const HitClassifier& c,
                 std::vector<std::vector<AccelHit>>& lists, std::vector<uint8_t>& opaque) {
  accel.allHitsBatch(rays, count, c, lists, opaque);
  ASSERT_GE(lists.size(), count);
  ASSERT_EQ(opaque.size(), count);
}

// Three parallel squares at z = -2, -4, -6 (instances 0, 1, 2).
void buildStack(Accel& accel) {
  const int mesh = accel.addMesh(squareMesh(false));
  for (int i = 0; i < 3; ++i) accel.addInstance(mesh, {translate(0, 0, -2.0f * (i + 1))});
  accel.commit();
}

TEST(Accel, ClosestHitOfSquareAtKnownDistance) {
  Accel accel(1);
  const int mesh = accel.addMesh(squareMesh(false));
  accel.addInstance(mesh, {translate(0, 0, -5)});
  accel.commit();
  AccelHit hit;
  ASSERT_TRUE(accel.closestHit(downZ(0.25f, 0.5f), hit));
  EXPECT_FLOAT_EQ(hit.t, 5.0f);  // origin at z = 0, square at z = -5, unit direction
  EXPECT_EQ(hit.instance, 0u);
  EXPECT_FALSE(accel.closestHit(downZ(1.5f, 0.0f), hit));  // outside the square
}

TEST(Accel, QuadMeshIsHitLikeItsTriangles) {
  Accel accel(1);
  const int mesh = accel.addMesh(squareMesh(true));
  accel.addInstance(mesh, {translate(0, 0, -3)});
  accel.commit();
  AccelHit hit;
  ASSERT_TRUE(accel.closestHit(downZ(-0.5f, 0.75f), hit));
  EXPECT_FLOAT_EQ(hit.t, 3.0f);
  EXPECT_EQ(hit.prim, 0u);
}

TEST(Accel, AllHitsComeFrontToBackThroughTransparentLayers) {
  Accel accel(1);
  buildStack(accel);
  ByInstance c;
  c.kinds = {HitKind::kTransparent, HitKind::kTransparent, HitKind::kTransparent};
  std::vector<AccelHit> hits;
  EXPECT_FALSE(accel.allHits(downZ(0.1f, 0.2f), c, hits));
  ASSERT_EQ(hits.size(), 3u);
  EXPECT_FLOAT_EQ(hits[0].t, 2.0f);
  EXPECT_FLOAT_EQ(hits[1].t, 4.0f);
  EXPECT_FLOAT_EQ(hits[2].t, 6.0f);
  EXPECT_EQ(hits[0].instance, 0u);
  EXPECT_EQ(hits[2].instance, 2u);
}

TEST(Accel, OpaqueHitHidesEverythingBehindIt) {
  Accel accel(1);
  buildStack(accel);
  ByInstance c;
  c.kinds = {HitKind::kTransparent, HitKind::kOpaque, HitKind::kTransparent};
  std::vector<AccelHit> hits;
  EXPECT_TRUE(accel.allHits(downZ(-0.3f, 0.7f), c, hits));
  ASSERT_EQ(hits.size(), 2u);
  EXPECT_FLOAT_EQ(hits[0].t, 2.0f);
  EXPECT_FLOAT_EQ(hits[1].t, 4.0f);
}

TEST(Accel, IgnoredHitsAreNotHitsAtAll) {
  Accel accel(1);
  buildStack(accel);
  ByInstance c;
  c.kinds = {HitKind::kIgnore, HitKind::kTransparent, HitKind::kOpaque};
  std::vector<AccelHit> hits;
  EXPECT_TRUE(accel.allHits(downZ(0.0f, 0.0f), c, hits));
  ASSERT_EQ(hits.size(), 2u);
  EXPECT_EQ(hits[0].instance, 1u);
  EXPECT_EQ(hits[1].instance, 2u);
}

TEST(Accel, AlwaysOpaqueMeshEndsAllHitsQueryWithoutClassifier) {
  // Transparent square at z = -2 (classified), always-opaque squares at -4 and -6 (never classified).
  Accel accel(1);
  const int classified = accel.addMesh(squareMesh(false));
  AccelMesh solid = squareMesh(false);
  solid.alwaysOpaque = true;
  const int opaque = accel.addMesh(solid);
  accel.addInstance(classified, {translate(0, 0, -2)});
  accel.addInstance(opaque, {translate(0, 0, -4)});
  accel.addInstance(opaque, {translate(0, 0, -6)});
  accel.commit();
  ByInstance c;
  c.kinds = {HitKind::kTransparent};  // .at() would throw for instances 1 and 2
  std::vector<AccelHit> hits;
  EXPECT_TRUE(accel.allHits(downZ(0.2f, -0.4f), c, hits));
  ASSERT_EQ(hits.size(), 2u);
  EXPECT_FLOAT_EQ(hits[0].t, 2.0f);
  EXPECT_FLOAT_EQ(hits[1].t, 4.0f);
  EXPECT_EQ(hits[1].instance, 1u);
}

TEST(Accel, BatchQueryGivesTheSameHitsAsSingleQueries) {
  Accel accel(1);
  buildStack(accel);
  ByInstance c;
  c.kinds = {HitKind::kTransparent, HitKind::kOpaque, HitKind::kTransparent};
  std::vector<AccelRay> rays;
  for (int i = 0; i < 37; ++i) rays.push_back(downZ(-1.5f + 0.08f * static_cast<float>(i), 0.3f));
  std::vector<std::vector<AccelHit>> batch;
  std::vector<uint8_t> opaque;
  ASSERT_NO_FATAL_FAILURE(streamLists(accel, rays.data(), rays.size(), c, batch, opaque));
  int hitting = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    std::vector<AccelHit> single;
    const bool o = accel.allHits(rays[i], c, single);
    EXPECT_EQ(o, opaque[i] != 0) << i;
    ASSERT_EQ(single.size(), batch[i].size()) << i;
    for (size_t k = 0; k < single.size(); ++k) {
      EXPECT_EQ(single[k].t, batch[i][k].t);
      EXPECT_EQ(single[k].instance, batch[i][k].instance);
    }
    hitting += !single.empty();
  }
  EXPECT_EQ(hitting, 25);  // x = -1.5 + 0.08 i inside [-1, 1] for i = 7..31
}

TEST(Accel, RayThroughSharedEdgeGivesOneHit) {
  // The ray passes exactly through the diagonal (0,0)-(... ) shared by both triangles.
  Accel accel(1);
  const int mesh = accel.addMesh(squareMesh(false));
  accel.addInstance(mesh, {translate(0, 0, -1)});
  accel.commit();
  ByInstance c;
  c.kinds = {HitKind::kTransparent};
  std::vector<AccelHit> hits;
  accel.allHits(downZ(0.0f, 0.0f), c, hits);  // (0,0) lies on the diagonal from (-1,-1) to (1,1)
  EXPECT_EQ(hits.size(), 1u);
}

TEST(Accel, MotionInstanceIsWhereItsTimeStepsPutIt) {
  // The square moves from x = 0 (time 0) to x = 10 (time 1), linearly in 2 steps.
  Accel accel(1);
  const int mesh = accel.addMesh(squareMesh(false));
  accel.addInstance(mesh, {translate(0, 0, -2), translate(10, 0, -2)});
  accel.commit();
  AccelHit hit;
  EXPECT_FALSE(accel.closestHit(downZ(5.0f, 0.0f, 0.0f), hit));  // at time 0 it spans x in [-1, 1]
  EXPECT_TRUE(accel.closestHit(downZ(5.0f, 0.0f, 0.5f), hit));   // at 0.5 it spans [4, 6]
  EXPECT_TRUE(accel.closestHit(downZ(10.5f, 0.0f, 1.0f), hit));  // at 1 it spans [9, 11]
  const glm::mat4 mid = accel.instanceTransform(0, 0.25f);
  EXPECT_FLOAT_EQ(mid[3].x, 2.5f);
  EXPECT_FLOAT_EQ(mid[3].z, -2.0f);
}

TEST(Accel, RejectsNonFiniteVertices) {
  Accel accel(1);
  std::vector<glm::vec3> p = kSquare;
  p[2].y = std::nanf("");
  AccelMesh m = squareMesh(false);
  m.name = "broken";
  m.positions = p.data();
  try {
    accel.addMesh(m);
    FAIL() << "no error";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("mesh 'broken': vertex 2 is not finite"), std::string::npos) << e.what();
  }
}

TEST(Accel, RejectsOutOfRangeIndices) {
  Accel accel(1);
  const std::vector<uint32_t> bad = {0, 1, 7};
  AccelMesh m = squareMesh(false);
  m.indices = bad.data();
  m.faceCount = 1;
  try {
    accel.addMesh(m);
    FAIL() << "no error";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("index 2 = 7 is out of range (4 vertices)"), std::string::npos) << e.what();
  }
}

}  // namespace

// Always-opaque single-sided meshes run no filter: a culling query traces them unculled
// and traces a chunk again, culled, where a closest hit may be a back face. Squares on
// the rays' path (down -z through x in [-0.9, 0.9], y = 0.1): instance 0 faces away
// (winding flipped: normal -z) at z = -2 over x in [-2.5, -0.5]; instance 1 is the +z
// square turned half a turn about y (normal -z), at z = -3, with two transforms over
// the shutter (a moving instance, still in place); instance 2 faces the rays at z = -5.
// Culling rays see only instance 2 (t = 5); the others see the first square on the way.
TEST(Accel, AlwaysOpaqueSingleSidedMeshesCullBackFacesInEveryQuery) {
  Accel accel(1);
  AccelMesh front = squareMesh(false);
  front.alwaysOpaque = true;
  front.cullBackFaces = true;
  const std::vector<uint32_t> flipped = {0, 2, 1, 0, 3, 2};
  AccelMesh back = front;
  back.indices = flipped.data();
  const int f = accel.addMesh(front), b = accel.addMesh(back);
  accel.addInstance(b, {translate(-1.5f, 0, -2)});
  glm::mat4 turned = translate(0, 0, -3);
  turned[0] = glm::vec4(-1, 0, 0, 0);  // half a turn about y: x -> -x, z -> -z
  turned[2] = glm::vec4(0, 0, -1, 0);
  accel.addInstance(f, {turned, turned});
  accel.addInstance(f, {translate(0, 0, -5)});
  accel.commit();
  ByInstance c;
  c.kinds = {HitKind::kOpaque, HitKind::kOpaque, HitKind::kOpaque};
  std::vector<AccelRay> rays;
  for (int i = 0; i < 150; ++i) {  // three Embree chunks of 64 rays, the last one short
    AccelRay r = downZ(-0.9f + 1.8f * static_cast<float>(i) / 149.0f, 0.1f, static_cast<float>(i % 7) / 7.0f);
    r.origin.z = 1.0f;
    r.tnear = 0.0f;
    rays.push_back(r);
  }
  std::vector<std::vector<AccelHit>> batch;
  std::vector<uint8_t> opaque;
  ASSERT_NO_FATAL_FAILURE(streamLists(accel, rays.data(), rays.size(), c, batch, opaque));
  for (size_t i = 0; i < rays.size(); ++i) {
    ASSERT_EQ(batch[i].size(), 1u) << i;
    EXPECT_EQ(batch[i][0].instance, 2u) << i;
    EXPECT_FLOAT_EQ(batch[i][0].t, 6.0f) << i;
    EXPECT_TRUE(opaque[i]) << i;
    std::vector<AccelHit> single;
    EXPECT_TRUE(accel.allHits(rays[i], c, single));
    ASSERT_EQ(single.size(), 1u) << i;
    EXPECT_EQ(single[0].instance, 2u) << i;
    AccelHit h;
    ASSERT_TRUE(accel.closestHit(rays[i], h));
    EXPECT_EQ(h.instance, 2u) << i;
    EXPECT_FLOAT_EQ(h.t, 6.0f) << i;
    AccelRay seesAll = rays[i];  // as shadow rays: both sides
    seesAll.cullBackFaces = false;
    ASSERT_TRUE(accel.closestHit(seesAll, h));
    const bool overFirst = rays[i].origin.x < -0.5f;
    EXPECT_EQ(h.instance, overFirst ? 0u : 1u) << i;
    EXPECT_FLOAT_EQ(h.t, overFirst ? 3.0f : 4.0f) << i;
  }
}

namespace {

// A closed UV sphere of radius 1 about the origin, counter-clockwise seen from outside.
struct SphereMesh {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  explicit SphereMesh(int segments) {
    for (int i = 0; i <= segments; ++i)
      for (int j = 0; j <= segments; ++j) {
        const float theta = 3.14159265f * float(i) / float(segments), phi = 6.2831853f * float(j) / float(segments);
        positions.emplace_back(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      }
    for (int i = 0; i < segments; ++i)
      for (int j = 0; j < segments; ++j) {
        const uint32_t a = uint32_t(i * (segments + 1) + j), b = a + uint32_t(segments + 1);
        indices.insert(indices.end(), {a, a + 1, b, a + 1, b + 1, b});
      }
  }
  AccelMesh mesh() const {
    AccelMesh m;
    m.name = "sphere";
    m.positions = positions.data();
    m.vertexCount = positions.size();
    m.indices = indices.data();
    m.faceCount = indices.size() / 3;
    return m;
  }
};

struct AllTransparent : HitClassifier {
  HitKind classify(const AccelHit&) const override { return HitKind::kTransparent; }
};

uint32_t bitsOf(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

void expectSameHit(const AccelHit& a, const AccelHit& b, const std::string& where) {
  EXPECT_EQ(bitsOf(a.t), bitsOf(b.t)) << where;
  EXPECT_EQ(a.instance, b.instance) << where;
  EXPECT_EQ(a.prim, b.prim) << where;
  EXPECT_EQ(bitsOf(a.u), bitsOf(b.u)) << where;
  EXPECT_EQ(bitsOf(a.v), bitsOf(b.v)) << where;
  for (int k = 0; k < 3; ++k) EXPECT_EQ(bitsOf(a.ng[k]), bitsOf(b.ng[k])) << where;
}

}  // namespace

// A scene of one still instance at the identity is traced without Embree's instance level
// (Accel::commit): every query gives bit for bit the hits of the same mesh traced through
// an instance, here the same mesh placed at the identity beside a second instance far
// away (so that the instance level stays). Random rays from inside and outside the sphere,
// culling and not, for a lazy-cull mesh, an always-opaque double-sided one and a
// transparent one.
// A culling ray whose unculled closest hit is the back face of a lazy-cull mesh is traced
// again with the culling test as Embree's context filter; behind that back face it meets a
// mesh of another kind: a double-sided opaque one (no filter), a transparent one (a geometry
// filter) or spheres. Embree (built with its assertions, as Debian's is) requires every scene
// the retrace enters to allow a context filter; without that it aborted the process. The
// expected hits follow from the layout: a ray up +z from z = -10 meets the lazy-cull square's
// back at z = -4 (culled), then the other mesh at z = -2 (t = 8).
TEST(Accel, CullingRetraceMeetsMeshesOfEveryOtherKind) {
  const std::vector<glm::vec4> sphere = {{0.0f, 0.0f, -2.0f, 0.5f}};
  for (int kind = 0; kind < 3; ++kind) {
    SCOPED_TRACE(kind);
    Accel accel(1);
    AccelMesh lazy = squareMesh(false);
    lazy.alwaysOpaque = true;
    lazy.cullBackFaces = true;
    AccelMesh other = squareMesh(false);
    other.alwaysOpaque = kind == 0;  // 0: double-sided opaque; 1: transparent; 2: spheres
    if (kind == 2) {
      other.shape = deepref::renderer::AccelShape::kSpheres;
      other.points = sphere.data();
      other.positions = nullptr;
      other.vertexCount = other.faceCount = 1;
      other.indices = nullptr;
    }
    const int l = accel.addMesh(lazy), o = accel.addMesh(other);
    accel.addInstance(l, {translate(0, 0, -4)});
    accel.addInstance(o, {kind == 2 ? glm::mat4(1.0f) : translate(0, 0, -2)});
    accel.commit();
    ByInstance c;
    c.kinds = {HitKind::kOpaque, kind == 1 ? HitKind::kTransparent : HitKind::kOpaque};
    std::vector<AccelRay> rays;
    for (int i = 0; i < 70; ++i) {  // a full Embree chunk and a short one
      AccelRay r;
      r.origin = glm::vec3(-0.05f + 0.1f * static_cast<float>(i) / 69.0f, 0.02f, -10.0f);
      r.direction = glm::vec3(0.0f, 0.0f, 1.0f);
      r.origin.x *= kind == 2 ? 0.01f : 1.0f;
      rays.push_back(r);
    }
    std::vector<std::vector<AccelHit>> batch;
    std::vector<uint8_t> opaque;
    ASSERT_NO_FATAL_FAILURE(streamLists(accel, rays.data(), rays.size(), c, batch, opaque));
    for (size_t i = 0; i < rays.size(); ++i) {
      ASSERT_EQ(batch[i].size(), 1u) << i;
      EXPECT_EQ(batch[i][0].instance, 1u) << i;
      // The square at z = -2: t = 8; the sphere (centre z = -2, radius 0.5) from below.
      const glm::vec3 o = rays[i].origin;
      const float expectT = kind == 2 ? 8.0f - std::sqrt(0.25f - o.x * o.x - o.y * o.y) : 8.0f;
      EXPECT_NEAR(batch[i][0].t, expectT, 1e-4f) << i;
      EXPECT_EQ(opaque[i] != 0, kind != 1) << i;
      std::vector<AccelHit> single;
      accel.allHits(rays[i], c, single);
      ASSERT_EQ(single.size(), 1u) << i;
      EXPECT_EQ(single[0].instance, 1u) << i;
      AccelHit h;
      ASSERT_TRUE(accel.closestHit(rays[i], h));
      EXPECT_EQ(h.instance, 1u) << i;
    }
  }
}

TEST(Accel, OneIdentityInstanceGivesTheHitsOfTheInstancedMesh) {
  const SphereMesh sphere(20);
  const std::vector<glm::vec3> far = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}};
  const std::vector<uint32_t> farIndex = {0, 1, 2};
  AccelMesh farMesh;
  farMesh.name = "far";
  farMesh.positions = far.data();
  farMesh.vertexCount = 3;
  farMesh.indices = farIndex.data();
  farMesh.faceCount = 1;
  std::vector<AccelRay> rays;
  SignedUnitStream next{12345u};
  for (int i = 0; i < 700; ++i) {
    AccelRay r;
    const float reach = i < 350 ? 2.0f : 0.7f;  // the second half starts inside the sphere
    r.origin = glm::vec3(next(), next(), next()) * reach;
    r.direction = glm::vec3(next(), next(), next());
    r.cullBackFaces = i % 3 != 0;
    rays.push_back(r);
  }
  const struct {
    bool alwaysOpaque, cull;
  } kinds[] = {{true, true}, {true, false}, {false, false}, {false, true}};
  const AllTransparent transparent;
  for (const auto& kind : kinds) {
    AccelMesh m = sphere.mesh();
    m.alwaysOpaque = kind.alwaysOpaque;
    m.cullBackFaces = kind.cull;
    Accel flat(1), instanced(1);
    flat.addInstance(flat.addMesh(m), {glm::mat4(1.0f)});
    flat.commit();
    instanced.addInstance(instanced.addMesh(m), {glm::mat4(1.0f)});
    instanced.addInstance(instanced.addMesh(farMesh), {translate(1e4f, 1e4f, 1e4f)});
    instanced.commit();
    int hits = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      const std::string where = "ray " + std::to_string(i) + " opaque " + std::to_string(kind.alwaysOpaque) +
                                " cull " + std::to_string(kind.cull);
      AccelHit a, b;
      const bool ha = flat.closestHit(rays[i], a), hb = instanced.closestHit(rays[i], b);
      ASSERT_EQ(ha, hb) << where;
      if (ha) expectSameHit(a, b, where);
      hits += ha;
    }
    EXPECT_GT(hits, 100);  // 158 of 700 with culling (inside rays see back faces), 350 or more without
    // The batch in two streams: one ray per culling choice (a batch shares rays[0]'s).
    for (const bool cull : {false, true}) {
      std::vector<AccelRay> same = rays;
      for (AccelRay& r : same) r.cullBackFaces = cull;
      std::vector<std::vector<AccelHit>> ha, hb;
      std::vector<uint8_t> oa, ob;
      ASSERT_NO_FATAL_FAILURE(streamLists(flat, same.data(), same.size(), transparent, ha, oa));
      ASSERT_NO_FATAL_FAILURE(streamLists(instanced, same.data(), same.size(), transparent, hb, ob));
      for (size_t i = 0; i < same.size(); ++i) {
        const std::string where = "batch ray " + std::to_string(i) + " cull " + std::to_string(cull);
        ASSERT_EQ(oa[i], ob[i]) << where;
        ASSERT_EQ(ha[i].size(), hb[i].size()) << where;
        for (size_t k = 0; k < ha[i].size(); ++k) expectSameHit(ha[i][k], hb[i][k], where);
      }
    }
  }
}

// blocked() (an occlusion query) against allHits() on the same rays: the same answer, and
// for a ray that is not blocked the same hits in the same order, bit for bit. Three
// spheres: transparent double-sided (instance 0), ignored where the classifier says so
// (instance 1, a cut-out), always opaque (instance 2), and spheres of points (instance 3,
// whose exit hits are never hits), each placed twice as many times over (two placements
// of each), rays from everywhere including inside them; and a culling ray, which takes
// allHits() itself.
TEST(Accel, BlockedGivesTheAnswerAndTheHitsOfAllHits) {
  const SphereMesh sphere(16);
  Accel accel(1);
  AccelMesh glass = sphere.mesh();
  const int g = accel.addMesh(glass);
  AccelMesh cut = sphere.mesh();
  cut.name = "cut";
  const int c = accel.addMesh(cut);
  AccelMesh solid = sphere.mesh();
  solid.name = "solid";
  solid.alwaysOpaque = true;
  solid.cullBackFaces = true;
  const int s = accel.addMesh(solid);
  const std::vector<glm::vec4> points = {{0, 0, 0, 0.3f}, {0.5f, 0.5f, 0, 0.2f}};
  AccelMesh balls;
  balls.name = "balls";
  balls.shape = deepref::renderer::AccelShape::kSpheres;
  balls.points = points.data();
  balls.vertexCount = balls.faceCount = points.size();
  const int b = accel.addMesh(balls);
  for (int k = 0; k < 2; ++k) {
    const float dx = k == 0 ? 0.0f : 0.4f;
    accel.addInstance(g, {translate(-1.2f + dx, 0, 0)});
    accel.addInstance(c, {translate(1.2f + dx, 0, 0)});
    accel.addInstance(s, {translate(0, 1.5f + dx, -0.5f)});
    accel.addInstance(b, {translate(0, -1.4f + dx, 0.3f)});
  }
  accel.commit();
  struct Kinds : HitClassifier {
    HitKind classify(const AccelHit& h) const override {
      switch (h.instance % 4) {
        case 0: return HitKind::kTransparent;
        case 1: return h.prim % 3 == 0 ? HitKind::kIgnore : HitKind::kTransparent;
        case 2: return HitKind::kOpaque;
        default: return h.prim == 0 ? HitKind::kTransparent : HitKind::kOpaque;
      }
    }
  } kinds;
  SignedUnitStream next{777u};
  int blockedRays = 0, seeThrough = 0, longest = 0;
  for (int i = 0; i < 3000; ++i) {
    AccelRay r;
    r.origin = glm::vec3(next() * 3.0f, next() * 3.0f, next() * 2.0f);
    r.direction = glm::vec3(next(), next(), next());
    r.tfar = i % 2 == 0 ? 1e30f : 0.5f + 4.0f * (next() + 1.0f);
    r.cullBackFaces = i % 50 == 0;
    std::vector<AccelHit> all, shadow;
    const bool a = accel.allHits(r, kinds, all);
    const bool o = accel.blocked(r, kinds, shadow);
    const std::string where = "ray " + std::to_string(i);
    ASSERT_EQ(a, o) << where;
    if (a) {
      ++blockedRays;
      continue;
    }
    ASSERT_EQ(all.size(), shadow.size()) << where;
    for (size_t k = 0; k < all.size(); ++k) expectSameHit(all[k], shadow[k], where + " hit " + std::to_string(k));
    seeThrough += !all.empty();
    longest = std::max(longest, int(all.size()));
  }
  EXPECT_GT(blockedRays, 200);
  EXPECT_GT(seeThrough, 200);
  EXPECT_GE(longest, 4);
}

namespace {

/// What the rays of streamAgainstSingleRays() met.
struct StreamTally {
  size_t empty = 0, longest = 0, ties = 0, opaque = 0, backFirst = 0;
};

/// allHitsBatch() against allHits() ray by ray, bit for bit, for streams of 1, 63, 64, 65
/// and 337 rays (Embree's 64-ray chunks: one short, one full, one and a bit, several), culling
/// and not, the same lists reused from a long stream to shorter ones (longer than the
/// stream, with an earlier stream's hits in them). backFirst counts the culling rays whose
/// closest hit seen from both sides is a back face of instance `culled`.
void streamAgainstSingleRays(const Accel& accel, const HitClassifier& kinds, const std::vector<AccelRay>& rays,
                             uint32_t culled, StreamTally& tally) {
  std::vector<std::vector<AccelHit>> lists;
  for (const bool cull : {true, false})
    for (const size_t count : {size_t(337), size_t(65), size_t(64), size_t(63), size_t(1)}) {
      std::vector<AccelRay> part(rays.end() - std::ptrdiff_t(count), rays.end());  // the stream's rays from its end
      for (AccelRay& r : part) r.cullBackFaces = cull;
      std::vector<uint8_t> opaque;
      ASSERT_NO_FATAL_FAILURE(streamLists(accel, part.data(), count, kinds, lists, opaque));
      for (size_t i = 0; i < count; ++i) {
        const std::string where = "stream of " + std::to_string(count) + " cull " + std::to_string(cull) + " ray " +
                                  std::to_string(i);
        std::vector<AccelHit> single;
        ASSERT_EQ(accel.allHits(part[i], kinds, single), opaque[i] != 0) << where;
        ASSERT_EQ(single.size(), lists[i].size()) << where;
        for (size_t k = 0; k < single.size(); ++k) expectSameHit(single[k], lists[i][k], where + " hit " + std::to_string(k));
        tally.empty += single.empty();
        tally.longest = std::max(tally.longest, single.size());
        for (size_t k = 1; k < single.size(); ++k) tally.ties += single[k].t == single[k - 1].t;
        tally.opaque += opaque[i];
        AccelRay both = part[i];
        both.cullBackFaces = false;
        AccelHit h;
        if (cull && accel.closestHit(both, h) && h.instance == culled && glm::dot(both.direction, h.ng) > 0.0f)
          ++tally.backFirst;
      }
    }
}

/// Random rays of five kinds: down a stack of squares at x in [3, 5] (with `diagonal` every other
/// one exactly through their shared diagonal), away from everything, from inside a sphere about
/// (1, 2.5, -3), and (two kinds) towards the spheres; every seventh ends at t = 3.9.
std::vector<AccelRay> streamTestRays(bool diagonal) {
  SignedUnitStream next{4242u};
  std::vector<AccelRay> rays;
  for (int i = 0; i < 337; ++i) {
    AccelRay r;
    switch (i % 5) {
      case 0:
        r.origin = glm::vec3(4.0f + next(), next(), 1.0f);
        if (diagonal && i % 10 == 0) r.origin.y = r.origin.x - 4.0f;  // the diagonal from (3, -1) to (5, 1)
        r.direction = glm::vec3(0.0f, 0.0f, -1.0f);
        break;
      case 1:
        r.origin = glm::vec3(next(), next(), 5.0f);
        r.direction = glm::vec3(0.1f * next(), 0.1f * next(), 1.0f);
        break;
      case 2:
        r.origin = glm::vec3(1.0f, 2.5f, -3.0f) + 0.5f * glm::vec3(next(), next(), next());
        r.direction = glm::vec3(next(), next(), next());
        break;
      default:
        r.origin = glm::vec3(3.0f * next(), 3.0f * next(), 2.0f);
        r.direction = glm::vec3(-1.5f + next(), 2.5f * next(), -7.0f) - 0.5f * r.origin;
    }
    r.tfar = i % 7 == 3 ? 3.9f : 1e30f;  // not 4: a square lies at t = 4, where single rays and streams differ
    rays.push_back(r);
  }
  return rays;
}

}  // namespace

// A stream's hits against single rays' (streamAgainstSingleRays) in a scene of recorded
// hits: a stack of 40 transparent squares (instances 0..39: up to 40 hits a ray, duplicates
// on their diagonal), two transparent spheres placed by the same transform (40, 41: hits at
// equal t, ties broken by instance), a sphere whose classifier ignores every third face (42),
// a transparent single-sided one (43, culled in the filter: rays from inside it) and one
// opaque by its classifier (44).
TEST(Accel, StreamGivesEveryRaysHitsOfAllHitsBitForBit) {
  const SphereMesh sphere(12);
  Accel accel(1);
  const int square = accel.addMesh(squareMesh(false));
  const int g = accel.addMesh(sphere.mesh());
  AccelMesh single = sphere.mesh();
  single.cullBackFaces = true;
  const int s = accel.addMesh(single);
  for (int i = 0; i < 40; ++i) accel.addInstance(square, {translate(4.0f, 0, -0.25f * static_cast<float>(i + 1))});
  accel.addInstance(g, {translate(-1.5f, 0, -3)});
  accel.addInstance(g, {translate(-1.5f, 0, -3)});
  accel.addInstance(g, {translate(-1.5f, 2.5f, -3)});
  accel.addInstance(s, {translate(1.0f, 2.5f, -3)});
  accel.addInstance(g, {translate(-1.5f, -2.5f, -4)});
  accel.commit();
  struct Kinds : HitClassifier {
    HitKind classify(const AccelHit& h) const override {
      if (h.instance == 42) return h.prim % 3 == 0 ? HitKind::kIgnore : HitKind::kTransparent;
      return h.instance == 44 ? HitKind::kOpaque : HitKind::kTransparent;
    }
  } kinds;
  StreamTally tally;
  streamAgainstSingleRays(accel, kinds, streamTestRays(true), 43, tally);
  EXPECT_GT(tally.empty, 50u);
  EXPECT_EQ(tally.longest, 40u);
  EXPECT_GT(tally.ties, 20u);
  EXPECT_GT(tally.opaque, 10u);
  EXPECT_GT(tally.backFirst, 20u);
}

// The same in a scene of lazy culling, where only the rays keep the hits (no filter runs):
// the squares, the sphere about (1, 2.5, -3) (instance 40: rays from inside meet a back face
// first, and their chunk is traced again) and another sphere (41), all always opaque and
// single-sided. (Every mesh lazy-cull: a retrace's context filter meeting a mesh of a
// prototype without Embree's context-filter flag trips an assertion in Debian's Embree.)
TEST(Accel, StreamGivesEveryRaysHitsOfAllHitsUnderLazyCulling) {
  const SphereMesh sphere(12);
  Accel accel(1);
  AccelMesh opaqueSquare = squareMesh(false);
  opaqueSquare.alwaysOpaque = true;
  opaqueSquare.cullBackFaces = true;
  const int square = accel.addMesh(opaqueSquare);
  AccelMesh solid = sphere.mesh();
  solid.alwaysOpaque = true;
  solid.cullBackFaces = true;
  const int s = accel.addMesh(solid);
  AccelMesh ball = sphere.mesh();
  ball.alwaysOpaque = true;
  ball.cullBackFaces = true;
  const int b = accel.addMesh(ball);
  for (int i = 0; i < 40; ++i) accel.addInstance(square, {translate(4.0f, 0, -0.25f * static_cast<float>(i + 1))});
  accel.addInstance(s, {translate(1.0f, 2.5f, -3)});
  accel.addInstance(b, {translate(-1.5f, 0, -3)});
  accel.commit();
  const AllTransparent kinds;  // never asked: every mesh is always opaque
  StreamTally tally;
  // No ray through the squares' diagonal: an always-opaque mesh keeps one closest hit, and
  // there a single ray and a stream may find different faces of the edge (Embree's kernels).
  streamAgainstSingleRays(accel, kinds, streamTestRays(false), 40, tally);
  EXPECT_GT(tally.empty, 50u);
  EXPECT_EQ(tally.longest, 1u);
  EXPECT_GT(tally.opaque, 50u);
  EXPECT_GT(tally.backFirst, 20u);
}
