// Volumes along a ray as segments: what renderer/ray_fragments.cpp cuts into
// volumetric fragments. A homogeneous volume (box, sphere) is one segment of
// constant extinction over its interval; a VDB volume (renderer/volume/) is
// marched in its index space at the ray's time (its transform moves over the
// shutter) with its `step`, over its active leaves only, and consecutive steps
// are composited into segments treated as homogeneous (each of optical depth at
// most the piece limit and at most kStepsPerSegment steps), whose colour is
// emission + albedo * the in-scattered light (VolumeLighting). Pure functions
// of their inputs; thread safe with per-thread scratch.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"
#include "renderer/volume/vdb_grid.h"

namespace deepref::renderer {

class Shader;
class TraceScene;
enum class ShadingMode;

/// Steps of a VDB march composited into one segment at most.
constexpr int kStepsPerSegment = 16;

/// One volume over [t0, t1] of a ray (ray parameter): extinction per scene
/// unit `sigma` (homogeneous over the segment) and the colour per unit alpha.
struct VolumeSegment {
  float t0 = 0.0f, t1 = 0.0f;
  double sigma = 0.0;
  glm::vec3 color{0.0f};
  uint32_t volume = 0;  ///< index into the scene's volumes
};

/// A ray in a VDB volume's index space (same parameter t as the world ray),
/// with the interval [t0, t1] where it crosses the grid's support.
struct VdbRay {
  glm::dvec3 origin{0.0}, direction{0.0};
  float t0 = 0.0f, t1 = 0.0f;
  uint32_t volume = 0;
};

/// The volume's local-to-world transform at shutter time `time` in [0,1]
/// (linear between `transform` and `transformClose`, as Embree interpolates
/// instance matrices).
glm::dmat4 vdbTransformAt(const Volume& v, float time);
/// `v`'s index-space view of the world ray; false when it misses the grid's support.
bool vdbRay(const Volume& v, uint32_t index, const glm::vec3& origin, const glm::vec3& direction, float time,
            VdbRay& out);

/// The in-scattered light of every VDB volume, cached once per render on a
/// lattice over each grid's support (at mid-shutter): ambient + the sum over
/// the scene's lights of their radiance times the transmittance of the surfaces
/// (shadow rays) and of every volume (marched) between the point and the light.
/// A scene without lights: ambient + 1 (an unshadowed headlight). Shading modes
/// other than lambert: 1 (the volume shows emission + albedo).
class VolumeLighting {
 public:
  /// Builds the caches in parallel (deterministic: each lattice point alone).
  VolumeLighting(const std::vector<Volume>& volumes, const TraceScene& scene, const Shader& shader, ShadingMode mode);
  /// The cached light at an index-space point of VDB volume `volume` (trilinear).
  glm::vec3 inScatter(uint32_t volume, const glm::dvec3& indexPoint) const;
  /// Lattice points lit (for the report), shadow rays traced.
  uint64_t points() const { return points_; }

 private:
  struct Cache {
    glm::ivec3 size{0};
    glm::dvec3 lo{0.0}, hi{0.0};
    std::vector<glm::vec3> values;
  };
  std::vector<Cache> caches_;  ///< per volume (empty for homogeneous ones)
  glm::vec3 uniform_{1.0f};    ///< the value when there is no cache
  uint64_t points_ = 0;
};

/// Optical depth of every volume along origin + t * direction, t in [t0, t1],
/// at shutter time `time` (VDB volumes marched at twice their step).
double volumeOpticalDepth(const std::vector<Volume>& volumes, const glm::vec3& origin, const glm::vec3& direction,
                          float t0, float t1, float time, std::vector<volume::DensityStep>& steps);

/// Appends the segments of VDB volume `v` along `ray` over [a, b] (world ray
/// with direction length `dirLength`), each of optical depth at most
/// `maxOpticalDepth` (unless one step alone is more) and at most
/// kStepsPerSegment steps. `lighting` may be null (colour = emission + albedo).
void vdbSegments(const Volume& v, const VdbRay& ray, const VolumeLighting* lighting, float a, float b,
                 double dirLength, double maxOpticalDepth, std::vector<volume::DensityStep>& steps,
                 std::vector<VolumeSegment>& out);

}  // namespace deepref::renderer
