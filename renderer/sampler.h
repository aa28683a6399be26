// Stratified, stateless sampling of one pixel's 8x8 subpixel cells. Every
// number is a hash of (pixel x, pixel y, cell, ray index, dimension, seed), so
// a ray's position, time and lens sample do not depend on which thread traced
// it or in which order tiles ran: renders are bit-identical for any thread
// count. Times over the shutter and lens positions are stratified over the
// pixel's 64 x raysPerCell rays through a per-pixel permutation of the strata,
// so motion blur and defocus spread evenly over the subpixel mask.
#pragma once

#include <cstdint>
#include <vector>

namespace deepref::renderer {

/// A 32-bit hash of five integers and a seed (a finaliser-quality mix); pure.
uint32_t sampleHash(uint32_t a, uint32_t b, uint32_t c, uint32_t d, uint32_t e, uint32_t seed);
/// The hash as a float uniformly in [0, 1) (24 random bits).
float sampleHashFloat(uint32_t a, uint32_t b, uint32_t c, uint32_t d, uint32_t e, uint32_t seed);

/// Where and when one ray of a pixel looks.
struct SubpixelSample {
  int cell = 0;        ///< SubpixelMask bit index: sy*8 + sx, sy counted from the BOTTOM
  int ray = 0;         ///< index of the ray inside its cell
  float fx = 0.5f;     ///< raster position inside the pixel, [0,1), x to the right
  float fy = 0.5f;     ///< raster position inside the pixel, [0,1), y DOWN (image rows)
  float time = 0.5f;   ///< shutter time in [0,1)
  float lensU = 0.5f;  ///< lens position in [0,1)^2 (mapped to the aperture disk by the camera)
  float lensV = 0.5f;
};

/// The samples of one pixel: each ray hashes (pixel, cell, ray, seed) once and
/// mixes that with the dimension for each number. Build one per pixel (cheap: one permutation of
/// 64 x raysPerCell strata per dimension); const methods are thread safe.
class PixelSampler {
 public:
  /// `raysPerCell` in [1, 255]; `seed` changes every random number.
  PixelSampler(int pixelX, int pixelY, int raysPerCell, uint32_t seed);
  /// The same sampler for another pixel, as if built anew, reusing its buffers
  /// (no allocation: the render loop keeps one per thread).
  void moveTo(int pixelX, int pixelY);

  int raysPerCell() const { return raysPerCell_; }
  int rayCount() const { return 64 * raysPerCell_; }
  /// Ray `ray` of cell `cell`: jittered uniformly inside the cell; time and lens stratified.
  SubpixelSample sample(int cell, int ray) const;
  /// Every ray of the pixel, out[cell * raysPerCell + ray] = sample(cell, ray) (rayCount() of them).
  void samplePixel(SubpixelSample* out) const;
  /// false: the lens positions are not drawn (lensU = lensV = 0.5 in every sample), for a
  /// camera that does not read them (CameraModel::usesLens); every other number is the
  /// same. Default true.
  void setLensSamples(bool lens);

 private:
  /// sample()'s body, inline for samplePixel() (defined and used in sampler.cpp only).
  inline SubpixelSample sampleAt(int cell, int ray) const;
  /// samplePixel() with one ray per cell and no lens samples, in vectorisable loops.
  void samplePinholeCells(SubpixelSample* out) const;
  int x_, y_, raysPerCell_;
  uint32_t seed_;
  uint32_t pixelHash_ = 0;  ///< sampleHash's state after (seed, x, y), set by moveTo
  bool lens_ = true;        ///< draw lens positions (setLensSamples)
  bool powerOfTwo_ = true;  ///< raysPerCell is a power of two: / rayCount() and / (8 raysPerCell) as products
  float inverseRays_ = 1.0f, inverseRows_ = 1.0f;
  std::vector<uint16_t> timeStrata_;  ///< stratum of sample index cell*raysPerCell+ray
  std::vector<uint16_t> lensStrata_;
};

/// Whether the per-ray loops built twice, plainly (SSE2) and for AVX2 (8 lanes; no FMA, so
/// the same operations round the same way), take their AVX2 build: the CPU has AVX2 (asked
/// once) and no test turned it off. Both builds give the same bits.
bool avx2Loops();
/// For tests: false makes those loops take their plain build; true gives back the CPU's choice.
void allowAvx2LoopsForTesting(bool allow);

/// Concentric (Shirley-Chiu) map of [0,1)^2 onto the unit disk; writes x, y in [-1,1].
void squareToDisk(float u, float v, float& x, float& y);

}  // namespace deepref::renderer
