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
                                     RayTraceSettings settings)
    : scene_(scene), shader_(shader), volumes_(volumes), settings_(settings) {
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
  /// A fragment of this ray over [z, zBack], the next hit index.
  deep::Fragment base(float z, float zBack) {
    deep::Fragment f;
    f.cell = static_cast<uint8_t>(cell);
    f.ray = static_cast<uint8_t>(rayIndex);
    f.hit = hitIndex++;
    f.z = z;
    f.zBack = zBack;
    return f;
  }
};

/// The volumes along the ray, clipped to [ray.tnear, tEnd], into scratch.active / volumeT0 / volumeT1.
void collectVolumes(const std::vector<Volume>& volumes, const AccelRay& ray, float tEnd, RayScratch& scratch) {
  scratch.active.clear();
  scratch.volumeT0.clear();
  scratch.volumeT1.clear();
  for (size_t i = 0; i < volumes.size(); ++i) {
    float t0, t1;
    if (!(volumes[i].density > 0.0f) || !intersectVolume(volumes[i], ray.origin, ray.direction, t0, t1)) continue;
    t0 = std::max(t0, ray.tnear);
    t1 = std::min(t1, tEnd);
    if (!(t1 > t0)) continue;
    scratch.active.push_back(static_cast<int>(i));
    scratch.volumeT0.push_back(t0);
    scratch.volumeT1.push_back(t1);
  }
}

/// The volumes' fragments of the equal pieces of [s0, s1] (a span inside which
/// the same volumes are open, of total density sigma), each of optical depth at
/// most maxOpticalDepth.
void emitVolumeSpan(float s0, float s1, double sigma, double dirLength, float maxOpticalDepth,
                    const std::vector<Volume>& volumes, const RayScratch& scratch, RayState& st) {
  const double length = static_cast<double>(s1 - s0) * dirLength;
  const double pieces = std::floor(sigma * length / maxOpticalDepth) + 1.0;
  const int count = static_cast<int>(std::min(pieces, 1e6));
  for (int j = 0; j < count && !st.full(); ++j) {
    const float p0 = s0 + (s1 - s0) * static_cast<float>(j) / static_cast<float>(count);
    const float p1 = j + 1 == count ? s1 : s0 + (s1 - s0) * static_cast<float>(j + 1) / static_cast<float>(count);
    const float z0 = p0 * st.depthPerT, z1 = p1 * st.depthPerT;
    if (!(z1 > z0)) continue;
    const double pieceLength = static_cast<double>(p1 - p0) * dirLength;
    for (size_t k = 0; k < scratch.active.size(); ++k) {
      if (!(scratch.volumeT0[k] <= s0 && scratch.volumeT1[k] >= s1)) continue;
      const Volume& v = volumes[static_cast<size_t>(scratch.active[k])];
      const float alpha = static_cast<float>(deep::alphaOfOpticalDepth(static_cast<double>(v.density) * pieceLength));
      if (!(alpha > 0.0f)) continue;
      deep::Fragment f = st.base(z0, z1);
      f.a = alpha;
      if (!v.matte) {
        f.r = v.color.r * alpha;
        f.g = v.color.g * alpha;
        f.b = v.color.b * alpha;
      }
      f.objectId = v.objectId;
      f.flags = deep::SampleFlags(v.matte ? deep::SampleFlags::kMatte : 0u);
      st.out.push_back(f);
    }
    st.transmittance *= static_cast<float>(deep::transmissionOfOpticalDepth(sigma * pieceLength));
  }
}

/// Volume pieces over [a, b], split at every volume boundary inside.
void emitVolumes(float a, float b, double dirLength, float maxOpticalDepth, const std::vector<Volume>& volumes,
                 RayScratch& scratch, RayState& st) {
  if (scratch.active.empty() || !(b > a)) return;
  std::vector<float>& cuts = scratch.cuts;
  cuts.assign({a, b});
  for (size_t k = 0; k < scratch.active.size(); ++k) {
    if (scratch.volumeT0[k] > a && scratch.volumeT0[k] < b) cuts.push_back(scratch.volumeT0[k]);
    if (scratch.volumeT1[k] > a && scratch.volumeT1[k] < b) cuts.push_back(scratch.volumeT1[k]);
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  for (size_t c = 0; c + 1 < cuts.size() && !st.full(); ++c) {
    const float s0 = cuts[c], s1 = cuts[c + 1];
    double sigma = 0.0;
    for (size_t k = 0; k < scratch.active.size(); ++k)
      if (scratch.volumeT0[k] <= s0 && scratch.volumeT1[k] >= s1)
        sigma += volumes[static_cast<size_t>(scratch.active[k])].density;
    if (sigma <= 0.0) continue;
    emitVolumeSpan(s0, s1, sigma, dirLength, maxOpticalDepth, volumes, scratch, st);
  }
}

}  // namespace

size_t RayFragmentTracer::fragmentsFromHits(const CameraRay& cray, float time, int cell, int rayIndex,
                                            std::vector<AccelHit>& hits, bool opaque, RayScratch& scratch,
                                            std::vector<deep::Fragment>& out, RayCounters& counters) const {
  const AccelRay ray = toAccelRay(cray, time);
  bool stopped = opaque;
  ++counters.primaryRays;
  if (hits.size() > static_cast<size_t>(settings_.maxLayers)) {
    hits.resize(static_cast<size_t>(settings_.maxLayers));
    stopped = true;
  }
  const float tEnd = stopped && !hits.empty() ? hits.back().t : ray.tfar;
  collectVolumes(volumes_, ray, tEnd, scratch);

  const float dirLength = glm::length(ray.direction);
  const float maxOpticalDepth = maxOpticalDepth_;
  RayState st{out, out.size(), cell, rayIndex, cray.depthPerT};
  float position = ray.tnear;
  for (const AccelHit& hit : hits) {
    if (st.full()) break;
    emitVolumes(position, hit.t, dirLength, maxOpticalDepth, volumes_, scratch, st);
    position = hit.t;
    if (st.full()) break;
    const SurfacePoint sp = scene_.surface(ray, hit);
    const float alpha = sp.baseColor.a;
    if (!(alpha > 0.0f)) continue;
    const float z = hit.t * cray.depthPerT;
    deep::Fragment f = st.base(z, z);
    f.a = alpha;
    if (!sp.matte) {
      glm::vec3 c;
      if (!scene_.shadeFromVertices(hit, ray.time, c)) {  // diced meshes under --shade-at vertices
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
    out.push_back(f);
    st.transmittance *= 1.0f - alpha;
  }
  if (!stopped && !st.full()) emitVolumes(position, tEnd, dirLength, maxOpticalDepth, volumes_, scratch, st);
  counters.fragments += out.size() - st.first;
  return out.size() - st.first;
}

}  // namespace deepref::renderer
