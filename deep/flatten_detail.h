// Internals of the exact flattener, shared by flatten.cpp (per-pixel driver,
// subpixel grouping, legacy "over", image loop) and flatten_exact.cpp (the
// depth sweep that integrates one subpixel's samples). Not a public header:
// nothing outside deep/flatten*.cpp should include it.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "deep/sample.h"

namespace deepref::deep::detail {

/// How a sample's cumulative alpha grows with depth (docs/deep-format.md section 5).
enum class SampleKind : uint8_t {
  kPoint,   ///< a step at z
  kVolume,  ///< a(z) = 1 - (1-alpha)^x over [z, zBack]
  kHard,    ///< a(z) = alpha * x over [z, zBack]
};

/// A sanitised double-precision copy of one sample, ready for the sweep.
struct PreparedSample {
  double z = 0.0, zBack = 0.0;  ///< zBack == z for points
  double alpha = 0.0;           ///< clamped to [0,1]
  /// What the sample emits: premultiplied r, g, b and the alpha it adds to the
  /// pixel's A (its alpha, or 0 for a matte, whose colour is also 0).
  double emit[4] = {0.0, 0.0, 0.0, 0.0};
  SampleKind kind = SampleKind::kPoint;
  bool additive = false;
  bool matte = false;
  uint64_t mask = 0;   ///< subpixel bits; 0 = covers every subpixel
  uint32_t flags = 0;  ///< raw flag bits, for the canonical order only
  double u = 0.0;      ///< optical depth -log1p(-alpha) (+inf for alpha 1)
  double v = 1.0;      ///< u / alpha (1 for alpha 0): a volume's colour weight per unit of da

  /// Recomputes u and v after alpha changed.
  void updateOpticalDepth() {
    u = alpha < 1.0 ? -std::log1p(-alpha) : std::numeric_limits<double>::infinity();
    v = alpha > 0.0 ? u / alpha : 1.0;
  }
};

/// Scratch buffers reused across pixels (one set per thread): no heap
/// allocation per pixel or subpixel once they have grown.
struct FlattenScratch {
  std::vector<PreparedSample> prepared;  ///< the pixel's samples, canonical order
  std::vector<PreparedSample> subset;    ///< the samples covering one subpixel group
  std::vector<double> bounds;            ///< sorted unique depth boundaries
  std::vector<size_t> active;            ///< indices into `subset` of open volumes / hards
  std::vector<double> hardF0, hardF1;    ///< open hard samples' factors (1 - a) at an interval's ends
  std::vector<double> hardIntegrals;     ///< per open hard sample: the integral without its own factor
  std::vector<double> suffix;            ///< suffix products at one quadrature node
};

/// The flattened result of one subpixel (or one group of identical subpixels), in double.
struct SubpixelResult {
  double rgba[4] = {0.0, 0.0, 0.0, 0.0};
};

/// Copies, sanitises and canonically sorts one pixel's samples into scratch.prepared:
/// NaN depths dropped, alpha clamped to [0,1], alpha-1 volumes kept as volumes,
/// an infinite end turns the sample into a point at z. Returns the pixel depth
/// (nearest z of a non-matte sample with alpha > 0, +inf when none).
float preparePixel(const DeepSample* samples, size_t count, FlattenScratch& scratch);

/// Exact flattening of the samples in scratch.subset (all covering the same
/// subpixel, in canonical order); uses the other scratch buffers.
SubpixelResult flattenSubset(FlattenScratch& scratch);

/// OpenEXR's rule for merging two coincident point samples (alpha a1, a2;
/// emission vectors e1, e2), result written to (a1, e1).
void mergeCoincident(double& a1, double e1[4], double a2, const double e2[4]);

}  // namespace deepref::deep::detail
