#include "renderer/trace_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <xmmintrin.h>

#include "common/error.h"

namespace deepref::renderer {

struct TraceScene::MeshRecord {
  Mesh mesh;                      // attributes (positions, normals, uv, colours, material)
  /// Faces: as given to Embree. Points: the vertex of each sphere. Curves: the two vertices of each segment.
  std::vector<uint32_t> indices;
  int verticesPerFace = 3;        // 3, 4 (faces), 1 (points), 2 (curve segments)
  std::vector<glm::vec4> points;  // points and curves: Embree's (x, y, z, radius) per vertex and time step
  std::vector<uint8_t> curveFlags;  // curves: kCurveJoins* per segment
  std::vector<uint32_t> segmentStarts;  // curves: each segment's first vertex in `points`
  int accelMesh = -1;
  size_t faceCount = 0;
  bool vertexShaded = false;      // diced: shaded at vertices (markVertexShaded)
  size_t timeSteps = 1;           // > 1: mesh.motionPositions (and motionNormals) over the shutter
  /// No vertex colours and no base colour texture: every hit's alpha is the material's
  /// clamped factor, `alpha` (what alphaOf() computes, without interpolating).
  bool constantAlpha = false;
  float alpha = 1.0f;
  /// No vertex colours, no base colour or emissive texture: fillMaterial() gives every hit
  /// the same base colour and emission, computed once by fillMaterial() itself.
  bool constantMaterial = false;
  glm::vec4 baseColor{1.0f};
  glm::vec3 emission{0.0f};
  /// Position of vertex i at shutter fraction `time`, as Embree interpolates the steps.
  glm::vec3 position(uint32_t i, float time) const {
    if (timeSteps < 2) return mesh.positions[i];
    const auto [s, a] = segment(time);
    return (1.0f - a) * mesh.motionPositions[s][i] + a * mesh.motionPositions[s + 1][i];
  }
  glm::vec3 normal(uint32_t i, float time) const {
    if (timeSteps < 2 || mesh.motionNormals.empty()) return mesh.normals[i];
    const auto [s, a] = segment(time);
    return (1.0f - a) * mesh.motionNormals[s][i] + a * mesh.motionNormals[s + 1][i];
  }
  /// The segment holding shutter fraction `time` and the fraction inside it.
  std::pair<size_t, float> segment(float time) const {
    const float f = std::clamp(time, 0.0f, 1.0f) * static_cast<float>(timeSteps - 1);
    const size_t s = std::min(static_cast<size_t>(f), timeSteps - 2);
    return {s, f - static_cast<float>(s)};
  }
};

struct TraceScene::InstanceRecord {
  int mesh = -1;
  uint32_t objectId = 0;
  bool matte = false;
  bool animated = false;
  glm::mat4 transform{1.0f};      // static instances: object to world
  glm::mat3 normalMatrix{1.0f};   // static instances: inverse transpose of its linear part
  std::vector<glm::vec3> vertexShades;  // shaded colour per mesh vertex and time step (vertex-shaded meshes)
  int shadeSteps = 1;                   // time steps in vertexShades, evenly over the shutter
  /// What Classifier::classify() gives every hit on this instance when that does not depend on
  /// the hit (an OPAQUE material, or a constant alpha), as a HitKind; -1 when it does.
  int kind = -1;
};

struct TraceScene::Classifier : HitClassifier {
  const TraceScene* owner = nullptr;
  // alphaMode() and hitAlpha() written out with the inline helpers (no call per candidate).
  HitKind classify(const AccelHit& hit) const override {
    const int kind = owner->instances_[hit.instance].kind;
    if (kind >= 0) return static_cast<HitKind>(kind);
    return classifyHit(hit);
  }
  /// classify() of a hit whose kind depends on the hit.
  HitKind classifyHit(const AccelHit& hit) const {
    const MeshRecord& rec = *owner->meshes_[static_cast<size_t>(owner->instances_[hit.instance].mesh)];
    const Material& mat = owner->materialOf(rec);
    switch (mat.alphaMode) {
      case Material::AlphaMode::kOpaque: return HitKind::kOpaque;
      case Material::AlphaMode::kMask: return owner->alphaOf(rec, mat, hit) > 0.5f ? HitKind::kOpaque : HitKind::kIgnore;
      case Material::AlphaMode::kBlend: {
        const float a = owner->alphaOf(rec, mat, hit);
        if (!(a > 0.0f)) return HitKind::kIgnore;
        return a >= 1.0f ? HitKind::kOpaque : HitKind::kTransparent;
      }
    }
    return HitKind::kOpaque;
  }
};

TraceScene::TraceScene(const Scene& scene, glm::vec2 shutter, int threads, int motionSteps, bool cullBackFaces)
    : scene_(scene), shutter_(shutter), motionSteps_(std::max(2, motionSteps)), cullBackFaces_(cullBackFaces),
      accel_(std::make_unique<Accel>(threads)), classifier_(std::make_unique<Classifier>()) {
  classifier_->owner = this;
  // glTF 2.0 section 3.9.6: a primitive without a material uses the default
  // material, baseColorFactor (1, 1, 1, 1) (Material's own defaults).
  defaultMaterial_.name = "default";
}

TraceScene::~TraceScene() = default;

const HitClassifier& TraceScene::classifier() const { return *classifier_; }

int TraceScene::addMesh(const Mesh& mesh) {
  const std::string where = "mesh '" + mesh.name + "'";
  const size_t nv = mesh.positions.size();
  auto checkSize = [&](size_t n, const char* what) {
    if (n != 0 && n != nv)
      throw Error(where + ": " + std::to_string(n) + " " + what + " for " + std::to_string(nv) + " vertices");
  };
  checkSize(mesh.normals.size(), "normals");
  checkSize(mesh.uv0.size(), "TEXCOORD_0 values");
  checkSize(mesh.uv1.size(), "TEXCOORD_1 values");
  checkSize(mesh.colors.size(), "COLOR_0 values");
  if (mesh.material >= 0 && static_cast<size_t>(mesh.material) >= scene_.materials.size())
    throw Error(where + ": material " + std::to_string(mesh.material) + " does not exist (" +
                std::to_string(scene_.materials.size()) + " materials)");
  auto record = std::make_unique<MeshRecord>();
  record->mesh = mesh;
  {
    const Material& mat = materialOf(*record);
    const bool texture = mat.baseColorTexture >= 0 && static_cast<size_t>(mat.baseColorTexture) < scene_.textures.size();
    record->constantAlpha = mesh.colors.empty() && !texture;
    record->alpha = std::clamp(mat.baseColorFactor.a, 0.0f, 1.0f);
    const bool emissive = mat.emissiveTexture >= 0 && static_cast<size_t>(mat.emissiveTexture) < scene_.textures.size();
    if (record->constantAlpha && !emissive) {
      const uint32_t idx[4] = {0, 0, 0, 0};
      const float w[4] = {1.0f, 0.0f, 0.0f, 0.0f};
      SurfacePoint sp;
      fillMaterial(*record, idx, w, 0, sp);  // reads no vertex: n = 0
      record->baseColor = sp.baseColor;
      record->emission = sp.emission;
      record->constantMaterial = true;
    }
  }
  if (mesh.kind != PrimitiveKind::kTriangles) {
    addPointsOrCurves(*record);
    meshes_.push_back(std::move(record));
    return static_cast<int>(meshes_.size() - 1);
  }
  if (mesh.faceSizes.empty()) {
    if (mesh.indices.size() % 3 != 0)
      throw Error(where + ": " + std::to_string(mesh.indices.size()) + " triangle indices is not a multiple of 3");
    record->indices = mesh.indices;
  } else {
    size_t total = 0;
    bool allQuads = true;
    for (size_t f = 0; f < mesh.faceSizes.size(); ++f) {
      if (mesh.faceSizes[f] < 3)
        throw Error(where + ": face " + std::to_string(f) + " has " + std::to_string(mesh.faceSizes[f]) + " vertices");
      total += mesh.faceSizes[f];
      allQuads = allQuads && mesh.faceSizes[f] == 4;
    }
    if (total != mesh.indices.size())
      throw Error(where + ": face sizes add up to " + std::to_string(total) + " but there are " +
                  std::to_string(mesh.indices.size()) + " indices");
    if (allQuads) {
      record->indices = mesh.indices;
      record->verticesPerFace = 4;
    } else {
      size_t start = 0;  // fans: (v0, vi, vi+1)
      for (uint32_t size : mesh.faceSizes) {
        for (uint32_t i = 1; i + 1 < size; ++i) {
          record->indices.push_back(mesh.indices[start]);
          record->indices.push_back(mesh.indices[start + i]);
          record->indices.push_back(mesh.indices[start + i + 1]);
        }
        start += size;
      }
    }
  }
  for (size_t i = 0; i < nv; ++i) {
    if (!mesh.normals.empty() && !std::isfinite(glm::dot(mesh.normals[i], mesh.normals[i])))
      throw Error(where + ": normal " + std::to_string(i) + " is not finite");
  }
  record->faceCount = record->indices.size() / static_cast<size_t>(record->verticesPerFace);
  if (record->faceCount > 0) addAccelMesh(*record);
  meshes_.push_back(std::move(record));
  return static_cast<int>(meshes_.size() - 1);
}

// The record's mesh into Embree: its time steps (checked against the vertex count), opacity and culling.
void TraceScene::addAccelMesh(MeshRecord& record) {
  const Mesh& mesh = record.mesh;
  const std::string where = "mesh '" + mesh.name + "'";
  const size_t nv = mesh.positions.size();
  std::vector<glm::vec3> steps;
  if (mesh.motionPositions.size() >= 2) {
    if (!mesh.motionNormals.empty() && mesh.motionNormals.size() != mesh.motionPositions.size())
      throw Error(where + ": " + std::to_string(mesh.motionNormals.size()) + " normal time steps for " +
                  std::to_string(mesh.motionPositions.size()) + " position time steps");
    for (size_t s = 0; s < mesh.motionPositions.size(); ++s) {
      const bool normalsBad = !mesh.motionNormals.empty() && mesh.motionNormals[s].size() != mesh.normals.size();
      if (mesh.motionPositions[s].size() != nv || normalsBad)
        throw Error(where + ": time step " + std::to_string(s) + " has " + std::to_string(mesh.motionPositions[s].size()) +
                    " positions for " + std::to_string(nv) + " vertices");
      steps.insert(steps.end(), mesh.motionPositions[s].begin(), mesh.motionPositions[s].end());
    }
    record.timeSteps = mesh.motionPositions.size();
  }
  AccelMesh am;
  am.name = mesh.name;
  am.positions = steps.empty() ? mesh.positions.data() : steps.data();
  am.vertexCount = nv;
  am.timeSteps = record.timeSteps;
  am.indices = record.indices.data();
  am.faceCount = record.faceCount;
  am.verticesPerFace = record.verticesPerFace;
  const Material& material = materialOf(record);
  am.alwaysOpaque = material.alphaMode == Material::AlphaMode::kOpaque;
  am.cullBackFaces = cullBackFaces_ && !material.doubleSided;
  record.accelMesh = accel_->addMesh(am);
}

void TraceScene::addInstance(int meshIndex, const Instance& instance) {
  if (meshIndex < 0 || static_cast<size_t>(meshIndex) >= meshes_.size())
    throw Error("instance '" + instance.name + "': unknown mesh " + std::to_string(meshIndex));
  const MeshRecord& mesh = *meshes_[static_cast<size_t>(meshIndex)];
  if (mesh.accelMesh < 0) return;  // nothing to hit
  if (instance.node >= static_cast<int>(scene_.nodes.size()))
    throw Error("instance '" + instance.name + "': node " + std::to_string(instance.node) + " does not exist");
  InstanceRecord rec;
  rec.mesh = meshIndex;
  rec.objectId = instance.objectId;
  rec.matte = instance.matte;
  rec.animated = instance.node >= 0 && scene_.isAnimated(instance.node) && shutter_.y > shutter_.x;
  std::vector<glm::mat4> steps;
  const int count = rec.animated ? motionSteps_ : 1;
  for (int s = 0; s < count; ++s) {
    const float f = count > 1 ? static_cast<float>(s) / static_cast<float>(count - 1) : 0.0f;
    const float t = shutter_.x + f * (shutter_.y - shutter_.x);
    steps.push_back(instance.node >= 0 ? scene_.worldTransform(instance.node, t) : glm::mat4(1.0f));
  }
  rec.transform = steps.front();
  rec.normalMatrix = glm::transpose(glm::inverse(glm::mat3(rec.transform)));
  const uint32_t id = accel_->addInstance(mesh.accelMesh, steps);
  if (id != instances_.size()) throw Error("accel: instance numbering out of step");
  instances_.push_back(rec);
  if (materialOf(mesh).alphaMode == Material::AlphaMode::kOpaque || mesh.constantAlpha) {
    AccelHit any;  // the kind does not depend on the hit: any hit on the instance gives it
    any.instance = id;
    instances_.back().kind = static_cast<int>(classifier_->classifyHit(any));
  }
}

void TraceScene::addSceneInstances(const std::vector<bool>& skipMeshes) {
  std::vector<int> meshIndex(scene_.meshes.size(), -1);
  for (const Instance& inst : scene_.instances) {
    if (inst.mesh < 0 || static_cast<size_t>(inst.mesh) >= scene_.meshes.size())
      throw Error("instance '" + inst.name + "': mesh " + std::to_string(inst.mesh) + " does not exist");
    const auto m = static_cast<size_t>(inst.mesh);
    if (m < skipMeshes.size() && skipMeshes[m]) continue;
    if (meshIndex[m] < 0) meshIndex[m] = addMesh(scene_.meshes[m]);
    addInstance(meshIndex[m], inst);
  }
}

void TraceScene::commit() { accel_->commit(); }

size_t TraceScene::faceCount() const {
  size_t n = 0;
  for (const auto& m : meshes_) n += m->faceCount;
  return n;
}

inline const Material& TraceScene::materialOf(const MeshRecord& mesh) const {
  return mesh.mesh.material >= 0 ? scene_.materials[static_cast<size_t>(mesh.mesh.material)] : defaultMaterial_;
}

inline void TraceScene::interpolate(const MeshRecord& mesh, const AccelHit& hit, uint32_t idx[4], float w[4], int& n) const {
  const uint32_t* face = &mesh.indices[static_cast<size_t>(hit.prim) * static_cast<size_t>(mesh.verticesPerFace)];
  const float u = hit.u, v = hit.v;
  if (mesh.verticesPerFace == 1) {  // a sphere: its vertex
    n = 1;
    idx[0] = face[0], w[0] = 1.0f;
    return;
  }
  if (mesh.verticesPerFace == 2) {  // a curve segment: u runs from its first vertex to its second
    n = 2;
    const float a = std::clamp(u, 0.0f, 1.0f);
    idx[0] = face[0], idx[1] = face[1];
    w[0] = 1.0f - a, w[1] = a;
    return;
  }
  if (mesh.verticesPerFace == 3) {
    n = 3;
    idx[0] = face[0], idx[1] = face[1], idx[2] = face[2];
    w[0] = 1.0f - u - v, w[1] = u, w[2] = v;
    return;
  }
  // Embree quads: triangles (v0,v1,v3) and (v2,v3,v1); u, v span the quad with
  // v0 at (0,0), v1 at (1,0), v2 at (1,1), v3 at (0,1).
  n = 3;
  if (u + v <= 1.0f) {
    idx[0] = face[0], idx[1] = face[1], idx[2] = face[3];
    w[0] = 1.0f - u - v, w[1] = u, w[2] = v;
  } else {
    idx[0] = face[2], idx[1] = face[3], idx[2] = face[1];
    w[0] = u + v - 1.0f, w[1] = 1.0f - u, w[2] = 1.0f - v;
  }
}

inline glm::vec4 TraceScene::baseColor(const MeshRecord& rec, const uint32_t idx[4], const float w[4], int n) const {
  const Material& mat = materialOf(rec);
  glm::vec4 c = mat.baseColorFactor;
  const Mesh& m = rec.mesh;
  if (!m.colors.empty()) {
    glm::vec4 vc(0.0f);
    for (int i = 0; i < n; ++i) vc += w[i] * m.colors[idx[i]];
    c *= vc;
  }
  if (mat.baseColorTexture >= 0 && static_cast<size_t>(mat.baseColorTexture) < scene_.textures.size()) {
    const std::vector<glm::vec2>& uvs = mat.baseColorTexCoord == 1 ? m.uv1 : m.uv0;
    glm::vec2 uv(0.0f);
    if (!uvs.empty())
      for (int i = 0; i < n; ++i) uv += w[i] * uvs[idx[i]];
    uv = glm::vec2(mat.baseColorTransform * glm::vec3(uv, 1.0f));
    c *= sampleTexture(scene_.textures[static_cast<size_t>(mat.baseColorTexture)], uv);
  }
  return c;
}

Material::AlphaMode TraceScene::alphaMode(const AccelHit& hit) const {
  return materialOf(*meshes_[static_cast<size_t>(instances_[hit.instance].mesh)]).alphaMode;
}

float TraceScene::hitAlpha(const AccelHit& hit) const {
  const MeshRecord& rec = *meshes_[static_cast<size_t>(instances_[hit.instance].mesh)];
  return alphaOf(rec, materialOf(rec), hit);
}

inline float TraceScene::alphaOf(const MeshRecord& rec, const Material& mat, const AccelHit& hit) const {
  if (mat.alphaMode == Material::AlphaMode::kOpaque) return 1.0f;
  float a = rec.alpha;
  if (!rec.constantAlpha) {
    uint32_t idx[4];
    float w[4];
    int n = 0;
    interpolate(rec, hit, idx, w, n);
    a = std::clamp(baseColor(rec, idx, w, n).a, 0.0f, 1.0f);
  }
  if (mat.alphaMode == Material::AlphaMode::kMask) return a >= mat.alphaCutoff ? 1.0f : 0.0f;
  return a;
}

SurfacePoint TraceScene::surface(const AccelRay& ray, const AccelHit& hit) const {
  const InstanceRecord& inst = instances_[hit.instance];
  const MeshRecord& rec = *meshes_[static_cast<size_t>(inst.mesh)];
  if (inst.animated) {
    const glm::mat4 xf = accel_->instanceTransform(hit.instance, ray.time);
    const glm::mat3 nm = glm::transpose(glm::inverse(glm::mat3(xf)));
    if (rec.mesh.kind != PrimitiveKind::kTriangles) return pointSurface(ray, hit, inst, rec, nm);
    return faceSurface(ray, hit, inst, rec, xf, nm, nullptr);
  }
  if (rec.mesh.kind != PrimitiveKind::kTriangles) return pointSurface(ray, hit, inst, rec, inst.normalMatrix);
  return faceSurface(ray, hit, inst, rec, inst.transform, inst.normalMatrix, nullptr);
}

SurfacePoint TraceScene::surface(const AccelRay& ray, const AccelHit& hit, SurfaceQuery& query) const {
  const InstanceRecord& inst = instances_[hit.instance];
  const MeshRecord& rec = *meshes_[static_cast<size_t>(inst.mesh)];
  if (inst.animated || rec.mesh.kind != PrimitiveKind::kTriangles) return surface(ray, hit);
  if (query.owner != this) {  // slots of another scene's faces
    query.forget();
    query.owner = this;
  }
  return faceSurface(ray, hit, inst, rec, inst.transform, inst.normalMatrix, &query);
}

// The unit world-space normal of the hit's face (before any flip), or -direction when it
// has none; a still face's reused from the query's slot and kept there.
inline glm::vec3 TraceScene::faceNormal(const AccelRay& ray, const AccelHit& hit, const MeshRecord& rec,
                                        const glm::mat3& nm, SurfaceQuery* query) const {
  const size_t slot = SurfaceQuery::slot(hit.instance, hit.prim);
  if (query && query->instance[slot] == hit.instance && query->prim[slot] == hit.prim) return query->faceNormal[slot];
  return newFaceNormal(ray, hit, rec, nm, query);
}

// faceNormal() of a face not in the query: computed (and kept there when it can be reused).
glm::vec3 TraceScene::newFaceNormal(const AccelRay& ray, const AccelHit& hit, const MeshRecord& rec,
                                    const glm::mat3& nm, SurfaceQuery* query) const {
  const size_t slot = SurfaceQuery::slot(hit.instance, hit.prim);
  const float time = ray.time;
  const uint32_t* face = &rec.indices[static_cast<size_t>(hit.prim) * static_cast<size_t>(rec.verticesPerFace)];
  auto at = [&](int k) { return rec.position(face[k], time); };
  const glm::vec3 ng = rec.verticesPerFace == 3 ? glm::cross(at(1) - at(0), at(2) - at(0))
                                                : glm::cross(at(2) - at(0), at(3) - at(1));
  glm::vec3 normal = nm * ng;
  const float len = glm::length(normal);
  const bool unit = len > 0.0f && std::isfinite(len);
  normal = unit ? normal / len : -glm::normalize(ray.direction);
  if (query && unit && rec.timeSteps < 2) {
    query->instance[slot] = hit.instance;
    query->prim[slot] = hit.prim;
    query->faceNormal[slot] = normal;
  }
  return normal;
}

// Triangles and quads: one `return sp`, so that sp is built in the caller's return slot
// (returned by copy, its bytes stored piecewise and read back whole: a store-forwarding stall).
// `query` (static instances only): the position skipped when not wanted, the unit face
// normal of a still mesh reused from the query's last face (the same computation on the
// same numbers: the same bits).
inline SurfacePoint TraceScene::faceSurface(const AccelRay& ray, const AccelHit& hit, const InstanceRecord& inst,
                                            const MeshRecord& rec, const glm::mat4& xf, const glm::mat3& nm,
                                            SurfaceQuery* query) const {
  const Mesh& m = rec.mesh;
  uint32_t idx[4];
  float w[4];
  int n = 0;
  interpolate(rec, hit, idx, w, n);
  const float time = ray.time;
  SurfacePoint sp;
  if (!query || query->position) {
    glm::vec3 p(0.0f);
    for (int i = 0; i < n; ++i) p += w[i] * rec.position(idx[i], time);
    sp.position = glm::vec3(xf * glm::vec4(p, 1.0f));
  }
  sp.geometricNormal = faceNormal(ray, hit, rec, nm, query);
  sp.shadingNormal = sp.geometricNormal;
  if (!m.normals.empty()) {
    glm::vec3 ns(0.0f);
    for (int i = 0; i < n; ++i) ns += w[i] * rec.normal(idx[i], time);
    ns = nm * ns;
    const float l = glm::length(ns);
    if (l > 0.0f && std::isfinite(l)) sp.shadingNormal = ns / l;
  }
  // Back faces reach here when they are double-sided (or culling is off): lit as
  // seen, both normals turn to face the ray.
  if (glm::dot(sp.geometricNormal, ray.direction) > 0.0f) {
    sp.backFace = true;
    sp.geometricNormal = -sp.geometricNormal;
    sp.shadingNormal = -sp.shadingNormal;
  }
  if (glm::dot(sp.shadingNormal, sp.geometricNormal) < 0.0f) sp.shadingNormal = sp.geometricNormal;

  fillMaterial(rec, idx, w, n, sp);
  sp.objectId = inst.objectId;
  sp.primId = hit.prim;
  sp.matte = inst.matte;
  return sp;
}

/// surfaces()' current face: the instance and mesh of a hit on a face of a still instance,
/// the three vertices interpolate() chose and their normals; `reusable` when every hit on
/// the same face has the same ones (a triangle of a still mesh), so that the next hits on it
/// skip the look-ups and loads.
struct TraceScene::FaceRun {
  uint32_t instance = ~0u, prim = ~0u;
  bool reusable = false;
  const InstanceRecord* inst = nullptr;
  const MeshRecord* rec = nullptr;
  uint32_t idx[4] = {0, 0, 0, 0};
  glm::vec3 normal[3] = {};  // set by startFace() before any read (initialised for GCC's flow analysis)
};

// The face of `hit` into `run` with interpolate()'s weights `w`; false (run not reusable)
// when the hit is not on a face of a still instance.
inline bool TraceScene::startFace(const AccelHit& hit, FaceRun& run, float w[3], float time) const {
  const InstanceRecord& inst = instances_[hit.instance];
  const MeshRecord& rec = *meshes_[static_cast<size_t>(inst.mesh)];
  run.instance = hit.instance, run.prim = hit.prim, run.inst = &inst, run.rec = &rec;
  run.reusable = false;
  if (inst.animated || rec.mesh.kind != PrimitiveKind::kTriangles) return false;
  float w4[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  int n = 0;
  interpolate(rec, hit, run.idx, w4, n);  // n = 3 for faces
  w[0] = w4[0], w[1] = w4[1], w[2] = w4[2];
  const bool normals = !rec.mesh.normals.empty();
  for (int i = 0; i < 3; ++i) run.normal[i] = normals ? rec.normal(run.idx[i], time) : glm::vec3(0.0f);
  run.reusable = rec.verticesPerFace == 3 && rec.timeSteps < 2;
  return true;
}

// surfaces()' first pass over a face of a still instance: `sp` as faceSurface() makes it but
// for the shading normal, whose inputs go to lane `lane` of `lanes` (weights and normals 0
// without vertex normals: then no unit normal comes out and the face's stays, as in faceSurface()).
__attribute__((always_inline)) inline void TraceScene::faceLane(const AccelRay& ray, const AccelHit& hit, const FaceRun& run, const float w[3],
                                 SurfaceQuery& query, SurfaceQuery::Lanes& lanes, int lane, SurfacePoint& sp) const {
  const InstanceRecord& inst = *run.inst;
  const MeshRecord& rec = *run.rec;
  glm::vec3 p(0.0f);
  if (query.position) {
    for (int i = 0; i < 3; ++i) p += w[i] * rec.position(run.idx[i], ray.time);
    p = glm::vec3(inst.transform * glm::vec4(p, 1.0f));
  }
  sp.position = p;
  sp.geometricNormal = faceNormal(ray, hit, rec, inst.normalMatrix, &query);
  const bool normals = !rec.mesh.normals.empty();
  for (int i = 0; i < 3; ++i) {
    lanes.w[i][lane] = normals ? w[i] : 0.0f;
    const glm::vec3& v = run.normal[i];
    lanes.n[3 * i][lane] = v.x, lanes.n[3 * i + 1][lane] = v.y, lanes.n[3 * i + 2][lane] = v.z;
  }
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) lanes.m[3 * c + r][lane] = inst.normalMatrix[c][r];
  fillMaterial(rec, run.idx, w, 3, sp);
  sp.objectId = inst.objectId;
  sp.primId = hit.prim;
  sp.matte = inst.matte;
  sp.backFace = false;
}

namespace {

/// Four hits' shading normals as faceSurface() computes each: ns = 0 + w0 n0 + w1 n1 + w2 n2,
/// ns = nm * ns (glm: row r = m[0][r] x + m[1][r] y + m[2][r] z), l = sqrt((x x + y y) + z z),
/// ns / l where l > 0 and finite. SSE's mul, add, sqrt and div round as the scalar ones do.
void shadingNormals(SurfaceQuery::Lanes& b) {
  const __m128 zero = _mm_setzero_ps();
  __m128 ns[3];
  for (int c = 0; c < 3; ++c) {
    __m128 acc = zero;
    for (int i = 0; i < 3; ++i) acc = _mm_add_ps(acc, _mm_mul_ps(_mm_loadu_ps(b.w[i]), _mm_loadu_ps(b.n[3 * i + c])));
    ns[c] = acc;
  }
  __m128 t[3];
  for (int r = 0; r < 3; ++r)
    t[r] = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_loadu_ps(b.m[r]), ns[0]), _mm_mul_ps(_mm_loadu_ps(b.m[3 + r]), ns[1])),
                      _mm_mul_ps(_mm_loadu_ps(b.m[6 + r]), ns[2]));
  const __m128 dot = _mm_add_ps(_mm_add_ps(_mm_mul_ps(t[0], t[0]), _mm_mul_ps(t[1], t[1])), _mm_mul_ps(t[2], t[2]));
  const __m128 l = _mm_sqrt_ps(dot);
  const __m128 ok = _mm_and_ps(_mm_cmpgt_ps(l, zero), _mm_cmple_ps(l, _mm_set1_ps(std::numeric_limits<float>::max())));
  for (int r = 0; r < 3; ++r) _mm_storeu_ps(b.out[r], _mm_div_ps(t[r], l));
  _mm_storeu_ps(b.out[3], _mm_and_ps(ok, _mm_set1_ps(1.0f)));
}

}  // namespace

void TraceScene::surfaces(const AccelRay* rays, const SurfaceRef* refs, size_t n, SurfaceQuery& query,
                          SurfacePoint* out) const {
  if (query.owner != this) {  // slots of another scene's faces
    query.forget();
    query.owner = this;
  }
  query.laneOf.resize(n);
  query.lanes.resize((n + 3) / 4);
  int32_t lanes = 0;
  FaceRun run;
  for (size_t k = 0; k < n; ++k) {
    const AccelRay& ray = rays[refs[k].ray];
    const AccelHit& hit = *refs[k].hit;
    float w[3];
    if (run.reusable && hit.instance == run.instance && hit.prim == run.prim) {
      w[0] = 1.0f - hit.u - hit.v, w[1] = hit.u, w[2] = hit.v;  // interpolate()'s triangle weights
    } else if (!startFace(hit, run, w, ray.time)) {
      query.laneOf[k] = -1;
      out[k] = surface(ray, hit);
      continue;
    }
    query.laneOf[k] = lanes;
    faceLane(ray, hit, run, w, query, query.lanes[static_cast<size_t>(lanes / 4)], lanes % 4, out[k]);
    ++lanes;
  }
  for (int32_t j = lanes; j % 4 != 0; ++j) {  // the last block's unused lanes: zeros (no normal)
    SurfaceQuery::Lanes& b = query.lanes[static_cast<size_t>(j / 4)];
    for (int r = 0; r < 3; ++r) b.w[r][j % 4] = 0.0f;
    for (int r = 0; r < 9; ++r) b.n[r][j % 4] = b.m[r][j % 4] = 0.0f;
  }
  for (int32_t b = 0; b * 4 < lanes; ++b) shadingNormals(query.lanes[static_cast<size_t>(b)]);
  for (size_t k = 0; k < n; ++k) {
    if (query.laneOf[k] < 0) continue;
    const SurfaceQuery::Lanes& b = query.lanes[static_cast<size_t>(query.laneOf[k] / 4)];
    const int lane = query.laneOf[k] % 4;
    SurfacePoint& sp = out[k];
    const glm::vec3& direction = rays[refs[k].ray].direction;
    sp.shadingNormal = b.out[3][lane] != 0.0f ? glm::vec3(b.out[0][lane], b.out[1][lane], b.out[2][lane]) : sp.geometricNormal;
    if (glm::dot(sp.geometricNormal, direction) > 0.0f) {  // as faceSurface() turns back faces
      sp.backFace = true;
      sp.geometricNormal = -sp.geometricNormal;
      sp.shadingNormal = -sp.shadingNormal;
    }
    if (glm::dot(sp.shadingNormal, sp.geometricNormal) < 0.0f) sp.shadingNormal = sp.geometricNormal;
  }
}

// Spheres and curves: the hit point along the ray, the surface normal Embree gives (object
// space, so through the normal matrix), both normals alike; there are no back faces.
inline SurfacePoint TraceScene::pointSurface(const AccelRay& ray, const AccelHit& hit, const InstanceRecord& inst,
                                      const MeshRecord& rec, const glm::mat3& normalMatrix) const {
  uint32_t idx[4];
  float w[4];
  int n = 0;
  interpolate(rec, hit, idx, w, n);
  SurfacePoint sp;
  sp.position = ray.origin + hit.t * ray.direction;
  const glm::vec3 ng = normalMatrix * hit.ng;
  const float len = glm::length(ng);
  sp.geometricNormal = len > 0.0f && std::isfinite(len) ? ng / len : -glm::normalize(ray.direction);
  if (glm::dot(sp.geometricNormal, ray.direction) > 0.0f) sp.geometricNormal = -sp.geometricNormal;
  sp.shadingNormal = sp.geometricNormal;
  fillMaterial(rec, idx, w, n, sp);
  sp.objectId = inst.objectId;
  sp.primId = hit.prim;
  sp.matte = inst.matte;
  return sp;
}

inline void TraceScene::fillMaterial(const MeshRecord& rec, const uint32_t idx[4], const float w[4], int n,
                              SurfacePoint& sp) const {
  if (rec.constantMaterial) {
    sp.baseColor = rec.baseColor;
    sp.emission = rec.emission;
    return;
  }
  const Mesh& m = rec.mesh;
  const Material& mat = materialOf(rec);
  sp.baseColor = baseColor(rec, idx, w, n);
  sp.baseColor = glm::clamp(sp.baseColor, glm::vec4(0.0f), glm::vec4(std::numeric_limits<float>::max()));
  sp.baseColor.a = std::min(sp.baseColor.a, 1.0f);
  if (mat.alphaMode == Material::AlphaMode::kOpaque) sp.baseColor.a = 1.0f;
  if (mat.alphaMode == Material::AlphaMode::kMask) sp.baseColor.a = sp.baseColor.a >= mat.alphaCutoff ? 1.0f : 0.0f;
  sp.emission = mat.emissiveFactor;
  if (mat.emissiveTexture >= 0 && static_cast<size_t>(mat.emissiveTexture) < scene_.textures.size()) {
    const std::vector<glm::vec2>& uvs = mat.emissiveTexCoord == 1 ? m.uv1 : m.uv0;
    glm::vec2 uv(0.0f);
    if (!uvs.empty())
      for (int i = 0; i < n; ++i) uv += w[i] * uvs[idx[i]];
    uv = glm::vec2(mat.emissiveTransform * glm::vec3(uv, 1.0f));
    sp.emission *= glm::vec3(sampleTexture(scene_.textures[static_cast<size_t>(mat.emissiveTexture)], uv));
  }
}

void TraceScene::markVertexShaded(int meshIndex) {
  if (meshIndex < 0 || static_cast<size_t>(meshIndex) >= meshes_.size())
    throw Error("markVertexShaded: unknown mesh " + std::to_string(meshIndex));
  MeshRecord& rec = *meshes_[static_cast<size_t>(meshIndex)];
  if (rec.mesh.normals.size() != rec.mesh.positions.size())
    throw Error("mesh '" + rec.mesh.name + "': shading at vertices needs a normal per vertex");
  rec.vertexShaded = true;
}

size_t TraceScene::instanceCount() const { return instances_.size(); }

size_t TraceScene::vertexShadedCount(uint32_t instance) const {
  const MeshRecord& rec = *meshes_[static_cast<size_t>(instances_.at(instance).mesh)];
  return rec.vertexShaded ? rec.mesh.positions.size() : 0;
}

int TraceScene::transformSteps(uint32_t instance) const { return instances_.at(instance).animated ? motionSteps_ : 1; }

SurfacePoint TraceScene::vertexSurface(uint32_t instance, uint32_t vertex, const AccelRay& eyeRay) const {
  const InstanceRecord& inst = instances_.at(instance);
  const MeshRecord& rec = *meshes_[static_cast<size_t>(inst.mesh)];
  glm::mat4 xf = inst.transform;
  glm::mat3 nm = inst.normalMatrix;
  if (inst.animated) {
    xf = accel_->instanceTransform(instance, eyeRay.time);
    nm = glm::transpose(glm::inverse(glm::mat3(xf)));
  }
  SurfacePoint sp;
  sp.position = glm::vec3(xf * glm::vec4(rec.position(vertex, eyeRay.time), 1.0f));
  const glm::vec3 nw = nm * rec.normal(vertex, eyeRay.time);
  const float len = glm::length(nw);
  sp.geometricNormal = len > 0.0f && std::isfinite(len) ? nw / len : -glm::normalize(eyeRay.direction);
  if (glm::dot(sp.geometricNormal, eyeRay.direction) > 0.0f) {
    sp.backFace = true;
    sp.geometricNormal = -sp.geometricNormal;
  }
  sp.shadingNormal = sp.geometricNormal;
  const uint32_t idx[4] = {vertex, 0, 0, 0};
  const float w[4] = {1.0f, 0.0f, 0.0f, 0.0f};
  fillMaterial(rec, idx, w, 1, sp);
  sp.objectId = inst.objectId;
  sp.matte = inst.matte;
  return sp;
}

void TraceScene::setVertexShades(uint32_t instance, std::vector<glm::vec3> shades, int steps) {
  if (steps < 1 || shades.size() != vertexShadedCount(instance) * static_cast<size_t>(steps))
    throw Error("setVertexShades: one colour per vertex and time step needed");
  instances_.at(instance).vertexShades = std::move(shades);
  instances_.at(instance).shadeSteps = steps;
  for (const InstanceRecord& inst : instances_) vertexShades_ = vertexShades_ || !inst.vertexShades.empty();
}

bool TraceScene::shadeFromVertices(const AccelHit& hit, float time, glm::vec3& colour) const {
  const InstanceRecord& inst = instances_[hit.instance];
  if (inst.vertexShades.empty()) return false;
  uint32_t idx[4];
  float w[4];
  int n = 0;
  const MeshRecord& rec = *meshes_[static_cast<size_t>(inst.mesh)];
  interpolate(rec, hit, idx, w, n);
  // The two shaded steps around `time`, blended linearly (as the geometry moves between steps).
  size_t s0 = 0, s1 = 0;
  float a = 0.0f;
  if (inst.shadeSteps > 1) {
    const float f = std::clamp(time, 0.0f, 1.0f) * static_cast<float>(inst.shadeSteps - 1);
    s0 = std::min(static_cast<size_t>(f), static_cast<size_t>(inst.shadeSteps - 2));
    s1 = s0 + 1;
    a = f - static_cast<float>(s0);
  }
  const size_t nv = rec.mesh.positions.size();
  colour = glm::vec3(0.0f);
  for (int i = 0; i < n; ++i)
    colour += w[i] * ((1.0f - a) * inst.vertexShades[s0 * nv + idx[i]] + a * inst.vertexShades[s1 * nv + idx[i]]);
  return true;
}

namespace {

/// A radius or width: finite, in [0, the world size].
void checkSize(float v, const std::string& where, const std::string& what) {
  if (!(v >= 0.0f && v <= static_cast<float>(1e9)))
    throw Error(where + ": " + what + " is " + std::to_string(v) + " (a size in [0, 1e9] expected)");
}

}  // namespace

// Points and curves: checks, then the vertices as Embree takes them (`layout`: the mesh
// vertex of each Embree vertex, `scale`: its taper factor) and what interpolation needs.
void TraceScene::addPointsOrCurves(MeshRecord& rec) {
  const Mesh& m = rec.mesh;
  const std::string where = "mesh '" + m.name + "'";
  const size_t nv = m.positions.size();
  const bool points = m.kind == PrimitiveKind::kPoints;
  if (!m.sizes.empty() && m.sizes.size() != nv)
    throw Error(where + ": " + std::to_string(m.sizes.size()) + " sizes for " + std::to_string(nv) + " vertices");
  checkSize(m.size, where, points ? "the radius" : "the width");
  for (size_t i = 0; i < m.sizes.size(); ++i) checkSize(m.sizes[i], where, "the size of vertex " + std::to_string(i));
  if (!(m.taper >= 0.0f && m.taper <= 1.0f)) throw Error(where + ": taper " + std::to_string(m.taper) + " is not in [0, 1]");
  for (size_t i = 0; i < m.indices.size(); ++i)
    if (m.indices[i] >= nv)
      throw Error(where + ": index " + std::to_string(i) + " = " + std::to_string(m.indices[i]) + " is out of range (" +
                  std::to_string(nv) + " vertices)");
  std::vector<uint32_t> layout;
  std::vector<float> scale;
  if (points) {
    if (m.indices.empty()) throw Error(where + ": no points");
    layout = m.indices;
    scale.assign(layout.size(), 1.0f);
    rec.indices = m.indices;
    rec.verticesPerFace = 1;
  } else {
    buildStrands(rec, layout, scale);
    rec.verticesPerFace = 2;
  }
  rec.faceCount = rec.indices.size() / static_cast<size_t>(rec.verticesPerFace);
  addAccelPoints(rec, layout, scale);
}

// Curves: each strand's vertices in order; an open strand's segments join their
// neighbours and taper by arc length, a closed one (LINE_LOOP) is laid out with the
// vertex before its first and the two after its last so that every segment has both neighbours.
void TraceScene::buildStrands(MeshRecord& rec, std::vector<uint32_t>& layout, std::vector<float>& scale) const {
  const Mesh& m = rec.mesh;
  const std::string where = "mesh '" + m.name + "'";
  if (m.faceSizes.empty()) throw Error(where + ": curves without strands");
  size_t start = 0;
  for (size_t s = 0; s < m.faceSizes.size(); ++s) {
    const uint32_t count = m.faceSizes[s];
    const uint32_t minimum = m.closedCurves ? 3 : 2;
    if (count < minimum || start + count > m.indices.size())
      throw Error(where + ": curve " + std::to_string(s) + " has " + std::to_string(count) + " vertices (at least " +
                  std::to_string(minimum) + " needed, within the " + std::to_string(m.indices.size()) + " indices)");
    const uint32_t* v = &m.indices[start];
    const auto base = static_cast<uint32_t>(layout.size());
    if (m.closedCurves) {
      layout.push_back(v[count - 1]);
      layout.insert(layout.end(), v, v + count);
      layout.insert(layout.end(), {v[0], v[1]});
      scale.resize(layout.size(), 1.0f);
      for (uint32_t j = 0; j < count; ++j) {
        rec.segmentStarts.push_back(base + 1 + j);
        rec.curveFlags.push_back(kCurveJoinsPrevious | kCurveJoinsNext);
        rec.indices.insert(rec.indices.end(), {v[j], v[(j + 1) % count]});
      }
    } else {
      std::vector<float> arc(count, 0.0f);
      for (uint32_t j = 1; j < count; ++j) arc[j] = arc[j - 1] + glm::length(m.positions[v[j]] - m.positions[v[j - 1]]);
      for (uint32_t j = 0; j < count; ++j) {
        const float along = arc.back() > 0.0f ? arc[j] / arc.back() : static_cast<float>(j) / static_cast<float>(count - 1);
        layout.push_back(v[j]);
        scale.push_back(1.0f + (m.taper - 1.0f) * along);
      }
      for (uint32_t j = 0; j + 1 < count; ++j) {
        rec.segmentStarts.push_back(base + j);
        rec.curveFlags.push_back(static_cast<uint8_t>((j > 0 ? kCurveJoinsPrevious : 0) | (j + 2 < count ? kCurveJoinsNext : 0)));
        rec.indices.insert(rec.indices.end(), {v[j], v[j + 1]});
      }
    }
    start += count;
  }
  if (start != m.indices.size())
    throw Error(where + ": strands of " + std::to_string(start) + " vertices for " + std::to_string(m.indices.size()) +
                " indices");
}

// Centres and radii of the laid-out vertices at every time step, into Embree.
void TraceScene::addAccelPoints(MeshRecord& rec, const std::vector<uint32_t>& layout, const std::vector<float>& scale) {
  const Mesh& m = rec.mesh;
  const std::string where = "mesh '" + m.name + "'";
  const size_t steps = m.motionPositions.size() >= 2 ? m.motionPositions.size() : 1;
  for (size_t s = 0; s < m.motionPositions.size() && steps > 1; ++s)
    if (m.motionPositions[s].size() != m.positions.size())
      throw Error(where + ": time step " + std::to_string(s) + " has " + std::to_string(m.motionPositions[s].size()) +
                  " positions for " + std::to_string(m.positions.size()) + " vertices");
  rec.timeSteps = steps;
  const bool points = m.kind == PrimitiveKind::kPoints;
  rec.points.resize(steps * layout.size());
  for (size_t s = 0; s < steps; ++s) {
    const std::vector<glm::vec3>& p = steps > 1 ? m.motionPositions[s] : m.positions;
    for (size_t k = 0; k < layout.size(); ++k) {
      const float size = m.sizes.empty() ? m.size : m.sizes[layout[k]];
      rec.points[s * layout.size() + k] = glm::vec4(p[layout[k]], (points ? size : 0.5f * size) * scale[k]);
    }
  }
  AccelMesh am;
  am.name = m.name;
  am.shape = points ? AccelShape::kSpheres : AccelShape::kRoundCurves;
  am.points = rec.points.data();
  am.vertexCount = layout.size();
  am.timeSteps = steps;
  am.indices = points ? nullptr : rec.segmentStarts.data();
  am.curveFlags = points ? nullptr : rec.curveFlags.data();
  am.faceCount = rec.faceCount;
  am.alwaysOpaque = materialOf(rec).alphaMode == Material::AlphaMode::kOpaque;
  rec.accelMesh = accel_->addMesh(am);
}

namespace {

int wrapIndex(int i, int n, Texture::Wrap mode) {
  switch (mode) {
    case Texture::Wrap::kClamp: return std::clamp(i, 0, n - 1);
    case Texture::Wrap::kMirror: {
      const int period = 2 * n;
      int k = ((i % period) + period) % period;
      return k < n ? k : period - 1 - k;
    }
    case Texture::Wrap::kRepeat: break;
  }
  return ((i % n) + n) % n;
}

}  // namespace

glm::vec4 sampleTexture(const Texture& texture, glm::vec2 uv) {
  const int w = texture.width, h = texture.height;
  if (texture.texelCount() == 0) return glm::vec4(1.0f);
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) uv = glm::vec2(0.0f);
  // Keep the coordinates small before converting to int (repeat is periodic anyway).
  if (texture.wrapS != Texture::Wrap::kClamp) uv.x -= 2.0f * std::floor(uv.x * 0.5f);
  if (texture.wrapT != Texture::Wrap::kClamp) uv.y -= 2.0f * std::floor(uv.y * 0.5f);
  uv = glm::clamp(uv, glm::vec2(-4.0f), glm::vec2(4.0f));
  auto texel = [&](int x, int y) {
    return texture.texel(static_cast<size_t>(wrapIndex(y, h, texture.wrapT)) * static_cast<size_t>(w) +
                         static_cast<size_t>(wrapIndex(x, w, texture.wrapS)));
  };
  const float x = uv.x * static_cast<float>(w) - 0.5f, y = uv.y * static_cast<float>(h) - 0.5f;
  if (texture.nearest) return texel(static_cast<int>(std::floor(x + 0.5f)), static_cast<int>(std::floor(y + 0.5f)));
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  return (1.0f - fy) * ((1.0f - fx) * texel(x0, y0) + fx * texel(x0 + 1, y0)) +
         fy * ((1.0f - fx) * texel(x0, y0 + 1) + fx * texel(x0 + 1, y0 + 1));
}

}  // namespace deepref::renderer
