// The clustering error bound (docs/clustering.md "The error bound"): a pixel is
// clustered, flattened with the contract's flattener and compared with the
// exact per-ray composite; where it is off by more than ClusterSettings::maxError
// it is clustered again more finely, down to unclustered output, which is exact.
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "deep/cluster.h"
#include "deep/cluster_detail.h"
#include "deep/flatten.h"

namespace deepref::deep {
namespace {

/// Per-thread buffers of the refinement (only pixels that fail the bound use them).
struct BoundScratch {
  std::vector<Fragment> rest, exact;        ///< the fragments of clustered / unclustered cells
  std::vector<size_t> restIndex, exactIndex;  ///< their indices in the pixel's fragment list
  ClusteredPixel clustered, split, unclustered;
  std::vector<DeepSample> cell;             ///< flattenSubpixel()'s scratch
  std::vector<std::pair<double, int>> cellError;
  detail::SortScratch sort;
};

BoundScratch& boundScratch() {
  thread_local BoundScratch scratch;
  return scratch;
}

/// Flattens `p` into flat[] and returns the largest |flat - target| over R G B A.
double measure(const ClusteredPixel& p, const float target[4], float flat[4]) {
  const FlatPixel f = flattenPixel(p.samples.data(), p.samples.size());
  flat[0] = f.r, flat[1] = f.g, flat[2] = f.b, flat[3] = f.a;
  double e = 0.0;
  for (int c = 0; c < 4; ++c) e = std::max(e, std::fabs(static_cast<double>(flat[c]) - static_cast<double>(target[c])));
  return e;
}

/// Depth and colour tolerances divided by `factor` (the normal angle only steers which
/// fragments join; colour differences are what the error comes from).
ClusterSettings tightened(const ClusterSettings& s, float factor) {
  ClusterSettings t = s;
  t.depthTolerance = s.depthTolerance / factor;
  t.colorTolerance = s.colorTolerance / factor;
  t.volumeEndTolerance = s.depthTolerance / factor;  // volume pieces that end apart stay apart
  return t;
}

ClusterSettings unclusteredSettings(const ClusterSettings& s) {
  ClusterSettings u = s;
  u.enabled = false;
  return u;
}

/// Appends the samples of `part` (clustered from the fragments `index` names) to `out`.
void append(const ClusteredPixel& part, const std::vector<size_t>& index, ClusteredPixel& out) {
  const int32_t base = static_cast<int32_t>(out.samples.size());
  out.samples.insert(out.samples.end(), part.samples.begin(), part.samples.end());
  out.objectIds.insert(out.objectIds.end(), part.objectIds.begin(), part.objectIds.end());
  for (size_t k = 0; k < index.size(); ++k)
    if (part.fragmentSample[k] >= 0) out.fragmentSample[index[k]] = base + part.fragmentSample[k];
}

/// The cells in `exactCells` unclustered (each cell's output depends on its own
/// fragments only, so they stay exact), the other cells' fragments clustered.
void splitPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings, uint64_t exactCells,
                BoundScratch& s, ClusteredPixel& out) {
  s.rest.clear(), s.exact.clear(), s.restIndex.clear(), s.exactIndex.clear();
  for (size_t i = 0; i < count; ++i) {
    const bool exact = (exactCells >> fragments[i].cell) & 1u;
    (exact ? s.exact : s.rest).push_back(fragments[i]);
    (exact ? s.exactIndex : s.restIndex).push_back(i);
  }
  clusterPixel(s.rest.data(), s.rest.size(), settings, s.clustered);
  clusterPixel(s.exact.data(), s.exact.size(), unclusteredSettings(settings), s.split);
  out.clear();
  out.fragmentSample.assign(count, -1);
  append(s.clustered, s.restIndex, out);
  append(s.split, s.exactIndex, out);
  detail::sortByDepth(out, s.sort);
}

/// s.cellError: the cells where `p` differs from the exact pixel, largest error
/// first (max over R G B A of the cell flattened alone), ties by cell index.
void rankCells(const ClusteredPixel& p, const ClusteredPixel& exact, BoundScratch& s) {
  s.cellError.clear();
  for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
    const FlatPixel a = flattenSubpixel(p.samples.data(), p.samples.size(), bit, s.cell);
    const FlatPixel b = flattenSubpixel(exact.samples.data(), exact.samples.size(), bit, s.cell);
    const double e = std::max({std::fabs(double(a.r) - b.r), std::fabs(double(a.g) - b.g),
                               std::fabs(double(a.b) - b.b), std::fabs(double(a.a) - b.a)});
    if (e > 0.0) s.cellError.emplace_back(e, bit);
  }
  std::sort(s.cellError.begin(), s.cellError.end(), [](const auto& x, const auto& y) {
    return x.first != y.first ? x.first > y.first : x.second < y.second;
  });
}

/// Level 3: the worst 1, then 2, 4, ... more cells of `out` (clustered with `tight`,
/// ranked again after each step) split out unclustered until the bound holds; false
/// when it still does not once every cell in error would be split.
bool splitWorstCells(const Fragment* fragments, size_t count, const ClusterSettings& tight, const float target[4],
                     BoundScratch& s, ClusteredPixel& out, BoundOutcome& o) {
  uint64_t cells = 0;
  for (size_t take = 1;; take *= 2) {
    rankCells(out, s.unclustered, s);  // split cells are exact: never ranked again
    if (s.cellError.size() <= take) return false;
    for (size_t k = 0; k < take; ++k) cells |= uint64_t{1} << s.cellError[k].second;
    splitPixel(fragments, count, tight, cells, s, out);
    o.error = measure(out, target, o.flat);
    if (o.error <= tight.maxError) return true;
  }
}

}  // namespace

BoundOutcome clusterPixelBounded(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                                 const float target[4], ClusteredPixel& out) {
  BoundOutcome o;
  const bool unclustered = !settings.enabled || !(settings.maxError > 0.0f);
  clusterPixel(fragments, count, unclustered ? unclusteredSettings(settings) : settings, out);
  o.firstSamples = out.samples.size();
  o.error = measure(out, target, o.flat);
  if (unclustered || o.error <= settings.maxError) return o;
  const float factors[2] = {4.0f, 32.0f};
  for (int level = 1; level <= 2; ++level) {
    clusterPixel(fragments, count, tightened(settings, factors[level - 1]), out);
    o.error = measure(out, target, o.flat);
    o.level = level;
    if (o.error <= settings.maxError) return o;
  }
  BoundScratch& s = boundScratch();
  clusterPixel(fragments, count, unclusteredSettings(settings), s.unclustered);
  o.level = 3;
  if (splitWorstCells(fragments, count, tightened(settings, factors[1]), target, s, out, o)) return o;
  out = s.unclustered;
  o.error = measure(out, target, o.flat);
  o.level = 4;
  return o;
}

}  // namespace deepref::deep
