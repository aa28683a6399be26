#include "renderer/vertex_shading.h"

#include <atomic>
#include <vector>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "common/error.h"

namespace deepref::renderer {

ShadeAt parseShadeAt(const std::string& name) {
  if (name == "hits") return ShadeAt::kHits;
  if (name == "vertices") return ShadeAt::kVertices;
  throw Error("'" + name + "' is not a place to shade (hits or vertices)");
}

const char* shadeAtName(ShadeAt where) { return where == ShadeAt::kVertices ? "vertices" : "hits"; }

namespace {

/// Every vertex of instance `i` shaded at shutter fraction `time`, seen from the camera then, into `out`.
uint64_t shadeStep(const TraceScene& scene, const Shader& shader, const CameraModel& camera, uint32_t i, float time,
                   glm::vec3* out, tbb::enumerable_thread_specific<std::vector<AccelHit>>& scratch) {
  const glm::mat4 eye = camera.cameraToWorld(time);
  const glm::vec3 eyePosition(eye * glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  const glm::vec3 forward = glm::normalize(glm::mat3(eye) * glm::vec3(0.0f, 0.0f, -1.0f));
  const bool orthographic = camera.camera().type == Camera::Type::kOrthographic;
  std::atomic<uint64_t> shadowRays{0};
  tbb::parallel_for(tbb::blocked_range<size_t>(0, scene.vertexShadedCount(i), 256), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<AccelHit>& hits = scratch.local();
    AccelCounters counters;
    for (size_t v = r.begin(); v != r.end(); ++v) {
      // The eye ray only gives the view direction (normals face it; the headlight shines along it).
      AccelRay ray;
      ray.time = time;
      ray.origin = eyePosition;
      ray.direction = forward;
      SurfacePoint sp = scene.vertexSurface(i, uint32_t(v), ray);
      if (!orthographic) {
        const glm::vec3 d = sp.position - eyePosition;
        if (glm::dot(d, d) > 0.0f) {
          ray.direction = glm::normalize(d);
          sp = scene.vertexSurface(i, uint32_t(v), ray);
        }
      }
      // Matte (holdout) surfaces carry no colour: nothing to shade.
      out[v] = sp.matte ? glm::vec3(0.0f) : shader.shade(sp, ray, hits, &counters);
    }
    shadowRays += counters.queries;
  });
  return shadowRays.load();
}

}  // namespace

uint64_t shadeVertices(TraceScene& scene, const Shader& shader, const CameraModel& camera) {
  // A moving instance or camera is shaded at each of the instance's transform time steps
  // (the camera's at those times), and hits blend the two steps around their time.
  const bool cameraMoves = camera.cameraToWorld(0.0f) != camera.cameraToWorld(1.0f);
  uint64_t shadowRays = 0;
  tbb::enumerable_thread_specific<std::vector<AccelHit>> scratch;
  for (uint32_t i = 0; i < scene.instanceCount(); ++i) {
    const size_t n = scene.vertexShadedCount(i);
    if (n == 0) continue;
    const int steps = cameraMoves ? scene.motionSteps() : scene.transformSteps(i);
    std::vector<glm::vec3> shades(n * size_t(steps));
    for (int s = 0; s < steps; ++s) {
      const float time = steps > 1 ? float(s) / float(steps - 1) : 0.0f;
      shadowRays += shadeStep(scene, shader, camera, i, time, shades.data() + size_t(s) * n, scratch);
    }
    scene.setVertexShades(i, std::move(shades), steps);
  }
  return shadowRays;
}

}  // namespace deepref::renderer
