// The diced limit surface against analytic Catmull-Clark values and against
// OpenSubdiv's independent evaluation path (Far::PatchTable + PatchMap).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include <opensubdiv/far/patchMap.h>
#include <opensubdiv/far/patchTableFactory.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include "common/error.h"
#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref;
using namespace deepref::renderer;
namespace Far = OpenSubdiv::Far;

struct V3 {
  double p[3];
  void Clear(void* = nullptr) { p[0] = p[1] = p[2] = 0; }
  void AddWithWeight(const V3& s, double w) {
    for (int i = 0; i < 3; ++i) p[i] += w * s.p[i];
  }
};

/// Limit evaluator built straight from the mesh with Far adaptive refinement and a
/// patch table (Gregory end caps), in double precision: the reference.
class PatchTableLimit {
 public:
  PatchTableLimit(const Mesh& mesh, int isolation) {
    using Desc = Far::TopologyDescriptor;
    Desc desc;
    desc.numVertices = int(mesh.positions.size());
    for (uint32_t n : mesh.faceSizes) sizes_.push_back(int(n));
    for (uint32_t i : mesh.indices) verts_.push_back(int(i));
    for (uint32_t i : mesh.creaseEdges) creases_.push_back(int(i));
    desc.numFaces = int(sizes_.size());
    desc.numVertsPerFace = sizes_.data();
    desc.vertIndicesPerFace = verts_.data();
    desc.numCreases = int(mesh.creaseWeights.size());
    desc.creaseVertexIndexPairs = creases_.data();
    desc.creaseWeights = mesh.creaseWeights.data();
    OpenSubdiv::Sdc::Options sdc;
    sdc.SetVtxBoundaryInterpolation(OpenSubdiv::Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
    refiner_.reset(Far::TopologyRefinerFactory<Desc>::Create(
        desc, Far::TopologyRefinerFactory<Desc>::Options(OpenSubdiv::Sdc::SCHEME_CATMARK, sdc)));
    Far::PatchTableFactory::Options po(isolation);
    po.SetEndCapType(Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS);
    refiner_->RefineAdaptive(po.GetRefineAdaptiveOptions());
    table_.reset(Far::PatchTableFactory::Create(*refiner_, po));
    const int refined = refiner_->GetNumVerticesTotal();
    points_.resize(refined + table_->GetNumLocalPoints());
    for (size_t i = 0; i < mesh.positions.size(); ++i)
      points_[i] = {{mesh.positions[i].x, mesh.positions[i].y, mesh.positions[i].z}};
    Far::PrimvarRefinerReal<double> primvar(*refiner_);
    V3* src = points_.data();
    for (int l = 1; l <= refiner_->GetMaxLevel(); ++l) {
      V3* dst = src + refiner_->GetLevel(l - 1).GetNumVertices();
      primvar.Interpolate(l, src, dst);
      src = dst;
    }
    table_->ComputeLocalPointValues(points_.data(), points_.data() + refined);
    map_ = std::make_unique<Far::PatchMap>(*table_);
  }

  glm::dvec3 at(int ptexFace, double u, double v) const {
    const Far::PatchTable::PatchHandle* h = map_->FindPatch(ptexFace, u, v);
    EXPECT_NE(h, nullptr) << "no patch at face " << ptexFace << " (" << u << ", " << v << ")";
    if (!h) return glm::dvec3(0);
    double w[20], wu[20], wv[20];
    table_->EvaluateBasis(*h, u, v, w, wu, wv);
    const auto cvs = table_->GetPatchVertices(*h);
    glm::dvec3 p(0.0);
    for (int i = 0; i < cvs.size(); ++i)
      p += w[i] * glm::dvec3(points_[cvs[i]].p[0], points_[cvs[i]].p[1], points_[cvs[i]].p[2]);
    return p;
  }

 private:
  std::vector<int> sizes_, verts_, creases_;
  std::unique_ptr<Far::TopologyRefiner> refiner_;
  std::unique_ptr<Far::PatchTable> table_;
  std::unique_ptr<Far::PatchMap> map_;
  std::vector<V3> points_;
};

DicedMesh diceAtLevel(Mesh mesh, int level, DicingParams::Mode mode = DicingParams::Mode::kUniform) {
  mesh.subdivision.level = level;
  DicingParams params;
  params.mode = mode;
  DicingBudget budget;
  return dice(mesh, params, budget);
}

/// Worst distance between diced vertices and the patch-table limit at their Ptex location.
/// With `isolation` at least the dicing level (and past any crease's sharpness), every
/// diced vertex is a patch corner, where Gregory end caps interpolate the exact limit.
double worstLimitError(const Mesh& mesh, const DicedMesh& d, int isolation) {
  const PatchTableLimit reference(mesh, isolation);
  double worst = 0;
  for (size_t i = 0; i < d.positions.size(); ++i) {
    const glm::dvec3 r = reference.at(int(d.ptexFaces[i]), d.ptexUVs[i].x, d.ptexUVs[i].y);
    worst = std::max(worst, glm::length(r - glm::dvec3(d.positions[i])));
  }
  return worst;
}

// Catmull-Clark on the cube [-1,1]^3 by hand. Level 1: face points are the face
// centres (1,0,0)...; the edge point of (1,1,1)-(-1,1,1) is the mean of its ends and
// its two face points, (0, 3/4, 3/4); the corner moves to (F + 2R + (n-3)P)/n with
// n = 3, F = (1/3)(1,1,1), R = (2/3)(1,1,1): (5/9)(1,1,1). The limit of a vertex whose
// faces are all quads is (n^2 P + 4 sum(edge nbrs) + sum(face-opposite vertices)) /
// (n (n + 5)) (Halstead et al. 1993); at level 0: (9 + 4*1 - 1)/24 = 1/2, and at level 1
// the same: (9*5/9 + 4*3/2 + 1)/24 = 1/2. So each corner's limit is (1/2)(1,1,1).
TEST(DiceUniform, CubeCornerLimitIsHalf) {
  const DicedMesh d = diceAtLevel(deepref::testing::cubeMesh(), 2);
  int corners = 0;
  for (size_t i = 0; i < d.positions.size(); ++i) {
    const glm::vec3 p = d.positions[i];
    if (std::fabs(std::fabs(p.x) - std::fabs(p.y)) > 1e-4f || std::fabs(std::fabs(p.y) - std::fabs(p.z)) > 1e-4f)
      continue;
    ++corners;
    EXPECT_NEAR(std::fabs(p.x), 0.5f, 1e-6f) << "vertex " << i;
    // By symmetry the normal is along the diagonal, outward.
    const glm::vec3 expected = glm::normalize(p);
    EXPECT_GT(glm::dot(d.normals[i], expected), 1.0f - 1e-5f) << "vertex " << i;
  }
  EXPECT_EQ(corners, 8);
}

// The face centre of x = +1: at level 1 it is the face point (1,0,0), a regular vertex
// whose 4 edge neighbours (edge points like (3/4, 0, 1/2)) sum to x = 3 and whose 4
// diagonal neighbours (level-1 corners) have x = 5/9. The bicubic B-spline limit mask
// (16, 4, 1)/36 gives x = (16 + 4*3 + 4*5/9)/36 = 68/81.
TEST(DiceUniform, CubeFaceCentreLimitIs68Over81) {
  const DicedMesh d = diceAtLevel(deepref::testing::cubeMesh(), 3);
  int found = 0;
  for (const glm::vec3& p : d.positions)
    if (p.x > 0.5f && std::fabs(p.y) < 1e-6f && std::fabs(p.z) < 1e-6f) {
      ++found;
      EXPECT_NEAR(p.x, 68.0f / 81.0f, 1e-6f);
    }
  EXPECT_EQ(found, 1);
}

TEST(DiceUniform, CubeMatchesPatchTableLimit) {
  const Mesh cube = deepref::testing::cubeMesh();
  for (int level : {1, 2, 3}) {
    const DicedMesh d = diceAtLevel(cube, level);
    EXPECT_EQ(d.micropolygonCount(), 6u << (2 * level));
    EXPECT_LT(worstLimitError(cube, d, 4), 1e-5) << "level " << level;
  }
}

// A cage with a pentagon, a triangle and a semi-sharp crease: checks the Ptex sub-face
// convention for non-quads and that creases reach OpenSubdiv. Far's Limit() is exact
// only after the crease (sharpness 2) has decayed, so dice() refines at least 2 levels.
Mesh houseMesh(bool crease) {
  Mesh m;
  m.name = "house";
  m.positions = {{0, 0, 0}, {2, 0, 0}, {2, 2, 0.5f}, {1, 3, 1}, {0, 2, 0.5f}, {1, -1, 0.3f}};
  m.indices = {0, 1, 2, 3, 4, 1, 0, 5};
  m.faceSizes = {5, 3};
  if (crease) {
    m.creaseEdges = {0, 1};
    m.creaseWeights = {2.0f};
  }
  m.subdivision.enabled = true;
  return m;
}

TEST(DiceUniform, PolygonsAndCreasesMatchPatchTableLimit) {
  const Mesh m = houseMesh(true);
  for (int level : {0, 1, 2, 3}) {
    const DicedMesh d = diceAtLevel(m, level);
    EXPECT_EQ(d.level, std::max(level, 2));
    EXPECT_EQ(d.micropolygonCount(), size_t(8) << (2 * (d.level - 1)));
    EXPECT_LT(worstLimitError(m, d, 4), 1e-5) << "level " << level;
  }
  // Without the crease, level 0: the pentagon as a fan of 3 triangles plus the
  // triangle; its vertices are the corners of the Ptex sub-faces, on the limit surface.
  const Mesh smooth = houseMesh(false);
  const DicedMesh d0 = diceAtLevel(smooth, 0);
  EXPECT_EQ(d0.micropolygonCount(), 4u);
  EXPECT_LT(worstLimitError(smooth, d0, 4), 1e-5);
}

// Bfr (the adaptive path) against the patch table at every diced point, arbitrary
// (u, v) included: both are exact B-spline patches away from the extraordinary
// vertices and Gregory approximations near them, isolated 6 levels deep on both sides
// (Bfr's approximation level is raised to 6 in dice_adaptive.cpp), so they agree.
TEST(DiceAdaptive, CubeMatchesPatchTableLimit) {
  const Mesh cube = deepref::testing::cubeMesh();
  Mesh m = cube;
  DicingParams params;
  params.mode = DicingParams::Mode::kAdaptive;
  params.shutter = {deepref::testing::lookAtSample({0.5f, 1.0f, 6.0f}, 48, 48)};
  DicingBudget budget;
  const DicedMesh d = dice(m, params, budget);
  ASSERT_GT(d.micropolygonCount(), 24u);
  const PatchTableLimit reference(cube, 6);
  double worstCorner = 0, worstAll = 0;
  for (size_t i = 0; i < d.positions.size(); ++i) {
    const glm::vec2 uv = d.ptexUVs[i];
    const double e = glm::length(reference.at(int(d.ptexFaces[i]), uv.x, uv.y) - glm::dvec3(d.positions[i]));
    worstAll = std::max(worstAll, e);
    const bool corner = (uv.x == 0 || uv.x == 1) && (uv.y == 0 || uv.y == 1);
    if (corner) worstCorner = std::max(worstCorner, e);
  }
  std::printf("adaptive vs patch table: corners %.3g, all points %.3g\n", worstCorner, worstAll);
  EXPECT_LT(worstCorner, 1e-5);
  EXPECT_LT(worstAll, 1e-5);
}

// The same for the pentagon-and-triangle cage: Bfr's sub-face parameterisation of
// the pentagon, converted to Ptex sub-faces, must land where the patch table says.
TEST(DiceAdaptive, PolygonsMatchPatchTableLimit) {
  const Mesh smooth = houseMesh(false);
  DicingParams params;
  params.mode = DicingParams::Mode::kAdaptive;
  params.shutter = {deepref::testing::lookAtSample({1.0f, 1.0f, 8.0f}, 48, 48)};
  DicingBudget budget;
  const DicedMesh d = dice(smooth, params, budget);
  ASSERT_GT(d.micropolygonCount(), 8u);
  const double worst = worstLimitError(smooth, d, 6);
  std::printf("adaptive pentagon vs patch table: %.3g\n", worst);
  EXPECT_LT(worst, 1e-5);
}

TEST(Dice, RejectsBadMeshesNamingThem) {
  Mesh bad = deepref::testing::cubeMesh();
  bad.indices[5] = 99;
  DicingParams params;
  DicingBudget budget;
  bad.subdivision.level = 1;
  try {
    dice(bad, params, budget);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mesh 'cube': face 1 uses vertex 99"), std::string::npos) << e.what();
  }
  Mesh crease = deepref::testing::cubeMesh();
  crease.subdivision.level = 1;
  crease.creaseEdges = {0, 7};  // a diagonal of the cube, not an edge
  crease.creaseWeights = {1.0f};
  EXPECT_THROW(dice(crease, params, budget), Error);
  Mesh loop = deepref::testing::cubeMesh();
  loop.subdivision.level = 1;
  loop.subdivision.scheme = SubdivisionSettings::Scheme::kLoop;
  EXPECT_THROW(dice(loop, params, budget), Error);
  Mesh noCamera = deepref::testing::cubeMesh();  // level -1 needs a shutter sample
  EXPECT_THROW(dice(noCamera, params, budget), Error);
  Mesh rate = deepref::testing::cubeMesh();
  rate.subdivision.shadingRate = 0.0f;
  rate.subdivision.level = 1;
  EXPECT_THROW(dice(rate, params, budget), Error);
}

}  // namespace
