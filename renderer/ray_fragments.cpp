#include "renderer/ray_fragments.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "deep/sample_model.h"

namespace deepref::renderer {

bool intersectVolume(const Volume& volume, const glm::vec3& origin, const glm::vec3& direction, float& t0, float& t1) {
  if (volume.shape == Volume::Shape::kBox) {
    float lo = -std::numeric_limits<float>::infinity(), hi = std::numeric_limits<float>::infinity();
    for (int axis = 0; axis < 3; ++axis) {
      const float o = origin[axis], d = direction[axis];
      const float mn = volume.boxMin[axis], mx = volume.boxMax[axis];
      if (d == 0.0f) {
        if (o < mn || o > mx) return false;
        continue;
      }
      float a = (mn - o) / d, b = (mx - o) / d;
      if (a > b) std::swap(a, b);
      lo = std::max(lo, a);
      hi = std::min(hi, b);
    }
    if (!(hi > lo)) return false;
    t0 = lo;
    t1 = hi;
    return true;
  }
  // Sphere: |o + t d - c|^2 = r^2, roots computed without cancellation.
  const glm::vec3 oc = origin - volume.center;
  const double a = glm::dot(direction, direction);
  const double b = 2.0 * glm::dot(direction, oc);
  const double c = static_cast<double>(glm::dot(oc, oc)) - static_cast<double>(volume.radius) * volume.radius;
  const double disc = b * b - 4.0 * a * c;
  if (!(a > 0.0) || !(disc > 0.0)) return false;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  double r0 = q / a, r1 = q != 0.0 ? c / q : r0;
  if (r0 > r1) std::swap(r0, r1);
  t0 = static_cast<float>(r0);
  t1 = static_cast<float>(r1);
  return t1 > t0;
}

RayFragmentTracer::RayFragmentTracer(const TraceScene& scene, const Shader& shader, const std::vector<Volume>& volumes,
                                     RayTraceSettings settings, const VolumeLighting* lighting)
    : scene_(scene), shader_(shader), volumes_(volumes), settings_(settings), lighting_(lighting) {
  settings_.maxLayers = std::clamp(settings_.maxLayers, 1, kMaxFragmentsPerRay);
  settings_.maxVolumePieceAlpha = std::clamp(settings_.maxVolumePieceAlpha, 0.01f, 0.99f);
  maxOpticalDepth_ = deep::opticalDepth(settings_.maxVolumePieceAlpha);
}

AccelRay toAccelRay(const CameraRay& cray, float time) {
  AccelRay ray;
  ray.origin = cray.origin;
  ray.direction = cray.direction;
  ray.tnear = cray.tnear;
  ray.tfar = cray.tfar;
  ray.time = time;
  return ray;
}

size_t RayFragmentTracer::trace(const CameraRay& cray, float time, int cell, int rayIndex, RayScratch& scratch,
                                std::vector<deep::Fragment>& out, RayCounters& counters) const {
  AccelCounters ac;
  const bool opaque = scene_.accel().allHits(toAccelRay(cray, time), scene_.classifier(), scratch.hits, &ac);
  counters.candidates += ac.candidates;
  return fragmentsFromHits(cray, time, cell, rayIndex, scratch.hits, opaque, scratch, out, counters);
}

namespace {

/// The fragments of one ray being appended to `out`, and its transmittance so far.
struct RayState {
  std::vector<deep::Fragment>& out;
  size_t first;  ///< index in `out` of the ray's first fragment
  int cell, rayIndex;
  float depthPerT;
  float transmittance = 1.0f;
  uint16_t hitIndex = 0;

  /// True once nothing behind can matter or the ray holds kMaxFragmentsPerRay fragments.
  bool full() const {
    return transmittance < kMinTransmittance || out.size() - first >= static_cast<size_t>(kMaxFragmentsPerRay);
  }
  /// Appends a fragment of this ray over [z, zBack] with the next hit index and returns
  /// it to be filled in place (a fragment built aside and then copied in is stored field by
  /// field and read back whole, a store-forwarding stall per fragment).
  deep::Fragment& append(float z, float zBack) {
    deep::Fragment& f = out.emplace_back();
    f.cell = static_cast<uint8_t>(cell);
    f.ray = static_cast<uint8_t>(rayIndex);
    f.hit = hitIndex++;
    f.z = z;
    f.zBack = zBack;
    return f;
  }
};

/// The volumes along the ray, clipped to [ray.tnear, tEnd]: homogeneous ones into
/// scratch.active / volumeT0 / volumeT1, VDB ones into scratch.vdbRays.
void collectVolumes(const std::vector<Volume>& volumes, const AccelRay& ray, float tEnd, RayScratch& scratch) {
  scratch.active.clear();
  scratch.volumeT0.clear();
  scratch.volumeT1.clear();
  scratch.vdbRays.clear();
  for (size_t i = 0; i < volumes.size(); ++i) {
    float t0, t1;
    if (volumes[i].shape == Volume::Shape::kVdb) {
      VdbRay vr;
      if (!(volumes[i].density > 0.0f) || !vdbRay(volumes[i], uint32_t(i), ray.origin, ray.direction, ray.time, vr))
        continue;
      vr.t0 = std::max(vr.t0, ray.tnear);
      vr.t1 = std::min(vr.t1, tEnd);
      if (vr.t1 > vr.t0) scratch.vdbRays.push_back(vr);
      continue;
    }
    if (!(volumes[i].density > 0.0f) || !intersectVolume(volumes[i], ray.origin, ray.direction, t0, t1)) continue;
    t0 = std::max(t0, ray.tnear);
    t1 = std::min(t1, tEnd);
    if (!(t1 > t0)) continue;
    scratch.active.push_back(static_cast<int>(i));
    scratch.volumeT0.push_back(t0);
    scratch.volumeT1.push_back(t1);
  }
}

/// The volumes' fragments of the equal pieces of [s0, s1] (a span covered by
/// the same segments, `covering` of them from `first`, of total extinction
/// sigma), each of optical depth at most maxOpticalDepth.
void emitVolumeSpan(float s0, float s1, double sigma, double dirLength, float maxOpticalDepth,
                    const std::vector<Volume>& volumes, const RayScratch& scratch, size_t first, size_t covering,
                    RayState& st) {
  const double length = static_cast<double>(s1 - s0) * dirLength;
  const double pieces = std::floor(sigma * length / maxOpticalDepth) + 1.0;
  const int count = static_cast<int>(std::min(pieces, 1e6));
  for (int j = 0; j < count && !st.full(); ++j) {
    const float p0 = s0 + (s1 - s0) * static_cast<float>(j) / static_cast<float>(count);
    const float p1 = j + 1 == count ? s1 : s0 + (s1 - s0) * static_cast<float>(j + 1) / static_cast<float>(count);
    const float z0 = p0 * st.depthPerT, z1 = p1 * st.depthPerT;
    if (!(z1 > z0)) continue;
    const double pieceLength = static_cast<double>(p1 - p0) * dirLength;
    for (size_t k = first; k < first + covering; ++k) {
      const VolumeSegment& seg = scratch.segments[scratch.spanSegments[k]];
      const Volume& v = volumes[seg.volume];
      const float alpha = static_cast<float>(deep::alphaOfOpticalDepth(seg.sigma * pieceLength));
      if (!(alpha > 0.0f)) continue;
      deep::Fragment& f = st.append(z0, z1);
      f.a = alpha;
      if (!v.matte) {
        f.r = seg.color.r * alpha;
        f.g = seg.color.g * alpha;
        f.b = seg.color.b * alpha;
      }
      f.objectId = v.objectId;
      f.flags = deep::SampleFlags(v.matte ? deep::SampleFlags::kMatte : 0u);
    }
    st.transmittance *= static_cast<float>(deep::transmissionOfOpticalDepth(sigma * pieceLength));
  }
}

/// The segments of every volume over [a, b], in volume order (homogeneous, then VDB), and the cuts between them.
void volumeSegmentsOver(float a, float b, double dirLength, float maxOpticalDepth, const std::vector<Volume>& volumes,
                        const VolumeLighting* lighting, RayScratch& scratch) {
  scratch.segments.clear();
  for (size_t k = 0; k < scratch.active.size(); ++k) {
    const float t0 = std::max(a, scratch.volumeT0[k]), t1 = std::min(b, scratch.volumeT1[k]);
    if (!(t1 > t0)) continue;
    const Volume& v = volumes[static_cast<size_t>(scratch.active[k])];
    scratch.segments.push_back({t0, t1, double(v.density), v.color, uint32_t(scratch.active[k])});
  }
  for (const VdbRay& vr : scratch.vdbRays)
    vdbSegments(volumes[vr.volume], vr, lighting, a, b, dirLength, maxOpticalDepth, scratch.steps, scratch.segments);
  std::vector<float>& cuts = scratch.cuts;
  cuts.assign({a, b});
  for (const VolumeSegment& seg : scratch.segments) {
    if (seg.t0 > a && seg.t0 < b) cuts.push_back(seg.t0);
    if (seg.t1 > a && seg.t1 < b) cuts.push_back(seg.t1);
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
}

/// For each span between cuts, the segments covering it (in segment order), as CSR in spanStart / spanSegments.
void coverSpans(RayScratch& scratch) {
  const std::vector<float>& cuts = scratch.cuts;
  const size_t spans = cuts.size() - 1;
  scratch.spanStart.assign(spans + 1, 0);
  auto range = [&](const VolumeSegment& seg, size_t& lo, size_t& hi) {
    lo = size_t(std::lower_bound(cuts.begin(), cuts.end(), seg.t0) - cuts.begin());
    hi = size_t(std::lower_bound(cuts.begin(), cuts.end(), seg.t1) - cuts.begin());
  };
  for (const VolumeSegment& seg : scratch.segments) {
    size_t lo, hi;
    range(seg, lo, hi);
    for (size_t c = lo; c < hi && c < spans; ++c) ++scratch.spanStart[c + 1];
  }
  for (size_t c = 0; c < spans; ++c) scratch.spanStart[c + 1] += scratch.spanStart[c];
  scratch.spanSegments.assign(scratch.spanStart[spans], 0);
  std::vector<uint32_t>& fill = scratch.spanFill;
  fill.assign(scratch.spanStart.begin(), scratch.spanStart.end() - 1);
  for (uint32_t s = 0; s < scratch.segments.size(); ++s) {
    size_t lo, hi;
    range(scratch.segments[s], lo, hi);
    for (size_t c = lo; c < hi && c < spans; ++c) scratch.spanSegments[fill[c]++] = s;
  }
}

/// Volume pieces over [a, b], split at every segment boundary inside.
void emitVolumes(float a, float b, double dirLength, float maxOpticalDepth, const std::vector<Volume>& volumes,
                 const VolumeLighting* lighting, RayScratch& scratch, RayState& st) {
  if ((scratch.active.empty() && scratch.vdbRays.empty()) || !(b > a)) return;
  volumeSegmentsOver(a, b, dirLength, maxOpticalDepth, volumes, lighting, scratch);
  if (scratch.segments.empty()) return;
  coverSpans(scratch);
  for (size_t c = 0; c + 1 < scratch.cuts.size() && !st.full(); ++c) {
    const size_t first = scratch.spanStart[c], covering = scratch.spanStart[c + 1] - first;
    double sigma = 0.0;
    for (size_t k = first; k < first + covering; ++k) sigma += scratch.segments[scratch.spanSegments[k]].sigma;
    if (sigma <= 0.0) continue;
    emitVolumeSpan(scratch.cuts[c], scratch.cuts[c + 1], sigma, dirLength, maxOpticalDepth, volumes, scratch, first,
                   covering, st);
  }
}

/// The accel's view of camera ray `cray` (toAccelRay(), written out: an exported function
/// is not inlined under -fPIC).
AccelRay accelRayOf(const CameraRay& cray, float time) {
  AccelRay ray;
  ray.origin = cray.origin;
  ray.direction = cray.direction;
  ray.tnear = cray.tnear;
  ray.tfar = cray.tfar;
  ray.time = time;
  return ray;
}

}  // namespace

size_t RayFragmentTracer::fragmentsFromHits(const CameraRay& cray, float time, int cell, int rayIndex,
                                            std::vector<AccelHit>& hits, bool opaque, RayScratch& scratch,
                                            std::vector<deep::Fragment>& out, RayCounters& counters) const {
  const AccelRay ray = accelRayOf(cray, time);
  bool stopped = opaque;
  if (hits.size() > static_cast<size_t>(settings_.maxLayers)) {
    hits.resize(static_cast<size_t>(settings_.maxLayers));
    stopped = true;
  }
  scratch.surfaceRefs.resize(hits.size());
  for (size_t h = 0; h < hits.size(); ++h) scratch.surfaceRefs[h] = SurfaceRef{&hits[h], 0};
  scratch.surfacePoints.resize(hits.size());
  scratch.surface.position = shader_.readsPosition();
  scene_.surfaces(&ray, scratch.surfaceRefs.data(), hits.size(), scratch.surface, scratch.surfacePoints.data());
  return emitRay(cray, ray, cell, rayIndex, hits, stopped, scratch.surfacePoints.data(), scratch, out, counters);
}

bool RayFragmentTracer::fragmentsFromHitsBatch(const CameraRay* rays, const AccelRay* accelRays,
                                               const SubpixelSample* samples, std::vector<AccelHit>* hits,
                                               const uint8_t* opaque, size_t count, RayScratch& scratch,
                                               std::vector<deep::Fragment>& out, size_t* ends,
                                               RayComposite* composites, RayCounters& counters) const {
  scratch.stopped.resize(count);
  const size_t maxLayers = static_cast<size_t>(settings_.maxLayers);
  size_t n = 0;
  for (size_t i = 0; i < count; ++i) {
    scratch.stopped[i] = opaque[i];
    if (hits[i].size() > maxLayers) {
      hits[i].resize(maxLayers);
      scratch.stopped[i] = 1;
    }
    n += hits[i].size();
  }
  scratch.surfaceRefs.resize(n);
  for (size_t i = 0, k = 0; i < count; ++i)
    for (const AccelHit& hit : hits[i]) {
      SurfaceRef& ref = scratch.surfaceRefs[k++];  // written in place (no copy of a stack temporary)
      ref.hit = &hit;
      ref.ray = static_cast<uint32_t>(i);
    }
  scratch.surfacePoints.resize(n);
  scratch.surface.position = shader_.readsPosition();
  scene_.surfaces(accelRays, scratch.surfaceRefs.data(), n, scratch.surface, scratch.surfacePoints.data());
  const SurfacePoint* points = scratch.surfacePoints.data();
  if (!volumes_.empty()) {
    for (size_t i = 0; i < count; ++i) {
      emitRay(rays[i], accelRays[i], samples[i].cell, samples[i].ray, hits[i], scratch.stopped[i] != 0, points,
              scratch, out, counters);
      points += hits[i].size();
      ends[i] = out.size();
    }
    return false;
  }
  // No volumes: emitRay() without them (nothing between or behind the hits), inline.
  out.reserve(out.size() + n);
  const size_t before = out.size();
  for (size_t i = 0; i < count; ++i) {
    const size_t nh = hits[i].size();
    composites[i] = surfaceFragments(rays[i].depthPerT, accelRays[i], samples[i].cell, samples[i].ray,
                                     hits[i].data(), nh, points, scratch, out, counters);
    points += nh;
    ends[i] = out.size();
  }
  counters.primaryRays += count;
  counters.fragments += out.size() - before;
  return true;
}

// emitRay()'s loop for a ray through no volume: its surfaces' fragments, front to back, until
// the ray is full. Each fragment's colour is shaded before it is appended, so that the
// compiler sees every field of the new fragment written right after its zeroing. Returns the
// ray's composite, made fragment by fragment with compositeRay()'s operations on the same
// values (hard surfaces only, so no coincident volume pieces; every fragment has alpha > 0).
inline RayComposite RayFragmentTracer::surfaceFragments(float depthPerT, const AccelRay& ray, int cell, int rayIndex,
                                                        const AccelHit* hits, size_t count,
                                                        const SurfacePoint* points, RayScratch& scratch,
                                                        std::vector<deep::Fragment>& out,
                                                        RayCounters& counters) const {
  RayComposite composite;
  double behind = 1.0;  // compositeRay()'s transmittance in front of the next fragment
  float transmittance = 1.0f;
  uint16_t hitIndex = 0;
  for (size_t h = 0; h < count; ++h) {
    if (transmittance < kMinTransmittance || hitIndex >= kMaxFragmentsPerRay) break;  // RayState::full()
    const SurfacePoint& sp = points[h];
    const float alpha = sp.baseColor.a;
    if (!(alpha > 0.0f)) continue;
    glm::vec3 c(0.0f);  // a matte's colour stays 0
    if (!sp.matte) {
      if (!scene_.hasVertexShades() || !scene_.shadeFromVertices(hits[h], ray.time, c)) {
        AccelCounters shadow;
        c = shader_.shade(sp, ray, scratch.shadowHits, &shadow);
        counters.shadowRays += shadow.queries;
        counters.candidates += shadow.candidates;
      }
      c *= alpha;
    }
    deep::Fragment& f = out.emplace_back();
    f.cell = static_cast<uint8_t>(cell);
    f.ray = static_cast<uint8_t>(rayIndex);
    f.hit = hitIndex++;
    f.z = f.zBack = hits[h].t * depthPerT;
    f.r = c.r, f.g = c.g, f.b = c.b, f.a = alpha;
    f.nx = sp.shadingNormal.x, f.ny = sp.shadingNormal.y, f.nz = sp.shadingNormal.z;
    f.objectId = sp.objectId;
    f.primId = sp.primId;
    f.flags = deep::SampleFlags(deep::SampleFlags::kHardSurface | (sp.matte ? deep::SampleFlags::kMatte : 0u));
    transmittance *= 1.0f - alpha;
    const double a = std::clamp(static_cast<double>(alpha), 0.0, 1.0);
    if (!sp.matte) {
      if (!composite.hasZ) composite.z = f.z, composite.hasZ = true;
      composite.r += behind * c.r;
      composite.g += behind * c.g;
      composite.b += behind * c.b;
      composite.a += behind * a;
    }
    behind *= 1.0 - a;
  }
  return composite;
}

size_t RayFragmentTracer::emitRay(const CameraRay& cray, const AccelRay& ray, int cell, int rayIndex,
                                  const std::vector<AccelHit>& hits, bool stopped, const SurfacePoint* points,
                                  RayScratch& scratch, std::vector<deep::Fragment>& out, RayCounters& counters) const {
  ++counters.primaryRays;
  const float tEnd = stopped && !hits.empty() ? hits.back().t : ray.tfar;
  const bool volumes = !volumes_.empty();
  if (volumes) collectVolumes(volumes_, ray, tEnd, scratch);

  const float dirLength = volumes ? glm::length(ray.direction) : 0.0f;  // only volumes use it
  const float maxOpticalDepth = maxOpticalDepth_;
  RayState st{out, out.size(), cell, rayIndex, cray.depthPerT};
  float position = ray.tnear;
  for (size_t h = 0; h < hits.size(); ++h) {
    const AccelHit& hit = hits[h];
    if (st.full()) break;
    if (volumes) emitVolumes(position, hit.t, dirLength, maxOpticalDepth, volumes_, lighting_, scratch, st);
    position = hit.t;
    if (st.full()) break;
    const SurfacePoint& sp = points[h];
    const float alpha = sp.baseColor.a;
    if (!(alpha > 0.0f)) continue;
    const float z = hit.t * cray.depthPerT;
    deep::Fragment& f = st.append(z, z);
    f.a = alpha;
    if (!sp.matte) {
      glm::vec3 c;
      if (!scene_.hasVertexShades() || !scene_.shadeFromVertices(hit, ray.time, c)) {  // diced meshes under --shade-at vertices
        AccelCounters shadow;
        c = shader_.shade(sp, ray, scratch.shadowHits, &shadow);
        counters.shadowRays += shadow.queries;
        counters.candidates += shadow.candidates;
      }
      c *= alpha;
      f.r = c.r;
      f.g = c.g;
      f.b = c.b;
    }
    f.nx = sp.shadingNormal.x;
    f.ny = sp.shadingNormal.y;
    f.nz = sp.shadingNormal.z;
    f.objectId = sp.objectId;
    f.primId = sp.primId;
    f.flags = deep::SampleFlags(deep::SampleFlags::kHardSurface | (sp.matte ? deep::SampleFlags::kMatte : 0u));
    st.transmittance *= 1.0f - alpha;
  }
  if (!stopped && !st.full() && volumes)
    emitVolumes(position, tEnd, dirLength, maxOpticalDepth, volumes_, lighting_, scratch, st);
  counters.fragments += out.size() - st.first;
  return out.size() - st.first;
}

}  // namespace deepref::renderer
