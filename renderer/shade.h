// Shading: deterministic and deliberately simple, because the point of deepref
// is the correctness of coverage and depth, not the look. Lambert (default):
// base colour * (ambient 0.1 + sum over lights of N.L * colour * intensity *
// falloff * shadow transmittance) + emission. Point and spot lights fall off as
// 1/r^2 (with glTF's smooth range window), spots use glTF's cone attenuation;
// shadow rays see through BLEND surfaces (transmittance 1 - alpha) and are
// stopped by opaque ones; volumes cast no shadows on surfaces (VDB volumes are
// lit through surfaces and volumes, renderer/volume_light.h). A scene without lights gets
// a headlight: a white directional light of intensity 1 shining along each
// view ray (no shadow rays: its shadows are hidden from the eye). Other modes:
// unlit (base colour + emission), normals (N * 0.5 + 0.5), ids (a hash colour
// per object id). Colours returned here are NOT premultiplied.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/trace_scene.h"

namespace deepref::renderer {

enum class ShadingMode { kLambert, kUnlit, kNormals, kIds };

/// "lambert", "unlit", "normals" or "ids"; throws deepref::Error otherwise.
ShadingMode parseShadingMode(const std::string& name);
const char* shadingModeName(ShadingMode mode);

/// A stable, saturated colour for an object id (0 = black). Pure.
glm::vec3 idColor(uint32_t objectId);

constexpr float kAmbient = 0.1f;  ///< ambient term of the lambert mode

class Shader {
 public:
  /// Lights of `scene.scene()` placed over the shutter [open, close] (animation seconds).
  Shader(const TraceScene& scene, ShadingMode mode, glm::vec2 shutter);

  ShadingMode mode() const { return mode_; }
  /// Whether shade() reads SurfacePoint::position (Lambert with lights: the shadow rays).
  bool readsPosition() const { return mode_ == ShadingMode::kLambert && !lights_.empty(); }
  /// The outgoing colour of `point`, seen along `ray` (time in [0,1] over the
  /// shutter). `scratch` is per-thread storage for shadow queries. Thread safe.
  glm::vec3 shade(const SurfacePoint& point, const AccelRay& ray, std::vector<AccelHit>& scratch,
                  AccelCounters* counters = nullptr) const;

  /// Where light `index` of the scene is seen from `point` at shutter time
  /// `time` in [0,1]: the unit direction towards it, the distance (1e30 for a
  /// directional light) and colour * intensity * falloff (range window, spot
  /// cone). False when it sends nothing there.
  struct LightRay {
    glm::vec3 direction{0.0f};
    float distance = 0.0f;
    float falloff = 0.0f;
    glm::vec3 radiance{0.0f};  ///< colour * intensity * falloff
  };
  size_t lightCount() const { return lights_.size(); }
  bool lightToward(size_t index, const glm::vec3& point, float time, LightRay& out) const;
  /// What the surfaces let through along origin + t * direction, t in [0, tfar]
  /// (BLEND: 1 - alpha each, opaque: 0). Thread safe with per-thread `scratch`.
  float surfaceTransmittance(const glm::vec3& origin, const glm::vec3& direction, float tfar, float time,
                             std::vector<AccelHit>& scratch, AccelCounters* counters = nullptr) const {
    return transmittance(origin, direction, tfar, time, scratch, counters);
  }

 private:
  struct PlacedLight {
    const Light* light = nullptr;
    bool animated = false;
    glm::vec3 position{0.0f}, direction{0.0f, 0.0f, -1.0f};  // world; direction = where it points
  };
  PlacedLight placeAt(const PlacedLight& base, float time) const;
  float transmittance(const glm::vec3& origin, const glm::vec3& direction, float tfar, float time,
                      std::vector<AccelHit>& scratch, AccelCounters* counters) const;

  const TraceScene& scene_;
  ShadingMode mode_;
  glm::vec2 shutter_;
  std::vector<PlacedLight> lights_;
};

}  // namespace deepref::renderer
