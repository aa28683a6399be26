// The camera model: turns a subpixel position, a lens sample and a shutter time
// into a world-space ray, for glTF perspective and orthographic cameras with an
// optional thin lens (depth of field). A moving camera is evaluated at each
// ray's own time. Every ray carries the factor that turns its parameter t into
// camera depth (distance along the view axis, positive in front), which is what
// deep samples store as Z: depth = t * depthPerT.
#pragma once

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace deepref::renderer {

struct SubpixelSample;  // renderer/sampler.h

/// A primary ray in world space.
struct CameraRay {
  glm::vec3 origin{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  ///< not unit: camera-space z component is -1
  float depthPerT = 1.0f;  ///< camera depth of the point origin + t*direction is t * depthPerT
  float tnear = 0.0f;      ///< znear expressed in t
  float tfar = 1e30f;      ///< zfar expressed in t
};

class CameraModel {
 public:
  /// `camera` placed by `scene` (its node, animated or not, or its own transform);
  /// an image of width x height pixels; shutter [open, close] in animation seconds.
  /// Throws deepref::Error for a non-positive size, fov or magnification.
  CameraModel(const Scene& scene, const Camera& camera, int width, int height, glm::vec2 shutter);

  /// The ray through raster position (x, y) in pixels (y down, (0,0) the top-left
  /// corner of the image), lens sample (u, v) in [0,1)^2 and shutter time in [0,1].
  /// Thread safe.
  CameraRay generate(float rasterX, float rasterY, float lensU, float lensV, float time) const;
  /// generate() for `count` rays of pixel (pixelX, pixelY): out[i] is the ray of raster
  /// position (pixelX + fx[i], pixelY + fy[i]) with samples[i]'s lens position and time.
  void generatePixel(int pixelX, int pixelY, const SubpixelSample* samples, size_t count, CameraRay* out) const;
  /// Whether rays depend on the samples' lens position (a perspective camera with an aperture).
  bool usesLens() const;

  /// Camera-to-world transform at shutter time `time` in [0,1].
  glm::mat4 cameraToWorld(float time) const;
  /// Animation time in seconds of shutter time `time` in [0,1].
  float animationTime(float time) const { return shutter_.x + time * (shutter_.y - shutter_.x); }
  const Camera& camera() const { return camera_; }

 private:
  /// generate()'s body, inline for generatePixel() (defined and used in camera.cpp only).
  inline CameraRay generateAt(float rasterX, float rasterY, float lensU, float lensV, float time) const;
  /// generatePixel() for a static pinhole camera (no aperture), bit for bit generateAt()'s rays.
  void pinholePixel(float x, float y, const SubpixelSample* samples, size_t count, CameraRay* out) const;
  /// pinholePixel()'s per-camera terms and its arrays of one block of rays.
  static constexpr size_t kPinholeBlock = 64;
  struct PinholeTerms {
    glm::mat3 linear{1.0f};
    glm::vec3 origin{0.0f};
    float nearNumerator = 0.0f, farNumerator = 1.0f;
    bool hasFar = false, originOk = true;
  };
  struct PinholeBlock {
    float ndcX[kPinholeBlock], ndcY[kPinholeBlock];
    float dx[kPinholeBlock], dy[kPinholeBlock], dz[kPinholeBlock];
    float depthPerT[kPinholeBlock], tnear[kPinholeBlock], tfar[kPinholeBlock];
  };
  PinholeTerms pinholeTerms() const;
  bool pinholeDirections(const PinholeTerms& terms, PinholeBlock& block, size_t n) const;
  static CameraRay blockRay(const PinholeTerms& terms, const PinholeBlock& block, size_t i) {
    CameraRay r;
    r.origin = terms.origin;
    r.direction = glm::vec3(block.dx[i], block.dy[i], block.dz[i]);
    r.depthPerT = block.depthPerT[i];
    r.tnear = block.tnear[i];
    r.tfar = block.tfar[i];
    return r;
  }
  const Scene& scene_;
  Camera camera_;
  int width_, height_;
  glm::vec2 shutter_;
  bool animated_ = false;
  glm::mat4 staticTransform_{1.0f};
  glm::vec3 staticForward_{0.0f, 0.0f, -1.0f};  ///< unit view axis of the static transform
  float tanX_ = 1.0f, tanY_ = 1.0f;
};

}  // namespace deepref::renderer
