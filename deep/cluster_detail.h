// Internals of sample collapsing shared by cluster.cpp and cluster_cells.cpp:
// the canonical fragment order (so that the result never depends on the order
// fragments arrive in), the rays of each cell with each fragment's share of
// its cell (the quantity that makes n rays per cell flatten to the per-ray
// average, docs/clustering.md "Several rays per cell"), the per-thread scratch
// that keeps clustering free of allocation once warm, and the final sort by
// depth. Not part of the public API.
#pragma once

#include <emmintrin.h>

#include <cstddef>
#include <cstdint>
#include <tuple>
#include <utility>
#include <vector>

#include "deep/cluster.h"
#include "deep/fragment.h"

namespace deepref::deep::detail {

/// A strict total order on fragments: (z, zBack, cell, ray, hit, objectId,
/// primId, flags, colour, normal). Sorting by it makes clustering order-free.
bool fragmentLess(const Fragment& x, const Fragment& y);

/// Throws deepref::Error naming the fragment when its cell is not in 0..63,
/// its ray index not below raysPerCell, a depth is NaN, zBack < z or a colour or
/// alpha is not finite.
void checkFragments(const Fragment* fragments, size_t count, int raysPerCell);

/// The lanes (R G B A) of f's colour and alpha that are not finite (exponent bits all set),
/// all bits set; OR-ed over fragments, one test at the end tells whether all are finite.
inline __m128i notFiniteColour(const Fragment& f) {
  const __m128i exponent = _mm_set1_epi32(0x7f800000);
  const __m128i bits = _mm_castps_si128(_mm_setr_ps(f.r, f.g, f.b, f.a));
  return _mm_cmpeq_epi32(_mm_and_si128(bits, exponent), exponent);
}

/// The rays of a pixel's cells, for holdout queries: which fragments each ray
/// of each cell holds, in its front-to-back order. Reusable: reset() keeps the
/// buffers, so a warm CellRays allocates nothing.
class CellRays {
 public:
  /// Rebuilds the lists for a pixel's fragments (which must outlive the queries).
  void reset(const Fragment* fragments, size_t count, int raysPerCell);
  /// reset() and checkFragments() in one pass for fragments in traced order (list by list,
  /// cell * raysPerCell + ray increasing, each ray's hits strictly increasing in (z, zBack,
  /// hit)), calling visible(i) for each fragment i whose ownHoldout(i) > 0, in index order.
  /// The lists and holdouts are reset()'s exactly: a list already strictly in ray order is
  /// what reset()'s sort leaves it. False when the fragments are not in that order or one
  /// would fail checkFragments() (then the lists are unusable: reset() them).
  template <class Visible>
  bool resetTraced(const Fragment* fragments, size_t count, int raysPerCell, Visible&& visible);
  /// H_r(f-): the holdout transmittance of fragment i's own ray in front of it
  /// (the product of (1 - alpha) of the ray's earlier hits).
  double ownHoldout(size_t i) const { return own_[i]; }
  /// Holdout transmittance of one ray of `cell` strictly in front of depth z.
  double holdout(int cell, int ray, double z) const;
  /// Mean over the n rays of `cell` of holdout() (rays without hits count as clear).
  double meanHoldout(int cell, double z) const;
  /// Holdout transmittance of one ray of `cell` just behind depth z (points at z count).
  double holdoutBehind(int cell, int ray, double z) const;
  /// Mean over the n rays of `cell` of holdoutBehind().
  double meanHoldoutBehind(int cell, double z) const;
  /// Fragment i's share of its cell, s = H_r(z-) / (n Havg(z-)) with z its depth,
  /// H_r its own ray's holdout and Havg the mean over the cell's n rays: the factor
  /// that turns its colour and alpha into its part of the cell's flattened result.
  /// 1 for n = 1; 0 when nothing is visible there.
  double share(size_t i) const;
  int raysPerCell() const { return static_cast<int>(n_); }

 private:
  const size_t* list(int cell, int ray, size_t& size) const;

  const Fragment* fragments_ = nullptr;
  size_t n_ = 1;
  std::vector<size_t> start_;  ///< per cell * n + ray: offset of its list in items_ (one more at the end)
  std::vector<size_t> items_;  ///< fragment indices, each list in ray order
  std::vector<double> own_;
};

/// The factor 1 - alpha by which a fragment holds out its own ray behind it, alpha clamped to [0, 1].
inline double transmittanceOf(float a) { return 1.0 - (a < 0.0f ? 0.0 : (a > 1.0f ? 1.0 : static_cast<double>(a))); }

/// The order of a ray's hits in CellRays' lists: (z, zBack, hit).
inline bool rayOrderLess(const Fragment& x, const Fragment& y) {
  return std::tie(x.z, x.zBack, x.hit) < std::tie(y.z, y.zBack, y.hit);
}

template <class Visible>
bool CellRays::resetTraced(const Fragment* fragments, size_t count, int raysPerCell, Visible&& visible) {
  if (raysPerCell < 1 || raysPerCell > kMaxRaysPerCell) return false;
  fragments_ = fragments;
  n_ = static_cast<size_t>(raysPerCell);
  const size_t n = n_, lists = 64 * n;
  start_.resize(lists + 1);
  items_.resize(count);
  own_.resize(count);
  // Local pointers: the stores through them (size_t, double) could alias the members, which
  // the loop would otherwise read again after each one.
  size_t* start = start_.data();
  size_t* items = items_.data();
  double* own = own_.data();
  size_t next = 0;  // the first list whose start is not written yet
  double h = 1.0;   // the current list's holdout in front of fragment i
  bool ok = true;
  __m128i notFinite = _mm_setzero_si128();
  for (size_t i = 0; i < count; ++i) {
    const Fragment& f = fragments[i];
    if (f.cell >= 64 || f.ray >= raysPerCell) return false;  // before the cell is used as an index
    const size_t list = f.cell * n + f.ray;
    if (list >= next) {  // a new list (the lists between it and the previous one are empty)
      for (; next <= list; ++next) start[next] = i;
      h = 1.0;
    } else if (list + 1 != next || !rayOrderLess(fragments[i - 1], f)) {
      return false;  // an earlier list, or the same ray not strictly in order
    }
    ok &= f.zBack >= f.z;  // false for a NaN depth, as in checkFragments()
    notFinite = _mm_or_si128(notFinite, notFiniteColour(f));
    items[i] = i;
    own[i] = h;
    if (h > 0.0) visible(i);
    h *= transmittanceOf(f.a);
  }
  for (; next <= lists; ++next) start[next] = count;
  return ok && _mm_movemask_epi8(notFinite) == 0;
}

/// The partial-coverage count c = round(256 s) for a share s, or 0 (no count,
/// full coverage) when s rounds to 256. Never 0 for s > 0 that is partial.
int coverageCountForShare(double share);

/// Coverage counts for the coincident shares of one cell: share i's fraction of
/// the sum, in 1/256 by largest remainder (ties to the lower index), so that the
/// counts add up to exactly 256, each at least 1. counts.size() = shares.size() >= 2.
void coincidentCounts(const double* shares, size_t n, int* counts);

/// Buffers of resolveCoincidentShares(), reused across pixels.
struct CoincidentScratch {
  std::vector<size_t> order;          ///< sample indices by (z, zBack, kind)
  std::vector<uint8_t> replaced;      ///< per sample: replaced by pieces
  std::vector<size_t> cellStart;      ///< per cell of a run: offset of its member list (65 entries)
  std::vector<size_t> cellMembers;    ///< run member indices covering each cell, in run order
  std::vector<uint64_t> classMask;    ///< per class of cells with the same members
  std::vector<int> classOfCell;       ///< per cell: its class, -1 outside the run's cells
  std::vector<int> objectCount;       ///< per object piece of a class: its count
  std::vector<std::pair<uint64_t, int32_t>> pairs;  ///< (class mask, piece) of each replaced member
  std::vector<int32_t> pairHead;      ///< per sample: its last entry in pairs, -1
  std::vector<int32_t> pairNext;      ///< per entry of pairs: the same member's previous entry, -1
  std::vector<int32_t> newIndex;      ///< per sample (pieces included): its index after compaction
};

/// n > 1: every sample is plain (the share chain is plain "over"), except where
/// samples of one depth range and kind (matte, point, hard or volume) share a cell
/// (docs/clustering.md "Several rays per cell"): there, per class of cells covered
/// by the same such samples, the samples of one object are summed into one plain
/// sample, and those of different objects become ADDITIVE samples whose coverage
/// counts (coincidentCounts) add up to exactly 256, so that both the contract's
/// coincident sum and OpenDCX's additive accumulation close the cell's group there.
/// shares[k] is sample k's share of its cells (aligned with out.samples, which
/// are not yet sorted); fragmentSample is updated.
void resolveCoincidentShares(const Fragment* fragments, std::vector<double>& shares, CoincidentScratch& scratch,
                             ClusteredPixel& out);

/// Buffers for sorting a ClusteredPixel by depth, reused across pixels.
struct SortScratch {
  std::vector<size_t> order;
  std::vector<int32_t> newIndex;
  std::vector<DeepSample> samples;
  std::vector<uint32_t> objectIds;
};

/// Sorts out's samples (and object ids) by (z, zBack), ties in construction
/// order, and renumbers fragmentSample to match. Allocates nothing once warm.
void sortByDepth(ClusteredPixel& out, SortScratch& scratch);

/// The buffers of the unclustered path (ClusterSettings::enabled == false).
struct UnclusteredScratch {
  std::vector<size_t> order;
  std::vector<double> shares;      ///< n > 1: per output sample, its share of its cell
  std::vector<size_t> boundStart;  ///< per cell: offset of its bounds (65 entries)
  std::vector<size_t> boundEnd;    ///< per cell: end of its sorted unique bounds
  std::vector<float> bounds;       ///< per cell, the depths where range fragments are cut
  CoincidentScratch coincident;    ///< n > 1 (also used by the clustered path)
};

/// One sample per fragment (ClusterSettings::enabled == false).
void unclusteredPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings, CellRays& rays,
                      UnclusteredScratch& scratch, SortScratch& sortScratch, ClusteredPixel& out);

}  // namespace deepref::deep::detail
