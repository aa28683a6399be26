// Scene animation: evaluating node TRS channels at a time and composing the
// node hierarchy into world transforms. Interpolation follows the glTF 2.0
// specification (Appendix C): LINEAR (spherical for rotations), STEP and
// CUBICSPLINE with tangents scaled by the key interval; times outside the keys
// clamp to the first or last key.
#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "renderer/scene/scene.h"

namespace deepref::renderer {
namespace {

/// The glTF spec's slerp between unit quaternions a and b (xyzw in vec4),
/// taking the shorter arc; falls back to a normalised lerp when they are close.
glm::vec4 slerpSpec(const glm::vec4& a, glm::vec4 b, float u) {
  float d = glm::dot(a, b);
  if (d < 0.0f) {
    d = -d;
    b = -b;
  }
  if (d > 0.9995f) return glm::normalize(a + (b - a) * u);
  const float angle = std::acos(std::min(d, 1.0f));
  const float s = std::sin(angle);
  return a * (std::sin(angle * (1.0f - u)) / s) + b * (std::sin(angle * u) / s);
}

glm::vec4 keyValue(const AnimationChannel& c, size_t key) {
  return c.interpolation == Interpolation::kCubicSpline ? c.values[key * 3 + 1] : c.values[key];
}

glm::vec4 finish(const AnimationChannel& c, glm::vec4 v) {
  if (c.path == AnimationChannel::Path::kRotation) {
    const float len = glm::length(v);
    if (len > 0.0f) v /= len;
  }
  return v;
}

}  // namespace

glm::vec4 sampleChannel(const AnimationChannel& c, float t) {
  const size_t keys = c.times.size();
  if (keys == 0) return glm::vec4(0.0f);
  if (t <= c.times.front() || keys == 1) return finish(c, keyValue(c, 0));
  if (t >= c.times.back()) return finish(c, keyValue(c, keys - 1));
  // First key strictly greater than t; the interval is [k, k+1].
  const size_t k1 = size_t(std::upper_bound(c.times.begin(), c.times.end(), t) - c.times.begin());
  const size_t k = k1 - 1;
  const float t0 = c.times[k], t1 = c.times[k1];
  const float td = t1 - t0;
  const float u = td > 0.0f ? (t - t0) / td : 0.0f;
  switch (c.interpolation) {
    case Interpolation::kStep:
      return finish(c, c.values[k]);
    case Interpolation::kLinear:
      if (c.path == AnimationChannel::Path::kRotation)
        return finish(c, slerpSpec(c.values[k], c.values[k1], u));
      return c.values[k] + (c.values[k1] - c.values[k]) * u;
    case Interpolation::kCubicSpline: {
      // p(u) = (2u^3 - 3u^2 + 1) v_k + td (u^3 - 2u^2 + u) b_k
      //      + (-2u^3 + 3u^2) v_k+1 + td (u^3 - u^2) a_k+1
      const glm::vec4 vk = c.values[k * 3 + 1], bk = c.values[k * 3 + 2];
      const glm::vec4 ak1 = c.values[k1 * 3 + 0], vk1 = c.values[k1 * 3 + 1];
      const float u2 = u * u, u3 = u2 * u;
      const glm::vec4 p = (2 * u3 - 3 * u2 + 1) * vk + td * (u3 - 2 * u2 + u) * bk +
                          (-2 * u3 + 3 * u2) * vk1 + td * (u3 - u2) * ak1;
      return finish(c, p);
    }
  }
  return keyValue(c, k);
}

glm::mat4 Scene::localTransform(int node, float t) const {
  const Node& n = nodes.at(size_t(node));
  if (n.hasMatrix) return n.matrix;
  glm::vec3 translation = n.translation;
  glm::quat rotation = n.rotation;
  glm::vec3 scale = n.scale;
  for (const AnimationChannel& c : n.animation) {
    const glm::vec4 v = sampleChannel(c, t);
    switch (c.path) {
      case AnimationChannel::Path::kTranslation: translation = glm::vec3(v); break;
      case AnimationChannel::Path::kRotation: rotation = glm::quat(v.w, v.x, v.y, v.z); break;
      case AnimationChannel::Path::kScale: scale = glm::vec3(v); break;
    }
  }
  // glTF: M = T * R * S.
  glm::mat4 m = glm::translate(glm::mat4(1.0f), translation);
  m = m * glm::mat4_cast(rotation);
  return glm::scale(m, scale);
}

glm::mat4 Scene::worldTransform(int node, float t) const {
  glm::mat4 m = localTransform(node, t);
  // The loader rejects cycles, so this walk terminates; guard anyway.
  size_t steps = 0;
  for (int p = nodes.at(size_t(node)).parent; p >= 0 && steps <= nodes.size();
       p = nodes[size_t(p)].parent, ++steps)
    m = localTransform(p, t) * m;
  return m;
}

bool Scene::isAnimated(int node) const {
  size_t steps = 0;
  for (int n = node; n >= 0 && steps <= nodes.size(); n = nodes.at(size_t(n)).parent, ++steps)
    if (!nodes[size_t(n)].animation.empty()) return true;
  return false;
}

glm::vec2 Scene::animationRange() const {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (const Node& n : nodes)
    for (const AnimationChannel& c : n.animation) {
      if (c.times.empty()) continue;
      lo = std::min(lo, c.times.front());
      hi = std::max(hi, c.times.back());
    }
  if (lo > hi) return glm::vec2(0.0f);
  return glm::vec2(lo, hi);
}

bool Scene::worldBounds(float t, glm::vec3& lo, glm::vec3& hi) const {
  bool any = false;
  glm::vec3 l(std::numeric_limits<float>::infinity()), h(-std::numeric_limits<float>::infinity());
  for (const Instance& inst : instances) {
    if (inst.mesh < 0 || size_t(inst.mesh) >= meshes.size()) continue;
    glm::mat4 m = inst.node >= 0 && inst.skin < 0 ? worldTransform(inst.node, t) : glm::mat4(1.0f);
    std::vector<glm::vec3> posed, normals;
    if (deforms(inst)) deformedVertices(inst, t, posed, normals);
    for (const glm::vec3& p : deforms(inst) ? posed : meshes[size_t(inst.mesh)].positions) {
      const glm::vec3 w = glm::vec3(m * glm::vec4(p, 1.0f));
      l = glm::min(l, w);
      h = glm::max(h, w);
      any = true;
    }
  }
  for (const Volume& v : volumes) {
    if (v.shape == Volume::Shape::kVdb) {
      if (!v.grid || v.grid->empty()) continue;
      for (const glm::mat4* xf : {&v.transform, &v.transformClose})
        for (int c = 0; c < 8; ++c) {
          const glm::dvec3 lo = v.grid->indexMin(), hi = v.grid->indexMax();
          const glm::dvec4 corner(c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z, 1.0);
          const glm::vec3 w = glm::vec3(glm::dmat4(*xf) * v.grid->indexToLocal() * corner);
          l = glm::min(l, w);
          h = glm::max(h, w);
          any = true;
        }
      continue;
    }
    const glm::vec3 vl = v.shape == Volume::Shape::kBox ? v.boxMin : v.center - glm::vec3(v.radius);
    const glm::vec3 vh = v.shape == Volume::Shape::kBox ? v.boxMax : v.center + glm::vec3(v.radius);
    l = glm::min(l, vl);
    h = glm::max(h, vh);
    any = true;
  }
  if (any) {
    lo = l;
    hi = h;
  }
  return any;
}

}  // namespace deepref::renderer
