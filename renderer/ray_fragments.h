// Everything one primary ray sees, as fragments (deep/fragment.h), front to
// back: each surface hit (OPAQUE stops the ray, BLEND lets it continue with
// alpha = base colour alpha, MASK cuts out below its cutoff), and the
// volumes it crosses (homogeneous, or VDB grids marched: renderer/volume_march.h),
// as pieces over [z, zBack] whose alpha 1 - exp(-density * length) stays below
// 0.5. Volume pieces are split at every
// surface hit and at every volume boundary, so surfaces interleave with them
// by depth and overlapping volumes give coincident pieces. Depth is camera
// depth (distance along the view axis), not ray t. Fragment colours are
// premultiplied by their alpha. Tracing stops after `maxLayers` surface hits or
// once the ray's transmittance falls below kMinTransmittance (what lies behind
// cannot change the pixel by more than that).
#pragma once

#include <cstdint>
#include <vector>

#include "deep/fragment.h"
#include "renderer/camera.h"
#include "renderer/film.h"
#include "renderer/sampler.h"
#include "renderer/shade.h"
#include "renderer/trace_scene.h"
#include "renderer/volume_march.h"

namespace deepref::renderer {

constexpr float kMinTransmittance = 1e-7f;  ///< below this a ray is treated as fully covered
constexpr int kMaxFragmentsPerRay = 4096;   ///< hard cap (fragment hit indices are 16-bit)

struct RayTraceSettings {
  int maxLayers = 64;              ///< surface hits per ray at most
  float maxVolumePieceAlpha = 0.5f;  ///< volume pieces are split below this alpha
};

/// Per-thread counters; summed by the render loop.
struct RayCounters {
  uint64_t primaryRays = 0;
  uint64_t shadowRays = 0;
  uint64_t fragments = 0;
  uint64_t candidates = 0;
};

/// Per-thread scratch space, so that tracing allocates nothing per ray once warm.
struct RayScratch {
  std::vector<AccelHit> hits;
  std::vector<std::vector<AccelHit>> batchHits;  ///< per ray of a batch
  std::vector<uint8_t> batchOpaque;
  std::vector<AccelRay> batchRays;
  std::vector<AccelHit> shadowHits;
  std::vector<float> cuts;
  std::vector<int> active;
  std::vector<float> volumeT0, volumeT1;
  std::vector<VdbRay> vdbRays;               ///< the ray in each VDB volume it crosses
  std::vector<VolumeSegment> segments;       ///< of the span being cut
  std::vector<volume::DensityStep> steps;    ///< of one VDB march
  std::vector<uint32_t> spanStart, spanSegments, spanFill;  ///< segments covering each cut span (CSR)
  SurfaceQuery surface;                      ///< the last face's normal, for TraceScene::surface
  std::vector<SurfaceRef> surfaceRefs;       ///< the run's hits
  std::vector<SurfacePoint> surfacePoints;   ///< their surfaces (TraceScene::surfaces)
  std::vector<uint8_t> stopped;              ///< per ray of the run: its last hit ends it
};

class RayFragmentTracer {
 public:
  /// All references must outlive the tracer. Homogeneous volumes are world
  /// space and static; VDB volumes move with their transforms. `lighting`
  /// (may be null: VDB colour = emission + albedo) lights the VDB volumes.
  RayFragmentTracer(const TraceScene& scene, const Shader& shader, const std::vector<Volume>& volumes,
                    RayTraceSettings settings, const VolumeLighting* lighting = nullptr);

  /// Traces `ray` at shutter time `time` in [0,1] and appends its fragments,
  /// with `cell` and `rayIndex` filled in and hit = 0, 1, ... in depth order.
  /// Returns the number of fragments appended. Thread safe (scratch per thread).
  size_t trace(const CameraRay& ray, float time, int cell, int rayIndex, RayScratch& scratch,
               std::vector<deep::Fragment>& out, RayCounters& counters) const;

  /// The second half of trace(), for rays whose hits were found already (e.g. by
  /// Accel::allHitsBatch over a pixel's rays): `hits` (front to back, modified)
  /// and `opaque` as the accel returned them for `toAccelRay(ray, time)`.
  size_t fragmentsFromHits(const CameraRay& ray, float time, int cell, int rayIndex, std::vector<AccelHit>& hits,
                           bool opaque, RayScratch& scratch, std::vector<deep::Fragment>& out,
                           RayCounters& counters) const;

  /// fragmentsFromHits() of `count` rays at once (camera ray i at samples[i]'s time, cell
  /// and ray index; accelRays[i] = toAccelRay(rays[i], samples[i].time), hits[i] and opaque[i]
  /// what the accel returned for it), their surfaces computed together (TraceScene::surfaces):
  /// the same fragments in the same order. ends[i] = out.size() after ray i's fragments. In a
  /// scene without volumes also composites[i] = compositeRay() of ray i's fragments, made as
  /// they are (one pass), and returns true; with volumes returns false, composites untouched.
  /// Thread safe (scratch per thread).
  bool fragmentsFromHitsBatch(const CameraRay* rays, const AccelRay* accelRays, const SubpixelSample* samples,
                              std::vector<AccelHit>* hits, const uint8_t* opaque, size_t count, RayScratch& scratch,
                              std::vector<deep::Fragment>& out, size_t* ends, RayComposite* composites,
                              RayCounters& counters) const;

 private:
  /// One ray's fragments from its hits (cut to maxLayers; `stopped`: the last one ends the
  /// ray) and their surfaces, volumes between them.
  size_t emitRay(const CameraRay& cray, const AccelRay& ray, int cell, int rayIndex, const std::vector<AccelHit>& hits,
                 bool stopped, const SurfacePoint* points, RayScratch& scratch, std::vector<deep::Fragment>& out,
                 RayCounters& counters) const;
  inline RayComposite surfaceFragments(float depthPerT, const AccelRay& ray, int cell, int rayIndex,
                                       const AccelHit* hits, size_t count, const SurfacePoint* points,
                                       RayScratch& scratch, std::vector<deep::Fragment>& out,
                                       RayCounters& counters) const;

  const TraceScene& scene_;
  const Shader& shader_;
  const std::vector<Volume>& volumes_;
  RayTraceSettings settings_;
  float maxOpticalDepth_ = 0.0f;  ///< of a volume piece of alpha maxVolumePieceAlpha, once (not per ray)
  const VolumeLighting* lighting_;
};

/// The accel's view of a camera ray at shutter time `time`.
AccelRay toAccelRay(const CameraRay& ray, float time);

/// Where a ray (origin + t*direction) is inside `volume`: writes [t0, t1] and
/// returns true when the intersection is non-empty. Pure.
bool intersectVolume(const Volume& volume, const glm::vec3& origin, const glm::vec3& direction, float& t0, float& t1);

}  // namespace deepref::renderer
