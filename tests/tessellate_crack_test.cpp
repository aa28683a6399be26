// Crack-freedom of adaptive dicing: faces of different rates meet without gaps.
// Checked two ways on a closed cube diced with very different rates per edge:
// topologically (every micropolygon edge is shared by exactly two micropolygons,
// in opposite directions) and by rays aimed from outside at points just either side
// of every diced edge, tested exactly against every diced triangle. A composite of
// two uniform levels, which has real cracks, must fail both checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>

#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref::renderer;
using deepref::testing::cubeMesh;
using deepref::testing::lookAtSample;
using deepref::testing::weldedPoints;

/// Undirected edges used other than once in each direction (0 for a closed manifold).
int unmatchedEdges(const DicedMesh& d) {
  const std::vector<uint32_t> id = weldedPoints(d);
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (size_t q = 0; q < d.quads.size(); q += 4)
    for (int i = 0; i < 4; ++i) {
      const uint32_t a = id[d.quads[q + i]], b = id[d.quads[q + (i + 1) % 4]];
      if (a != b) ++directed[{a, b}];
    }
  int bad = 0;
  for (const auto& [edge, count] : directed) {
    const auto back = directed.find({edge.second, edge.first});
    if (count != 1 || back == directed.end() || back->second != 1) ++bad;
  }
  return bad;
}

size_t weldedPointCount(const DicedMesh& d) {
  const std::vector<uint32_t> id = weldedPoints(d);
  return id.empty() ? 0 : *std::max_element(id.begin(), id.end()) + 1;
}

/// Möller-Trumbore in double, edges inclusive; returns t or -1.
double hitTriangle(const glm::dvec3& o, const glm::dvec3& dir, const glm::dvec3& a,
                   const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 e1 = b - a, e2 = c - a, p = glm::cross(dir, e2);
  const double det = glm::dot(e1, p);
  if (std::fabs(det) < 1e-30) return -1;
  const glm::dvec3 s = o - a;
  const double u = glm::dot(s, p) / det;
  const glm::dvec3 q = glm::cross(s, e1);
  const double v = glm::dot(dir, q) / det;
  if (u < 0 || v < 0 || u + v > 1) return -1;
  return glm::dot(e2, q) / det;
}

/// For every diced edge of every micropolygon: a grazing ray (45 degrees) that comes
/// from above this micropolygon and aims at a point `eps` beyond the edge, i.e. on the
/// neighbour. Where the neighbour's edge does not coincide (a crack: the coarse chord
/// lies under the fine polyline), such a ray slips through the gap into the inside.
/// Counts rays that find no triangle near their target (t in [0.5, 1.5]).
int missedRays(const DicedMesh& d, double eps) {
  std::vector<std::array<glm::dvec3, 3>> tris;
  for (size_t q = 0; q < d.quads.size(); q += 4) {
    const uint32_t* v = &d.quads[q];
    tris.push_back({glm::dvec3(d.positions[v[0]]), glm::dvec3(d.positions[v[1]]), glm::dvec3(d.positions[v[2]])});
    if (v[3] != v[2])
      tris.push_back({glm::dvec3(d.positions[v[0]]), glm::dvec3(d.positions[v[2]]), glm::dvec3(d.positions[v[3]])});
  }
  int missed = 0;
  for (size_t q = 0; q < d.quads.size(); q += 4) {
    glm::dvec3 centre(0.0);
    for (int i = 0; i < 4; ++i) centre += 0.25 * glm::dvec3(d.positions[d.quads[q + i]]);
    for (int i = 0; i < 4; ++i) {
      const uint32_t ia = d.quads[q + i], ib = d.quads[q + (i + 1) % 4];
      if (ia == ib) continue;
      const glm::dvec3 a(d.positions[ia]), b(d.positions[ib]);
      const glm::dvec3 n = glm::normalize(glm::dvec3(d.normals[ia]) + glm::dvec3(d.normals[ib]));
      glm::dvec3 out = glm::normalize(glm::cross(b - a, n));
      if (glm::dot(out, 0.5 * (a + b) - centre) < 0) out = -out;  // away from this micropolygon
      const glm::dvec3 dir = glm::normalize(out - n);
      for (double along : {0.25, 0.5, 0.75}) {
        const glm::dvec3 target = a + along * (b - a) + eps * out;
        const glm::dvec3 origin = target - dir;
        bool hit = false;
        for (const auto& t : tris) {
          const double tt = hitTriangle(origin, dir, t[0], t[1], t[2]);
          if (tt > 0.5 && tt < 1.5) { hit = true; break; }
        }
        missed += hit ? 0 : 1;
      }
    }
  }
  return missed;
}

DicedMesh adaptiveCube() {
  // The eye close to one corner: near edges get many segments, far ones few.
  DicingParams params;
  params.mode = DicingParams::Mode::kAdaptive;
  params.shutter = {lookAtSample({1.25f, 1.2f, 1.35f}, 40, 40, glm::mat4(1.0f), 1.6f)};
  DicingBudget budget;
  Mesh cube = cubeMesh();
  cube.subdivision.shadingRate = 2.0f;
  return dice(cube, params, budget);
}

TEST(DiceAdaptive, FacesUseDifferentRates) {
  const DicedMesh d = adaptiveCube();
  std::vector<size_t> perFace(6, 0);
  for (uint32_t f : d.baseFaces) ++perFace[f];
  const auto [lo, hi] = std::minmax_element(perFace.begin(), perFace.end());
  EXPECT_GE(*hi, *lo * 13 / 10) << "the test needs faces of different rates";
  // A face whose edges all have its own rate is all quads (PreserveQuads); the
  // triangles are the transitions where a shared edge is coarser or finer.
  size_t triangles = 0;
  for (size_t q = 0; q < d.micropolygonCount(); ++q) triangles += d.quads[4 * q + 2] == d.quads[4 * q + 3];
  EXPECT_GT(triangles, 0u);
}

TEST(DiceAdaptive, ClosedCubeHasNoCracksTopologically) {
  EXPECT_EQ(unmatchedEdges(adaptiveCube()), 0);
}

TEST(DiceAdaptive, RaysThroughEveryDicedEdgeHit) {
  const DicedMesh d = adaptiveCube();
  EXPECT_EQ(missedRays(d, 1e-4), 0) << "of " << 3 * 4 * d.micropolygonCount() << " rays";
}

// A glTF-style cube: 24 vertices, each face its own 4 with UVs (0,0)..(1,1), so every
// cube edge is a UV seam. The cage is welded (one closed surface), the UVs stay per
// face: the diced mesh is closed on positions and its UVs cover [0,1] on every face.
TEST(DiceAdaptive, UVSeamsSplitVerticesButNotTheSurface) {
  const Mesh cube = cubeMesh();
  Mesh split;
  split.name = "gltfCube";
  split.subdivision.enabled = true;
  for (size_t f = 0; f < 6; ++f) {
    const glm::vec2 corners[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int i = 0; i < 4; ++i) {
      split.indices.push_back(uint32_t(split.positions.size()));
      split.positions.push_back(cube.positions[cube.indices[4 * f + i]]);
      split.uv0.push_back(corners[i]);
    }
    split.faceSizes.push_back(4);
  }
  for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
    DicingParams params;
    params.mode = mode;
    params.shutter = {lookAtSample({1.2f, 1.5f, 4.0f}, 32, 32)};
    DicingBudget budget;
    const DicedMesh d = dice(split, params, budget);
    EXPECT_EQ(unmatchedEdges(d), 0);
    EXPECT_GT(d.positions.size(), weldedPointCount(d)) << "seams must split vertices";
    for (const glm::vec2& uv : d.uvs) {
      EXPECT_GE(uv.x, -1e-6f);
      EXPECT_LE(uv.x, 1.0f + 1e-6f);
      EXPECT_GE(uv.y, -1e-6f);
      EXPECT_LE(uv.y, 1.0f + 1e-6f);
    }
  }
}

// The negative control: faces 0-2 at uniform level 1 next to faces 3-5 at level 3
// leave T-junctions and real gaps along the seams; both checks must see them.
TEST(DiceAdaptive, CheckDetectsCracksOfMixedLevels) {
  Mesh cube = cubeMesh();
  DicingParams params;
  DicingBudget budget;
  cube.subdivision.level = 1;
  const DicedMesh coarse = dice(cube, params, budget);
  cube.subdivision.level = 3;
  const DicedMesh fine = dice(cube, params, budget);
  DicedMesh mixed;
  auto take = [&](const DicedMesh& from, bool low) {
    const uint32_t base = uint32_t(mixed.positions.size());
    mixed.positions.insert(mixed.positions.end(), from.positions.begin(), from.positions.end());
    mixed.normals.insert(mixed.normals.end(), from.normals.begin(), from.normals.end());
    for (size_t q = 0; q < from.micropolygonCount(); ++q)
      if ((from.baseFaces[q] < 3) == low)
        for (int i = 0; i < 4; ++i) mixed.quads.push_back(base + from.quads[4 * q + i]);
  };
  take(coarse, true);
  take(fine, false);
  EXPECT_GT(unmatchedEdges(mixed), 0);
  EXPECT_GT(missedRays(mixed, 1e-4), 0);
}

}  // namespace
