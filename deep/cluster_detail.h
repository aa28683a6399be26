// Internals of sample collapsing shared by cluster.cpp and cluster_shares.cpp:
// the canonical fragment order (so that the result never depends on the order
// fragments arrive in) and each fragment's share of its subpixel cell, the
// quantity that makes n rays per cell flatten to the per-ray average (see
// docs/clustering.md, "Several rays per cell"). Not part of the public API.
#pragma once

#include <cstddef>
#include <vector>

#include "deep/fragment.h"

namespace deepref::deep::detail {

/// A strict total order on fragments: (z, zBack, cell, ray, hit, objectId,
/// primId, flags, colour, normal). Sorting by it makes clustering order-free.
bool fragmentLess(const Fragment& x, const Fragment& y);

/// Throws deepref::Error naming the fragment when its cell is not in 0..63,
/// its ray index not below raysPerCell, a depth is NaN or zBack < z.
void checkFragments(const Fragment* fragments, size_t count, int raysPerCell);

/// For each fragment, the factor s = H_r(z-) / (n * Havg(z-)) that turns its
/// own colour and alpha into its part of the cell's flattened result, where
/// H_r(z-) is the holdout transmittance of its own ray r in front of it and
/// Havg(z-) the mean over the cell's n rays (rays without fragments count as
/// clear) at the same depth. s = 1 for n = 1; 0 when nothing is visible there.
std::vector<double> cellShares(const Fragment* fragments, size_t count, int raysPerCell);

/// The rays of a pixel's cells, for holdout queries: which fragments each ray
/// of each cell holds, in its front-to-back order.
class CellRays {
 public:
  CellRays(const Fragment* fragments, size_t count, int raysPerCell);
  /// H_r(f-): the holdout transmittance of fragment i's own ray in front of it
  /// (the product of (1 - alpha) of the ray's earlier hits).
  double ownHoldout(size_t i) const { return own_[i]; }
  /// Mean over the n rays of `cell` of their holdout transmittance strictly in
  /// front of depth z (rays without hits count as clear).
  double meanHoldout(int cell, double z) const;
  /// Holdout transmittance of one ray of `cell` just behind depth z (points at z count).
  double holdoutBehind(int cell, int ray, double z) const;
  /// Mean over the n rays of `cell` of holdoutBehind().
  double meanHoldoutBehind(int cell, double z) const;
  int raysPerCell() const { return static_cast<int>(n_); }

 private:
  const Fragment* fragments_;
  size_t n_;
  std::vector<std::vector<size_t>> lists_;  ///< per cell * n + ray, in ray order
  std::vector<double> own_;
};

/// The partial-coverage count c = round(256 s) for a share s, or 0 (no count,
/// full coverage) when s rounds to 256. Never 0 for s > 0 that is partial.
int coverageCountForShare(double share);

}  // namespace deepref::deep::detail
