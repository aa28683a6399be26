// The two dicing strategies behind dice(): Far uniform refinement with limit
// projection, and Bfr per-face tessellation with one rate per shared base edge.
// Internal to renderer/tessellate; dice.cpp chooses levels, rates and caps.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "renderer/tessellate/diced_mesh.h"
#include "renderer/tessellate/screen_measure.h"
#include "renderer/tessellate/subdivision_topology.h"

namespace deepref::renderer::tessellate {

/// A diced mesh and, per vertex, its geometric point (vertices split at UV seams share one).
struct DiceResult {
  DicedMesh mesh;
  std::vector<uint32_t> pointOf;
};

/// Appends one vertex's face-varying attributes (`a`, in the cage's layout) to the
/// uvs, uv1s and colors of `out`.
inline void appendAttributes(const Cage& cage, const float* a, DicedMesh& out) {
  if (cage.uv0Offset >= 0) out.uvs.emplace_back(a[cage.uv0Offset], a[cage.uv0Offset + 1]);
  if (cage.uv1Offset >= 0) out.uv1s.emplace_back(a[cage.uv1Offset], a[cage.uv1Offset + 1]);
  if (cage.colorOffset >= 0) {
    const float* c = a + cage.colorOffset;
    out.colors.emplace_back(c[0], c[1], c[2], c[3]);
  }
}

/// Micropolygons that uniform refinement of `cage` to `level` produces.
std::size_t uniformMicropolygonCount(const Cage& cage, const Mesh& mesh, int level);

/// Refines uniformly to `level`, projects to the limit (positions, normals from the
/// limit derivatives, face-varying UVs) and emits the last level's faces.
DiceResult diceUniform(const Cage& cage, const Mesh& mesh, int level);

/// Segments per base edge (cage.edgeVertexPairs order) for diceAdaptive().
struct EdgeRates {
  std::vector<int> rates;
};

/// Screen length (pixels, longest over the shutter) of each base edge's limit curve,
/// measured as a 4-segment polyline of limit points evaluated with Bfr.
std::vector<float> limitEdgePixels(const Cage& cage, const Mesh& mesh, const ScreenMeasure& measure);

/// Micropolygons that diceAdaptive() will produce with `rates` (exact).
std::size_t adaptiveMicropolygonCount(const Cage& cage, const Mesh& mesh, const EdgeRates& rates);

/// Tessellates every base face with Bfr at its edges' rates (inner rates inferred),
/// sharing corner and edge points between neighbours so the mesh has no cracks.
DiceResult diceAdaptive(const Cage& cage, const Mesh& mesh, const EdgeRates& rates);

}  // namespace deepref::renderer::tessellate
