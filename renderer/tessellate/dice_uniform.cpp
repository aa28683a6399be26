// Uniform dicing: Far::TopologyRefiner::RefineUniform, Far::PrimvarRefiner for
// positions and UVs level by level, then Limit() on the last level. Each vertex's
// Ptex location is tracked through the levels from which parent vertex, edge or
// face it was born of.
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyRefiner.h>

#include "common/error.h"
#include "renderer/tessellate/dicers.h"
#include "renderer/tessellate/displace.h"

namespace deepref::renderer::tessellate {
namespace {

namespace Far = OpenSubdiv::Far;

struct Point3 {
  float p[3];
  void Clear(void* = nullptr) { p[0] = p[1] = p[2] = 0.0f; }
  void AddWithWeight(const Point3& s, float w) {
    p[0] += w * s.p[0];
    p[1] += w * s.p[1];
    p[2] += w * s.p[2];
  }
  glm::vec3 vec() const { return {p[0], p[1], p[2]}; }
};

/// The face-varying attributes of one value (UVs, colours; see Cage::attributes).
struct Attributes {
  float p[kMaxAttributes];
  void Clear(void* = nullptr) {
    for (float& v : p) v = 0.0f;
  }
  void AddWithWeight(const Attributes& s, float w) {
    for (int i = 0; i < kMaxAttributes; ++i) p[i] += w * s.p[i];
  }
};

/// Per face of one level: its Ptex face and the (u,v) of each of its corners.
struct LevelParams {
  std::vector<uint32_t> ptex;
  std::vector<int> offset;          // into corners, per face
  std::vector<glm::vec2> corners;
};

bool isLoop(const Mesh& mesh) { return mesh.subdivision.scheme == SubdivisionSettings::Scheme::kLoop; }

LevelParams baseParams(const Far::TopologyLevel& base, bool loop) {
  LevelParams lp;
  uint32_t ptex = 0;
  for (int f = 0; f < base.GetNumFaces(); ++f) {
    const int n = base.GetFaceVertices(f).size();
    lp.ptex.push_back(ptex);
    lp.offset.push_back(static_cast<int>(lp.corners.size()));
    if (loop) {
      lp.corners.insert(lp.corners.end(), {{0, 0}, {1, 0}, {0, 1}});
    } else if (n == 4) {
      lp.corners.insert(lp.corners.end(), {{0, 0}, {1, 0}, {1, 1}, {0, 1}});
    } else {
      for (int i = 0; i < n; ++i) lp.corners.emplace_back(0.0f);  // resolved per sub-face
    }
    ptex += (loop || n == 4) ? 1 : n;
  }
  return lp;
}

/// Parameters of level l+1 from level l: a child vertex born of a parent vertex
/// keeps its corner's (u,v), of an edge takes the midpoint, of a face the centre.
/// A non-quad base face's children are its Ptex sub-faces: origin at the corner
/// vertex, u towards the next vertex, v towards the previous one.
LevelParams childParams(const Far::TopologyLevel& parent, const Far::TopologyLevel& child,
                        const LevelParams& lp, bool loop, bool fromBase) {
  enum Kind : uint8_t { kVertex, kEdge, kFace };
  std::vector<Kind> kind(child.GetNumVertices());
  std::vector<int> source(child.GetNumVertices());
  for (int v = 0; v < parent.GetNumVertices(); ++v) {
    const int c = parent.GetVertexChildVertex(v);
    if (c >= 0) kind[c] = kVertex, source[c] = v;
  }
  for (int e = 0; e < parent.GetNumEdges(); ++e) {
    const int c = parent.GetEdgeChildVertex(e);
    if (c >= 0) kind[c] = kEdge, source[c] = e;
  }
  if (!loop)
    for (int f = 0; f < parent.GetNumFaces(); ++f) {
      const int c = parent.GetFaceChildVertex(f);
      if (c >= 0) kind[c] = kFace, source[c] = f;
    }

  LevelParams out;
  out.ptex.resize(child.GetNumFaces());
  out.offset.resize(child.GetNumFaces());
  for (int cf = 0; cf < child.GetNumFaces(); ++cf) {
    const int pf = child.GetFaceParentFace(cf);
    const auto pVerts = parent.GetFaceVertices(pf);
    const auto pEdges = parent.GetFaceEdges(pf);
    const int n = pVerts.size();
    const glm::vec2* pc = &lp.corners[lp.offset[pf]];
    const bool subFaces = fromBase && !loop && n != 4;
    const auto cVerts = child.GetFaceVertices(cf);
    out.offset[cf] = static_cast<int>(out.corners.size());
    out.ptex[cf] = lp.ptex[pf];
    if (subFaces) {
      // Which corner's sub-face: the child holding that corner's child vertex.
      for (int i = 0; i < cVerts.size(); ++i)
        if (kind[cVerts[i]] == kVertex)
          for (int j = 0; j < n; ++j)
            if (pVerts[j] == source[cVerts[i]]) out.ptex[cf] = lp.ptex[pf] + j;
    }
    const int corner = static_cast<int>(out.ptex[cf] - lp.ptex[pf]);
    for (int i = 0; i < cVerts.size(); ++i) {
      const int cv = cVerts[i];
      glm::vec2 uv(0.0f);
      if (kind[cv] == kFace) {
        if (subFaces) {
          uv = {1, 1};
        } else {
          for (int j = 0; j < n; ++j) uv += pc[j];
          uv /= static_cast<float>(n);
        }
      } else {
        for (int j = 0; j < n; ++j) {
          if (kind[cv] == kVertex && pVerts[j] == source[cv]) uv = subFaces ? glm::vec2(0) : pc[j];
          if (kind[cv] == kEdge && pEdges[j] == source[cv]) {
            if (subFaces)
              uv = j == corner ? glm::vec2(1, 0) : glm::vec2(0, 1);
            else
              uv = 0.5f * (pc[j] + pc[(j + 1) % n]);
          }
        }
      }
      out.corners.push_back(uv);
    }
  }
  return out;
}

}  // namespace

std::size_t uniformMicropolygonCount(const Cage& cage, const Mesh& mesh, int level) {
  size_t count = 0;
  const bool loop = isLoop(mesh);
  for (int n : cage.faceSizes) {
    if (level == 0)
      count += (loop || n == 4) ? 1 : static_cast<size_t>(n - 2);
    else
      count += (loop ? 4 : static_cast<size_t>(n)) << (2 * (level - 1));
  }
  return count;
}

namespace {

/// Limit positions and derivatives of the last level's vertices.
struct LimitPoints {
  std::vector<Point3> limit, du, dv;
};

/// Positions through the levels, then the limit with its derivatives.
LimitPoints limitPoints(const Far::TopologyRefiner& refiner, const Far::PrimvarRefiner& primvar, const Cage& cage,
                        int level) {
  std::vector<Point3> points(refiner.GetNumVerticesTotal());
  for (size_t i = 0; i < cage.points.size(); ++i) points[i] = {{cage.points[i].x, cage.points[i].y, cage.points[i].z}};
  Point3* src = points.data();
  for (int l = 1; l <= level; ++l) {
    Point3* dst = src + refiner.GetLevel(l - 1).GetNumVertices();
    primvar.Interpolate(l, src, dst);
    src = dst;
  }
  const int count = refiner.GetLevel(level).GetNumVertices();
  LimitPoints out{std::vector<Point3>(count), std::vector<Point3>(count), std::vector<Point3>(count)};
  primvar.Limit(src, out.limit, out.du, out.dv);
  return out;
}

/// UVs and colours (face-varying channel 0) through the levels, at the limit.
std::vector<Attributes> limitAttributes(const Far::TopologyRefiner& refiner, const Far::PrimvarRefiner& primvar,
                                        const Cage& cage, const Mesh& mesh, int level) {
  const int width = cage.attributeWidth;
  std::vector<Attributes> values(refiner.GetNumFVarValuesTotal(0));
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    values[i].Clear();
    for (int k = 0; k < width; ++k) values[i].p[k] = cage.attributes[i * width + k];
  }
  Attributes* usrc = values.data();
  for (int l = 1; l <= level; ++l) {
    Attributes* udst = usrc + refiner.GetLevel(l - 1).GetNumFVarValues(0);
    primvar.InterpolateFaceVarying(l, usrc, udst);
    usrc = udst;
  }
  std::vector<Attributes> uvLimit(refiner.GetLevel(level).GetNumFVarValues(0));
  primvar.LimitFaceVarying(usrc, uvLimit);
  return uvLimit;
}

/// Base face of each last-level face, through the parent chain.
std::vector<uint32_t> baseFaces(const Far::TopologyRefiner& refiner, int level) {
  const Far::TopologyLevel& last = refiner.GetLevel(level);
  std::vector<uint32_t> baseFace(last.GetNumFaces());
  for (int f = 0; f < last.GetNumFaces(); ++f) {
    int face = f;
    for (int l = level; l > 0; --l) face = refiner.GetLevel(l).GetFaceParentFace(face);
    baseFace[f] = static_cast<uint32_t>(face);
  }
  return baseFace;
}

/// The output vertices of the last level: one per (refined vertex, UV value).
/// The first UV value a vertex meets is looked up directly; further ones (UV
/// seams) go through a map.
class UniformVertices {
 public:
  UniformVertices(const Cage& cage, const Far::TopologyLevel& last, const LimitPoints& points,
                  const std::vector<Attributes>& uvLimit, const LevelParams& params, int level, bool loop,
                  DiceResult& result)
      : cage_(cage), last_(last), points_(points), uvLimit_(uvLimit), params_(params), level_(level), loop_(loop),
        haveUV_(!cage.faceAttrIndices.empty()), result_(result), firstOut_(last.GetNumVertices(), UINT32_MAX),
        firstUV_(last.GetNumVertices(), -1) {
    DicedMesh& out = result.mesh;
    const size_t vertexGuess = static_cast<size_t>(last.GetNumVertices());
    out.positions.reserve(vertexGuess);
    out.normals.reserve(vertexGuess);
    out.ptexFaces.reserve(vertexGuess);
    out.ptexUVs.reserve(vertexGuess);
    if (haveUV_) out.uvs.reserve(vertexGuess);
    result.pointOf.reserve(vertexGuess);
    out.quads.reserve(4 * static_cast<size_t>(last.GetNumFaces()));
    out.baseFaces.reserve(static_cast<size_t>(last.GetNumFaces()));
  }

  /// The output vertex of corner `corner` of last-level face `face`.
  uint32_t emit(int face, int corner) {
    const int v = last_.GetFaceVertices(face)[corner];
    const int uvIndex = haveUV_ ? last_.GetFaceFVarValues(face)[corner] : 0;
    if (firstOut_[v] != UINT32_MAX && firstUV_[v] == uvIndex) return firstOut_[v];
    const uint64_t key = (static_cast<uint64_t>(v) << 32) | static_cast<uint32_t>(uvIndex);
    if (firstOut_[v] != UINT32_MAX) {
      const auto it = seamVertices_.find(key);
      if (it != seamVertices_.end()) return it->second;
    }
    const uint32_t index = static_cast<uint32_t>(result_.mesh.positions.size());
    if (firstOut_[v] == UINT32_MAX) {
      firstOut_[v] = index;
      firstUV_[v] = uvIndex;
    } else {
      seamVertices_.emplace(key, index);
    }
    append(face, corner, v, uvIndex);
    return index;
  }

 private:
  void append(int face, int corner, int v, int uvIndex) {
    DicedMesh& out = result_.mesh;
    out.positions.push_back(points_.limit[v].vec());
    const glm::vec3 n = glm::cross(points_.du[v].vec(), points_.dv[v].vec());
    const float len = glm::length(n);
    out.normals.push_back(len > 0.0f && std::isfinite(len) ? n / len : glm::vec3(0.0f));
    if (haveUV_) appendAttributes(cage_, uvLimit_[uvIndex].p, out);
    // The Ptex location of this face's corner (a level-0 n-gon: sub-face `corner`).
    const int size = last_.GetFaceVertices(face).size();
    const bool subFace = level_ == 0 && !loop_ && size != 4;
    out.ptexFaces.push_back(params_.ptex[face] + (subFace ? corner : 0));
    out.ptexUVs.push_back(params_.corners[params_.offset[face] + corner]);
    result_.pointOf.push_back(static_cast<uint32_t>(v));
  }

  const Cage& cage_;
  const Far::TopologyLevel& last_;
  const LimitPoints& points_;
  const std::vector<Attributes>& uvLimit_;
  const LevelParams& params_;
  const int level_;
  const bool loop_, haveUV_;
  DiceResult& result_;
  std::vector<uint32_t> firstOut_;
  std::vector<int> firstUV_;
  std::unordered_map<uint64_t, uint32_t> seamVertices_;
};

}  // namespace

DiceResult diceUniform(const Cage& cage, const Mesh& mesh, int level) {
  auto refiner = createRefiner(cage, mesh);
  const bool loop = isLoop(mesh);
  if (level > 0) {
    Far::TopologyRefiner::UniformOptions options(level);
    options.fullTopologyInLastLevel = true;  // Limit() needs the last level's neighbourhoods
    refiner->RefineUniform(options);
  }
  const Far::PrimvarRefiner primvar(*refiner);
  const LimitPoints points = limitPoints(*refiner, primvar, cage, level);
  const std::vector<Attributes> uvLimit =
      cage.faceAttrIndices.empty() ? std::vector<Attributes>() : limitAttributes(*refiner, primvar, cage, mesh, level);
  LevelParams params = baseParams(refiner->GetLevel(0), loop);
  for (int l = 1; l <= level; ++l)
    params = childParams(refiner->GetLevel(l - 1), refiner->GetLevel(l), params, loop, l == 1);

  DiceResult result;
  DicedMesh& out = result.mesh;
  out.name = mesh.name;
  out.level = level;
  const Far::TopologyLevel& last = refiner->GetLevel(level);
  UniformVertices vertices(cage, last, points, uvLimit, params, level, loop, result);
  const std::vector<uint32_t> baseFace = baseFaces(*refiner, level);
  for (int f = 0; f < last.GetNumFaces(); ++f) {
    const int n = last.GetFaceVertices(f).size();
    if (n == 4) {
      for (int i = 0; i < 4; ++i) out.quads.push_back(vertices.emit(f, i));
      out.baseFaces.push_back(baseFace[f]);
      continue;
    }
    // A triangle, or a fan of triangles for a level-0 n-gon.
    for (int i = 1; i + 1 < n; ++i) {
      const uint32_t a = vertices.emit(f, 0), b = vertices.emit(f, i), c = vertices.emit(f, i + 1);
      out.quads.insert(out.quads.end(), {a, b, c, c});
      out.baseFaces.push_back(baseFace[f]);
    }
  }
  gridNormals(out, result.pointOf, true);
  return result;
}

}  // namespace deepref::renderer::tessellate
