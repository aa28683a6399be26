// How long an object-space segment is on screen over the shutter: the measure
// behind every dicing decision (levels, edge rates) and behind the test that
// diced edges stay within the shading rate. Internal to renderer/tessellate.
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "renderer/tessellate/diced_mesh.h"

namespace deepref::renderer::tessellate {

class ScreenMeasure {
 public:
  explicit ScreenMeasure(const DicingParams& params);

  /// True when there is no shutter sample (nothing to measure against).
  bool empty() const { return objectToRaster_.empty(); }

  /// Longest raster length (pixels) of segment a-b (object space) over the shutter
  /// samples; the part behind minDepth is clipped away. Thread-safe.
  float edgePixels(const glm::vec3& a, const glm::vec3& b) const;

 private:
  std::vector<glm::mat4> objectToRaster_;
  float minDepth_;
};

}  // namespace deepref::renderer::tessellate
