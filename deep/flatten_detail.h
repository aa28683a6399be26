// Internals of the exact flattener, shared by flatten.cpp (per-pixel driver,
// subpixel grouping, legacy "over", image loop) and flatten_exact.cpp (the
// depth sweep that integrates one subpixel's samples). Not a public header:
// nothing outside deep/flatten*.cpp should include it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "deep/sample.h"
#include "deep/sample_model.h"

namespace deepref::deep::detail {

/// A sanitised double-precision copy of one sample, ready for the sweep.
struct PreparedSample {
  /// User-provided, so that emplace_back() runs the member initialisers below without first
  /// zero-filling the whole object (value-initialisation of an implicit constructor does).
  PreparedSample() {}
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
  double u = 0.0;      ///< optical depth opticalDepth(alpha) (+inf for alpha 1)
  double v = 1.0;      ///< u / alpha (1 for alpha 0): a volume's colour weight per unit of da
  double invLength = 0.0;  ///< 1 / (zBack - z) for a volume or hard sample (0 for points)
  double weight = 1.0;  ///< an additive sample's coverage weight (1 for the others)
  int group = -1;       ///< additive group within the subpixel (flattenSubset), -1 for the others

  /// Recomputes u and v after alpha changed.
  void updateOpticalDepth() {
    u = opticalDepth(alpha);
    v = opticalDepthPerAlpha(alpha, u);
  }
};

/// Two doubles on one SSE2 lane pair (GCC's vector extension): the sweep keeps r, g, b and the
/// alpha added as two of them; lane-wise + and * are the scalar IEEE operations.
using Pair = double __attribute__((vector_size(16)));

/// An open volume in the sweep: between two boundaries its depth fraction grows linearly, by
/// (d1 - d0) / (zBack - z), so its optical depth and emission per unit depth are constants.
struct OpenVolume {
  Pair rateRg = {0.0, 0.0}, rateBa = {0.0, 0.0};  ///< emission per unit depth and unit integral: emit v / (zBack - z)
  double back = 0.0;     ///< zBack
  double density = 0.0;  ///< optical depth per unit depth u / (zBack - z)
};

/// An open hard sample in the sweep, its depth fraction at the sweep's depth and its factor 1 - alpha x there.
struct OpenHard {
  const PreparedSample* p = nullptr;
  double x = 0.0, f = 1.0;
};

/// Scratch buffers reused across pixels (one set per thread): no heap
/// allocation per pixel or subpixel once they have grown.
struct FlattenScratch {
  std::vector<PreparedSample> unsorted;  ///< the pixel's samples in stored order (NaN depths dropped)
  std::vector<const PreparedSample*> prepared;  ///< the same in canonical order (pointers into `unsorted`)
  std::vector<const PreparedSample*> refs;  ///< the samples covering one subpixel group (in `unsorted`)
  std::vector<PreparedSample> subset;    ///< a copy of them when some is additive (the grouping edits them)
  bool subsetAdditive = false;           ///< some sample of `refs` is additive
  bool subsetPointsOnly = false;         ///< every sample of `refs` is a point
  std::vector<OpenVolume> openVolumes;   ///< the sweep's open volumes
  std::vector<OpenHard> openHards;       ///< the sweep's open hard samples
  std::vector<double> hardDx;            ///< open hard samples' steps in fraction over an interval
  std::vector<double> hardF0, hardF1;    ///< open hard samples' factors (1 - a) at an interval's ends
  std::vector<double> hardIntegrals;     ///< per open hard sample: the integral without its own factor
  std::vector<double> suffix;            ///< suffix products at one quadrature node
};

/// The flattened result of one subpixel (or one group of identical subpixels), in double.
struct SubpixelResult {
  double rgba[4] = {0.0, 0.0, 0.0, 0.0};
};

/// Copies and sanitises one pixel's samples into scratch.unsorted and puts pointers to them in
/// canonical order into scratch.prepared:
/// NaN depths dropped, alpha clamped to [0,1], alpha-1 volumes kept as volumes,
/// an infinite end turns the sample into a point at z. Returns the pixel depth
/// (nearest z of a non-matte sample with alpha > 0, +inf when none).
float preparePixel(const DeepSample* samples, size_t count, FlattenScratch& scratch);

/// Coincident additive samples (same range, kind and matte bit) summed into one,
/// alpha clamped to 1, weights added; then the additive groups numbered in depth
/// order (PreparedSample::group). True when some group needs the grouped sweep:
/// it has two or more members or a volume member of weight below 1 (a weight
/// below the sample's alpha is raised to the alpha). Otherwise every additive sample composites
/// exactly like an independent sample of its stored alpha.
bool formAdditiveGroups(std::vector<PreparedSample>& subset);

/// The exact flattening of a subpixel whose additive samples form groups
/// (docs/flattening.md, "Additive groups"): each group is one independent unit
/// whose members stand side by side in fractions of the subpixel.
SubpixelResult flattenGrouped(const std::vector<PreparedSample>& subset);

/// Exact flattening of the first `count` samples scratch.refs points to (all covering the same
/// subpixel, in canonical order); uses the other scratch buffers.
SubpixelResult flattenSubset(FlattenScratch& scratch, size_t count);

}  // namespace deepref::deep::detail
