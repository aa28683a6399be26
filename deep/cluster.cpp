// Sample collapsing: best-fit clustering of a pixel's fragments, the sample
// cap, and turning each cluster into masked samples (docs/clustering.md).
#include "deep/cluster.h"

#include <emmintrin.h>

#include <algorithm>
#include <cstddef>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "deep/cluster_detail.h"

namespace deepref::deep {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr uint32_t kKindBits = SampleFlags::kHardSurface | SampleFlags::kMatte;

/// One group of a cluster's cells that share a coverage count (0 = full): one output sample.
struct CellGroup {
  int count = 0;  ///< the coverage count
  long band = 0;  ///< hard surfaces: the depth band of its cells (docs/clustering.md "Depth bands")
  SubpixelMask mask;
  double value[4] = {0, 0, 0, 0};  ///< sum over cells of the cell's share-weighted colour
  double weight = 0.0;             ///< sum over cells of the cell's share
  int cells = 0;
  float zMin = std::numeric_limits<float>::infinity(), zMax = -std::numeric_limits<float>::infinity();
};

struct Cluster {
  uint32_t objectId = 0;
  uint32_t kind = 0;  ///< flag bits hard | matte of every member
  double zMin = kInfinity, zMax = -kInfinity;
  double normal[3] = {0, 0, 0};  ///< sum of member normals
  double normalLength = 0.0;     ///< its length, as cosineOf() computes it (kept by addMember)
  double rgba[4] = {0, 0, 0, 0};  ///< sum of member colours
  std::vector<uint64_t> usedCells;  ///< per ray index: the cells whose ray this cluster holds
  std::vector<size_t> members;
  std::vector<CellGroup> groups;  ///< its coverage groups by increasing count (see cellGroups())

  /// Starts an empty cluster of f's object and kind, keeping the buffers' capacity.
  void reset(const Fragment& f, int raysPerCell) {
    objectId = f.objectId;
    kind = f.flags.bits() & kKindBits;
    zMin = kInfinity, zMax = -kInfinity;
    std::fill(normal, normal + 3, 0.0);
    normalLength = 0.0;
    std::fill(rgba, rgba + 4, 0.0);
    usedCells.assign(static_cast<size_t>(raysPerCell), 0);
    members.clear();
    groups.clear();
  }
  double meanColor(int c) const { return rgba[c] / static_cast<double>(members.size()); }
  bool isSurface() const { return kind & SampleFlags::kHardSurface; }
};

/// The leading fields of detail::fragmentLess (z, zBack, then cell, ray and hit packed
/// into one word in that order) beside the fragment's index, so that the sort reads
/// contiguous keys and reaches the fragments only for ties of all three.
struct SortKey {
  uint64_t depths;      ///< z then zBack, each as orderedBits(): integer order = float order
  uint32_t cellRayHit;
  uint32_t index;
};

/// The bits of a depth (never NaN: detail::checkFragments) as an unsigned integer whose
/// order is the float order, -0 and +0 alike (-0 + 0 is +0).
uint32_t orderedBits(float v) {
  const float w = v + 0.0f;
  uint32_t u;
  std::memcpy(&u, &w, sizeof u);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

/// Everything clusterPixel() needs besides its output, per thread and reused:
/// no allocation once the buffers have grown to the largest pixel seen.
struct ClusterScratch {
  detail::CellRays rays;
  std::vector<size_t> order;      ///< visible fragments in canonical order
  std::vector<SortKey> keys;      ///< visibleOrder's sort keys
  std::vector<SortKey> spareKeys; ///< the radix sort's second buffer
  std::vector<double> lengths;    ///< per visible fragment in canonical order: lengthOf() of its normal
  std::vector<Cluster> clusters;  ///< a pool: the first `count` are this pixel's
  size_t count = 0;
  std::vector<uint8_t> alive;     ///< per cluster: not absorbed by the sample cap
  std::vector<double> cost;       ///< the cap's pairwise merge costs, count x count
  std::vector<size_t> rowBest;    ///< per cluster: its cheapest partner
  detail::SortScratch sort;
  detail::UnclusteredScratch unclustered;
  bool shortcuts = true;  ///< the radix sort, oneRayGroup() and normalLengths() (off: cluster_paths::generalReference)
};

ClusterScratch& threadScratch() {
  thread_local ClusterScratch scratch;
  return scratch;
}

double positive(double tolerance) { return tolerance > 1e-12 ? tolerance : 1e-12; }

/// The length of a vector as cosineOf() computes it.
double lengthOf(const double* a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

/// cosineOf() of two vectors whose lengths (lengthOf) are given.
double cosineOfLengths(const double* a, double la, const double* b, double lb) {
  if (la < 1e-12 || lb < 1e-12) return 1.0;
  return std::clamp((a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb), -1.0, 1.0);
}

/// Cosine of the angle between two vectors, clamped to [-1, 1]; 1 (angle 0) when
/// either is (nearly) zero. NaN passes through.
double cosineOf(const double* a, const double* b) { return cosineOfLengths(a, lengthOf(a), b, lengthOf(b)); }

/// The angle in degrees of a cosine from cosineOf (acos(1) is exactly 0).
double degreesOf(double cosine) { return std::acos(cosine) * (180.0 / M_PI); }

/// Angle in degrees between two vectors, 0 when either is (nearly) zero.
double angleDegrees(const double* a, const double* b) { return degreesOf(cosineOf(a, b)); }

/// The normal test `angle > limit` without acos where the cosine decides it: away from
/// the limit's cosine by more than kCosineMargin (whose angle is thousands of times the
/// round-off of acos and of cos(limit)) the answer is the same as the angle's; near it
/// (and for NaN) the angle itself is compared, so every decision is the acos one.
struct AngleLimit {
  explicit AngleLimit(float degrees) : degrees(degrees), cosine(std::cos(static_cast<double>(degrees) * (M_PI / 180.0))) {}
  bool exceeded(double c) const {
    if (c < cosine - kCosineMargin) return true;
    if (c > cosine + kCosineMargin) return false;
    return degreesOf(c) > degrees;
  }
  static constexpr double kCosineMargin = 1e-9;
  float degrees;
  double cosine;
};

/// The terms of the combined normalised distance of fragment f to cluster c.
struct FitTerms {
  double depth = 0.0, cosine = 1.0, color = 0.0;
  /// depth + angle / tolerance + colour / tolerance, in this order (as it always was summed).
  double distance(const ClusterSettings& s) const {
    return depth + degreesOf(cosine) / positive(s.normalAngleDegrees) + color / positive(s.colorTolerance);
  }
};

/// The depth term of fragment f against cluster c, or false when depth forbids the join.
bool depthTerm(const Fragment& f, const Cluster& c, const ClusterSettings& s, double& term) {
  const double lo = std::min<double>(c.zMin, f.z), hi = std::max<double>(c.zMax, f.zBack);
  if (c.isSurface()) {
    const double tol = positive(s.depthTolerance * std::max(std::fabs(lo), 1e-6));
    if (hi - lo > tol) return false;
    term = std::max({0.0, c.zMin - f.zBack, f.z - c.zMax}) / tol;
    return true;
  }
  // Volume pieces join by depth overlap: at least half of the shorter range.
  const double overlap = std::min<double>(c.zMax, f.zBack) - std::max<double>(c.zMin, f.z);
  const double shorter = std::min<double>(c.zMax - c.zMin, f.zBack - f.z);
  if (shorter <= 0.0) {
    if (overlap < 0.0) return false;
    term = 0.0;
  } else {
    if (overlap < 0.5 * shorter) return false;
    term = 1.0 - std::min(1.0, overlap / shorter);
  }
  if (s.volumeEndTolerance > 0.0f && c.zMin <= c.zMax) {
    const double tol = s.volumeEndTolerance * std::max(std::fabs(lo), 1e-6);
    if (std::fabs(f.z - c.zMin) > tol || std::fabs(f.zBack - c.zMax) > tol) return false;
  }
  return true;
}

/// Whether fragment f may join cluster c (no tolerance, the object, the kind or the
/// one-ray rule forbids it), with the terms of its distance. Each test only rejects,
/// so their order does not change the answer; the angle comes last, its acos only
/// near the limit.
/// `fn`, `fnLength`: f's normal in double and its lengthOf().
bool fits(const Fragment& f, const double* fn, double fnLength, const Cluster& c, const ClusterSettings& s,
          const AngleLimit& limit, FitTerms& t) {
  if (f.objectId != c.objectId || (f.flags.bits() & kKindBits) != c.kind) return false;
  if ((c.usedCells[f.ray] >> f.cell) & 1u) return false;
  if (!depthTerm(f, c, s, t.depth)) return false;
  const double fc[4] = {f.r, f.g, f.b, f.a};
  for (int k = 0; k < 4; ++k) t.color = std::max(t.color, std::fabs(fc[k] - c.meanColor(k)));
  if (t.color > s.colorTolerance) return false;
  t.cosine = cosineOfLengths(fn, fnLength, c.normal, c.normalLength);
  return !limit.exceeded(t.cosine);
}

/// Cost of merging two clusters under the sample cap: the same normalised
/// terms without limits, plus penalties that make merges of different objects,
/// kinds and one ray's fragments the last resort.
double mergeCost(const Cluster& a, const Cluster& b, const ClusterSettings& s) {
  const double lo = std::min(a.zMin, b.zMin), hi = std::max(a.zMax, b.zMax);
  const double tol = positive(s.depthTolerance * std::max(std::fabs(lo), 1e-6));
  double cost = (hi - lo) / tol;
  cost += angleDegrees(a.normal, b.normal) / positive(s.normalAngleDegrees);
  double colorDiff = 0.0;
  for (int k = 0; k < 4; ++k) colorDiff = std::max(colorDiff, std::fabs(a.meanColor(k) - b.meanColor(k)));
  cost += colorDiff / positive(s.colorTolerance);
  if (a.objectId != b.objectId) cost += 1e3;
  if (a.kind != b.kind) cost += 1e4;
  for (size_t r = 0; r < a.usedCells.size(); ++r) {
    if (a.usedCells[r] & b.usedCells[r]) {
      cost += 1e5;
      break;
    }
  }
  return cost;
}

void addMember(Cluster& c, const Fragment& f, size_t index) {
  c.zMin = std::min<double>(c.zMin, f.z);
  c.zMax = std::max<double>(c.zMax, f.zBack);
  c.normal[0] += f.nx, c.normal[1] += f.ny, c.normal[2] += f.nz;
  c.normalLength = lengthOf(c.normal);
  c.rgba[0] += f.r, c.rgba[1] += f.g, c.rgba[2] += f.b, c.rgba[3] += f.a;
  c.usedCells[f.ray] |= uint64_t{1} << f.cell;
  c.members.push_back(index);
}

void absorb(Cluster& into, Cluster& from) {
  if (from.members.size() > into.members.size()) {
    into.objectId = from.objectId;
    into.kind = from.kind;
  }
  into.zMin = std::min(into.zMin, from.zMin);
  into.zMax = std::max(into.zMax, from.zMax);
  for (int k = 0; k < 3; ++k) into.normal[k] += from.normal[k];
  into.normalLength = lengthOf(into.normal);
  for (int k = 0; k < 4; ++k) into.rgba[k] += from.rgba[k];
  for (size_t r = 0; r < into.usedCells.size(); ++r) into.usedCells[r] |= from.usedCells[r];
  into.members.insert(into.members.end(), from.members.begin(), from.members.end());
}

/// One coverage group of cells with one fragment each (oneRayGroup(), the fast path), summed
/// cell by cell as cellGroups() sums it (a cell's value is its one member's, 0 + v * 1 with
/// alpha clamped to [0, 1]): R G and B A each in two double lanes, the same additions of
/// the same values per channel.
struct SurfaceSum {
  __m128d rg = _mm_setzero_pd(), ba = _mm_setzero_pd();
  int cells = 0;
  float zMin = std::numeric_limits<float>::infinity(), zMax = -std::numeric_limits<float>::infinity();

  void add(const Fragment& f) {
    // std::clamp(v, 0, 1) is v < 0 ? 0 : (1 < v ? 1 : v): maxps(0, v) then minps(1, v), operand
    // for operand; the colour lanes' bounds (-inf, inf) leave them as they are (finite).
    const float inf = std::numeric_limits<float>::infinity();
    const __m128 low = _mm_setr_ps(-inf, -inf, -inf, 0.0f), high = _mm_setr_ps(inf, inf, inf, 1.0f);
    const __m128 c = _mm_min_ps(high, _mm_max_ps(low, _mm_setr_ps(f.r, f.g, f.b, f.a)));
    // v * 1 is v, and 0 + v only turns -0 into +0, which a sum started at +0 does anyway.
    rg = _mm_add_pd(rg, _mm_cvtps_pd(c));
    ba = _mm_add_pd(ba, _mm_cvtps_pd(_mm_movehl_ps(c, c)));
    cells += 1;
    zMin = std::min(zMin, f.z), zMax = std::max(zMax, f.zBack);
  }
  void value(double v[4]) const { _mm_storeu_pd(v, rg), _mm_storeu_pd(v + 2, ba); }
};

/// cellGroups() for one ray per cell without depth bands: every cell's share is 1 (count
/// 0, band 0), so the cluster is one group. When no two members share a cell (always, but
/// for clusters merged by the sample cap) it is summed here cell by cell in cell order with
/// the same operations on the same values as the general loop (a cell's value is its one
/// member's, 0 + v * 1), without the per-cell table; false (c.groups untouched) otherwise.
bool oneRayGroup(Cluster& c, const Fragment* fragments) {
  const Fragment* byCell[SubpixelMask::kBits];
  uint64_t touched = 0;
  for (size_t m : c.members) {
    const Fragment& f = fragments[m];
    const uint64_t bit = uint64_t{1} << f.cell;
    if (touched & bit) return false;
    touched |= bit;
    byCell[f.cell] = &f;
  }
  SurfaceSum sum;
  for (uint64_t bits = touched; bits != 0; bits &= bits - 1) sum.add(*byCell[__builtin_ctzll(bits)]);
  // The general loop's weight is a sum of one 1.0 per cell, its depths min(inf, z) and
  // max(-inf, zBack) per cell: the cell count and the members' own depths, exactly.
  CellGroup g;
  sum.value(g.value);
  g.weight = sum.cells;
  g.cells = sum.cells;
  g.zMin = sum.zMin, g.zMax = sum.zMax;
  g.mask = SubpixelMask(touched);
  c.groups.clear();
  c.groups.push_back(g);
  return true;
}

/// The samples of one cluster, keyed by coverage count, into c.groups. Per
/// cell, each member f of ray r stands for H_r(f-)/n of the cell's rays;
/// relative to what reaches the cluster's front in that cell (the rays' mean
/// holdout there), the members sum to the cell's weight s (docs/clustering.md).
/// With one ray per cell s = 1. Cells of equal count are then summed into one group.
void cellGroups(Cluster& c, const Fragment* fragments, const detail::CellRays& rays, float depthBand, bool shortcut) {
  struct Cell {
    double value[4] = {0, 0, 0, 0};
    double weight = 0.0;  ///< sum of H_r(f-)/n over the cell's members
    float zMin = std::numeric_limits<float>::infinity(), zMax = -std::numeric_limits<float>::infinity();
  };
  const bool oneRay = rays.raysPerCell() == 1;
  if (shortcut && oneRay && !(depthBand > 0.0f && c.isSurface()) && oneRayGroup(c, fragments)) return;
  Cell cells[SubpixelMask::kBits];
  uint64_t touched = 0;
  for (size_t m : c.members) {
    const Fragment& f = fragments[m];
    touched |= uint64_t{1} << f.cell;
    Cell& cell = cells[f.cell];
    const double w = oneRay ? 1.0 : rays.ownHoldout(m) / rays.raysPerCell();
    cell.value[0] += f.r * w, cell.value[1] += f.g * w, cell.value[2] += f.b * w;
    cell.value[3] += std::clamp(f.a, 0.0f, 1.0f) * w;
    cell.weight += w;
    cell.zMin = std::min(cell.zMin, f.z), cell.zMax = std::max(cell.zMax, f.zBack);
  }
  c.groups.clear();
  const double bandWidth = depthBand > 0.0f && c.isSurface() ? depthBand * std::max(std::fabs(c.zMin), 1e-6) : 0.0;
  for (uint64_t bits = touched; bits != 0; bits &= bits - 1) {
    const int index = __builtin_ctzll(bits);
    Cell& cell = cells[index];
    if (!oneRay) {
      const double front = rays.meanHoldout(index, cell.zMin);
      const double scale = front > 0.0 ? 1.0 / front : 0.0;
      for (double& v : cell.value) v *= scale;
      cell.weight = std::min(1.0, cell.weight * scale);
    }
    // One ray per cell: the weight is the cell's member count, >= 1, whose count is 0.
    const int count = oneRay ? 0 : detail::coverageCountForShare(cell.weight);
    const long band = bandWidth > 0.0 ? static_cast<long>(std::floor((cell.zMin - c.zMin) / bandWidth)) : 0;
    auto it = std::find_if(c.groups.begin(), c.groups.end(),
                           [&](const CellGroup& g) { return g.count == count && g.band == band; });
    if (it == c.groups.end()) {
      c.groups.emplace_back();
      c.groups.back().count = count;
      c.groups.back().band = band;
      it = c.groups.end() - 1;
    }
    CellGroup& g = *it;
    g.mask |= SubpixelMask(uint64_t{1} << index);
    for (int k = 0; k < 4; ++k) g.value[k] += cell.value[k];
    g.weight += cell.weight;
    g.cells += 1;
    g.zMin = std::min(g.zMin, cell.zMin), g.zMax = std::max(g.zMax, cell.zMax);
  }
  std::sort(c.groups.begin(), c.groups.end(), [](const CellGroup& x, const CellGroup& y) {
    return x.count != y.count ? x.count < y.count : x.band < y.band;
  });
}

/// Appends the sample of group g and records it for the members whose cell it covers.
void emitGroup(const Cluster& c, const CellGroup& g, int count, bool severalRays, const Fragment* fragments,
               std::vector<double>& shares, ClusteredPixel& out) {
  for (size_t m : c.members) {
    if (g.mask.test(fragments[m].cell)) out.fragmentSample[m] = static_cast<int32_t>(out.samples.size());
  }
  DeepSample s;
  s.z = g.zMin;
  s.zBack = g.zMax;
  s.mask = g.mask;
  s.r = static_cast<float>(g.value[0] / g.cells);
  s.g = static_cast<float>(g.value[1] / g.cells);
  s.b = static_cast<float>(g.value[2] / g.cells);
  s.a = std::min(1.0f, static_cast<float>(g.value[3] / g.cells));
  // n > 1: plain, the share already in colour and alpha (see shareFlags in cluster_cells.cpp);
  // coincident samples of one cell are resolved afterwards (detail::resolveCoincidentShares).
  s.flags = severalRays ? SampleFlags(c.kind) : SampleFlags(c.kind).withCoverageCount(count);
  out.samples.push_back(s);
  out.objectIds.push_back(c.objectId);
  shares.push_back(g.cells > 0 ? g.weight / g.cells : 0.0);
}

/// The order of visibleOrder's keys: depths, cell/ray/hit, then the full fragment order
/// (fragments alike in every field by index).
struct SortKeyLess {
  const Fragment* fragments;
  bool operator()(const SortKey& x, const SortKey& y) const {
    if (x.depths != y.depths) return x.depths < y.depths;
    if (x.cellRayHit != y.cellRayHit) return x.cellRayHit < y.cellRayHit;
    if (detail::fragmentLess(fragments[x.index], fragments[y.index])) return true;
    if (detail::fragmentLess(fragments[y.index], fragments[x.index])) return false;
    return x.index < y.index;
  }
};

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the radix sort reads SortKey's bytes in memory order");
static_assert(offsetof(SortKey, depths) == 0 && offsetof(SortKey, cellRayHit) == 8, "SortKey's layout");

/// Byte `offset` of a key in memory (little-endian: depths' bytes 0..7 from the least
/// significant, then cellRayHit's 8..11).
inline uint32_t keyByte(const SortKey& k, int offset) {
  uint8_t b;
  std::memcpy(&b, reinterpret_cast<const unsigned char*>(&k) + offset, 1);
  return b;
}

/// Which bits differ between a pixel's keys (each against the first), gathered as they are built.
/// Also whether the keys come in strictly increasing cellRayHit order (the tracer appends a
/// pixel's rays cell by cell, each ray's hits in order): then the passes over those bytes would
/// not move a key, and no two keys are equal.
struct KeySpread {
  uint64_t depths = 0, surface = 0;  ///< surface: z's bits against zBack's, 0 when every zBack is its z
  uint32_t cellRayHit = 0;
  bool cellRayHitIncreasing = true;
  explicit KeySpread(const SortKey& first) : surface((first.depths >> 32) ^ (first.depths & 0xffffffffu)) {}
  /// A key after the first; `previous` is the one before it.
  void add(const SortKey& k, const SortKey& first, const SortKey& previous) {
    depths |= k.depths ^ first.depths;
    cellRayHit |= k.cellRayHit ^ first.cellRayHit;
    surface |= (k.depths >> 32) ^ (k.depths & 0xffffffffu);
    cellRayHitIncreasing &= k.cellRayHit > previous.cellRayHit;
  }
};

/// The key bytes (memory offsets) a least-significant-digit radix sort must pass over:
/// those that differ between keys, least significant first (cellRayHit's, then depths');
/// cellRayHit's left out when the keys already come in its increasing order (a stable pass
/// would keep them as they are), zBack's (depths' bytes 0..3) when every key's zBack equals its z (then
/// (z, zBack) orders as z alone). Returns their number.
int radixDigits(const KeySpread& spread, int digits[12]) {
  int n = 0;
  for (int d = 0; d < 4 && !spread.cellRayHitIncreasing; ++d)
    if ((spread.cellRayHit >> (8 * d)) & 0xffu) digits[n++] = 8 + d;
  for (int d = spread.surface == 0 ? 4 : 0; d < 8; ++d)
    if ((spread.depths >> (8 * d)) & 0xffu) digits[n++] = d;
  return n;
}

/// Sorts keys (built in index order) by SortKeyLess: a stable radix sort on the varying
/// bytes of (depths, cellRayHit), so keys equal in those stay in index order, and runs of
/// such equal keys (several fragments of one cell, ray and hit at one depth: never traced,
/// and impossible when the keys came in increasing cellRayHit order) sorted by the full
/// order. `spare` is the second buffer.
void radixSortKeys(std::vector<SortKey>& keys, std::vector<SortKey>& spare, const KeySpread& spread,
                   const Fragment* fragments) {
  int digits[12];
  const int passes = radixDigits(spread, digits);
  const size_t n = keys.size();
  spare.resize(n);
  SortKey* src = keys.data();
  SortKey* dst = spare.data();
  uint32_t start[12][256];
  std::memset(start, 0, sizeof(start[0]) * static_cast<size_t>(passes));
  for (size_t i = 0; i < n; ++i)  // every pass's histogram in one sweep
    for (int p = 0; p < passes; ++p) ++start[p][keyByte(src[i], digits[p])];
  for (int p = 0; p < passes; ++p) {
    uint32_t sum = 0;
    for (uint32_t& c : start[p]) {
      const uint32_t v = c;
      c = sum;
      sum += v;
    }
    const int d = digits[p];
    uint32_t* at = start[p];
    for (size_t i = 0; i < n; ++i) dst[at[keyByte(src[i], d)]++] = src[i];
    std::swap(src, dst);
  }
  if (src != keys.data()) keys.swap(spare);
  for (size_t a = 0; a < n && !spread.cellRayHitIncreasing;) {
    size_t b = a + 1;
    while (b < n && keys[b].depths == keys[a].depths && keys[b].cellRayHit == keys[a].cellRayHit) ++b;
    if (b - a > 1) std::sort(keys.begin() + static_cast<long>(a), keys.begin() + static_cast<long>(b), SortKeyLess{fragments});
    a = b;
  }
}

/// Below this many keys std::sort is cheaper than the radix sort's fixed cost (a 256-entry
/// histogram per byte).
constexpr size_t kRadixMinKeys = 48;

/// Fragment i's sort key.
SortKey keyOf(const Fragment& f, size_t i) {
  const uint32_t packed = (uint32_t{f.cell} << 24) | (uint32_t{f.ray} << 16) | uint32_t{f.hit};
  const uint64_t depths = (uint64_t{orderedBits(f.z)} << 32) | orderedBits(f.zBack);
  return SortKey{depths, packed, static_cast<uint32_t>(i)};
}

/// Sorts s.keys (the visible fragments' keys in index order) into s.order: by the radix sort
/// (with the keys' spread) when there are enough of them and `spread` is given, else std::sort.
void sortKeys(const Fragment* fragments, const KeySpread* spread, ClusterScratch& s) {
  const size_t n = s.keys.size();
  if (spread != nullptr && n >= kRadixMinKeys) {
    radixSortKeys(s.keys, s.spareKeys, *spread, fragments);
  } else {
    std::sort(s.keys.begin(), s.keys.end(), SortKeyLess{fragments});
  }
  s.order.resize(n);
  for (size_t k = 0; k < n; ++k) s.order[k] = s.keys[k].index;
}

/// The fragments not hidden behind opaque hits of their own ray, in canonical order
/// (detail::fragmentLess; fragments equal in every field in index order).
void visibleOrder(const Fragment* fragments, size_t count, ClusterScratch& s) {
  s.keys.resize(count);
  SortKey* keys = s.keys.data();
  size_t n = 0;
  for (size_t i = 0; i < count; ++i) {
    if (s.rays.ownHoldout(i) > 0.0) keys[n++] = keyOf(fragments[i], i);
  }
  s.keys.resize(n);
  if (!s.shortcuts || n < kRadixMinKeys) {
    sortKeys(fragments, nullptr, s);
    return;
  }
  KeySpread spread(keys[0]);
  for (size_t k = 1; k < n; ++k) spread.add(keys[k], keys[0], keys[k - 1]);
  sortKeys(fragments, &spread, s);
}

/// s.rays.reset(), detail::checkFragments() and visibleOrder() in one pass over fragments in
/// traced order (detail::CellRays::resetTraced): the same lists, keys (in index order, so the
/// same sort) and spread. False when the fragments are not in that order or one would fail
/// the checks; then none of the three is done.
bool tracedVisibleOrder(const Fragment* fragments, size_t count, int raysPerCell, ClusterScratch& s) {
  s.keys.resize(count);
  SortKey* keys = s.keys.data();
  size_t n = 0;
  KeySpread spread(SortKey{});  // (keys, n and spread locals: the pass's stores cannot alias them)
  const auto visible = [&](size_t i) {
    keys[n] = keyOf(fragments[i], i);
    if (n == 0) {
      spread = KeySpread(keys[0]);
    } else {
      spread.add(keys[n], keys[0], keys[n - 1]);
    }
    ++n;
  };
  if (!s.rays.resetTraced(fragments, count, raysPerCell, visible)) return false;
  s.keys.resize(n);
  sortKeys(fragments, &spread, s);
  return true;
}

/// lengthOf() of every visible fragment's normal, in canonical order, into s.lengths: two at
/// a time in SSE2 lanes (the same products and sums in the same order and the same correctly
/// rounded square root as lengthOf()), out of best fit's chain of dependent operations.
void normalLengths(const Fragment* fragments, ClusterScratch& s) {
  const size_t n = s.order.size();
  s.lengths.resize(n);
  size_t j = 0;
  for (; j + 1 < n; j += 2) {
    const Fragment& a = fragments[s.order[j]];
    const Fragment& b = fragments[s.order[j + 1]];
    const __m128d x = _mm_set_pd(b.nx, a.nx), y = _mm_set_pd(b.ny, a.ny), z = _mm_set_pd(b.nz, a.nz);
    const __m128d sum = _mm_add_pd(_mm_add_pd(_mm_mul_pd(x, x), _mm_mul_pd(y, y)), _mm_mul_pd(z, z));
    _mm_storeu_pd(s.lengths.data() + j, _mm_sqrt_pd(sum));
  }
  if (j < n) {
    const Fragment& f = fragments[s.order[j]];
    const double fn[3] = {f.nx, f.ny, f.nz};
    s.lengths[j] = lengthOf(fn);
  }
}

/// Best fit: each fragment joins the cluster it fits best (the least distance; the
/// first of equals), or starts a new one. A fragment that fits one cluster only joins
/// it without its distance (acos) being computed: that is the only case where the
/// distance cannot change the choice, as long as it is a finite number (it is whenever
/// its terms are; a fragment with a non-finite term is compared by distance at once).
void buildClusters(const Fragment* fragments, const ClusterSettings& settings, ClusterScratch& s) {
  s.count = 0;
  const AngleLimit limit(settings.normalAngleDegrees);
  if (s.shortcuts) normalLengths(fragments, s);
  for (size_t j = 0; j < s.order.size(); ++j) {
    const size_t i = s.order[j];
    const Fragment& f = fragments[i];
    const double fn[3] = {f.nx, f.ny, f.nz};
    const double fnLength = s.shortcuts ? s.lengths[j] : lengthOf(fn);
    size_t best = s.count;
    double bestDistance = kInfinity;
    FitTerms bestTerms;
    bool deferred = false;  // best fits, its distance not computed yet
    for (size_t k = 0; k < s.count; ++k) {
      FitTerms t;
      if (!fits(f, fn, fnLength, s.clusters[k], settings, limit, t)) continue;
      if (best == s.count && std::isfinite(t.depth) && std::isfinite(t.cosine) && std::isfinite(t.color)) {
        best = k, bestTerms = t, deferred = true;
        continue;
      }
      if (deferred) bestDistance = bestTerms.distance(settings), deferred = false;
      const double d = t.distance(settings);
      if (d < bestDistance) bestDistance = d, best = k;
    }
    if (best == s.count) {
      if (s.count == s.clusters.size()) s.clusters.emplace_back();
      s.clusters[s.count++].reset(f, settings.raysPerCell);
    }
    addMember(s.clusters[best], f, i);
  }
}

/// The cheapest live partner of cluster i under the cap (k = none).
size_t cheapestPartner(const ClusterScratch& s, size_t i) {
  const size_t k = s.count;
  size_t best = k;
  for (size_t j = 0; j < k; ++j) {
    if (j != i && s.alive[j] && (best == k || s.cost[i * k + j] < s.cost[i * k + best])) best = j;
  }
  return best;
}

/// The sample cap: greedily merges the cheapest pair of clusters, with each
/// row's cheapest partner cached, while there are more coverage groups (output
/// samples) than `cap`. `total` is the number of groups, updated.
void capSamples(const Fragment* fragments, const ClusterSettings& settings, size_t cap, size_t& total,
                ClusterScratch& s) {
  size_t aliveCount = s.count;
  if (!(cap > 0 && total > cap && aliveCount > 1)) return;
  const size_t k = s.count;
  s.cost.assign(k * k, kInfinity);
  for (size_t a = 0; a < k; ++a)
    for (size_t b = a + 1; b < k; ++b)
      s.cost[a * k + b] = s.cost[b * k + a] = mergeCost(s.clusters[a], s.clusters[b], settings);
  s.rowBest.assign(k, k);
  for (size_t i = 0; i < k; ++i) s.rowBest[i] = cheapestPartner(s, i);
  while (total > cap && aliveCount > 1) {
    size_t a = k;
    for (size_t i = 0; i < k; ++i) {
      if (s.alive[i] && s.rowBest[i] < k && (a == k || s.cost[i * k + s.rowBest[i]] < s.cost[a * k + s.rowBest[a]]))
        a = i;
    }
    size_t b = s.rowBest[a];
    if (b < a) std::swap(a, b);  // the earlier cluster absorbs the later one
    absorb(s.clusters[a], s.clusters[b]);
    s.alive[b] = 0;
    --aliveCount;
    total -= s.clusters[a].groups.size() + s.clusters[b].groups.size();
    cellGroups(s.clusters[a], fragments, s.rays, settings.depthBand, s.shortcuts);
    s.clusters[b].groups.clear();
    total += s.clusters[a].groups.size();
    for (size_t j = 0; j < k; ++j) {
      if (j != a && s.alive[j]) s.cost[a * k + j] = s.cost[j * k + a] = mergeCost(s.clusters[a], s.clusters[j], settings);
    }
    for (size_t i = 0; i < k; ++i) {
      if (!s.alive[i]) continue;
      if (i == a || s.rowBest[i] == a || s.rowBest[i] == b) {
        s.rowBest[i] = cheapestPartner(s, i);
      } else if (s.cost[i * k + a] < s.cost[i * k + s.rowBest[i]]) {
        s.rowBest[i] = a;
      }
    }
  }
}

/// One sample per coverage group of every live cluster; a cluster still over
/// the cap (only one left) becomes one sample of mean weight.
void emitSamples(const Fragment* fragments, size_t count, const ClusterSettings& settings, bool overCap,
                 ClusterScratch& s, ClusteredPixel& out) {
  const bool severalRays = settings.raysPerCell > 1;
  out.fragmentSample.assign(count, -1);
  std::vector<double>& shares = s.unclustered.shares;
  shares.clear();
  for (size_t k = 0; k < s.count; ++k) {
    if (!s.alive[k]) continue;
    const Cluster& c = s.clusters[k];
    if (overCap) {
      CellGroup all;
      for (const CellGroup& g : c.groups) {
        all.mask |= g.mask;
        for (int j = 0; j < 4; ++j) all.value[j] += g.value[j];
        all.weight += g.weight, all.cells += g.cells;
        all.zMin = std::min(all.zMin, g.zMin), all.zMax = std::max(all.zMax, g.zMax);
      }
      emitGroup(c, all, detail::coverageCountForShare(all.weight / all.cells), severalRays, fragments, shares, out);
      continue;
    }
    for (const CellGroup& g : c.groups) emitGroup(c, g, g.count, severalRays, fragments, shares, out);
  }
}

/// What singleSurfacePixel() needs of a pixel's fragments, gathered in one pass; false when
/// the pixel is not one hard surface of one object with one fragment per cell, or when a
/// fragment would fail detail::checkFragments() (one ray per cell): a pixel gather() accepts
/// needs no other check, and clusterPixel() checks every other pixel before the general path.
/// (In float: the min and max of floats are the floats the double min and max would give.)
struct SurfaceExtent {
  static constexpr float kInf = std::numeric_limits<float>::infinity();
  uint64_t cells = 0;
  bool cellOrder = true;  ///< the fragments come in increasing cell order (as traced)
  float zMin = kInf, zMax = -kInf;
  float lo[4] = {kInf, kInf, kInf, kInf}, hi[4] = {-kInf, -kInf, -kInf, -kInf};

  bool gather(const Fragment* fragments, size_t count) {
    const Fragment& first = fragments[0];
    const uint32_t kind = first.flags.bits() & kKindBits;
    if (!(kind & SampleFlags::kHardSurface)) return false;
    // R G B A in the lanes: minps(c, lo) is std::min(lo, c) and maxps(c, hi) std::max(hi, c),
    // operand for operand.
    __m128 lo4 = _mm_loadu_ps(lo), hi4 = _mm_loadu_ps(hi);
    __m128i notFinite = _mm_setzero_si128();
    int previous = -1;
    for (size_t i = 0; i < count; ++i) {
      const Fragment& f = fragments[i];
      // Depths finite (so not NaN) and zBack >= z: z > -inf, zBack < inf and zBack >= z.
      if (f.cell >= SubpixelMask::kBits || f.ray != 0 || !(f.z > -kInf && f.zBack < kInf && f.zBack >= f.z))
        return false;
      const uint64_t bit = uint64_t{1} << f.cell;
      if ((cells & bit) || f.objectId != first.objectId || (f.flags.bits() & kKindBits) != kind) return false;
      cells |= bit;
      cellOrder &= f.cell > previous;
      previous = f.cell;
      zMin = std::min(zMin, f.z), zMax = std::max(zMax, f.zBack);
      const __m128 c = _mm_setr_ps(f.r, f.g, f.b, f.a);
      notFinite = _mm_or_si128(notFinite, detail::notFiniteColour(f));
      lo4 = _mm_min_ps(c, lo4), hi4 = _mm_max_ps(c, hi4);
    }
    _mm_storeu_ps(lo, lo4), _mm_storeu_ps(hi, hi4);
    return _mm_movemask_epi8(notFinite) == 0;
  }
};

/// Whether every normal is within half the angle limit of the first one, with room to
/// spare: then the sum of any of them lies in that cone (a convex cone: the half angle
/// is below 90 degrees), so the angle between any fragment and any cluster's normal sum
/// is below the limit by far more than cosineOf's round-off and AngleLimit's margin.
/// The test is d = cos(angle to the first) > t with 2 t^2 - 1 = cosine + 1e-6 (angle <=
/// 2 acos(d): its cosine 2 d^2 - 1), and lengths in (0.5, 2), without a square root or a
/// division: with m = n . n0, d = m / (|n| |n0|) > t (t > 0) iff m > 0 and m^2 > t^2 |n|^2 |n0|^2.
/// Double round-off (1e-16) moves the boundary far less than the 1e-6 to spare.
bool normalsWithinHalfLimit(const Fragment* fragments, size_t count, const AngleLimit& limit) {
  const double t2 = 0.5 * (1.0 + limit.cosine + 1e-6);
  const double a[3] = {fragments[0].nx, fragments[0].ny, fragments[0].nz};
  const double a2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
  if (!(a2 > 0.25 && a2 < 4.0)) return false;  // also NaN
  const double bound = t2 * a2;
  bool ok = true;
  for (size_t i = 1; i < count; ++i) {
    const Fragment& f = fragments[i];
    const double n[3] = {f.nx, f.ny, f.nz};
    const double n2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    const double m = n[0] * a[0] + n[1] * a[1] + n[2] * a[2];
    ok = ok && n2 > 0.25 && n2 < 4.0 && m > 0.0 && m * m > bound * n2;  // && : NaN fails
  }
  return ok && t2 < 1.0;
}

/// The fast path's group of the fragments e gathered, summed in cell order: in the fragments'
/// own order when they come in it (as traced), else through a table by cell. False when a
/// fragment lies outside the first depth band (bandWidth > 0).
bool sumInCellOrder(const Fragment* fragments, size_t count, const SurfaceExtent& e, double zMin, double bandWidth,
                    SurfaceSum& sum) {
  const auto add = [&](const Fragment& f) {
    if (bandWidth > 0.0 && static_cast<long>(std::floor((f.z - zMin) / bandWidth)) != 0) return false;
    sum.add(f);
    return true;
  };
  if (e.cellOrder) {
    for (size_t i = 0; i < count; ++i)
      if (!add(fragments[i])) return false;
    return true;
  }
  const Fragment* byCell[SubpixelMask::kBits];
  for (size_t i = 0; i < count; ++i) byCell[fragments[i].cell] = &fragments[i];
  for (uint64_t bits = e.cells; bits != 0; bits &= bits - 1)
    if (!add(*byCell[__builtin_ctzll(bits)])) return false;
  return true;
}

/// The common pixel, one ray per cell: every fragment one hard surface of one object,
/// one fragment per cell, the depths, colours and normals close enough that best fit
/// puts every fragment into the first cluster whatever their order (depth range within
/// the tolerance of the nearest depth; per channel, max - min within the colour
/// tolerance, which bounds every |colour - cluster mean|; the normals by
/// normalsWithinHalfLimit). Then the output is that cluster's one coverage group (every
/// cell's share is 1: count 0), computed here exactly as cellGroups() and emitGroup()
/// compute it, in cell order, and the general path's sort is not needed. Returns false
/// (out untouched) for any other pixel. The proof is ClusterFastPath in the tests.
bool singleSurfacePixel(const Fragment* fragments, size_t count, const ClusterSettings& settings, ClusteredPixel& out) {
  if (!settings.enabled || settings.raysPerCell != 1 || count > 64) return false;
  if (count == 0) return true;  // no clusters, no samples
  SurfaceExtent e;
  if (!e.gather(fragments, count)) return false;
  const double zMin = e.zMin, zMax = e.zMax;
  const double tol = positive(settings.depthTolerance * std::max(std::fabs(zMin), 1e-6));
  if (zMax - zMin > tol) return false;
  for (int k = 0; k < 4; ++k)
    if (double(e.hi[k]) - double(e.lo[k]) > settings.colorTolerance) return false;
  if (!normalsWithinHalfLimit(fragments, count, AngleLimit(settings.normalAngleDegrees))) return false;
  const double bandWidth = settings.depthBand > 0.0f ? settings.depthBand * std::max(std::fabs(zMin), 1e-6) : 0.0;
  SurfaceSum g;
  if (!sumInCellOrder(fragments, count, e, zMin, bandWidth, g)) return false;
  double value[4];
  g.value(value);
  DeepSample s;
  s.z = g.zMin;
  s.zBack = g.zMax;
  s.mask = SubpixelMask(e.cells);
  s.r = static_cast<float>(value[0] / g.cells);
  s.g = static_cast<float>(value[1] / g.cells);
  s.b = static_cast<float>(value[2] / g.cells);
  s.a = std::min(1.0f, static_cast<float>(value[3] / g.cells));
  s.flags = SampleFlags(fragments[0].flags.bits() & kKindBits).withCoverageCount(0);
  out.samples.push_back(s);
  out.objectIds.push_back(fragments[0].objectId);
  out.fragmentSample.assign(count, 0);
  return true;
}

/// cluster_paths::general(); `checked`: the fragments have passed detail::checkFragments(),
/// else it is run here where the traced pass (which checks them) does not take the pixel.
void generalPath(const Fragment* fragments, size_t count, const ClusterSettings& settings, bool checked,
                 ClusteredPixel& out) {
  out.clear();
  ClusterScratch& s = threadScratch();
  if (!settings.enabled) {
    if (!checked) detail::checkFragments(fragments, count, settings.raysPerCell);
    detail::unclusteredPixel(fragments, count, settings, s.rays, s.unclustered, s.sort, out);
    return;
  }
  if (!(s.shortcuts && tracedVisibleOrder(fragments, count, settings.raysPerCell, s))) {
    if (!checked) detail::checkFragments(fragments, count, settings.raysPerCell);
    s.rays.reset(fragments, count, settings.raysPerCell);
    visibleOrder(fragments, count, s);
  }
  buildClusters(fragments, settings, s);
  // Coverage groups (= output samples) of each cluster; the cap counts those.
  size_t total = 0;
  for (size_t k = 0; k < s.count; ++k) {
    cellGroups(s.clusters[k], fragments, s.rays, settings.depthBand, s.shortcuts);
    total += s.clusters[k].groups.size();
  }
  const size_t cap = settings.maxSamples > 0 ? static_cast<size_t>(settings.maxSamples) : 0;
  s.alive.assign(s.count, 1);
  capSamples(fragments, settings, cap, total, s);
  emitSamples(fragments, count, settings, cap > 0 && total > cap, s, out);
  if (settings.raysPerCell > 1) detail::resolveCoincidentShares(fragments, s.unclustered.shares, s.unclustered.coincident, out);
  // Sort by (z, zBack); ties keep the deterministic construction order.
  detail::sortByDepth(out, s.sort);
}

}  // namespace

void clusterPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                  ClusteredPixel& out) {
  out.clear();
  // The fast path takes only fragments that pass the checks (SurfaceExtent::gather), the
  // general path checks the rest.
  if (singleSurfacePixel(fragments, count, settings, out)) return;
  generalPath(fragments, count, settings, false, out);
}

void cluster_paths::generalReference(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                                     ClusteredPixel& out) {
  ClusterScratch& s = threadScratch();
  struct Restore {
    ClusterScratch& s;
    ~Restore() { s.shortcuts = true; }
  } restore{s};
  s.shortcuts = false;
  general(fragments, count, settings, out);
}

bool cluster_paths::singleSurface(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                                  ClusteredPixel& out) {
  out.clear();
  return singleSurfacePixel(fragments, count, settings, out);
}

void cluster_paths::canonicalOrder(const Fragment* fragments, size_t count, int raysPerCell,
                                   std::vector<size_t>& order) {
  ClusterScratch& s = threadScratch();
  s.rays.reset(fragments, count, raysPerCell);
  visibleOrder(fragments, count, s);
  order = s.order;
}

bool cluster_paths::tracedOrder(const Fragment* fragments, size_t count, int raysPerCell, std::vector<size_t>& order) {
  ClusterScratch& s = threadScratch();
  if (!tracedVisibleOrder(fragments, count, raysPerCell, s)) return false;
  order = s.order;
  return true;
}

void cluster_paths::general(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                            ClusteredPixel& out) {
  generalPath(fragments, count, settings, true, out);
}

}  // namespace deepref::deep
