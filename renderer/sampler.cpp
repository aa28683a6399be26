#include "renderer/sampler.h"

#include <atomic>
#include <cmath>

#include "common/error.h"
#include "common/hash.h"

namespace deepref::renderer {

namespace {

std::atomic<bool> avx2Allowed{true};  // allowAvx2LoopsForTesting()

bool cpuHasAvx2() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return has;
}

}  // namespace

bool avx2Loops() { return cpuHasAvx2() && avx2Allowed.load(std::memory_order_relaxed); }

void allowAvx2LoopsForTesting(bool allow) { avx2Allowed.store(allow, std::memory_order_relaxed); }

namespace {

// Dimensions of the hash, so that no two uses share a stream.
enum Dimension : uint32_t {
  kJitterX = 1,
  kJitterY,
  kTimeJitter,
  kLensJitterU,
  kLensJitterV,
  kTimePermutation,
  kLensPermutation,
};

// Fisher-Yates with hashed choices: a permutation of 0..n-1 for this pixel and
// dimension, into `p` (resized; no allocation once it holds n). The choice for
// element i is mix32 of the pixel's hash with i.
void permutation(int n, int x, int y, uint32_t dimension, uint32_t seed, std::vector<uint16_t>& p) {
  p.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) p[static_cast<size_t>(i)] = static_cast<uint16_t>(i);
  const uint32_t pixel = sampleHash(static_cast<uint32_t>(x), static_cast<uint32_t>(y), 0xFFFFu, 0, dimension, seed);
  for (int i = n - 1; i > 0; --i) {
    const uint32_t h = mix32(pixel ^ (static_cast<uint32_t>(i) * 0x9e3779b9U));
    const int j = static_cast<int>((static_cast<uint64_t>(h) * static_cast<uint64_t>(i + 1)) >> 32);
    std::swap(p[static_cast<size_t>(i)], p[static_cast<size_t>(j)]);
  }
}

// The largest float below each cell's upper edge, (k + 1) / 8 for k = 0..7, and below 1:
// std::nextafter once, not per sample.
struct CellLimits {
  float upper[8];
  float belowOne;
  CellLimits() {
    for (int k = 0; k < 8; ++k) upper[k] = std::nextafter(static_cast<float>(k + 1) * 0.125f, 0.0f);
    belowOne = std::nextafter(1.0f, 0.0f);
  }
};
const CellLimits kCellLimits;

// Per cell (sy * 8 + sx) of the pixel: its column sx and raster row 7 - sy as floats and the
// largest floats below their upper edges, as tables that the vectorised loops read lane by lane.
struct CellTables {
  float x[64], y[64], upperX[64], upperY[64];
  CellTables() {
    for (int cell = 0; cell < 64; ++cell) {
      const int sx = cell % 8, row = 7 - cell / 8;
      x[cell] = static_cast<float>(sx);
      y[cell] = static_cast<float>(row);
      upperX[cell] = kCellLimits.upper[sx];
      upperY[cell] = kCellLimits.upper[row];
    }
  }
};
const CellTables kCellTables;

// std::fmin(v, limit) for a limit that is never NaN, inlined.
inline float atMost(float v, float limit) { return v < limit ? v : limit; }

// The d-th number of one ray: its (pixel, cell, ray, seed) hash mixed with the dimension.
float rayFloat(uint32_t rayHash, uint32_t dimension) {
  return static_cast<float>(mix32(rayHash ^ (dimension * 0x632be5abU)) >> 8) * (1.0f / 16777216.0f);
}

}  // namespace

namespace {

// sampleHash in two parts: its state after (seed, a, b), the same for all of a pixel's
// samples, and the rest of it from that state.
uint32_t hashPrefix(uint32_t a, uint32_t b, uint32_t seed) {
  uint32_t h = mix32(seed ^ 0x9e3779b9U);
  h = mix32(h ^ a);
  return mix32(h ^ (b * 0x85ebca6bU));
}

uint32_t hashRest(uint32_t prefix, uint32_t c, uint32_t d, uint32_t e) {
  uint32_t h = mix32(prefix ^ (c * 0xc2b2ae35U));
  h = mix32(h ^ (d * 0x27d4eb2fU));
  return mix32(h ^ (e * 0x165667b1U));
}

}  // namespace

uint32_t sampleHash(uint32_t a, uint32_t b, uint32_t c, uint32_t d, uint32_t e, uint32_t seed) {
  return hashRest(hashPrefix(a, b, seed), c, d, e);
}

float sampleHashFloat(uint32_t a, uint32_t b, uint32_t c, uint32_t d, uint32_t e, uint32_t seed) {
  return static_cast<float>(sampleHash(a, b, c, d, e, seed) >> 8) * (1.0f / 16777216.0f);
}

PixelSampler::PixelSampler(int pixelX, int pixelY, int raysPerCell, uint32_t seed)
    : x_(pixelX), y_(pixelY), raysPerCell_(raysPerCell), seed_(seed) {
  if (raysPerCell < 1 || raysPerCell > 255)
    throw Error("sampler: rays per cell must be in [1, 255], got " + std::to_string(raysPerCell));
  powerOfTwo_ = (raysPerCell & (raysPerCell - 1)) == 0;
  inverseRays_ = 1.0f / static_cast<float>(rayCount());
  inverseRows_ = 1.0f / static_cast<float>(8 * raysPerCell);
  moveTo(pixelX, pixelY);
}

void PixelSampler::moveTo(int pixelX, int pixelY) {
  x_ = pixelX;
  y_ = pixelY;
  pixelHash_ = hashPrefix(static_cast<uint32_t>(x_), static_cast<uint32_t>(y_), seed_);
  permutation(rayCount(), x_, y_, kTimePermutation, seed_, timeStrata_);
  if (lens_) permutation(rayCount(), x_, y_, kLensPermutation, seed_, lensStrata_);
}

SubpixelSample PixelSampler::sample(int cell, int ray) const { return sampleAt(cell, ray); }

inline SubpixelSample PixelSampler::sampleAt(int cell, int ray) const {
  SubpixelSample s;
  s.cell = cell;
  s.ray = ray;
  const uint32_t rayHash = hashRest(pixelHash_, static_cast<uint32_t>(cell), static_cast<uint32_t>(ray), 0);
  const int sx = cell % 8, sy = cell / 8;
  // Raster y points down while sy counts from the bottom: row 7 - sy of the pixel.
  s.fx = (static_cast<float>(sx) + rayFloat(rayHash, kJitterX)) * 0.125f;
  s.fy = (static_cast<float>(7 - sy) + rayFloat(rayHash, kJitterY)) * 0.125f;
  // Keep the jittered position inside its cell despite float rounding.
  s.fx = atMost(s.fx, kCellLimits.upper[sx]);
  s.fy = atMost(s.fy, kCellLimits.upper[7 - sy]);

  const size_t index = static_cast<size_t>(cell) * static_cast<size_t>(raysPerCell_) + static_cast<size_t>(ray);
  // / n and / rows, as products when they are powers of two (the same rounding, exactly).
  const float time = static_cast<float>(timeStrata_[index]) + rayFloat(rayHash, kTimeJitter);
  s.time = powerOfTwo_ ? time * inverseRays_ : time / static_cast<float>(rayCount());
  s.time = atMost(s.time, kCellLimits.belowOne);
  if (!lens_) return s;  // lensU, lensV stay 0.5: the camera does not read them
  // Lens strata: an 8 x (8*raysPerCell) grid over the unit square.
  const int stratum = lensStrata_[index];
  const float rows = static_cast<float>(8 * raysPerCell_);
  s.lensU = (static_cast<float>(stratum % 8) + rayFloat(rayHash, kLensJitterU)) * 0.125f;
  const float v = static_cast<float>(stratum / 8) + rayFloat(rayHash, kLensJitterV);
  s.lensV = powerOfTwo_ ? v * inverseRows_ : v / rows;
  s.lensU = atMost(s.lensU, kCellLimits.belowOne);
  s.lensV = atMost(s.lensV, kCellLimits.belowOne);
  return s;
}

void PixelSampler::samplePixel(SubpixelSample* out) const {
  if (raysPerCell_ == 1 && !lens_) {
    samplePinholeCells(out);
    return;
  }
  size_t k = 0;
  for (int cell = 0; cell < 64; ++cell)
    for (int r = 0; r < raysPerCell_; ++r) out[k++] = sampleAt(cell, r);  // inlined: no call per ray
}

namespace {

// samplePinholeCells()'s numbers of the 64 cells.
struct PinholeCells {
  float fx[64], fy[64], time[64];
};

// sampleAt(cell, 0)'s hashes and float operations for every cell, in their order, as loops
// over arrays that the compiler vectorises: the same integer hashes and the same correctly
// rounded float operations lane by lane, so the same bits, 4 lanes plainly and 8 with AVX2
// (where a 32-bit product is one instruction, not SSE2's shuffles of two). The ray hashes
// (three mix32 in a chain) have a loop of their own: its 8 vectors' chains overlap, where
// one loop doing everything is bound by each vector's chain of products (152 -> 114 ns a
// pixel alone).
__attribute__((always_inline)) inline void pinholeCells(uint32_t pixelHash, const uint16_t* strata, float inverseRays,
                                                        PinholeCells& out) {
  const CellTables& c = kCellTables;
  uint32_t hashes[64];
  for (uint32_t k = 0; k < 64; ++k) hashes[k] = hashRest(pixelHash, k, 0, 0);
  for (uint32_t k = 0; k < 64; ++k) {
    const uint32_t hash = hashes[k];
    out.fx[k] = atMost((c.x[k] + rayFloat(hash, kJitterX)) * 0.125f, c.upperX[k]);
    out.fy[k] = atMost((c.y[k] + rayFloat(hash, kJitterY)) * 0.125f, c.upperY[k]);
    out.time[k] = atMost((static_cast<float>(strata[k]) + rayFloat(hash, kTimeJitter)) * inverseRays,
                         kCellLimits.belowOne);
  }
}
void pinholeCellsPlain(uint32_t pixelHash, const uint16_t* strata, float inverseRays, PinholeCells& out) {
  pinholeCells(pixelHash, strata, inverseRays, out);
}
__attribute__((target("avx2"))) void pinholeCellsAvx2(uint32_t pixelHash, const uint16_t* strata, float inverseRays,
                                                      PinholeCells& out) {
  pinholeCells(pixelHash, strata, inverseRays, out);
}

}  // namespace

// sampleAt(cell, 0) for the 64 cells of a one-ray-per-cell pixel without lens samples
// (then rayCount() = 64, a power of two: time * inverseRays_), its numbers from pinholeCells().
void PixelSampler::samplePinholeCells(SubpixelSample* out) const {
  PinholeCells cells;
  if (avx2Loops()) {
    pinholeCellsAvx2(pixelHash_, timeStrata_.data(), inverseRays_, cells);
  } else {
    pinholeCellsPlain(pixelHash_, timeStrata_.data(), inverseRays_, cells);
  }
  for (int cell = 0; cell < 64; ++cell) {
    SubpixelSample& s = out[cell];
    s.cell = cell;
    s.ray = 0;
    s.lensU = 0.5f;  // SubpixelSample's defaults: the camera reads no lens position
    s.lensV = 0.5f;
    s.fx = cells.fx[cell];
    s.fy = cells.fy[cell];
    s.time = cells.time[cell];
  }
}

void PixelSampler::setLensSamples(bool lens) {
  if (lens == lens_) return;
  lens_ = lens;
  moveTo(x_, y_);
}

void squareToDisk(float u, float v, float& x, float& y) {
  const float a = 2.0f * u - 1.0f, b = 2.0f * v - 1.0f;
  if (a == 0.0f && b == 0.0f) {
    x = y = 0.0f;
    return;
  }
  constexpr float kQuarterPi = 0.78539816339744831f;
  float r, phi;
  if (std::fabs(a) > std::fabs(b)) {
    r = a;
    phi = kQuarterPi * (b / a);
  } else {
    r = b;
    phi = 2.0f * kQuarterPi - kQuarterPi * (a / b);
  }
  x = r * std::cos(phi);
  y = r * std::sin(phi);
}

}  // namespace deepref::renderer
