// Adaptive dicing with OpenSubdiv Bfr: each base face is a Bfr::Surface
// tessellated by a Bfr::Tessellation whose outer rates are the rates of its
// edges. A base edge has one rate, so both faces sharing it place the same
// points on it; those points are evaluated once and shared by index, which makes
// the diced mesh watertight by construction (no T-junctions, no cracks).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include <opensubdiv/bfr/refinerSurfaceFactory.h>
#include <opensubdiv/bfr/surface.h>
#include <opensubdiv/bfr/tessellation.h>

#include "common/error.h"
#include "renderer/tessellate/dicers.h"
#include "renderer/tessellate/displace.h"

namespace deepref::renderer::tessellate {
namespace {

namespace Bfr = OpenSubdiv::Bfr;
using OpenSubdiv::Sdc::SchemeType;

constexpr int kApproxLevelSmooth = 6;

SchemeType schemeOf(const Mesh& mesh) {
  return mesh.subdivision.scheme == SubdivisionSettings::Scheme::kLoop ? OpenSubdiv::Sdc::SCHEME_LOOP
                                                                       : OpenSubdiv::Sdc::SCHEME_CATMARK;
}

Bfr::Tessellation::Options tessOptions() {
  Bfr::Tessellation::Options options;
  options.SetFacetSize(4).PreserveQuads(true);
  return options;
}

/// Rates of face f for Bfr::Tessellation: the outer rates of its edges, then explicit
/// inner rates, the finer of each pair of opposite edges for a quad (u, v) and the
/// finest edge otherwise, and never 1 unless the whole face is one micropolygon: an
/// inner rate of 1 makes Bfr fan the face around its centre, with edges half a
/// diagonal long however fine the outer rates are.
std::vector<int> faceRates(const Cage& cage, const EdgeRates& rates, size_t f) {
  const int n = cage.faceSizes[f];
  std::vector<int> r(n);
  for (int i = 0; i < n; ++i) r[i] = rates.rates[cage.faceEdges[cage.faceOffsets[f] + i]];
  const int finest = *std::max_element(r.begin(), r.end());
  const int least = finest > 1 ? 2 : 1;
  if (n == 4) {
    r.push_back(std::max({r[0], r[2], least}));
    r.push_back(std::max({r[1], r[3], least}));
  } else {
    r.push_back(std::max(finest, least));
  }
  return r;
}

}  // namespace

std::size_t adaptiveMicropolygonCount(const Cage& cage, const Mesh& mesh, const EdgeRates& rates) {
  const SchemeType scheme = schemeOf(mesh);
  size_t count = 0;
  for (size_t f = 0; f < cage.faceSizes.size(); ++f) {
    const std::vector<int> r = faceRates(cage, rates, f);
    const Bfr::Tessellation tess(Bfr::Parameterization(scheme, cage.faceSizes[f]),
                                 static_cast<int>(r.size()), r.data(), tessOptions());
    count += static_cast<size_t>(tess.GetNumFacets());
  }
  return count;
}

std::vector<float> limitEdgePixels(const Cage& cage, const Mesh& mesh, const ScreenMeasure& measure) {
  constexpr int kSegments = 4;
  auto refiner = createRefiner(cage, mesh);
  Bfr::SurfaceFactory::Options factoryOptions;
  factoryOptions.SetApproxLevelSmooth(kApproxLevelSmooth);
  Bfr::RefinerSurfaceFactory<> factory(*refiner, factoryOptions);
  const size_t edgeCount = cage.edgeVertexPairs.size() / 2;
  std::vector<float> px(edgeCount, 0.0f);
  std::vector<bool> done(edgeCount, false);
  Bfr::Surface<float> surface;
  std::vector<float> patchPoints;
  float uv[2 * (kSegments + 1)];
  for (size_t f = 0; f < cage.faceSizes.size(); ++f) {
    const int n = cage.faceSizes[f];
    bool needed = false;
    for (int i = 0; i < n; ++i) needed = needed || !done[cage.faceEdges[cage.faceOffsets[f] + i]];
    if (!needed || !factory.InitVertexSurface(static_cast<int>(f), &surface)) continue;
    patchPoints.resize(static_cast<size_t>(surface.GetNumPatchPoints()) * 3);
    surface.PreparePatchPoints(&cage.points[0].x, 3, patchPoints.data(), 3);
    const Bfr::Tessellation tess(surface.GetParameterization(), kSegments, tessOptions());
    for (int i = 0; i < n; ++i) {
      const int e = cage.faceEdges[cage.faceOffsets[f] + i];
      if (done[e]) continue;
      done[e] = true;
      tess.GetVertexCoord(i, uv);
      tess.GetEdgeCoords(i, uv + 2);
      tess.GetVertexCoord((i + 1) % n, uv + 2 * kSegments);
      glm::vec3 previous(0.0f);
      for (int k = 0; k <= kSegments; ++k) {
        float P[3];
        surface.Evaluate(uv + 2 * k, patchPoints.data(), 3, P);
        const glm::vec3 p(P[0], P[1], P[2]);
        if (k > 0) px[e] += measure.edgePixels(previous, p);
        previous = p;
      }
    }
  }
  return px;
}

DiceResult diceAdaptive(const Cage& cage, const Mesh& mesh, const EdgeRates& rates) {
  auto refiner = createRefiner(cage, mesh);
  // Irregular regions are approximated by Gregory patches after this many levels
  // (Bfr's default is 2); higher is closer to the true limit surface.
  Bfr::SurfaceFactory::Options factoryOptions;
  factoryOptions.SetApproxLevelSmooth(kApproxLevelSmooth);
  Bfr::RefinerSurfaceFactory<> factory(*refiner, factoryOptions);
  const bool haveUV = !cage.faceAttrIndices.empty();  // UVs and colours
  const int width = cage.attributeWidth;
  const float* meshPoints = &cage.points[0].x;
  const float* meshUVs = haveUV ? cage.attributes.data() : nullptr;
  std::vector<float> vertexAttributes;  // per output vertex, `width` floats, for seam tests

  // Geometric points: base corners and edge points are shared between faces.
  const size_t edgeCount = cage.edgeVertexPairs.size() / 2;
  std::vector<int64_t> cornerPoint(cage.points.size(), -1);
  std::vector<int64_t> edgeFirst(edgeCount, -1);
  std::vector<glm::vec3> pointP, pointN;
  std::vector<uint32_t> pointPtex;
  std::vector<glm::vec2> pointPtexUV;
  // Output vertex of each point: the first one directly, more (UV seams) in a map.
  std::vector<uint32_t> firstVertex;
  std::unordered_map<int64_t, std::vector<uint32_t>> seamVertices;

  DiceResult result;
  DicedMesh& out = result.mesh;
  out.name = mesh.name;
  Bfr::Surface<float> surface, uvSurface;
  std::vector<float> patchPoints, uvPatchPoints, coords;
  std::vector<int> facets;
  std::vector<int64_t> pointOfCoord;
  uint32_t ptexBase = 0;

  for (size_t f = 0; f < cage.faceSizes.size(); ++f) {
    const int n = cage.faceSizes[f];
    const int ptexCount = (schemeOf(mesh) == OpenSubdiv::Sdc::SCHEME_LOOP || n == 4) ? 1 : n;
    const uint32_t facePtex = ptexBase;
    ptexBase += ptexCount;
    if (!factory.InitVertexSurface(static_cast<int>(f), &surface)) continue;  // a hole
    patchPoints.resize(static_cast<size_t>(surface.GetNumPatchPoints()) * 3);
    surface.PreparePatchPoints(meshPoints, 3, patchPoints.data(), 3);
    if (haveUV) {
      if (!factory.InitFaceVaryingSurface(static_cast<int>(f), &uvSurface, 0))
        throw Error("mesh '" + mesh.name + "': no face-varying UV surface for face " +
                    std::to_string(f));
      uvPatchPoints.resize(static_cast<size_t>(uvSurface.GetNumPatchPoints()) * width);
      uvSurface.PreparePatchPoints(meshUVs, width, uvPatchPoints.data(), width);
    }

    const std::vector<int> r = faceRates(cage, rates, f);
    const Bfr::Parameterization param = surface.GetParameterization();
    const Bfr::Tessellation tess(param, static_cast<int>(r.size()), r.data(), tessOptions());
    if (!tess.IsValid())
      throw Error("mesh '" + mesh.name + "': no tessellation for face " + std::to_string(f));
    coords.resize(static_cast<size_t>(tess.GetNumCoords()) * 2);
    tess.GetCoords(coords.data());

    // Global point of each coordinate: boundary first (corner i, then edge i's points).
    pointOfCoord.assign(tess.GetNumCoords(), -1);
    const int* fv = &cage.faceVertices[cage.faceOffsets[f]];
    int b = 0;
    for (int i = 0; i < n; ++i) {
      int64_t& corner = cornerPoint[fv[i]];
      pointOfCoord[b++] = corner;  // may be -1: created below and stored back
      const int e = cage.faceEdges[cage.faceOffsets[f] + i];
      const int inner = tess.GetNumEdgeCoords(i);
      if (inner != r[i] - 1)
        throw Error("mesh '" + mesh.name + "': face " + std::to_string(f) + " edge " +
                    std::to_string(i) + " has " + std::to_string(inner) + " points for rate " +
                    std::to_string(r[i]));
      const bool forward = cage.edgeVertexPairs[2 * e] == fv[i];
      for (int k = 0; k < inner; ++k) {
        const int along = forward ? k : inner - 1 - k;
        pointOfCoord[b++] = edgeFirst[e] < 0 ? -1 : edgeFirst[e] + along;
      }
    }
    if (b != tess.GetNumBoundaryCoords())
      throw Error("mesh '" + mesh.name + "': face " + std::to_string(f) +
                  " boundary coordinates do not match its edge rates");

    auto evaluate = [&](int c) {
      float P[3], Du[3], Dv[3];
      surface.Evaluate(&coords[2 * c], patchPoints.data(), 3, P, Du, Dv);
      const glm::vec3 nrm = glm::cross(glm::vec3(Du[0], Du[1], Du[2]), glm::vec3(Dv[0], Dv[1], Dv[2]));
      const float len = glm::length(nrm);
      pointP.emplace_back(P[0], P[1], P[2]);
      pointN.push_back(len > 0.0f && std::isfinite(len) ? nrm / len : glm::vec3(0.0f));
      float sub[2] = {coords[2 * c], coords[2 * c + 1]};
      int subFace = 0;
      if (param.HasSubFaces()) subFace = param.ConvertCoordToNormalizedSubFace(&coords[2 * c], sub);
      pointPtex.push_back(facePtex + static_cast<uint32_t>(subFace));
      pointPtexUV.emplace_back(sub[0], sub[1]);
      firstVertex.push_back(UINT32_MAX);
      return static_cast<int64_t>(pointP.size() - 1);
    };
    // Create missing points: corners, whole edges at once (in edge order), interior.
    b = 0;
    for (int i = 0; i < n; ++i) {
      if (pointOfCoord[b] < 0) pointOfCoord[b] = cornerPoint[fv[i]] = evaluate(b);
      ++b;
      const int e = cage.faceEdges[cage.faceOffsets[f] + i];
      const int inner = r[i] - 1;
      if (inner > 0 && edgeFirst[e] < 0) {
        const bool forward = cage.edgeVertexPairs[2 * e] == fv[i];
        edgeFirst[e] = static_cast<int64_t>(pointP.size());
        for (int k = 0; k < inner; ++k) evaluate(b + (forward ? k : inner - 1 - k));
        for (int k = 0; k < inner; ++k) pointOfCoord[b + k] = edgeFirst[e] + (forward ? k : inner - 1 - k);
      }
      b += inner;
    }
    for (int c = b; c < tess.GetNumCoords(); ++c) pointOfCoord[c] = evaluate(c);

    // Output vertices (split where the UVs of two faces differ) and micropolygons.
    auto vertexOf = [&](int c) -> uint32_t {
      const int64_t p = pointOfCoord[c];
      float attr[kMaxAttributes] = {};
      if (haveUV) uvSurface.Evaluate(&coords[2 * c], uvPatchPoints.data(), width, attr);
      auto same = [&](uint32_t v) {
        for (int k = 0; k < width; ++k)
          if (std::fabs(vertexAttributes[static_cast<size_t>(v) * width + k] - attr[k]) > 1e-6f) return false;
        return true;
      };
      if (firstVertex[p] != UINT32_MAX) {
        if (same(firstVertex[p])) return firstVertex[p];
        const auto it = seamVertices.find(p);
        if (it != seamVertices.end())
          for (uint32_t v : it->second)
            if (same(v)) return v;
      }
      const uint32_t v = static_cast<uint32_t>(out.positions.size());
      if (firstVertex[p] == UINT32_MAX) firstVertex[p] = v;
      else seamVertices[p].push_back(v);
      vertexAttributes.insert(vertexAttributes.end(), attr, attr + width);
      if (haveUV) appendAttributes(cage, attr, out);
      out.positions.push_back(pointP[p]);
      out.normals.push_back(pointN[p]);
      out.ptexFaces.push_back(pointPtex[p]);
      out.ptexUVs.push_back(pointPtexUV[p]);
      result.pointOf.push_back(static_cast<uint32_t>(p));
      return v;
    };
    facets.resize(static_cast<size_t>(tess.GetNumFacets()) * 4);
    tess.GetFacets(facets.data());
    for (int q = 0; q < tess.GetNumFacets(); ++q) {
      const int* idx = &facets[4 * q];
      const uint32_t a = vertexOf(idx[0]), bb = vertexOf(idx[1]), c = vertexOf(idx[2]);
      const uint32_t d = (idx[3] < 0 || idx[3] == idx[2]) ? c : vertexOf(idx[3]);
      out.quads.insert(out.quads.end(), {a, bb, c, d});
      out.baseFaces.push_back(static_cast<uint32_t>(f));
    }
  }
  gridNormals(out, result.pointOf, true);
  return result;
}

}  // namespace deepref::renderer::tessellate
