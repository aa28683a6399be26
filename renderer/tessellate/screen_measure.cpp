#include "renderer/tessellate/screen_measure.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"

namespace deepref::renderer {
namespace tessellate {

ScreenMeasure::ScreenMeasure(const DicingParams& params) : minDepth_(params.minDepth) {
  if (!(params.minDepth > 0.0f) || !std::isfinite(params.minDepth))
    throw Error("dicing: minDepth " + std::to_string(params.minDepth) + " must be a positive number");
  for (size_t i = 0; i < params.shutter.size(); ++i) {
    const glm::mat4 m = params.shutter[i].worldToRaster * params.shutter[i].objectToWorld;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(m[c][r]))
          throw Error("dicing: shutter sample " + std::to_string(i) + " has a non-finite transform");
    objectToRaster_.push_back(m);
  }
  if (params.rasterSize.x > 0.0f && params.rasterSize.y > 0.0f) {
    if (!(params.offscreenCoarsening >= 1.0f) || !std::isfinite(params.offscreenCoarsening))
      throw Error("dicing: offscreenCoarsening " + std::to_string(params.offscreenCoarsening) + " must be >= 1");
    const float margin = 0.1f * std::max(params.rasterSize.x, params.rasterSize.y) + kOffscreenMargin;
    cull_ = true;
    lo_ = glm::vec2(-margin);
    hi_ = params.rasterSize + glm::vec2(margin);
    offscreenScale_ = 1.0f / params.offscreenCoarsening;
  }
}

float ScreenMeasure::clipLength(glm::vec4 ca, glm::vec4 cb) const {
  if (ca.w < minDepth_ && cb.w < minDepth_) return 0.0f;
  // Clip in homogeneous space, where the segment stays a straight line.
  if (ca.w < minDepth_) ca = cb + (ca - cb) * ((cb.w - minDepth_) / (cb.w - ca.w));
  if (cb.w < minDepth_) cb = ca + (cb - ca) * ((ca.w - minDepth_) / (ca.w - cb.w));
  const glm::vec2 ra(ca.x / ca.w, ca.y / ca.w);
  const glm::vec2 rb(cb.x / cb.w, cb.y / cb.w);
  const float length = glm::length(ra - rb);
  // Both ends beyond the same side of the (grown) image: the whole segment is off screen.
  if (cull_ && ((ra.x < lo_.x && rb.x < lo_.x) || (ra.x > hi_.x && rb.x > hi_.x) ||
                (ra.y < lo_.y && rb.y < lo_.y) || (ra.y > hi_.y && rb.y > hi_.y)))
    return length * offscreenScale_;
  return length;
}

float ScreenMeasure::edgePixels(const glm::vec3& a, const glm::vec3& b) const {
  float longest = 0.0f;
  for (const glm::mat4& m : objectToRaster_)
    longest = std::max(longest, clipLength(m * glm::vec4(a, 1.0f), m * glm::vec4(b, 1.0f)));
  return longest;
}

std::vector<glm::vec4> ScreenMeasure::project(const std::vector<glm::vec3>& points) const {
  std::vector<glm::vec4> out;
  out.reserve(points.size() * objectToRaster_.size());
  for (const glm::mat4& m : objectToRaster_)
    for (const glm::vec3& p : points) out.push_back(m * glm::vec4(p, 1.0f));
  return out;
}

std::vector<float> ScreenMeasure::longestEdges(const std::vector<glm::vec3>& positions,
                                               const std::vector<uint32_t>& quads) const {
  std::vector<float> longest(quads.size() / 4, 0.0f);
  const std::vector<glm::vec4> clip = project(positions);
  for (size_t s = 0; s < objectToRaster_.size(); ++s) {
    const glm::vec4* c = clip.data() + s * positions.size();
    for (size_t q = 0; q < longest.size(); ++q) {
      const uint32_t* v = &quads[4 * q];
      for (int i = 0; i < 4; ++i) {
        const uint32_t a = v[i], b = v[(i + 1) % 4];
        if (a != b) longest[q] = std::max(longest[q], clipLength(c[a], c[b]));
      }
    }
  }
  return longest;
}

}  // namespace tessellate

float maxProjectedEdgePixels(const DicedMesh& diced, const DicingParams& params) {
  const tessellate::ScreenMeasure measure(params);
  const std::vector<float> longest = measure.longestEdges(diced.positions, diced.quads);
  return longest.empty() ? 0.0f : *std::max_element(longest.begin(), longest.end());
}

glm::mat4 rasterFromCamera(const Camera& camera, const glm::mat4& cameraToWorld, int width,
                           int height) {
  const float w = static_cast<float>(width), h = static_cast<float>(height);
  const float aspect = w / h;  // square pixels, as renderer/camera.cpp traces them
  glm::mat4 proj(0.0f);  // camera space -> homogeneous raster; glm is m[column][row]
  if (camera.type == Camera::Type::kPerspective) {
    const float t = std::tan(0.5f * camera.yfov);
    // x_r = W/2 (x / (-z t aspect) + 1), y_r = H/2 (1 - y / (-z t)), w = -z.
    proj[0][0] = 0.5f * w / (t * aspect);
    proj[2][0] = -0.5f * w;
    proj[1][1] = -0.5f * h / t;
    proj[2][1] = -0.5f * h;
    proj[2][2] = -1.0f;
    proj[2][3] = -1.0f;
  } else {
    proj[0][0] = 0.5f * w / camera.xmag;
    proj[3][0] = 0.5f * w;
    proj[1][1] = -0.5f * h / camera.ymag;
    proj[3][1] = 0.5f * h;
    proj[2][2] = -1.0f;
    proj[3][3] = 1.0f;
  }
  return proj * glm::inverse(cameraToWorld);
}

}  // namespace deepref::renderer
