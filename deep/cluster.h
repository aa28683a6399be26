// Sample collapsing (DigiPro 2015): the fragments of one pixel (every hit of
// its 8x8 x raysPerCell rays) become a few masked deep samples. Unclustered
// mode turns every fragment into its own sample, which flattens to exactly what
// the rays saw (with several rays per cell, each weighted by its share of the
// cell). See docs/clustering.md for the maths and the measured defaults.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "deep/fragment.h"
#include "deep/sample.h"

namespace deepref::deep {

/// Most rays per subpixel cell: a fragment's ray index is 8 bits (deep::Fragment::ray).
inline constexpr int kMaxRaysPerCell = 255;

struct ClusterSettings {
  bool enabled = true;            ///< false: one sample per fragment (the naive output)
  int raysPerCell = 1;            ///< rays traced in each of the 64 cells, 1..kMaxRaysPerCell
  float depthTolerance = 0.05f;   ///< relative: a surface cluster's depth range stays within depthTolerance * z
  float normalAngleDegrees = 30;  ///< largest angle between normals that join
  float colorTolerance = 0.05f;   ///< largest difference of premultiplied RGBA that joins
  int maxSamples = 0;             ///< cap on samples per pixel, 0 = no cap
  /// Bound on |flatten(pixel) - exact composite| per channel R G B A, enforced by
  /// clusterPixelBounded() (docs/clustering.md "The error bound"); 0 = unclustered output.
  float maxError = 1e-3f;
  /// Relative: volume pieces join only when both their ends lie within this times z of
  /// the cluster's; 0 = the overlap rule alone. Set by the refinement of clusterPixelBounded().
  float volumeEndTolerance = 0.0f;
  /// Relative: a hard-surface cluster's cells are split into depth bands this times z wide,
  /// one sample each, so that no sample's [Z, ZBack] is wider; 0 = no bands (docs/clustering.md
  /// "Depth bands").
  float depthBand = 0.0f;
};

struct ClusteredPixel {
  std::vector<DeepSample> samples;    ///< sorted by (z, zBack)
  std::vector<uint32_t> objectIds;    ///< one per sample
  /// For each input fragment (input order), the index of the output sample that
  /// holds it, or -1 when it was dropped as invisible (hidden on every ray of its cell).
  std::vector<int32_t> fragmentSample;
  void clear() { samples.clear(); objectIds.clear(); fragmentSample.clear(); }
};

/// Turns one pixel's fragments into masked samples. Fragments may come in any
/// order. Thread safe; the result depends only on the fragments and settings.
/// Throws deepref::Error naming the fragment for a cell outside 0..63, a ray
/// index not below raysPerCell, a NaN depth, zBack < z or non-finite colour.
void clusterPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                  ClusteredPixel& out);

/// The two paths of clusterPixel(), apart, so that tests can hold them against each
/// other (the fragments must have passed clusterPixel()'s checks). clusterPixel() takes
/// the fast path for the common pixel and the general best-fit clustering otherwise;
/// the fast path's output is the general path's bit for bit.
namespace cluster_paths {
/// The general best-fit clustering (without the fast path).
void general(const Fragment* fragments, size_t count, const ClusterSettings& settings, ClusteredPixel& out);
/// general() without its shortcuts (the canonical order by comparison sort alone, the
/// one-ray coverage group by the general per-cell loop): the reference the tests hold
/// general() against.
void generalReference(const Fragment* fragments, size_t count, const ClusterSettings& settings, ClusteredPixel& out);
/// The fast path: true, with `out` what general() gives, when raysPerCell is 1 and the
/// pixel is one hard surface of one object with one fragment per cell whose depths,
/// colours and normals let best fit put every fragment into one cluster in any order
/// (docs/clustering.md "The fast path"); false (out cleared) otherwise.
bool singleSurface(const Fragment* fragments, size_t count, const ClusterSettings& settings, ClusteredPixel& out);
/// The general path's canonical order: the indices of the fragments not hidden behind
/// opaque hits of their own ray, sorted by (z, zBack, cell, ray, hit, then every other
/// field, then index), -0 as +0.
void canonicalOrder(const Fragment* fragments, size_t count, int raysPerCell, std::vector<size_t>& order);
/// canonicalOrder() by the general path's one pass over fragments in traced order (list by
/// list in increasing cell * raysPerCell + ray, each ray's hits strictly increasing in (z,
/// zBack, hit)) that also checks them: true with `order` canonicalOrder()'s when the fragments
/// come so and pass clusterPixel()'s checks; false otherwise (then clusterPixel() takes the
/// separate checks, lists and order).
bool tracedOrder(const Fragment* fragments, size_t count, int raysPerCell, std::vector<size_t>& order);
}  // namespace cluster_paths

/// What clusterPixelBounded() did to one pixel.
struct BoundOutcome {
  float flat[4] = {0, 0, 0, 0};  ///< flattenPixel(out) R G B A
  double error = 0.0;            ///< max over R G B A of |flat - target|
  int level = 0;                 ///< 0: first clustering kept; 1, 2: tighter tolerances; 3: cells split out; 4: unclustered
  size_t firstSamples = 0;       ///< samples of the first clustering (out has at least as many when refined)
};

/// clusterPixel(), then verified: flattenPixel(out) must lie within settings.maxError
/// of `target` (the exact per-ray composite, R G B A) in every channel. Where it does
/// not, the pixel is clustered again more finely: tolerances / 4, then / 16, then the
/// cells with the largest error emitted unclustered (1, 2, 4, ... cells; unclustered
/// cells are exact), finally everything unclustered (exact to float round-off).
/// maxError 0 (or enabled false) gives the unclustered output at once. Deterministic.
BoundOutcome clusterPixelBounded(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                                 const float target[4], ClusteredPixel& out);

}  // namespace deepref::deep
