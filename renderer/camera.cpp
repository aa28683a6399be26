#include "renderer/camera.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <cstdint>
#include <sstream>

#include "common/error.h"
#include "renderer/scene/render_limits.h"
#include "renderer/sampler.h"

namespace deepref::renderer {

namespace {

/// The thin lens within render_limits.h: aperture radius in kApertureRadius,
/// and with an aperture a focus distance in kFocusDistance.
void checkLens(const std::string& where, const Camera& camera) {
  const bool aperture = limits::kApertureRadius.contains(camera.apertureRadius);
  if (!aperture || (camera.apertureRadius > 0.0f && !limits::kFocusDistance.contains(camera.focusDistance))) {
    std::ostringstream m;
    m << where << ": aperture radius " << camera.apertureRadius << " / focus distance " << camera.focusDistance
      << " are not valid (aperture radius in [" << limits::kApertureRadius.min << ", " << limits::kApertureRadius.max
      << "], with an aperture a focus distance in [" << limits::kFocusDistance.min << ", "
      << limits::kFocusDistance.max << "])";
    throw Error(m.str());
  }
}

/// What Embree accepts (renderer/accel checks it again): coordinates and
/// direction components within 1.8e18, tnear and tfar not NaN.
bool traceable(const CameraRay& r) {
  const float big = 1.8e18f;
  for (int k = 0; k < 3; ++k)
    if (!(std::fabs(r.origin[k]) <= big && std::fabs(r.direction[k]) <= big)) return false;
  return r.tnear >= 0.0f && !std::isnan(r.tfar);
}

}  // namespace

CameraModel::CameraModel(const Scene& scene, const Camera& camera, int width, int height, glm::vec2 shutter)
    : scene_(scene), camera_(camera), width_(width), height_(height), shutter_(shutter) {
  const std::string where = "camera " + quotedName(camera.name);
  if (width <= 0 || height <= 0)
    throw Error(where + ": image size " + std::to_string(width) + "x" + std::to_string(height) + " is not positive");
  if (!(shutter.y >= shutter.x) || !std::isfinite(shutter.x) || !std::isfinite(shutter.y))
    throw Error(where + ": shutter [" + std::to_string(shutter.x) + ", " + std::to_string(shutter.y) +
                "] is not an interval");
  if (camera.type == Camera::Type::kPerspective) {
    if (!(camera.yfov > 0.0f && camera.yfov < 3.14159f))
      throw Error(where + ": yfov " + std::to_string(camera.yfov) + " is not in (0, pi)");
    tanY_ = std::tan(0.5f * camera.yfov);
    // Square pixels: the horizontal extent follows the image's aspect ratio.
    tanX_ = tanY_ * static_cast<float>(width) / static_cast<float>(height);
  } else if (!(camera.xmag > 0.0f && camera.ymag > 0.0f)) {
    throw Error(where + ": orthographic xmag/ymag " + std::to_string(camera.xmag) + "/" +
                std::to_string(camera.ymag) + " must be positive");
  }
  checkLens(where, camera);
  animated_ = camera.node >= 0 && scene.isAnimated(camera.node);
  staticTransform_ = camera.node >= 0 ? scene.worldTransform(camera.node, shutter.x) : camera.transform;
  staticForward_ = glm::normalize(glm::mat3(staticTransform_) * glm::vec3(0.0f, 0.0f, -1.0f));
  if (!std::isfinite(glm::dot(staticForward_, staticForward_)))
    throw Error(where + ": its transform is not finite or not invertible");
  const glm::vec3 position(staticTransform_[3]);
  if (!(glm::length(position) <= float(limits::kWorldSize)))
    throw Error(where + ": its position is beyond the world-size limit of " +
                std::to_string(int64_t(limits::kWorldSize)) + " scene units");
}

glm::mat4 CameraModel::cameraToWorld(float time) const {
  if (!animated_) return staticTransform_;
  return scene_.worldTransform(camera_.node, animationTime(time));
}

CameraRay CameraModel::generate(float rasterX, float rasterY, float lensU, float lensV, float time) const {
  return generateAt(rasterX, rasterY, lensU, lensV, time);
}

__attribute__((always_inline)) inline CameraRay CameraModel::generateAt(float rasterX, float rasterY, float lensU, float lensV, float time) const {
  const float ndcX = 2.0f * rasterX / static_cast<float>(width_) - 1.0f;
  const float ndcY = 1.0f - 2.0f * rasterY / static_cast<float>(height_);
  glm::vec3 origin(0.0f), direction(0.0f, 0.0f, -1.0f);
  if (camera_.type == Camera::Type::kPerspective) {
    direction = glm::vec3(ndcX * tanX_, ndcY * tanY_, -1.0f);
    if (camera_.apertureRadius > 0.0f) {
      // Thin lens: every lens point sees the point on the focus plane sharp.
      float dx, dy;
      squareToDisk(lensU, lensV, dx, dy);
      origin = glm::vec3(dx * camera_.apertureRadius, dy * camera_.apertureRadius, 0.0f);
      const glm::vec3 focus = direction * camera_.focusDistance;
      direction = (focus - origin) / camera_.focusDistance;  // keeps z = -1
    }
  } else {
    origin = glm::vec3(ndcX * camera_.xmag, ndcY * camera_.ymag, 0.0f);
  }
  const glm::mat4& m = animated_ ? scene_.worldTransform(camera_.node, animationTime(time)) : staticTransform_;
  const glm::mat3 linear(m);
  CameraRay ray;
  ray.origin = glm::vec3(m * glm::vec4(origin, 1.0f));
  ray.direction = linear * direction;
  const glm::vec3 forward =
      animated_ ? glm::normalize(linear * glm::vec3(0.0f, 0.0f, -1.0f)) : staticForward_;
  ray.depthPerT = glm::dot(ray.direction, forward);
  if (!(ray.depthPerT > 0.0f)) ray.depthPerT = 1e-30f;
  ray.tnear = std::fmax(camera_.znear, 0.0f) / ray.depthPerT;
  ray.tfar = camera_.zfar > 0.0f && std::isfinite(camera_.zfar) ? camera_.zfar / ray.depthPerT : 1e30f;
  if (!traceable(ray))
    throw Error("camera " + quotedName(camera_.name) + ": a ray at raster (" + std::to_string(rasterX) + ", " +
                std::to_string(rasterY) + ") and time " + std::to_string(time) +
                " is not finite or beyond what the tracer accepts (transform, lens or animation values too large)");
  return ray;
}

namespace {

/// x / d as a product when d is a power of two (then x * (1 / d) rounds the same exact
/// value x / d does, for every x), else the division itself.
struct ExactDivisor {
  explicit ExactDivisor(float d) : d(d) {
    int e = 0;
    power = std::isfinite(d) && d > 0.0f && std::frexp(d, &e) == 0.5f && e > -120 && e < 120;
    inverse = power ? 1.0f / d : 0.0f;
  }
  float divide(float x) const { return power ? x * inverse : x / d; }
  float d, inverse;
  bool power;
};

/// v[i] = d.divide(v[i]) for i < n, as one loop of products or of divisions.
void divideAll(const ExactDivisor& d, float* v, size_t n) {
  if (d.power) {
    for (size_t i = 0; i < n; ++i) v[i] = v[i] * d.inverse;
  } else {
    for (size_t i = 0; i < n; ++i) v[i] = v[i] / d.d;
  }
}

}  // namespace

bool CameraModel::usesLens() const {
  return camera_.type == Camera::Type::kPerspective && camera_.apertureRadius > 0.0f;
}

void CameraModel::generatePixel(int pixelX, int pixelY, const SubpixelSample* samples, size_t count,
                                CameraRay* out) const {
  const float x = static_cast<float>(pixelX), y = static_cast<float>(pixelY);
  if (animated_ || camera_.type != Camera::Type::kPerspective || camera_.apertureRadius > 0.0f) {
    for (size_t i = 0; i < count; ++i) {
      const SubpixelSample& s = samples[i];
      out[i] = generateAt(x + s.fx, y + s.fy, s.lensU, s.lensV, s.time);  // inlined: no call per ray
    }
    return;
  }
  pinholePixel(x, y, samples, count, out);
}

// generateAt() for a static pinhole camera, its per-camera terms out of the loop: the same
// operations on the same values, so the same bits (a division by a power of two is the
// product with its exact inverse; znear 0 gives tnear +0). The rays go block by block
// through arrays, one quantity per loop, which the compiler vectorises (SSE2, four rays per
// division: the same correctly rounded quotients as one by one); the tracer's check of
// every ray (traceable()) is one combined flag per block, and only a block that fails
// it is searched for the ray to name.
void CameraModel::pinholePixel(float x, float y, const SubpixelSample* samples, size_t count, CameraRay* out) const {
  const ExactDivisor w(static_cast<float>(width_)), h(static_cast<float>(height_));
  const PinholeTerms terms = pinholeTerms();
  for (size_t b = 0; b < count; b += kPinholeBlock) {
    const size_t n = std::min(kPinholeBlock, count - b);
    PinholeBlock block;
    for (size_t i = 0; i < n; ++i) {
      block.ndcX[i] = 2.0f * (x + samples[b + i].fx);
      block.ndcY[i] = 2.0f * (y + samples[b + i].fy);
    }
    divideAll(w, block.ndcX, n);
    divideAll(h, block.ndcY, n);
    for (size_t i = 0; i < n; ++i) {
      block.ndcX[i] = block.ndcX[i] - 1.0f;
      block.ndcY[i] = 1.0f - block.ndcY[i];
    }
    if (pinholeDirections(terms, block, n)) {
      for (size_t i = 0; i < n; ++i)
        if (!traceable(blockRay(terms, block, i)))
          throw Error("camera " + quotedName(camera_.name) + ": a ray at raster (" +
                      std::to_string(x + samples[b + i].fx) + ", " + std::to_string(y + samples[b + i].fy) +
                      ") and time " + std::to_string(samples[b + i].time) +
                      " is not finite or beyond what the tracer accepts (transform, lens or animation values too "
                      "large)");
    }
    // Field by field into the caller's rays (a ray built aside and copied as whole 16-byte
    // words would stall on its own partial stores).
    for (size_t i = 0; i < n; ++i) {
      CameraRay& r = out[b + i];
      r.origin = terms.origin;
      r.direction.x = block.dx[i];
      r.direction.y = block.dy[i];
      r.direction.z = block.dz[i];
      r.depthPerT = block.depthPerT[i];
      r.tnear = block.tnear[i];
      r.tfar = block.tfar[i];
    }
  }
}

CameraModel::PinholeTerms CameraModel::pinholeTerms() const {
  PinholeTerms t;
  t.linear = glm::mat3(staticTransform_);
  t.origin = glm::vec3(staticTransform_ * glm::vec4(glm::vec3(0.0f), 1.0f));
  const float znear = std::fmax(camera_.znear, 0.0f);
  t.nearNumerator = znear > 0.0f ? znear : 0.0f;  // +0 / depthPerT (> 0) is the +0 generateAt() writes
  t.hasFar = camera_.zfar > 0.0f && std::isfinite(camera_.zfar);
  t.farNumerator = t.hasFar ? camera_.zfar : 1.0f;
  t.originOk = std::fabs(t.origin.x) <= 1.8e18f && std::fabs(t.origin.y) <= 1.8e18f && std::fabs(t.origin.z) <= 1.8e18f;
  return t;
}

// Directions, depthPerT, tnear and tfar of block.ndc*[0, n); true when a ray fails traceable().
bool CameraModel::pinholeDirections(const PinholeTerms& t, PinholeBlock& block, size_t n) const {
  const glm::mat3& m = t.linear;
  for (size_t i = 0; i < n; ++i) {
    // glm's mat3 * vec3 and dot, written out in their order of operations.
    const float vx = block.ndcX[i] * tanX_, vy = block.ndcY[i] * tanY_, vz = -1.0f;
    const float dx = m[0][0] * vx + m[1][0] * vy + m[2][0] * vz;
    const float dy = m[0][1] * vx + m[1][1] * vy + m[2][1] * vz;
    const float dz = m[0][2] * vx + m[1][2] * vy + m[2][2] * vz;
    block.dx[i] = dx;
    block.dy[i] = dy;
    block.dz[i] = dz;
    const float along = dx * staticForward_.x + dy * staticForward_.y + dz * staticForward_.z;
    block.depthPerT[i] = along > 0.0f ? along : 1e-30f;  // as !(along > 0) -> 1e-30, NaN included
  }
  for (size_t i = 0; i < n; ++i) block.tnear[i] = t.nearNumerator / block.depthPerT[i];
  if (t.hasFar) {
    for (size_t i = 0; i < n; ++i) block.tfar[i] = t.farNumerator / block.depthPerT[i];
  } else {
    for (size_t i = 0; i < n; ++i) block.tfar[i] = 1e30f;
  }
  const float big = 1.8e18f;
  int bad = t.originOk ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    const int ok = (std::fabs(block.dx[i]) <= big) & (std::fabs(block.dy[i]) <= big) &
                   (std::fabs(block.dz[i]) <= big) & (block.tnear[i] >= 0.0f) & (block.tfar[i] == block.tfar[i]);
    bad |= ok ^ 1;
  }
  return bad != 0;
}

}  // namespace deepref::renderer
