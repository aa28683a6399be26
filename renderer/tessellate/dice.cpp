// dice(): validates, picks the uniform level or the per-edge rates from the
// projected size of the cage over the shutter, applies the caps, dices,
// displaces, then measures the result and refines again where an edge is still
// longer than the shading rate on screen.
#include <algorithm>
#include <cmath>
#include <sstream>

#include <opensubdiv/sdc/crease.h>

#include "common/error.h"
#include "renderer/tessellate/dicers.h"
#include "renderer/tessellate/displace.h"

namespace deepref::renderer {
namespace {

using namespace tessellate;

constexpr int kMaxRefits = 8;  ///< extra passes when a diced edge is still too long
/// Adaptive rates aim this much finer than the edge lengths ask: the triangles that
/// join an edge's points to a face's inner rows are longer than either spacing.
constexpr float kTransitionMargin = 1.2f;

std::string fmt(float v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

void finish(DiceResult& r, const Mesh& mesh, const DicingParams& params) {
  displace(r.mesh, r.pointOf, mesh, params.textures);
  r.mesh.maxEdgePixels = maxProjectedEdgePixels(r.mesh, params);
}

DicedMesh diceUniformMesh(const Cage& cage, const Mesh& mesh, const DicingParams& params,
                          const ScreenMeasure& measure, std::size_t cap, std::string& capNote) {
  const SubdivisionSettings& s = mesh.subdivision;
  const bool fixed = s.level >= 0;
  int level = 0;
  if (fixed) {
    level = std::min(s.level, params.maxLevel);
  } else {
    // Measure each edge's limit curve on screen; each uniform level halves every
    // edge, Catmull-Clark and Loop alike.
    const std::vector<float> px = limitEdgePixels(cage, mesh, measure);
    const float longest = px.empty() ? 0.0f : *std::max_element(px.begin(), px.end());
    if (longest > s.shadingRate)
      level = static_cast<int>(std::ceil(std::log2(longest / s.shadingRate)));
    level = std::clamp(level, 0, params.maxLevel);
  }
  // Far's Limit() is exact only once semi-sharp creases have decayed (one unit of
  // sharpness per level), so refine at least that far.
  float sharpest = 0.0f;
  for (float w : cage.creaseWeights)
    if (w < OpenSubdiv::Sdc::Crease::SHARPNESS_INFINITE) sharpest = std::max(sharpest, w);
  level = std::max(level, std::min(params.maxLevel, static_cast<int>(std::ceil(sharpest))));
  const int wanted = level;
  while (level > 0 && uniformMicropolygonCount(cage, mesh, level) > cap) --level;
  if (level < wanted)
    capNote = "level " + std::to_string(wanted) + " lowered to " + std::to_string(level);
  DiceResult r = diceUniform(cage, mesh, level);
  finish(r, mesh, params);
  // The estimate is a chord: refine while a diced edge is still too long on screen.
  for (int refit = 0; !fixed && capNote.empty() && refit < kMaxRefits; ++refit) {
    if (r.mesh.maxEdgePixels <= s.shadingRate || level >= params.maxLevel) break;
    if (uniformMicropolygonCount(cage, mesh, level + 1) > cap) {
      capNote = "level " + std::to_string(level + 1) + " needed, kept at " + std::to_string(level);
      break;
    }
    r = diceUniform(cage, mesh, ++level);
    finish(r, mesh, params);
  }
  return std::move(r.mesh);
}

DicedMesh diceAdaptiveMesh(const Cage& cage, const Mesh& mesh, const DicingParams& params,
                           const ScreenMeasure& measure, std::size_t cap, std::string& capNote) {
  const float rate = mesh.subdivision.shadingRate;
  const std::vector<float> px = limitEdgePixels(cage, mesh, measure);
  const size_t faceCount = cage.faceSizes.size();
  std::vector<float> faceScale(faceCount, kTransitionMargin);  // grows where a diced edge came out too long
  float capScale = 1.0f;                          // shrinks when the cap is hit
  EdgeRates rates;
  auto computeRates = [&]() {
    std::vector<float> edgeScale(px.size(), 1.0f);
    for (size_t f = 0; f < faceCount; ++f)
      for (int i = 0; i < cage.faceSizes[f]; ++i) {
        float& e = edgeScale[cage.faceEdges[cage.faceOffsets[f] + i]];
        e = std::max(e, faceScale[f]);
      }
    rates.rates.resize(px.size());
    for (size_t e = 0; e < px.size(); ++e) {
      double want = std::ceil(double(px[e]) * edgeScale[e] * capScale / rate);
      if (!(want >= 1.0)) want = 1.0;  // also NaN (a degenerate projection)
      rates.rates[e] = static_cast<int>(std::clamp(want, 1.0, double(params.maxEdgeRate)));
    }
  };
  auto fitCap = [&]() {
    computeRates();
    for (int pass = 0; pass < 32; ++pass) {
      const size_t count = adaptiveMicropolygonCount(cage, mesh, rates);
      if (count <= cap) break;
      capScale *= 0.95f * std::sqrt(float(cap) / float(count));
      computeRates();
      if (capNote.empty()) capNote = std::to_string(count) + " micropolygons reduced";
    }
  };
  fitCap();
  DiceResult r = diceAdaptive(cage, mesh, rates);
  finish(r, mesh, params);
  for (int refit = 0; refit < kMaxRefits && capNote.empty() && r.mesh.maxEdgePixels > rate;
       ++refit) {
    // Grow the rate of every base face holding a too-long micropolygon edge.
    std::vector<float> worst(faceCount, 0.0f);
    const DicedMesh& d = r.mesh;
    const std::vector<float> longest = measure.longestEdges(d.positions, d.quads);
    for (size_t q = 0; q < longest.size(); ++q) worst[d.baseFaces[q]] = std::max(worst[d.baseFaces[q]], longest[q]);
    for (size_t f = 0; f < faceCount; ++f)
      if (worst[f] > rate) faceScale[f] *= 1.1f * worst[f] / rate;
    fitCap();
    r = diceAdaptive(cage, mesh, rates);
    finish(r, mesh, params);
  }
  return std::move(r.mesh);
}

}  // namespace

DicedMesh dice(const Mesh& mesh, const DicingParams& params, DicingBudget& budget) {
  const SubdivisionSettings& s = mesh.subdivision;
  if (!(s.shadingRate > 0.0f) || !std::isfinite(s.shadingRate))
    throw Error("mesh '" + mesh.name + "': shading rate " + fmt(s.shadingRate) +
                " must be a positive number of pixels");
  const ScreenMeasure measure(params);
  if (s.level < 0 && measure.empty())
    throw Error("mesh '" + mesh.name +
                "': no dicing level set and no camera over the shutter to choose one");
  const Cage cage = buildCage(mesh);
  if (cage.misorientedEdges > 0)
    budget.warnings.push_back("mesh '" + mesh.name + "': faces are not consistently oriented (" +
                              std::to_string(cage.misorientedEdges) + " edges, e.g. points " +
                              std::to_string(cage.misorientedA) + "-" + std::to_string(cage.misorientedB) +
                              ", run the same way in two faces); the surface is sharp (non-manifold) there");
  const std::size_t cap = std::min(params.maxMicropolygonsPerMesh, budget.sceneRemaining);
  std::string capNote;
  DicedMesh out = (params.mode == DicingParams::Mode::kUniform || s.level >= 0)
                      ? diceUniformMesh(cage, mesh, params, measure, cap, capNote)
                      : diceAdaptiveMesh(cage, mesh, params, measure, cap, capNote);
  const std::size_t count = out.micropolygonCount();
  if (!capNote.empty() || count > cap) {
    budget.warnings.push_back(
        "mesh '" + mesh.name + "': micropolygon cap (" +
        std::to_string(params.maxMicropolygonsPerMesh) + " per mesh, " +
        std::to_string(budget.sceneRemaining) + " left in the scene) hit: " +
        (capNote.empty() ? std::string("coarsest dicing still over") : capNote) + ", " +
        std::to_string(count) + " micropolygons, edges up to " + fmt(out.maxEdgePixels) +
        " px for a shading rate of " + fmt(s.shadingRate));
  } else if (s.level < 0 && out.maxEdgePixels > s.shadingRate) {
    // Not the cap: the refits (or maxLevel / maxEdgeRate) ran out first.
    budget.warnings.push_back("mesh '" + mesh.name + "': longest diced edge " + fmt(out.maxEdgePixels) +
                              " px after the last refinement, over the shading rate of " +
                              fmt(s.shadingRate) + " px");
  }
  budget.sceneRemaining -= std::min(budget.sceneRemaining, count);
  return out;
}

}  // namespace deepref::renderer
