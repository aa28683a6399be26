// Ray queries against the scene's triangles and quads: the only code in deepref
// that talks to Embree. A device is created with its error callback installed
// before anything else, so every Embree failure becomes a deepref::Error. Each
// mesh gets its own BVH (a prototype); prototypes are placed by instances whose
// transform may move over the shutter (time steps, so Embree does transform
// motion blur). Queries: the closest hit, and every hit along a ray front to
// back, where a caller-supplied classifier decides per candidate hit whether it
// is ignored (a MASK cut-out), seen through (BLEND) or stops the ray (opaque).
// One traversal per query: the classifier runs inside Embree's filter callback.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

struct RTCRayHit;  // Embree's ray-and-hit record (embree3/rtcore_ray.h), used only inside accel.cpp

namespace deepref::renderer {

/// What a prototype is made of.
enum class AccelShape {
  kFaces,        ///< triangles or quads (verticesPerFace), `positions`
  kSpheres,      ///< RTC_GEOMETRY_TYPE_SPHERE_POINT: one sphere per vertex of `points`
  kRoundCurves,  ///< RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE: segments of `points`, `indices`, `curveFlags`
};

/// Curve segment flags (Embree's RTCCurveFlags): the segment joins the one before / after it.
constexpr uint8_t kCurveJoinsPrevious = 1, kCurveJoinsNext = 2;

/// A mesh in its own (object) space, as Embree takes it: triangles or quads, spheres or
/// round linear curves. Spheres and curves have no back faces: the exit hit through one
/// (the ray along its outward normal) is never a hit, for any ray.
struct AccelMesh {
  std::string name;                 ///< for error messages
  AccelShape shape = AccelShape::kFaces;
  /// kSpheres, kRoundCurves: timeSteps * vertexCount centres and radii (x, y, z, radius),
  /// step by step like `positions` (which they use instead). Radii finite and >= 0.
  const glm::vec4* points = nullptr;
  /// kRoundCurves: one per segment (faceCount), RTCCurveFlags-style kCurveJoins* bits.
  const uint8_t* curveFlags = nullptr;
  /// timeSteps * vertexCount positions, step by step: step s is the mesh at shutter
  /// fraction s / (timeSteps - 1) (deformation motion blur; Embree interpolates linearly).
  const glm::vec3* positions = nullptr;
  size_t vertexCount = 0;
  size_t timeSteps = 1;             ///< 1: a still mesh; 2..129: a multi-segment motion-blur mesh
  /// kFaces: verticesPerFace indices per face; kRoundCurves: one per segment, its first
  /// vertex (the segment joins it to the next vertex); kSpheres: unused (sphere i = vertex i).
  const uint32_t* indices = nullptr;
  size_t faceCount = 0;             ///< faces, spheres (= vertexCount) or curve segments
  int verticesPerFace = 3;          ///< 3 (triangles) or 4 (quads)
  /// Every hit on this mesh is opaque: its candidates skip the classifier (no
  /// filter callback, Embree's fastest path) and all-hits queries end on it. With
  /// cullBackFaces as well, culling is lazy (docs/renderer.md "Back faces"): the mesh has
  /// no intersection filter at all; a culling query traces it unculled, tests the side of
  /// each closest hit afterwards, and traces again, with the culling test as Embree's
  /// context filter, only the 64-ray chunks that hold a hit that may be a back face.
  bool alwaysOpaque = false;
  /// Single-sided: a face seen from behind (the ray along its counter-clockwise normal)
  /// is no hit for rays that cull (AccelRay::cullBackFaces), as if it were not there:
  /// rejected in the intersection filter, or, for an alwaysOpaque mesh, by lazy culling
  /// (above), with the same result.
  bool cullBackFaces = false;
};

/// One ray: origin, direction (not necessarily unit), parametric range, time in [0,1] over the shutter.
struct AccelRay {
  glm::vec3 origin{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};
  float tnear = 0.0f;
  float tfar = 1e30f;
  float time = 0.0f;
  /// Back faces of culling meshes (AccelMesh::cullBackFaces) are not hits. Camera rays
  /// cull; shadow rays do not (docs/renderer.md). One batch (allHitsBatch) shares rays[0]'s choice.
  bool cullBackFaces = true;
};

/// One intersection: parametric distance, which instance and face, the face's own coordinates.
struct AccelHit {
  float t = 0.0f;
  uint32_t instance = 0;   ///< index returned by addInstance()
  uint32_t prim = 0;       ///< face index inside the instance's mesh
  float u = 0.0f, v = 0.0f;  ///< Embree barycentrics (triangles), quad parameters, or (curves) u along the segment
  /// Embree's geometric normal (not unit) in the mesh's object space: the surface normal
  /// of a sphere or round curve at the hit, the counter-clockwise face normal of a face.
  glm::vec3 ng{0.0f};
};

/// What a candidate hit means for an all-hits query.
enum class HitKind {
  kIgnore,       ///< not a hit at all (alpha-mask cut-out): the ray passes untouched
  kTransparent,  ///< recorded, and the ray continues behind it
  kOpaque,       ///< recorded, and nothing behind it is seen
};

/// Decides what each candidate hit is. Called from Embree's traversal, possibly
/// several times for the same face; must be thread safe for concurrent queries.
class HitClassifier {
 public:
  virtual ~HitClassifier() = default;
  virtual HitKind classify(const AccelHit& hit) const = 0;
};

/// Counts what queries did (per thread; sum them yourself).
struct AccelCounters {
  uint64_t queries = 0;
  uint64_t candidates = 0;   ///< filter invocations
};

class Accel {
 public:
  /// Creates the Embree device (error callback first). `threads` 0 = Embree's default.
  explicit Accel(int threads = 0);
  ~Accel();
  Accel(const Accel&) = delete;
  Accel& operator=(const Accel&) = delete;

  /// Adds `mesh` (object space) as a prototype, its BVH built by commit(); returns its
  /// prototype index. The data is copied. Throws deepref::Error naming the mesh for non-finite
  /// positions, out-of-range indices or a bad face size.
  int addMesh(const AccelMesh& mesh);
  /// Places prototype `mesh` with object-to-world transforms evenly spaced over
  /// the shutter (one transform = static). Returns the instance index (0, 1, ...).
  uint32_t addInstance(int mesh, const std::vector<glm::mat4>& transformsOverShutter);
  /// Builds every mesh's BVH and the top-level one. Call once, after every addInstance(), before any query.
  void commit();

  size_t instanceCount() const;
  /// The object-to-world transform of `instance` at shutter time `time` in [0,1],
  /// interpolated exactly as Embree does for its traversal.
  glm::mat4 instanceTransform(uint32_t instance, float time) const;
  /// Number of faces of prototype `mesh`.
  size_t faceCount(int mesh) const;

  /// The closest hit in (tnear, tfar) with every candidate accepted. Thread safe after commit().
  bool closestHit(const AccelRay& ray, AccelHit& hit, AccelCounters* counters = nullptr) const;
  /// Every hit in [tnear, tfar) front to back, up to and including the first
  /// opaque one, as `classifier` decides; duplicates (same instance and face at
  /// nearly the same t) removed. Order is deterministic: (t, instance, prim).
  /// Returns true if the ray ended on an opaque hit. Thread safe after commit().
  bool allHits(const AccelRay& ray, const HitClassifier& classifier, std::vector<AccelHit>& hits,
               AccelCounters* counters = nullptr) const;
  /// Whether the ray is stopped by an opaque hit in [tnear, tfar) (as `classifier` decides),
  /// as allHits() returns it, by an occlusion query that ends at the first opaque hit
  /// found (a shadow ray); when it is not, `hits` gets allHits()'s hits (the transparent
  /// ones, front to back). Otherwise `hits` is unspecified. Thread safe after commit().
  bool blocked(const AccelRay& ray, const HitClassifier& classifier, std::vector<AccelHit>& hits,
               AccelCounters* counters = nullptr) const;
  /// allHits() for `count` rays at once, as one Embree ray stream (coherent rays,
  /// e.g. one pixel's, trace much faster together). hits[i] and opaque[i] (1 when
  /// ray i ended on an opaque hit) get ray i's result; the vectors grow as needed.
  /// Same results as allHits() ray by ray. Thread safe after commit().
  void allHitsBatch(const AccelRay* rays, size_t count, const HitClassifier& classifier,
                    std::vector<std::vector<AccelHit>>& hits, std::vector<uint8_t>& opaque,
                    AccelCounters* counters = nullptr) const;

 private:
  struct Impl;
  inline bool finishHits(const ::RTCRayHit& rh, const HitClassifier& classifier, std::vector<AccelHit>& hits) const;
  /// finishHits() beyond its common cases (sort, duplicates, the accepted opaque hit).
  bool finishHitsInGeneral(const ::RTCRayHit& rh, const HitClassifier& classifier, std::vector<AccelHit>& hits) const;
  std::unique_ptr<Impl> impl_;
};

}  // namespace deepref::renderer
