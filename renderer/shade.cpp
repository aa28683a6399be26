#include "renderer/shade.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "renderer/sampler.h"

namespace deepref::renderer {

ShadingMode parseShadingMode(const std::string& name) {
  if (name == "lambert") return ShadingMode::kLambert;
  if (name == "unlit") return ShadingMode::kUnlit;
  if (name == "normals") return ShadingMode::kNormals;
  if (name == "ids") return ShadingMode::kIds;
  throw Error("unknown shading mode '" + name + "' (lambert, unlit, normals or ids)");
}

const char* shadingModeName(ShadingMode mode) {
  switch (mode) {
    case ShadingMode::kLambert: return "lambert";
    case ShadingMode::kUnlit: return "unlit";
    case ShadingMode::kNormals: return "normals";
    case ShadingMode::kIds: return "ids";
  }
  return "lambert";
}

glm::vec3 idColor(uint32_t objectId) {
  if (objectId == 0) return glm::vec3(0.0f);
  // Hue from the hash, full-ish saturation and value so neighbours differ.
  const uint32_t h = sampleHash(objectId, 0, 0, 0, 0, 0x1d5u);
  const float hue = static_cast<float>(h & 0xFFFFu) / 65536.0f * 6.0f;
  const float sat = 0.55f + 0.45f * static_cast<float>((h >> 16) & 0xFFu) / 255.0f;
  const float val = 0.6f + 0.4f * static_cast<float>(h >> 24) / 255.0f;
  const int sector = static_cast<int>(hue) % 6;
  const float f = hue - std::floor(hue);
  const float p = val * (1.0f - sat), q = val * (1.0f - sat * f), t = val * (1.0f - sat * (1.0f - f));
  switch (sector) {
    case 0: return {val, t, p};
    case 1: return {q, val, p};
    case 2: return {p, val, t};
    case 3: return {p, q, val};
    case 4: return {t, p, val};
    default: return {val, p, q};
  }
}

Shader::Shader(const TraceScene& scene, ShadingMode mode, glm::vec2 shutter)
    : scene_(scene), mode_(mode), shutter_(shutter) {
  const Scene& s = scene.scene();
  for (const Light& light : s.lights) {
    PlacedLight pl;
    pl.light = &light;
    pl.animated = light.node >= 0 && s.isAnimated(light.node) && shutter.y > shutter.x;
    const glm::mat4 m = light.node >= 0 ? s.worldTransform(light.node, shutter.x) : light.transform;
    pl.position = glm::vec3(m * glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
    pl.direction = glm::normalize(glm::mat3(m) * glm::vec3(0.0f, 0.0f, -1.0f));
    if (!std::isfinite(glm::dot(pl.position, pl.position)) || !std::isfinite(glm::dot(pl.direction, pl.direction)))
      throw Error("light '" + light.name + "': its transform is not finite");
    lights_.push_back(pl);
  }
}

Shader::PlacedLight Shader::placeAt(const PlacedLight& base, float time) const {
  if (!base.animated) return base;
  PlacedLight pl = base;
  const float t = shutter_.x + time * (shutter_.y - shutter_.x);
  const glm::mat4 m = scene_.scene().worldTransform(base.light->node, t);
  pl.position = glm::vec3(m * glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  pl.direction = glm::normalize(glm::mat3(m) * glm::vec3(0.0f, 0.0f, -1.0f));
  return pl;
}

float Shader::transmittance(const glm::vec3& origin, const glm::vec3& direction, float tfar, float time,
                            std::vector<AccelHit>& scratch, AccelCounters* counters) const {
  AccelRay ray;
  ray.origin = origin;
  ray.direction = direction;
  ray.tnear = 0.0f;
  ray.tfar = tfar;
  ray.time = time;
  ray.cullBackFaces = false;  // a single-sided surface blocks light from both sides (docs/renderer.md)
  if (scene_.accel().blocked(ray, scene_.classifier(), scratch, counters)) return 0.0f;
  float t = 1.0f;
  for (const AccelHit& h : scratch) t *= 1.0f - scene_.hitAlpha(h);
  return t;
}

bool Shader::lightToward(size_t index, const glm::vec3& point, float time, LightRay& out) const {
  const PlacedLight pl = placeAt(lights_[index], time);
  const Light& l = *pl.light;
  float falloff = 1.0f;
  out.distance = 1e30f;
  if (l.type == Light::Type::kDirectional) {
    out.direction = -pl.direction;
  } else {
    const glm::vec3 d = pl.position - point;
    const float distance2 = glm::dot(d, d);
    if (!(distance2 > 0.0f)) return false;
    const float distance = std::sqrt(distance2);
    out.direction = d / distance;
    out.distance = distance;
    falloff = 1.0f / distance2;
    if (l.range > 0.0f) {
      const float r = distance / l.range;
      falloff *= std::clamp(1.0f - r * r * r * r, 0.0f, 1.0f);
    }
    if (l.type == Light::Type::kSpot) {
      const float cosOuter = std::cos(l.outerConeAngle), cosInner = std::cos(l.innerConeAngle);
      const float scaleCone = 1.0f / std::max(0.001f, cosInner - cosOuter);
      const float a = std::clamp((glm::dot(pl.direction, -out.direction) - cosOuter) * scaleCone, 0.0f, 1.0f);
      falloff *= a * a;
    }
  }
  out.falloff = falloff;
  out.radiance = (falloff * l.intensity) * l.color;
  return falloff > 0.0f;
}

glm::vec3 Shader::shade(const SurfacePoint& sp, const AccelRay& ray, std::vector<AccelHit>& scratch,
                        AccelCounters* counters) const {
  const glm::vec3 base(sp.baseColor);
  switch (mode_) {
    case ShadingMode::kUnlit: return base + sp.emission;
    case ShadingMode::kNormals: return sp.shadingNormal * 0.5f + 0.5f;
    case ShadingMode::kIds: return idColor(sp.objectId);
    case ShadingMode::kLambert: break;
  }
  const glm::vec3& n = sp.shadingNormal;
  if (lights_.empty()) {
    const float ndotl = std::max(0.0f, glm::dot(n, -glm::normalize(ray.direction)));
    return base * (kAmbient + ndotl) + sp.emission;
  }
  // Shadow rays start just off the surface, on the side the light is on.
  const float scale = std::max({1.0f, std::fabs(sp.position.x), std::fabs(sp.position.y), std::fabs(sp.position.z)});
  const float offset = 1e-4f * scale;
  glm::vec3 light(0.0f);
  for (size_t i = 0; i < lights_.size(); ++i) {
    LightRay lr;
    if (!lightToward(i, sp.position, ray.time, lr)) continue;
    const glm::vec3& toLight = lr.direction;
    const float tfar = lr.distance, falloff = lr.falloff;
    const Light& l = *lights_[i].light;
    const float ndotl = glm::dot(n, toLight);
    if (!(ndotl > 0.0f) || !(falloff > 0.0f)) continue;
    const glm::vec3 side = glm::dot(sp.geometricNormal, toLight) >= 0.0f ? sp.geometricNormal : -sp.geometricNormal;
    const glm::vec3 origin = sp.position + side * offset;
    const float shadowFar = l.type == Light::Type::kDirectional ? 1e30f : std::max(0.0f, tfar - offset);
    const float visible = transmittance(origin, toLight, shadowFar, ray.time, scratch, counters);
    if (visible <= 0.0f) continue;
    light += (ndotl * falloff * l.intensity * visible) * l.color;
  }
  return base * (glm::vec3(kAmbient) + light) + sp.emission;
}

}  // namespace deepref::renderer
