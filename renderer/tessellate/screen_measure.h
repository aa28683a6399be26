// How long an object-space segment is on screen over the shutter: the measure
// behind every dicing decision (levels, edge rates) and behind the test that
// diced edges stay within the shading rate. Internal to renderer/tessellate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/tessellate/diced_mesh.h"

namespace deepref::renderer::tessellate {

/// Off-screen culling margin: 10% of the larger image side plus this many pixels.
constexpr float kOffscreenMargin = 8.0f;

class ScreenMeasure {
 public:
  explicit ScreenMeasure(const DicingParams& params);

  /// True when there is no shutter sample (nothing to measure against).
  bool empty() const { return objectToRaster_.empty(); }

  /// Longest raster length (pixels) of segment a-b (object space) over the shutter
  /// samples; the part behind minDepth is clipped away. Thread-safe.
  float edgePixels(const glm::vec3& a, const glm::vec3& b) const;

  /// Clip-space (homogeneous raster) coordinates of every point at every sample:
  /// sample s, point i at [s * points.size() + i].
  std::vector<glm::vec4> project(const std::vector<glm::vec3>& points) const;
  std::size_t sampleCount() const { return objectToRaster_.size(); }

  /// Raster length of the segment between two projected points, clipped at minDepth.
  float clipLength(glm::vec4 ca, glm::vec4 cb) const;

  /// Per micropolygon of `quads`, its longest edge on screen over the samples.
  std::vector<float> longestEdges(const std::vector<glm::vec3>& positions,
                                  const std::vector<uint32_t>& quads) const;

 private:
  std::vector<glm::mat4> objectToRaster_;
  float minDepth_;
  bool cull_ = false;
  glm::vec2 lo_{0.0f}, hi_{0.0f};        ///< the image grown by the margin (raster)
  float offscreenScale_ = 1.0f;
};

}  // namespace deepref::renderer::tessellate
