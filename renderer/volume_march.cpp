#include "renderer/volume_march.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "deep/sample_model.h"
#include "renderer/ray_fragments.h"
#include "renderer/shade.h"

namespace deepref::renderer {

glm::dmat4 vdbTransformAt(const Volume& v, float time) {
  if (time <= 0.0f || v.transform == v.transformClose) return glm::dmat4(v.transform);
  const double s = std::min(1.0, double(time));
  return glm::dmat4(v.transform) * (1.0 - s) + glm::dmat4(v.transformClose) * s;
}

bool vdbRay(const Volume& v, uint32_t index, const glm::vec3& origin, const glm::vec3& direction, float time,
            VdbRay& out) {
  if (!v.grid || v.grid->empty()) return false;
  const glm::dmat4 toWorld = vdbTransformAt(v, time) * v.grid->indexToLocal();  // affine
  const glm::dmat3 inverse = glm::inverse(glm::dmat3(toWorld));
  out.origin = inverse * (glm::dvec3(origin) - glm::dvec3(toWorld[3]));
  out.direction = inverse * glm::dvec3(direction);
  out.volume = index;
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  const glm::dvec3 bmin = v.grid->indexMin(), bmax = v.grid->indexMax();
  for (int axis = 0; axis < 3; ++axis) {
    const double o = out.origin[axis], d = out.direction[axis];
    if (d == 0.0) {
      if (o < bmin[axis] || o > bmax[axis]) return false;
      continue;
    }
    double a = (bmin[axis] - o) / d, b = (bmax[axis] - o) / d;
    if (a > b) std::swap(a, b);
    lo = std::max(lo, a);
    hi = std::min(hi, b);
  }
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return false;
  out.t0 = float(lo);
  out.t1 = float(hi);
  return out.t1 > out.t0;
}

double volumeOpticalDepth(const std::vector<Volume>& volumes, const glm::vec3& origin, const glm::vec3& direction,
                          float t0, float t1, float time, std::vector<volume::DensityStep>& steps) {
  const double dirLength = glm::length(glm::dvec3(direction));
  double depth = 0.0;
  for (uint32_t i = 0; i < volumes.size(); ++i) {
    const Volume& v = volumes[i];
    if (!(v.density > 0.0f)) continue;
    if (v.shape != Volume::Shape::kVdb) {
      float a, b;
      if (!intersectVolume(v, origin, direction, a, b)) continue;
      a = std::max(a, t0);
      b = std::min(b, t1);
      if (b > a) depth += double(v.density) * double(b - a) * dirLength;
      continue;
    }
    VdbRay ray;
    if (!vdbRay(v, i, origin, direction, time, ray)) continue;
    steps.clear();
    v.grid->march(ray.origin, ray.direction, std::max(t0, ray.t0), std::min(t1, ray.t1),
                  2.0 * double(v.step) / dirLength, steps);
    for (const volume::DensityStep& s : steps) depth += double(v.density) * s.density * double(s.t1 - s.t0) * dirLength;
  }
  return depth;
}

void vdbSegments(const Volume& v, const VdbRay& ray, const VolumeLighting* lighting, float a, float b,
                 double dirLength, double maxOpticalDepth, std::vector<volume::DensityStep>& steps,
                 std::vector<VolumeSegment>& out) {
  const float lo = std::max(a, ray.t0), hi = std::min(b, ray.t1);
  if (!(hi > lo) || !(v.density > 0.0f)) return;
  steps.clear();
  v.grid->march(ray.origin, ray.direction, lo, hi, double(v.step) / dirLength, steps);
  VolumeSegment seg;
  double depth = 0.0, transmission = 1.0;
  glm::dvec3 premult(0.0);
  int count = 0;
  auto close = [&]() {
    if (count == 0) return;
    const double alpha = 1.0 - transmission;
    seg.sigma = depth / (double(seg.t1 - seg.t0) * dirLength);
    seg.color = alpha > 0.0 ? glm::vec3(premult / alpha) : glm::vec3(0.0f);
    seg.volume = ray.volume;
    if (seg.t1 > seg.t0 && seg.sigma > 0.0) out.push_back(seg);
    depth = 0.0;
    transmission = 1.0;
    premult = glm::dvec3(0.0);
    count = 0;
  };
  for (const volume::DensityStep& s : steps) {
    const double tau = double(v.density) * s.density * double(s.t1 - s.t0) * dirLength;
    if (count > 0 && (s.t0 != seg.t1 || count == kStepsPerSegment || depth + tau > maxOpticalDepth)) close();
    if (count == 0) seg.t0 = s.t0;
    seg.t1 = s.t1;
    const double mid = 0.5 * (double(s.t0) + double(s.t1));
    const glm::vec3 light = lighting ? lighting->inScatter(ray.volume, ray.origin + mid * ray.direction) : glm::vec3(1.0f);
    const glm::dvec3 c = glm::dvec3(v.emission) + glm::dvec3(v.color) * glm::dvec3(light);
    const double alpha = deep::alphaOfOpticalDepth(tau);
    premult += transmission * alpha * c;
    transmission *= 1.0 - alpha;
    depth += tau;
    ++count;
  }
  close();
}

namespace {

/// The light reaching world point `p` at mid-shutter through surfaces and volumes.
glm::vec3 lightAt(const glm::vec3& p, const std::vector<Volume>& volumes, const Shader& shader,
                  std::vector<AccelHit>& hits, std::vector<volume::DensityStep>& steps) {
  glm::vec3 sum(kAmbient);
  for (size_t l = 0; l < shader.lightCount(); ++l) {
    Shader::LightRay lr;
    if (!shader.lightToward(l, p, 0.5f, lr)) continue;
    const float surfaces = shader.surfaceTransmittance(p, lr.direction, lr.distance, 0.5f, hits);
    if (!(surfaces > 0.0f)) continue;
    const double depth = volumeOpticalDepth(volumes, p, lr.direction, 0.0f, lr.distance, 0.5f, steps);
    sum += lr.radiance * (surfaces * float(deep::transmissionOfOpticalDepth(depth)));
  }
  return sum;
}

}  // namespace

VolumeLighting::VolumeLighting(const std::vector<Volume>& volumes, const TraceScene& /*scene*/, const Shader& shader,
                               ShadingMode mode) {
  caches_.resize(volumes.size());
  if (mode != ShadingMode::kLambert) return;  // uniform_ = 1
  uniform_ = glm::vec3(kAmbient + 1.0f);      // no lights: the headlight
  if (shader.lightCount() == 0) return;
  for (size_t i = 0; i < volumes.size(); ++i) {
    const Volume& v = volumes[i];
    if (v.shape != Volume::Shape::kVdb || !v.grid || v.grid->empty()) continue;
    Cache& c = caches_[i];
    c.lo = v.grid->indexMin();
    c.hi = v.grid->indexMax();
    const glm::dvec3 extent = c.hi - c.lo;
    for (int a = 0; a < 3; ++a) c.size[a] = std::clamp(int(std::ceil(extent[a] / 2.0)) + 1, 2, 33);
    c.values.assign(size_t(c.size.x) * c.size.y * c.size.z, glm::vec3(0.0f));
    const glm::dmat4 toWorld = vdbTransformAt(v, 0.5f) * v.grid->indexToLocal();
    tbb::parallel_for(tbb::blocked_range<int>(0, c.size.z), [&](const tbb::blocked_range<int>& r) {
      std::vector<AccelHit> hits;
      std::vector<volume::DensityStep> steps;
      for (int z = r.begin(); z != r.end(); ++z)
        for (int y = 0; y < c.size.y; ++y)
          for (int x = 0; x < c.size.x; ++x) {
            const glm::dvec3 u = glm::dvec3(x, y, z) / glm::dvec3(c.size - 1);
            const glm::vec3 p(toWorld * glm::dvec4(c.lo + u * extent, 1.0));
            c.values[(size_t(z) * c.size.y + y) * c.size.x + x] = lightAt(p, volumes, shader, hits, steps);
          }
    });
    points_ += c.values.size();
  }
}

glm::vec3 VolumeLighting::inScatter(uint32_t volume, const glm::dvec3& p) const {
  if (volume >= caches_.size() || caches_[volume].values.empty()) return uniform_;
  const Cache& c = caches_[volume];
  glm::dvec3 u = (p - c.lo) / (c.hi - c.lo) * glm::dvec3(c.size - 1);
  u = glm::clamp(u, glm::dvec3(0.0), glm::dvec3(c.size - 1));
  const glm::ivec3 i0 = glm::min(glm::ivec3(glm::floor(u)), c.size - 2);
  const glm::dvec3 f = u - glm::dvec3(i0);
  glm::dvec3 out(0.0);
  for (int k = 0; k < 8; ++k) {
    const glm::ivec3 d(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    const glm::ivec3 q = i0 + d;
    const double w = (d.x ? f.x : 1 - f.x) * (d.y ? f.y : 1 - f.y) * (d.z ? f.z : 1 - f.z);
    out += w * glm::dvec3(c.values[(size_t(q.z) * c.size.y + q.y) * c.size.x + q.x]);
  }
  return glm::vec3(out);
}

}  // namespace deepref::renderer
