#include "renderer/accel/accel.h"

#include <embree3/rtcore.h>
#include <emmintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "common/error.h"

namespace deepref::renderer {

namespace {

const char* errorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "unrecognised error";
}

// The context Embree hands back to the filter callback: RTCIntersectContext
// must come first so the callback can cast its argument back.
struct QueryContext {
  RTCIntersectContext base;
  bool cull = true;                            // back faces of culling meshes are no hits
  const HitClassifier* classifier = nullptr;  // null: accept every candidate
  std::vector<AccelHit>* hits = nullptr;       // one ray's list, or (batches) one list per ray id
  uint64_t candidates = 0;
  bool flat = false;  // the query traces the only instance's mesh itself (Accel::Impl::traced): instance 0
};

// What the filter knows of a mesh (Embree's geometry user data).
struct GeometryInfo {
  bool opaque = false;     // hits are accepted as they are (only culling runs)
  bool cull = false;       // single-sided
  bool frontOnly = false;  // spheres and curves: exit hits are never hits, whatever the ray
  /// Always-opaque single-sided faces: no geometry filter. A culling query traces them
  /// unculled and checks the closest hit's side afterwards; a chunk of rays whose hit may
  /// be a back face is traced again with cullFilter as the context filter, so the result
  /// is the culled traversal's (see Accel::Impl::cullChunks).
  bool lazyCull = false;
};

// A back face: the ray runs along the face's counter-clockwise normal. Embree's Ng is
// (v1 - v0) x (v2 - v0) for a triangle; the filter sees the ray and Ng in the same
// (instance) space, and the sign of their dot product does not depend on the space.
bool backFacing(const RTCFilterFunctionNArguments* args, unsigned n, unsigned i) {
  const float d = RTCRayN_dir_x(args->ray, n, i) * RTCHitN_Ng_x(args->hit, n, i) +
                  RTCRayN_dir_y(args->ray, n, i) * RTCHitN_Ng_y(args->hit, n, i) +
                  RTCRayN_dir_z(args->ray, n, i) * RTCHitN_Ng_z(args->hit, n, i);
  return d > 0.0f;
}

/// Bit k set when lane `first + k` of a filter call is one Embree asks about (valid == -1),
/// for the up to 32 lanes from `first`: four lanes a compare (SSE2, every x86-64 has it), so
/// that a call of 16 lanes with one candidate (Embree's stream kernels) is not 16 tests.
inline uint32_t askedLanes(const int* valid, unsigned first, unsigned n) {
  const unsigned end = std::min(n, first + 32);
  uint32_t bits = 0;
  unsigned i = first;
  for (; i + 4 <= end; i += 4) {
    const __m128i lanes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(valid + i));
    const int mask = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(lanes, _mm_set1_epi32(-1))));
    bits |= static_cast<uint32_t>(mask) << (i - first);
  }
  for (; i < end; ++i) bits |= static_cast<uint32_t>(valid[i] == -1) << (i - first);
  return bits;
}

// intersectFilter()'s decision for lane i: culled, ignored, recorded and seen through, or
// recorded and kept (the ray stops there).
inline void filterLane(const RTCFilterFunctionNArguments* args, QueryContext* ctx, const GeometryInfo* info, bool cull,
                       unsigned n, unsigned i) {
  if (cull && backFacing(args, n, i)) {
    args->valid[i] = 0;  // not there: traversal goes on behind it
    return;
  }
  if (ctx->classifier == nullptr || (info != nullptr && info->opaque)) return;
  std::vector<AccelHit>& list = ctx->hits[RTCRayN_id(args->ray, n, i)];
  AccelHit hit;
  hit.t = RTCRayN_tfar(args->ray, n, i);  // Embree sets tfar to the candidate's distance
  hit.instance = ctx->flat ? 0u : RTCHitN_instID(args->hit, n, i, 0);
  hit.prim = RTCHitN_primID(args->hit, n, i);
  hit.u = RTCHitN_u(args->hit, n, i);
  hit.v = RTCHitN_v(args->hit, n, i);
  hit.ng = glm::vec3(RTCHitN_Ng_x(args->hit, n, i), RTCHitN_Ng_y(args->hit, n, i), RTCHitN_Ng_z(args->hit, n, i));
  ++ctx->candidates;
  const HitKind kind = ctx->classifier->classify(hit);
  if (kind == HitKind::kIgnore) {
    args->valid[i] = 0;
    return;
  }
  list.push_back(hit);
  if (kind == HitKind::kTransparent) args->valid[i] = 0;  // reject: traversal goes on behind it
}

// Each asked lane in increasing order, as a loop over every lane would take them (a lane's
// decision writes only its own valid flag).
void intersectFilter(const RTCFilterFunctionNArguments* args) {
  auto* ctx = reinterpret_cast<QueryContext*>(args->context);
  const auto* info = static_cast<const GeometryInfo*>(args->geometryUserPtr);
  const bool cull = info != nullptr && ((ctx->cull && info->cull) || info->frontOnly);
  if (!cull && (ctx->classifier == nullptr || (info != nullptr && info->opaque))) return;
  const unsigned n = args->N;
  for (unsigned first = 0; first < n; first += 32)
    for (uint32_t bits = askedLanes(args->valid, first, n); bits != 0; bits &= bits - 1)
      filterLane(args, ctx, info, cull, n, first + static_cast<unsigned>(__builtin_ctz(bits)));
}

/// The context filter of a culling retrace: the back faces of lazy-cull meshes are
/// not there (what intersectFilter does for the other single-sided meshes).
void cullFilter(const RTCFilterFunctionNArguments* args) {
  const auto* info = static_cast<const GeometryInfo*>(args->geometryUserPtr);
  if (info == nullptr || !info->lazyCull) return;
  const unsigned n = args->N;
  for (unsigned i = 0; i < n; ++i)
    if (args->valid[i] == -1 && backFacing(args, n, i)) args->valid[i] = 0;
}

/// The order of a hit list, as a type (std::sort inlines its comparisons; through a
/// function pointer it calls one per comparison).
struct HitLess {
  bool operator()(const AccelHit& a, const AccelHit& b) const {
    if (a.t != b.t) return a.t < b.t;
    if (a.instance != b.instance) return a.instance < b.instance;
    return a.prim < b.prim;
  }
};

}  // namespace

struct Accel::Impl {
  RTCDevice device = nullptr;
  RTCScene top = nullptr;
  /// What queries trace: `top`, or for a scene of one still instance placed by the identity
  /// the instance's mesh itself (see commit()), its hits then being instance 0's.
  RTCScene traced = nullptr;
  bool flat = false;
  std::vector<RTCScene> prototypes;
  std::vector<std::string> prototypeNames;  // "mesh 'NAME'", for the errors of its BVH build
  std::vector<size_t> prototypeFaces;
  std::vector<bool> prototypeOpaque;
  std::vector<bool> prototypeLazyCull;
  std::vector<std::unique_ptr<GeometryInfo>> geometryInfo;  // user data of the filter, stable addresses
  std::vector<RTCGeometry> instances;
  std::vector<int> instanceMesh;
  std::vector<uint8_t> instanceOpaque;       // its mesh is always opaque
  bool anyLazyCull = false;                  // some instance's mesh is lazy-cull
  std::vector<uint8_t> instanceLazyCull;     // its mesh is lazy-cull (GeometryInfo::lazyCull)
  std::vector<uint8_t> instanceMoves;        // more than one transform over the shutter
  std::vector<glm::mat3> instanceWorldToLocal;  // still instances: the inverse of the linear part
  std::vector<uint8_t> instanceIdentity;     // still, and its linear part is the identity
  bool committed = false;
  std::mutex errorMutex;
  std::string firstError;

  static void onError(void* user, RTCError code, const char* message) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(self->errorMutex);
    if (self->firstError.empty())
      self->firstError = std::string(errorName(code)) + (message ? std::string(": ") + message : "");
  }
  void check(const std::string& what) {
    std::string message;
    {
      std::lock_guard<std::mutex> lock(errorMutex);
      message.swap(firstError);
    }
    const RTCError code = rtcGetDeviceError(device);
    if (message.empty() && code != RTC_ERROR_NONE) message = errorName(code);
    if (!message.empty()) throw Error("embree: " + what + ": " + message);
  }
  void initContext(QueryContext& ctx) const {
    rtcInitIntersectContext(&ctx.base);
    ctx.flat = flat;
  }
  /// The instance of the hit Embree left in the ray (a hit there is assumed).
  uint32_t instanceOf(const RTCRayHit& rh) const { return flat ? 0u : rh.hit.instID[0]; }
  inline bool mayBeBackFace(const RTCRayHit& rh) const;
  void cullChunks(RTCRayHit* stream, const AccelRay* rays, size_t count, QueryContext& ctx) const;
  void cullChunk(RTCRayHit* stream, const AccelRay* rays, size_t c, size_t count, QueryContext& ctx) const;
  RTCGeometry newMeshGeometry(const AccelMesh& mesh, const std::string& where);
  RTCGeometry newPointGeometry(const AccelMesh& mesh, const std::string& where);

  ~Impl() {
    for (RTCGeometry g : instances) rtcReleaseGeometry(g);
    if (top) rtcReleaseScene(top);
    for (RTCScene s : prototypes) rtcReleaseScene(s);
    if (device) rtcReleaseDevice(device);
  }
};

// The Embree geometry of `mesh`: its index buffer and one vertex buffer per time step.
RTCGeometry Accel::Impl::newMeshGeometry(const AccelMesh& mesh, const std::string& where) {
  const bool quads = mesh.verticesPerFace == 4;
  RTCGeometry geom = rtcNewGeometry(device, quads ? RTC_GEOMETRY_TYPE_QUAD : RTC_GEOMETRY_TYPE_TRIANGLE);
  check("creating the geometry of " + where);
  if (mesh.timeSteps > 1) rtcSetGeometryTimeStepCount(geom, static_cast<unsigned>(mesh.timeSteps));
  for (size_t step = 0; step < mesh.timeSteps; ++step) {
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step),
                                                                 RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                                 std::max<size_t>(mesh.vertexCount, 1)));
    check("allocating the vertices of " + where);
    if (mesh.vertexCount == 0) vertices[0] = vertices[1] = vertices[2] = 0.0f;
    const glm::vec3* p = mesh.positions + step * mesh.vertexCount;
    for (size_t i = 0; i < mesh.vertexCount; ++i) {
      vertices[3 * i + 0] = p[i].x;
      vertices[3 * i + 1] = p[i].y;
      vertices[3 * i + 2] = p[i].z;
    }
  }
  auto* indices = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, quads ? RTC_FORMAT_UINT4 : RTC_FORMAT_UINT3,
      mesh.verticesPerFace * sizeof(uint32_t), mesh.faceCount));
  check("allocating the indices of " + where);
  std::copy(mesh.indices, mesh.indices + mesh.faceCount * static_cast<size_t>(mesh.verticesPerFace), indices);
  return geom;
}

// The Embree geometry of spheres or round linear curves: (x, y, z, radius) per vertex and
// time step, and for curves the segments' first vertices and their neighbour flags.
RTCGeometry Accel::Impl::newPointGeometry(const AccelMesh& mesh, const std::string& where) {
  const bool curves = mesh.shape == AccelShape::kRoundCurves;
  RTCGeometry geom = rtcNewGeometry(device, curves ? RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE : RTC_GEOMETRY_TYPE_SPHERE_POINT);
  check("creating the geometry of " + where);
  if (mesh.timeSteps > 1) rtcSetGeometryTimeStepCount(geom, static_cast<unsigned>(mesh.timeSteps));
  for (size_t step = 0; step < mesh.timeSteps; ++step) {
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step),
                                                                 RTC_FORMAT_FLOAT4, 4 * sizeof(float), mesh.vertexCount));
    check("allocating the vertices of " + where);
    std::copy(&mesh.points[step * mesh.vertexCount].x, &mesh.points[step * mesh.vertexCount].x + 4 * mesh.vertexCount,
              vertices);
  }
  if (!curves) return geom;
  auto* indices = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT,
                                                                 sizeof(uint32_t), mesh.faceCount));
  check("allocating the segments of " + where);
  std::copy(mesh.indices, mesh.indices + mesh.faceCount, indices);
  auto* flags = static_cast<uint8_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_FLAGS, 0, RTC_FORMAT_UCHAR,
                                                              sizeof(uint8_t), mesh.faceCount));
  check("allocating the segment flags of " + where);
  for (size_t i = 0; i < mesh.faceCount; ++i) {
    const uint8_t f = mesh.curveFlags != nullptr ? mesh.curveFlags[i] : 0;
    flags[i] = static_cast<uint8_t>(((f & kCurveJoinsPrevious) ? RTC_CURVE_FLAG_NEIGHBOR_LEFT : 0) |
                                    ((f & kCurveJoinsNext) ? RTC_CURVE_FLAG_NEIGHBOR_RIGHT : 0));
  }
  return geom;
}

Accel::Accel(int threads) : impl_(std::make_unique<Impl>()) {
  const std::string config = threads > 0 ? "threads=" + std::to_string(threads) : std::string();
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl_->device) throw Error(std::string("embree: cannot create a device: ") + errorName(rtcGetDeviceError(nullptr)));
  rtcSetDeviceErrorFunction(impl_->device, &Impl::onError, impl_.get());
  impl_->top = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->top, RTC_SCENE_FLAG_ROBUST);
  impl_->check("creating the scene");
}

Accel::~Accel() = default;

namespace {

std::string stepText(size_t i, size_t vertexCount, size_t timeSteps) {
  return timeSteps > 1 ? " at time step " + std::to_string(i / std::max<size_t>(vertexCount, 1)) : std::string();
}

/// Spheres and curves: every centre finite, every radius finite and >= 0, every segment's
/// two vertices in range.
void checkPoints(const AccelMesh& mesh, const std::string& where) {
  if (mesh.points == nullptr || mesh.vertexCount == 0) throw Error(where + ": no points");
  const size_t count = mesh.vertexCount * mesh.timeSteps;
  for (size_t i = 0; i < count; ++i) {
    const glm::vec4& p = mesh.points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.w) || p.w < 0.0f)
      throw Error(where + ": vertex " + std::to_string(i % mesh.vertexCount) + stepText(i, mesh.vertexCount, mesh.timeSteps) +
                  " has centre (" + std::to_string(p.x) + ", " + std::to_string(p.y) + ", " + std::to_string(p.z) +
                  ") and radius " + std::to_string(p.w) + " (finite, radius >= 0 expected)");
  }
  if (mesh.shape == AccelShape::kSpheres) {
    if (mesh.faceCount != mesh.vertexCount) throw Error(where + ": one sphere per vertex expected");
    return;
  }
  for (size_t i = 0; i < mesh.faceCount; ++i)
    if (mesh.indices[i] >= mesh.vertexCount - 1)
      throw Error(where + ": segment " + std::to_string(i) + " starts at vertex " + std::to_string(mesh.indices[i]) +
                  ", leaving no vertex after it (" + std::to_string(mesh.vertexCount) + " vertices)");
}

/// Triangles and quads: face size, finite positions, indices in range.
void checkFaces(const AccelMesh& mesh, const std::string& where) {
  if (mesh.verticesPerFace != 3 && mesh.verticesPerFace != 4)
    throw Error(where + ": " + std::to_string(mesh.verticesPerFace) + " vertices per face (3 or 4 expected)");
  const size_t positionCount = mesh.vertexCount * mesh.timeSteps;
  for (size_t i = 0; i < positionCount; ++i) {
    const glm::vec3& p = mesh.positions[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw Error(where + ": vertex " + std::to_string(i % std::max<size_t>(mesh.vertexCount, 1)) +
                  stepText(i, mesh.vertexCount, mesh.timeSteps) + " is not finite (" + std::to_string(p.x) + ", " +
                  std::to_string(p.y) + ", " + std::to_string(p.z) + ")");
  }
  const size_t indexCount = mesh.faceCount * static_cast<size_t>(mesh.verticesPerFace);
  for (size_t i = 0; i < indexCount; ++i)
    if (mesh.indices[i] >= mesh.vertexCount)
      throw Error(where + ": index " + std::to_string(i) + " = " + std::to_string(mesh.indices[i]) +
                  " is out of range (" + std::to_string(mesh.vertexCount) + " vertices)");
}

}  // namespace

int Accel::addMesh(const AccelMesh& mesh) {
  const std::string where = "mesh '" + mesh.name + "'";
  if (impl_->committed) throw Error("accel: " + where + " added after commit()");
  if (mesh.vertexCount > 0xFFFFFFFFull || mesh.faceCount > 0x7FFFFFFFull)
    throw Error(where + ": too many vertices or faces for Embree");
  if (mesh.timeSteps < 1 || mesh.timeSteps > 129)
    throw Error(where + ": " + std::to_string(mesh.timeSteps) + " time steps (1..129 expected)");
  const bool faces = mesh.shape == AccelShape::kFaces;
  if (faces) checkFaces(mesh, where);
  else checkPoints(mesh, where);
  RTCGeometry geom = faces ? impl_->newMeshGeometry(mesh, where) : impl_->newPointGeometry(mesh, where);
  auto info = std::make_unique<GeometryInfo>();
  info->opaque = mesh.alwaysOpaque;
  info->cull = mesh.cullBackFaces;
  info->frontOnly = !faces;
  info->lazyCull = faces && mesh.alwaysOpaque && mesh.cullBackFaces;
  const bool lazyCull = info->lazyCull;
  rtcSetGeometryUserData(geom, info.get());
  impl_->geometryInfo.push_back(std::move(info));
  if (!mesh.alwaysOpaque || !faces) {
    rtcSetGeometryIntersectFilterFunction(geom, &intersectFilter);
    rtcSetGeometryOccludedFilterFunction(geom, &intersectFilter);  // the same decisions for blocked()
  }
  rtcCommitGeometry(geom);
  RTCScene scene = rtcNewScene(impl_->device);
  rtcAttachGeometryByID(scene, geom, 0);
  rtcReleaseGeometry(geom);  // the scene holds it now; its BVH is built by commit()
  impl_->prototypes.push_back(scene);
  impl_->prototypeNames.push_back(where);
  impl_->prototypeFaces.push_back(mesh.faceCount);
  impl_->prototypeOpaque.push_back(mesh.alwaysOpaque);
  impl_->prototypeLazyCull.push_back(lazyCull);
  impl_->check("adding " + where);
  return static_cast<int>(impl_->prototypes.size() - 1);
}

uint32_t Accel::addInstance(int mesh, const std::vector<glm::mat4>& transforms) {
  if (impl_->committed) throw Error("accel: instance added after commit()");
  if (mesh < 0 || static_cast<size_t>(mesh) >= impl_->prototypes.size())
    throw Error("accel: instance of unknown mesh " + std::to_string(mesh));
  if (transforms.empty()) throw Error("accel: instance without a transform");
  for (size_t s = 0; s < transforms.size(); ++s)
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(transforms[s][c][r]))
          throw Error("accel: instance transform " + std::to_string(s) + " of mesh " + std::to_string(mesh) +
                      " is not finite");
  RTCGeometry inst = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(inst, impl_->prototypes[static_cast<size_t>(mesh)]);
  rtcSetGeometryTimeStepCount(inst, static_cast<unsigned>(transforms.size()));
  for (size_t s = 0; s < transforms.size(); ++s)
    rtcSetGeometryTransform(inst, static_cast<unsigned>(s), RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &transforms[s][0][0]);
  rtcCommitGeometry(inst);
  const auto id = static_cast<uint32_t>(impl_->instances.size());
  rtcAttachGeometryByID(impl_->top, inst, id);
  impl_->instances.push_back(inst);  // keeps our reference for instanceTransform()
  impl_->instanceMesh.push_back(mesh);
  impl_->instanceOpaque.push_back(impl_->prototypeOpaque[static_cast<size_t>(mesh)] ? 1 : 0);
  impl_->instanceLazyCull.push_back(impl_->prototypeLazyCull[static_cast<size_t>(mesh)] ? 1 : 0);
  impl_->anyLazyCull = impl_->anyLazyCull || impl_->instanceLazyCull.back() != 0;
  impl_->instanceMoves.push_back(transforms.size() > 1 ? 1 : 0);
  impl_->instanceWorldToLocal.push_back(glm::inverse(glm::mat3(transforms.front())));
  impl_->instanceIdentity.push_back(transforms.size() == 1 && glm::mat3(transforms.front()) == glm::mat3(1.0f) ? 1 : 0);
  impl_->check("adding instance " + std::to_string(id));
  return id;
}

// A scene of one still instance whose transform is the identity is traced without the
// instance level: Embree's transform of a ray into the instance's space by the identity
// gives the same ray (up to the sign of a zero component), the mesh's BVH is the same one
// the instance holds, so every hit is the same, at about 70% of the time (docs/renderer.md
// "Branch speed6a"). The top-level BVH is built all the same (instanceTransform() reads it).
// Every prototype's BVH, then the top level's. A culling retrace (cullChunk) sets cullFilter
// as the context filter, and Embree (built with its assertions, as Debian's is) aborts when
// that traversal runs a filter in a scene without RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION: a
// lazy-cull mesh's own scene, and any other mesh's the retrace enters (one with a geometry
// filter, or an always-opaque double-sided one). So when some instance is lazy-cull every
// prototype has the flag (it keeps the filter-capable kernels, as a geometry filter does);
// otherwise no query sets a context filter and none needs it.
void Accel::commit() {
  if (impl_->committed) throw Error("accel: commit() called twice");
  const RTCSceneFlags flags = impl_->anyLazyCull
                                  ? RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION
                                  : RTC_SCENE_FLAG_ROBUST;
  for (size_t p = 0; p < impl_->prototypes.size(); ++p) {
    rtcSetSceneFlags(impl_->prototypes[p], flags);
    rtcCommitScene(impl_->prototypes[p]);
    impl_->check("building the BVH of " + impl_->prototypeNames[p]);
  }
  rtcCommitScene(impl_->top);
  impl_->committed = true;
  impl_->check("building the top-level BVH");
  impl_->traced = impl_->top;
  impl_->flat = false;
  if (impl_->instances.size() == 1 && !impl_->instanceMoves[0]) {
    glm::mat4 m(0.0f);
    rtcGetGeometryTransform(impl_->instances[0], 0.0f, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &m[0][0]);
    if (m == glm::mat4(1.0f)) {
      impl_->traced = impl_->prototypes[static_cast<size_t>(impl_->instanceMesh[0])];
      impl_->flat = true;
    }
  }
}

size_t Accel::instanceCount() const { return impl_->instances.size(); }

size_t Accel::faceCount(int mesh) const { return impl_->prototypeFaces.at(static_cast<size_t>(mesh)); }

glm::mat4 Accel::instanceTransform(uint32_t instance, float time) const {
  glm::mat4 m(1.0f);
  rtcGetGeometryTransform(impl_->instances.at(instance), time, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &m[0][0]);
  return m;
}

namespace {

/// Embree's own ray check (all(valid, ray.valid()) in its intersectors, an
/// assertion): every origin and direction component within FLT_LARGE (1.844e18),
/// tnear and tfar not NaN. Branch-free, for a stream's combined flag.
inline bool rayAccepted(const AccelRay& in) {
  const float large = 1.844e18f;
  return (in.tnear >= 0.0f) & !std::isnan(in.tfar) &  // tnear: not NaN either
         (std::fabs(in.origin.x) <= large) & (std::fabs(in.origin.y) <= large) & (std::fabs(in.origin.z) <= large) &
         (std::fabs(in.direction.x) <= large) & (std::fabs(in.direction.y) <= large) &
         (std::fabs(in.direction.z) <= large);
}

/// A ray failing rayAccepted() is refused here, before Embree sees it.
[[noreturn]] __attribute__((noinline, cold)) void refuseRay(const AccelRay& in) {
  throw Error("render: a ray is not finite or lies beyond 1.8e18 (origin " + std::to_string(in.origin.x) + ", " +
              std::to_string(in.origin.y) + ", " + std::to_string(in.origin.z) +
              "): the scene's transforms or vertices are beyond the world-size limit");
}

inline void checkRay(const AccelRay& in) {
  if (!rayAccepted(in)) refuseRay(in);
}

/// The hit Embree left in the ray itself (the closest accepted one), written into `h`
/// (in place in a hit list: no copy of a hit built aside).
void rayHit(const RTCRayHit& rh, uint32_t instance, AccelHit& h) {
  h.t = rh.ray.tfar;
  h.instance = instance;
  h.prim = rh.hit.primID;
  h.u = rh.hit.u;
  h.v = rh.hit.v;
  h.ng = glm::vec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
}

/// `in` as Embree's ray record, no hit yet (ray id 0); `in` already checked.
inline void fillCheckedRay(const AccelRay& in, RTCRayHit& rh) {
  rh.ray.org_x = in.origin.x;
  rh.ray.org_y = in.origin.y;
  rh.ray.org_z = in.origin.z;
  rh.ray.dir_x = in.direction.x;
  rh.ray.dir_y = in.direction.y;
  rh.ray.dir_z = in.direction.z;
  rh.ray.tnear = in.tnear;
  rh.ray.tfar = in.tfar;
  rh.ray.time = in.time;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

void fillRay(const AccelRay& in, RTCRayHit& rh) {
  checkRay(in);
  fillCheckedRay(in, rh);
}

/// Rays Embree traces together in a coherent stream (its MAX_INTERNAL_STREAM_SIZE): a
/// stream is traced chunk by chunk from its start, each chunk on its own.
constexpr size_t kEmbreeChunk = 64;

}  // namespace

// Whether the closest hit of a culling query may be a back face of a lazy-cull mesh: the
// side test of backFacing() on the ray in the instance's space, with a margin (1e-4 of
// |d| |Ng|) far wider than the round-off between this transform and Embree's, so that
// every hit the filter would have culled is caught (and some grazing front faces).
inline bool Accel::Impl::mayBeBackFace(const RTCRayHit& rh) const {
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  const size_t inst = instanceOf(rh);
  if (!instanceLazyCull[inst]) return false;
  const glm::vec3 world(rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z);
  glm::vec3 local;
  if (instanceMoves[inst]) {
    glm::mat4 m(1.0f);
    rtcGetGeometryTransform(instances[inst], rh.ray.time, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &m[0][0]);
    local = glm::inverse(glm::mat3(m)) * world;
  } else if (instanceIdentity[inst]) {
    local = world;  // what the identity matrix gives, up to the sign of a zero
  } else {
    local = instanceWorldToLocal[inst] * world;
  }
  const glm::vec3 ng(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  const float d = glm::dot(local, ng);  // d < -1e-4 |local| |ng|, without the square roots:
  return !(d < 0.0f && d * d > 1e-8f * glm::dot(local, local) * glm::dot(ng, ng));
}

// The culled result for every chunk of the stream (kEmbreeChunk rays from its start, as
// Embree traces them) holding a ray whose unculled closest hit may be a back face: the
// chunk again, exactly as it was traced with culling by a geometry filter (same rays, same
// chunk, the same filter-capable kernels), cullFilter as the context filter. Elsewhere
// the unculled closest hit is a front face, and then it is the culled traversal's hit.
void Accel::Impl::cullChunks(RTCRayHit* stream, const AccelRay* rays, size_t count, QueryContext& ctx) const {
  if (!anyLazyCull) return;
  for (size_t c = 0; c < count; c += kEmbreeChunk) cullChunk(stream, rays, c, count, ctx);
}

// cullChunks() for the chunk starting at ray c of the stream of `count` rays.
void Accel::Impl::cullChunk(RTCRayHit* stream, const AccelRay* rays, size_t c, size_t count, QueryContext& ctx) const {
  const size_t n = std::min(kEmbreeChunk, count - c);
  bool again = false;
  for (size_t i = c; i < c + n && !again; ++i) again = mayBeBackFace(stream[i]);
  if (!again) return;
  for (size_t i = c; i < c + n; ++i) {
    const unsigned id = stream[i].ray.id;
    fillCheckedRay(rays[i], stream[i]);  // checked when the stream was set up
    stream[i].ray.id = id;
    if (ctx.hits != nullptr) ctx.hits[id].clear();
  }
  ctx.base.filter = &cullFilter;
  if (n == 1 && count == 1)
    rtcIntersect1(traced, &ctx.base, stream + c);
  else
    rtcIntersect1M(traced, &ctx.base, stream + c, static_cast<unsigned>(n), sizeof(RTCRayHit));
  ctx.base.filter = nullptr;
}

bool Accel::closestHit(const AccelRay& ray, AccelHit& hit, AccelCounters* counters) const {
  QueryContext ctx;
  impl_->initContext(ctx);
  ctx.cull = ray.cullBackFaces;
  RTCRayHit rh;
  fillRay(ray, rh);
  rtcIntersect1(impl_->traced, &ctx.base, &rh);
  if (ctx.cull) impl_->cullChunks(&rh, &ray, 1, ctx);
  if (counters) ++counters->queries;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  rayHit(rh, impl_->instanceOf(rh), hit);
  return true;
}

bool Accel::allHits(const AccelRay& ray, const HitClassifier& classifier, std::vector<AccelHit>& hits,
                    AccelCounters* counters) const {
  hits.clear();
  QueryContext ctx;
  impl_->initContext(ctx);
  ctx.classifier = &classifier;
  ctx.cull = ray.cullBackFaces;
  ctx.hits = &hits;
  RTCRayHit rh;
  fillRay(ray, rh);
  rtcIntersect1(impl_->traced, &ctx.base, &rh);
  if (ctx.cull) impl_->cullChunks(&rh, &ray, 1, ctx);
  if (counters) {
    ++counters->queries;
    counters->candidates += ctx.candidates;
  }
  return finishHits(rh, classifier, hits);
}

// One occlusion query (rtcOccluded1, which ends at the first hit it keeps). The filter
// keeps exactly the hits allHits()'s keeps (opaque ones) and records and rejects the same
// transparent ones; with none kept, traversal went everywhere allHits()'s did (its tfar
// never shrank either), so the recorded hits are allHits()'s, and finishHits() gives them
// in allHits()'s order. A culling ray takes allHits() itself: lazy-cull meshes run no
// filter, so only a closest-hit query can test their sides afterwards.
bool Accel::blocked(const AccelRay& ray, const HitClassifier& classifier, std::vector<AccelHit>& hits,
                    AccelCounters* counters) const {
  if (ray.cullBackFaces) return allHits(ray, classifier, hits, counters);
  hits.clear();
  QueryContext ctx;
  impl_->initContext(ctx);
  ctx.classifier = &classifier;
  ctx.cull = false;
  ctx.hits = &hits;
  RTCRayHit rh;
  fillRay(ray, rh);
  rtcOccluded1(impl_->traced, &ctx.base, &rh.ray);
  if (counters) {
    ++counters->queries;
    counters->candidates += ctx.candidates;
  }
  if (rh.ray.tfar == -std::numeric_limits<float>::infinity()) return true;  // Embree's mark of an occluded ray
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;  // no opaque hit: finishHits() sorts and de-duplicates
  return finishHits(rh, classifier, hits);
}

void Accel::allHitsBatch(const AccelRay* rays, size_t count, const HitClassifier& classifier,
                         std::vector<std::vector<AccelHit>>& hits, std::vector<uint8_t>& opaque,
                         AccelCounters* counters) const {
  thread_local std::vector<RTCRayHit> stream;
  stream.resize(count);
  if (hits.size() < count) hits.resize(count);
  opaque.assign(count, 0);
  bool accepted = true;  // every ray checked, one combined flag; the first bad one named
  for (size_t i = 0; i < count; ++i) {
    hits[i].clear();
    accepted &= rayAccepted(rays[i]);
    fillCheckedRay(rays[i], stream[i]);
    stream[i].ray.id = static_cast<unsigned>(i);
  }
  if (!accepted)
    for (size_t i = 0; i < count; ++i) checkRay(rays[i]);
  QueryContext ctx;
  impl_->initContext(ctx);
  ctx.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  ctx.classifier = &classifier;
  ctx.cull = count == 0 || rays[0].cullBackFaces;
  ctx.hits = hits.data();
  if (count > 0)
    rtcIntersect1M(impl_->traced, &ctx.base, stream.data(), static_cast<unsigned>(count), sizeof(RTCRayHit));
  // Chunk by chunk (as Embree traced them): the culled result where a hit may be a back
  // face, then the chunk's hit lists while its rays are still in the cache. A chunk's
  // retrace touches only its own rays and lists, so the order changes nothing.
  const bool cull = ctx.cull && impl_->anyLazyCull;
  for (size_t c = 0; c < count; c += kEmbreeChunk) {
    if (cull) impl_->cullChunk(stream.data(), rays, c, count, ctx);
    const size_t end = std::min(count, c + kEmbreeChunk);
    for (size_t i = c; i < end; ++i) opaque[i] = finishHits(stream[i], classifier, hits[i]) ? 1 : 0;
  }
  if (counters) {
    counters->queries += count;
    counters->candidates += ctx.candidates;
  }
}

inline bool Accel::finishHits(const RTCRayHit& rh, const HitClassifier& classifier, std::vector<AccelHit>& hits) const {
  const bool opaque = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
  // The common cases in short (the general path gives the same): a miss with at most
  // one recorded hit keeps it; a lone hit on an always-opaque mesh (which ran no filter,
  // so its hit is only in the ray) is the result.
  if (!opaque) {
    if (hits.size() <= 1) return false;
  } else if (hits.empty() && impl_->instanceOpaque[impl_->instanceOf(rh)] != 0) {
    rayHit(rh, impl_->instanceOf(rh), hits.emplace_back());
    return true;
  }
  return finishHitsInGeneral(rh, classifier, hits);
}

bool Accel::finishHitsInGeneral(const RTCRayHit& rh, const HitClassifier& classifier,
                                std::vector<AccelHit>& hits) const {
  const bool opaque = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
  // An always-opaque mesh ran no filter, so its hit is only in the ray.
  if (opaque && impl_->instanceOpaque[impl_->instanceOf(rh)] != 0) rayHit(rh, impl_->instanceOf(rh), hits.emplace_back());
  std::sort(hits.begin(), hits.end(), HitLess{});
  // Keep what lies strictly in front of the accepted opaque hit, then that hit
  // (the first of equal ones in (t, instance, prim) order), so the result does
  // not depend on the order in which Embree visited the candidates.
  size_t kept = 0;
  bool placedOpaque = false;
  for (size_t i = 0; i < hits.size() && !placedOpaque; ++i) {
    AccelHit h = hits[i];
    if (opaque && h.t >= rh.ray.tfar) {
      if (h.t > rh.ray.tfar) break;
      const bool alwaysOpaque = impl_->instanceOpaque[h.instance] != 0;
      if (!alwaysOpaque && classifier.classify(h) != HitKind::kOpaque) continue;
      placedOpaque = true;
    }
    // A duplicate: the same instance at nearly the same distance (a face found
    // twice, or a ray through an edge shared by two faces of one mesh).
    bool duplicate = false;
    for (size_t k = kept; k-- > 0;) {
      const float tolerance = 1e-6f * std::max(1.0f, std::fabs(h.t));
      if (h.t - hits[k].t > tolerance) break;
      if (hits[k].instance == h.instance) duplicate = true;
    }
    if (duplicate && !placedOpaque) continue;
    if (duplicate && placedOpaque) {
      // The opaque hit supersedes a transparent twin of itself just in front of it.
      while (kept > 0 && hits[kept - 1].instance == h.instance &&
             h.t - hits[kept - 1].t <= 1e-6f * std::max(1.0f, std::fabs(h.t)))
        --kept;
    }
    hits[kept++] = h;
  }
  hits.resize(kept);
  return opaque && placedOpaque;
}

}  // namespace deepref::renderer
