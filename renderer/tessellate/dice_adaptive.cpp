// Adaptive dicing with OpenSubdiv Bfr: each base face is a Bfr::Surface
// tessellated by a Bfr::Tessellation whose outer rates are the rates of its
// edges. A base edge has one rate, so both faces sharing it place the same
// points on it; those points are evaluated once and shared by index, which makes
// the diced mesh watertight by construction (no T-junctions, no cracks).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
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

namespace {

Bfr::SurfaceFactory::Options factoryOptions() {
  // Irregular regions are approximated by Gregory patches after this many levels
  // (Bfr's default is 2); higher is closer to the true limit surface.
  Bfr::SurfaceFactory::Options options;
  options.SetApproxLevelSmooth(kApproxLevelSmooth);
  return options;
}

/// One adaptive dicing of a mesh, face by face. Geometric points (base corners
/// and edge points) are shared between the faces that meet there; each point's
/// output vertex is split where the UVs of two faces differ (a seam).
class AdaptiveDicer {
 public:
  AdaptiveDicer(const Cage& cage, const Mesh& mesh, const EdgeRates& rates)
      : cage_(cage), mesh_(mesh), rates_(rates), refiner_(createRefiner(cage, mesh)),
        factory_(*refiner_, factoryOptions()), haveUV_(!cage.faceAttrIndices.empty()), width_(cage.attributeWidth),
        cornerPoint_(cage.points.size(), -1), edgeFirst_(cage.edgeVertexPairs.size() / 2, -1) {
    result_.mesh.name = mesh.name;
  }

  DiceResult run() {
    uint32_t ptexBase = 0;
    for (size_t f = 0; f < cage_.faceSizes.size(); ++f) {
      const int n = cage_.faceSizes[f];
      const int ptexCount = (schemeOf(mesh_) == OpenSubdiv::Sdc::SCHEME_LOOP || n == 4) ? 1 : n;
      const uint32_t facePtex = ptexBase;
      ptexBase += ptexCount;
      diceFace(f, facePtex);
    }
    gridNormals(result_.mesh, result_.pointOf, true);
    return std::move(result_);
  }

 private:
  void diceFace(size_t f, uint32_t facePtex) {
    if (!prepareSurfaces(f)) return;  // a hole
    face_ = f;
    facePtex_ = facePtex;
    faceRates_ = faceRates(cage_, rates_, f);
    param_ = surface_.GetParameterization();
    const Bfr::Tessellation tess(param_, static_cast<int>(faceRates_.size()), faceRates_.data(), tessOptions());
    if (!tess.IsValid()) fail("no tessellation for face " + std::to_string(f));
    coords_.resize(static_cast<size_t>(tess.GetNumCoords()) * 2);
    tess.GetCoords(coords_.data());
    mapBoundary(tess);
    createPoints(tess);
    emitFacets(tess);
  }

  [[noreturn]] void fail(const std::string& what) const { throw Error("mesh '" + mesh_.name + "': " + what); }

  /// The face's limit surface (and its UV surface); false for a hole.
  bool prepareSurfaces(size_t f) {
    if (!factory_.InitVertexSurface(static_cast<int>(f), &surface_)) return false;
    patchPoints_.resize(static_cast<size_t>(surface_.GetNumPatchPoints()) * 3);
    surface_.PreparePatchPoints(&cage_.points[0].x, 3, patchPoints_.data(), 3);
    if (haveUV_) {
      if (!factory_.InitFaceVaryingSurface(static_cast<int>(f), &uvSurface_, 0))
        fail("no face-varying UV surface for face " + std::to_string(f));
      uvPatchPoints_.resize(static_cast<size_t>(uvSurface_.GetNumPatchPoints()) * width_);
      uvSurface_.PreparePatchPoints(cage_.attributes.data(), width_, uvPatchPoints_.data(), width_);
    }
    return true;
  }

  /// Global point of each boundary coordinate (corner i, then edge i's points)
  /// that an earlier face already made; -1 where none exists yet.
  void mapBoundary(const Bfr::Tessellation& tess) {
    pointOfCoord_.assign(tess.GetNumCoords(), -1);
    const int n = cage_.faceSizes[face_];
    const int* fv = &cage_.faceVertices[cage_.faceOffsets[face_]];
    int b = 0;
    for (int i = 0; i < n; ++i) {
      pointOfCoord_[b++] = cornerPoint_[fv[i]];  // may be -1: created by createPoints and stored back
      const int e = cage_.faceEdges[cage_.faceOffsets[face_] + i];
      const int inner = tess.GetNumEdgeCoords(i);
      if (inner != faceRates_[i] - 1)
        fail("face " + std::to_string(face_) + " edge " + std::to_string(i) + " has " + std::to_string(inner) +
             " points for rate " + std::to_string(faceRates_[i]));
      const bool forward = cage_.edgeVertexPairs[2 * e] == fv[i];
      for (int k = 0; k < inner; ++k) {
        const int along = forward ? k : inner - 1 - k;
        pointOfCoord_[b++] = edgeFirst_[e] < 0 ? -1 : edgeFirst_[e] + along;
      }
    }
    if (b != tess.GetNumBoundaryCoords())
      fail("face " + std::to_string(face_) + " boundary coordinates do not match its edge rates");
  }

  /// The missing points: corners, whole edges at once (in edge order), then the interior.
  void createPoints(const Bfr::Tessellation& tess) {
    const int n = cage_.faceSizes[face_];
    const int* fv = &cage_.faceVertices[cage_.faceOffsets[face_]];
    int b = 0;
    for (int i = 0; i < n; ++i) {
      if (pointOfCoord_[b] < 0) pointOfCoord_[b] = cornerPoint_[fv[i]] = evaluate(b);
      ++b;
      const int e = cage_.faceEdges[cage_.faceOffsets[face_] + i];
      const int inner = faceRates_[i] - 1;
      if (inner > 0 && edgeFirst_[e] < 0) {
        const bool forward = cage_.edgeVertexPairs[2 * e] == fv[i];
        edgeFirst_[e] = static_cast<int64_t>(pointP_.size());
        for (int k = 0; k < inner; ++k) evaluate(b + (forward ? k : inner - 1 - k));
        for (int k = 0; k < inner; ++k) pointOfCoord_[b + k] = edgeFirst_[e] + (forward ? k : inner - 1 - k);
      }
      b += inner;
    }
    for (int c = b; c < tess.GetNumCoords(); ++c) pointOfCoord_[c] = evaluate(c);
  }

  /// A new point at coordinate c of the face: position, unit normal, ptex face and coordinate.
  int64_t evaluate(int c) {
    float P[3], Du[3], Dv[3];
    surface_.Evaluate(&coords_[2 * c], patchPoints_.data(), 3, P, Du, Dv);
    const glm::vec3 nrm = glm::cross(glm::vec3(Du[0], Du[1], Du[2]), glm::vec3(Dv[0], Dv[1], Dv[2]));
    const float len = glm::length(nrm);
    pointP_.emplace_back(P[0], P[1], P[2]);
    pointN_.push_back(len > 0.0f && std::isfinite(len) ? nrm / len : glm::vec3(0.0f));
    float sub[2] = {coords_[2 * c], coords_[2 * c + 1]};
    int subFace = 0;
    if (param_.HasSubFaces()) subFace = param_.ConvertCoordToNormalizedSubFace(&coords_[2 * c], sub);
    pointPtex_.push_back(facePtex_ + static_cast<uint32_t>(subFace));
    pointPtexUV_.emplace_back(sub[0], sub[1]);
    firstVertex_.push_back(UINT32_MAX);
    return static_cast<int64_t>(pointP_.size() - 1);
  }

  bool sameAttributes(uint32_t v, const float* attr) const {
    for (int k = 0; k < width_; ++k)
      if (std::fabs(vertexAttributes_[static_cast<size_t>(v) * width_ + k] - attr[k]) > 1e-6f) return false;
    return true;
  }

  /// The output vertex of coordinate c: its point's, unless the UVs differ there (a seam).
  uint32_t vertexOf(int c) {
    const int64_t p = pointOfCoord_[c];
    float attr[kMaxAttributes] = {};
    if (haveUV_) uvSurface_.Evaluate(&coords_[2 * c], uvPatchPoints_.data(), width_, attr);
    if (firstVertex_[p] != UINT32_MAX) {
      if (sameAttributes(firstVertex_[p], attr)) return firstVertex_[p];
      const auto it = seamVertices_.find(p);
      if (it != seamVertices_.end())
        for (uint32_t v : it->second)
          if (sameAttributes(v, attr)) return v;
    }
    DicedMesh& out = result_.mesh;
    const uint32_t v = static_cast<uint32_t>(out.positions.size());
    if (firstVertex_[p] == UINT32_MAX) firstVertex_[p] = v;
    else seamVertices_[p].push_back(v);
    vertexAttributes_.insert(vertexAttributes_.end(), attr, attr + width_);
    if (haveUV_) appendAttributes(cage_, attr, out);
    out.positions.push_back(pointP_[p]);
    out.normals.push_back(pointN_[p]);
    out.ptexFaces.push_back(pointPtex_[p]);
    out.ptexUVs.push_back(pointPtexUV_[p]);
    result_.pointOf.push_back(static_cast<uint32_t>(p));
    return v;
  }

  /// The face's micropolygons (triangles as quads with a repeated last vertex).
  void emitFacets(const Bfr::Tessellation& tess) {
    facets_.resize(static_cast<size_t>(tess.GetNumFacets()) * 4);
    tess.GetFacets(facets_.data());
    DicedMesh& out = result_.mesh;
    for (int q = 0; q < tess.GetNumFacets(); ++q) {
      const int* idx = &facets_[4 * q];
      const uint32_t a = vertexOf(idx[0]), bb = vertexOf(idx[1]), c = vertexOf(idx[2]);
      const uint32_t d = (idx[3] < 0 || idx[3] == idx[2]) ? c : vertexOf(idx[3]);
      out.quads.insert(out.quads.end(), {a, bb, c, d});
      out.baseFaces.push_back(static_cast<uint32_t>(face_));
    }
  }

  const Cage& cage_;
  const Mesh& mesh_;
  const EdgeRates& rates_;
  std::unique_ptr<OpenSubdiv::Far::TopologyRefiner> refiner_;
  Bfr::RefinerSurfaceFactory<> factory_;
  const bool haveUV_;  ///< UVs and colours
  const int width_;
  // Shared points: base corners and edge points, by index.
  std::vector<int64_t> cornerPoint_, edgeFirst_;
  std::vector<glm::vec3> pointP_, pointN_;
  std::vector<uint32_t> pointPtex_;
  std::vector<glm::vec2> pointPtexUV_;
  // Output vertex of each point: the first one directly, more (UV seams) in a map.
  std::vector<uint32_t> firstVertex_;
  std::unordered_map<int64_t, std::vector<uint32_t>> seamVertices_;
  std::vector<float> vertexAttributes_;  ///< per output vertex, `width_` floats, for seam tests
  DiceResult result_;
  // The face being diced.
  size_t face_ = 0;
  uint32_t facePtex_ = 0;
  std::vector<int> faceRates_;
  Bfr::Parameterization param_;
  Bfr::Surface<float> surface_, uvSurface_;
  std::vector<float> patchPoints_, uvPatchPoints_, coords_;
  std::vector<int> facets_;
  std::vector<int64_t> pointOfCoord_;
};

}  // namespace

DiceResult diceAdaptive(const Cage& cage, const Mesh& mesh, const EdgeRates& rates) {
  return AdaptiveDicer(cage, mesh, rates).run();
}

}  // namespace deepref::renderer::tessellate
