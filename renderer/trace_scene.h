// The scene as the tracer sees it: every instance's mesh in an Embree
// acceleration structure (renderer/accel), with what a hit needs afterwards:
// the mesh's faces as Embree took them, the material, the object id, the
// object-to-world transform at the ray's time. It turns a raw hit into a
// SurfacePoint (world position, normals facing the ray, texture coordinates,
// base colour and emission after textures, factors and vertex colours), and it
// is the HitClassifier that makes MASK materials cut out and BLEND ones
// transparent. Meshes enter through addMesh(), which also takes meshes diced by
// renderer/tessellate (object space, triangles or quads) beside the glTF ones, and
// points and curves (Mesh::kind), which become Embree spheres and round linear curves.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/accel/accel.h"
#include "renderer/scene/scene.h"

namespace deepref::renderer {

/// What shading needs to know about one surface hit (world space).
struct SurfacePoint {
  glm::vec3 position{0.0f};
  glm::vec3 geometricNormal{0.0f, 0.0f, 1.0f};  ///< unit, flipped to face the ray's origin
  glm::vec3 shadingNormal{0.0f, 0.0f, 1.0f};    ///< unit, interpolated, on the same side as geometricNormal
  glm::vec4 baseColor{1.0f};   ///< linear RGBA: factor * texture * vertex colour
  glm::vec3 emission{0.0f};    ///< linear
  uint32_t objectId = 0;
  uint32_t primId = 0;
  bool matte = false;
  bool backFace = false;       ///< the ray hit the face's back (before flipping the normals)
};

/// What TraceScene::surface() may reuse and skip for a run of hits of one thread:
/// the unit world-space face normals of the last still faces (a still mesh in a still
/// instance) it met, each the same for every hit on its face, and whether the
/// caller reads SurfacePoint::position (the shader with lights does; left 0 when not).
struct SurfaceQuery {
  bool position = true;
  /// The unit world-space normals (before any flip) of the last still faces met, by
  /// slot(instance, prim): a ray's layers are on different faces, each its own slot.
  static constexpr size_t kSlots = 64;
  /// A multiplicative hash: faces a row of a regular mesh apart (prims a power of two apart) do not share a slot.
  static size_t slot(uint32_t instance, uint32_t prim) { return (prim * 0x9E3779B1u + instance * 0x85EBCA77u) >> 26; }
  uint32_t instance[kSlots], prim[kSlots];
  glm::vec3 faceNormal[kSlots];
  /// TraceScene::surfaces()' shading normals, four hits to a block, in lanes: the
  /// interpolation weights, the three vertex normals and the normal matrix of each hit in,
  /// the unit shading normal and whether it has one (1) out. Reused (no allocation once warm).
  struct Lanes {
    float w[3][4], n[9][4], m[9][4];
    float out[4][4];
  };
  std::vector<Lanes> lanes;
  std::vector<int32_t> laneOf;  ///< per hit of the run: its lane (block * 4 + lane), -1 when computed alone
  /// The TraceScene whose face normals the slots hold: surfaces() and surface() empty them for another one.
  const void* owner = nullptr;
  SurfaceQuery() { forget(); }
  /// Empties the face normal slots.
  void forget() {
    for (size_t k = 0; k < kSlots; ++k) instance[k] = prim[k] = ~0u;
  }
};

/// One hit of a run for TraceScene::surfaces(): the hit and the index of its ray.
struct SurfaceRef {
  const AccelHit* hit = nullptr;
  uint32_t ray = 0;
};

class TraceScene {
 public:
  /// Prepares (not yet builds) the tracer's view of `scene`, which must outlive
  /// this object. `shutter` = [open, close] in animation seconds; animated
  /// instances get `motionSteps` transforms over it (>= 2), static ones one. A mesh with
  /// Mesh::motionPositions becomes a multi-segment Embree mesh (deformation motion blur).
  /// `cullBackFaces`: camera rays do not see the back faces of single-sided materials
  /// (glTF doubleSided false); shadow rays always see both sides.
  TraceScene(const Scene& scene, glm::vec2 shutter, int threads = 0, int motionSteps = 9, bool cullBackFaces = true);
  ~TraceScene();
  TraceScene(const TraceScene&) = delete;
  TraceScene& operator=(const TraceScene&) = delete;

  /// Adds an object-space mesh (triangles, quads, or polygons split into fans);
  /// returns its index for addInstance(). The mesh is copied. Throws
  /// deepref::Error naming the mesh for bad indices, sizes or non-finite data.
  int addMesh(const Mesh& mesh);
  /// Places mesh `meshIndex` like `instance` (its node's world transform, object id, matte flag).
  void addInstance(int meshIndex, const Instance& instance);
  /// Adds every scene instance with its scene mesh; meshes listed in `skipMeshes`
  /// (e.g. subdivided ones the caller dices itself) are left out.
  void addSceneInstances(const std::vector<bool>& skipMeshes = {});
  /// Builds the BVHs. Call once before tracing.
  void commit();

  const Accel& accel() const { return *accel_; }
  const Scene& scene() const { return scene_; }
  /// Classifier for primary rays: OPAQUE stops, MASK below cutoff is ignored, BLEND is transparent.
  const HitClassifier& classifier() const;
  /// Coverage alpha of a hit's material (factor * texture * vertex colour; MASK gives 0 or 1).
  float hitAlpha(const AccelHit& hit) const;
  /// Alpha mode of the material at a hit.
  Material::AlphaMode alphaMode(const AccelHit& hit) const;
  /// The full surface description of `hit` on `ray`. Thread safe.
  SurfacePoint surface(const AccelRay& ray, const AccelHit& hit) const;
  /// surface() reusing and skipping what `query` allows; the same bits in every field the
  /// query keeps. Thread safe with one query per thread.
  SurfacePoint surface(const AccelRay& ray, const AccelHit& hit, SurfaceQuery& query) const;
  /// out[k] = surface(rays[refs[k].ray], *refs[k].hit, query) for k < n, bit for bit, the
  /// faces of still instances together: their shading normals four at a time (SSE lanes,
  /// the same operations in the same order on the same values). Thread safe with one query per thread.
  void surfaces(const AccelRay* rays, const SurfaceRef* refs, size_t n, SurfaceQuery& query, SurfacePoint* out) const;
  /// Total primitives given to Embree: faces, spheres and curve segments.
  size_t faceCount() const;

  // Shading at vertices (renderer/vertex_shading.h): REYES-style shading of diced meshes.
  /// Marks mesh `meshIndex` (from addMesh) as shaded at its vertices; it must have normals.
  void markVertexShaded(int meshIndex);
  /// Instances added so far (Embree instance ids 0..n-1).
  size_t instanceCount() const;
  /// Vertices of instance `instance`'s mesh if it is marked vertex-shaded, else 0.
  size_t vertexShadedCount(uint32_t instance) const;
  /// Transform time steps of `instance` over the shutter (1: still; motionSteps() when animated).
  int transformSteps(uint32_t instance) const;
  /// The transform time steps of an animated instance (>= 2).
  int motionSteps() const { return motionSteps_; }
  /// The surface at vertex `vertex` of `instance` at the shutter time of `eyeRay` (in [0, 1]),
  /// normals facing `eyeRay` (a ray from the eye towards the vertex; only its direction and
  /// time are used). Thread safe.
  SurfacePoint vertexSurface(uint32_t instance, uint32_t vertex, const AccelRay& eyeRay) const;
  /// Stores the shaded colours of a vertex-shaded instance: `steps` sets of one colour per
  /// vertex, set s shaded at shutter fraction s / (steps - 1) (one set: at shutter open).
  void setVertexShades(uint32_t instance, std::vector<glm::vec3> shades, int steps = 1);
  /// If `hit` is on an instance with vertex shades, its colour interpolated over the
  /// micropolygon with Embree's u, v (as surface() interpolates) and between the two shaded
  /// time steps around shutter fraction `time`, and true; else false.
  bool shadeFromVertices(const AccelHit& hit, float time, glm::vec3& colour) const;
  /// Whether some instance has vertex shades (else shadeFromVertices() is always false).
  bool hasVertexShades() const { return vertexShades_; }

 private:
  struct MeshRecord;
  struct InstanceRecord;
  struct Classifier;
  // Inline, defined and used in trace_scene.cpp only: -fPIC keeps GCC from inlining
  // functions that could be interposed, which the inline ones cannot.
  inline const Material& materialOf(const MeshRecord& mesh) const;
  inline void interpolate(const MeshRecord& mesh, const AccelHit& hit, uint32_t idx[4], float w[4], int& n) const;
  void addAccelMesh(MeshRecord& record);
  void addPointsOrCurves(MeshRecord& record);
  void buildStrands(MeshRecord& record, std::vector<uint32_t>& layout, std::vector<float>& scale) const;
  void addAccelPoints(MeshRecord& record, const std::vector<uint32_t>& layout, const std::vector<float>& scale);
  inline float alphaOf(const MeshRecord& mesh, const Material& material, const AccelHit& hit) const;
  glm::vec3 newFaceNormal(const AccelRay& ray, const AccelHit& hit, const MeshRecord& rec, const glm::mat3& nm,
                          SurfaceQuery* query) const;
  inline glm::vec3 faceNormal(const AccelRay& ray, const AccelHit& hit, const MeshRecord& rec, const glm::mat3& nm,
                              SurfaceQuery* query) const;
  struct FaceRun;
  inline bool startFace(const AccelHit& hit, FaceRun& run, float w[3], float time) const;
  inline void faceLane(const AccelRay& ray, const AccelHit& hit, const FaceRun& run, const float w[3],
                       SurfaceQuery& query, SurfaceQuery::Lanes& lanes, int lane, SurfacePoint& sp) const;
  inline SurfacePoint faceSurface(const AccelRay& ray, const AccelHit& hit, const InstanceRecord& inst,
                                  const MeshRecord& rec, const glm::mat4& xf, const glm::mat3& nm, SurfaceQuery* query) const;
  inline SurfacePoint pointSurface(const AccelRay& ray, const AccelHit& hit, const InstanceRecord& inst,
                            const MeshRecord& rec, const glm::mat3& normalMatrix) const;
  inline glm::vec4 baseColor(const MeshRecord& mesh, const uint32_t idx[4], const float w[4], int n) const;
  inline void fillMaterial(const MeshRecord& mesh, const uint32_t idx[4], const float w[4], int n, SurfacePoint& sp) const;

  const Scene& scene_;
  glm::vec2 shutter_;
  int motionSteps_;
  bool cullBackFaces_;
  std::unique_ptr<Accel> accel_;
  std::vector<std::unique_ptr<MeshRecord>> meshes_;
  std::vector<InstanceRecord> instances_;
  std::unique_ptr<Classifier> classifier_;
  Material defaultMaterial_;
  bool vertexShades_ = false;
};

/// Bilinear (or nearest) lookup of `texture` at glTF UV (u, v) ((0,0) = top-left
/// of the image) with its wrap modes; linear RGBA. Thread safe.
glm::vec4 sampleTexture(const Texture& texture, glm::vec2 uv);

}  // namespace deepref::renderer
