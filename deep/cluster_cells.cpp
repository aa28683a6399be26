// Per-cell maths of sample collapsing: canonical fragment order, input
// checks, each fragment's share of its cell, and the unclustered output.
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <tuple>

#include "deep/cluster.h"
#include "deep/cluster_detail.h"
#include "common/error.h"
#include "deep/sample_model.h"

namespace deepref::deep::detail {
namespace {

double clampAlpha(float a) { return a < 0.0f ? 0.0 : (a > 1.0f ? 1.0 : static_cast<double>(a)); }

/// Fragment p as the sample model sees it, alpha clamped to [0,1].
SampleShape shape(const Fragment& p) { return shapeOf(p, clampAlpha(p.a)); }

/// The factor (1 - a_p(z)) by which fragment p holds out what lies at depth z
/// (strictly in front of z for a point).
double holdoutFactor(const Fragment& p, double z) { return transmissionInFront(shape(p), z, PointAtDepth::kBehind); }

/// As holdoutFactor(), but just behind z: a point at z already counts.
double holdoutFactorBehind(const Fragment& p, double z) {
  return transmissionInFront(shape(p), z, PointAtDepth::kInFront);
}

/// The colour (or alpha) a range fragment with channel value v has put in front
/// of depth z, composited alone.
double cumulativeValue(const Fragment& p, double v, double z) {
  return colourInFront(shape(p), v, z, PointAtDepth::kBehind);
}

std::string describe(const Fragment& f, size_t index) {
  std::ostringstream s;
  s << "clusterPixel: fragment " << index << " (cell " << int(f.cell) << ", ray " << int(f.ray)
    << ", hit " << f.hit << ", z " << f.z << ", zBack " << f.zBack << ")";
  return s.str();
}

/// Whether every fragment passes checkFragments()'s tests, in one pass without a branch per
/// test (a pixel's fragments almost always do; the naming loop runs only when one does not).
/// !(zBack >= z) is a NaN depth or zBack < z.
bool allValid(const Fragment* fragments, size_t count, int raysPerCell) {
  bool ok = true;
  __m128i notFinite = _mm_setzero_si128();
  for (size_t i = 0; i < count; ++i) {
    const Fragment& f = fragments[i];
    ok &= (f.cell < 64) & (f.ray < raysPerCell) & (f.zBack >= f.z);
    notFinite = _mm_or_si128(notFinite, notFiniteColour(f));
  }
  return ok && _mm_movemask_epi8(notFinite) == 0;
}

}  // namespace

bool fragmentLess(const Fragment& x, const Fragment& y) {
  const uint32_t xf = x.flags.bits(), yf = y.flags.bits();
  return std::tie(x.z, x.zBack, x.cell, x.ray, x.hit, x.objectId, x.primId, xf, x.r, x.g, x.b, x.a, x.nx,
                  x.ny, x.nz) < std::tie(y.z, y.zBack, y.cell, y.ray, y.hit, y.objectId, y.primId, yf, y.r,
                                         y.g, y.b, y.a, y.nx, y.ny, y.nz);
}

void checkFragments(const Fragment* fragments, size_t count, int raysPerCell) {
  if (raysPerCell < 1 || raysPerCell > kMaxRaysPerCell) {
    throw Error("clusterPixel: raysPerCell " + std::to_string(raysPerCell) + " outside 1.." +
                std::to_string(kMaxRaysPerCell));
  }
  if (allValid(fragments, count, raysPerCell)) return;
  for (size_t i = 0; i < count; ++i) {
    const Fragment& f = fragments[i];
    if (f.cell >= 64) throw Error(describe(f, i) + ": cell outside 0..63");
    if (f.ray >= raysPerCell)
      throw Error(describe(f, i) + ": ray index not below raysPerCell " + std::to_string(raysPerCell));
    if (std::isnan(f.z) || std::isnan(f.zBack)) throw Error(describe(f, i) + ": NaN depth");
    if (f.zBack < f.z) throw Error(describe(f, i) + ": zBack in front of z");
    if (!std::isfinite(f.r) || !std::isfinite(f.g) || !std::isfinite(f.b) || !std::isfinite(f.a))
      throw Error(describe(f, i) + ": colour or alpha not finite");
  }
}

void CellRays::reset(const Fragment* fragments, size_t count, int raysPerCell) {
  fragments_ = fragments;
  n_ = static_cast<size_t>(raysPerCell);
  const size_t lists = 64 * n_;
  start_.assign(lists + 1, 0);
  bool grouped = true;  // the fragments come list by list in list order (as traced)
  size_t previous = 0;
  for (size_t i = 0; i < count; ++i) {
    const size_t list = fragments[i].cell * n_ + fragments[i].ray;
    ++start_[list + 1];
    grouped &= list >= previous;
    previous = list;
  }
  for (size_t k = 0; k < lists; ++k) start_[k + 1] += start_[k];
  items_.resize(count);
  own_.assign(count, 1.0);
  if (grouped) {  // each list's fragments are already where the fill below would put them
    for (size_t i = 0; i < count; ++i) items_[i] = i;
  } else {
    // Fill each list in fragment order, start_[k] serving as list k's cursor,
    // then shift the cursors (now the lists' ends) back into starts.
    for (size_t i = 0; i < count; ++i) items_[start_[fragments[i].cell * n_ + fragments[i].ray]++] = i;
    for (size_t k = lists; k > 0; --k) start_[k] = start_[k - 1];
    start_[0] = 0;
  }
  for (size_t k = 0; k < lists; ++k) {
    size_t* first = items_.data() + start_[k];
    size_t* last = items_.data() + start_[k + 1];
    // A ray with one fragment (the common case) has nothing to sort, nor has a short list
    // already in order (as the tracer appends a ray's hits): std::sort of at most 16 is an
    // insertion sort, stable, so it would leave such a list as it is.
    const auto less = [&](size_t x, size_t y) { return rayOrderLess(fragments[x], fragments[y]); };
    if (last - first > 1 && (last - first > 16 || !std::is_sorted(first, last, less))) std::sort(first, last, less);
    double h = 1.0;
    for (const size_t* i = first; i != last; ++i) {
      own_[*i] = h;
      h *= transmittanceOf(fragments[*i].a);
    }
  }
}

const size_t* CellRays::list(int cell, int ray, size_t& size) const {
  const size_t k = static_cast<size_t>(cell) * n_ + static_cast<size_t>(ray);
  size = start_[k + 1] - start_[k];
  return items_.data() + start_[k];
}

double CellRays::holdout(int cell, int ray, double z) const {
  size_t size = 0;
  const size_t* items = list(cell, ray, size);
  double h = 1.0;
  for (size_t k = 0; k < size; ++k) h *= holdoutFactor(fragments_[items[k]], z);
  return h;
}

double CellRays::meanHoldout(int cell, double z) const {
  double sum = 0.0;
  for (size_t ray = 0; ray < n_; ++ray) sum += holdout(cell, static_cast<int>(ray), z);
  return sum / static_cast<double>(n_);
}

double CellRays::holdoutBehind(int cell, int ray, double z) const {
  size_t size = 0;
  const size_t* items = list(cell, ray, size);
  double h = 1.0;
  for (size_t k = 0; k < size; ++k) h *= holdoutFactorBehind(fragments_[items[k]], z);
  return h;
}

double CellRays::meanHoldoutBehind(int cell, double z) const {
  double sum = 0.0;
  for (size_t ray = 0; ray < n_; ++ray) sum += holdoutBehind(cell, static_cast<int>(ray), z);
  return sum / static_cast<double>(n_);
}

double CellRays::share(size_t i) const {
  const Fragment& f = fragments_[i];
  double sum = own_[i];
  for (size_t other = 0; other < n_; ++other) {
    if (other != f.ray) sum += holdout(f.cell, static_cast<int>(other), f.z);
  }
  // s = H_r / (n * Havg) = H_r / sum over rays.
  return sum > 0.0 ? own_[i] / sum : 0.0;
}

int coverageCountForShare(double share) {
  const long c = std::lround(share * 256.0);
  if (c >= 256) return 0;
  return c < 1 ? 1 : static_cast<int>(c);
}

void coincidentCounts(const double* shares, size_t n, int* counts) {
  double total = 0.0;
  for (size_t i = 0; i < n; ++i) total += std::max(0.0, shares[i]);
  auto quota = [&](size_t i) {
    return total > 0.0 ? 256.0 * std::max(0.0, shares[i]) / total : 256.0 / static_cast<double>(n);
  };
  int used = 0;
  for (size_t i = 0; i < n; ++i) used += counts[i] = static_cast<int>(std::floor(quota(i)));
  for (; used < 256; ++used) {  // the largest remainders take the counts left, ties to the lower index
    size_t best = 0;
    for (size_t i = 1; i < n; ++i)
      if (quota(i) - counts[i] > quota(best) - counts[best]) best = i;
    ++counts[best];
  }
  if (n > 256) return;  // cannot give each a count (never: a cell has at most 255 rays)
  for (size_t i = 0; i < n; ++i) {
    if (counts[i] > 0) continue;
    size_t most = 0;  // the largest count gives one (ties to the lower index)
    for (size_t k = 1; k < n; ++k)
      if (counts[k] > counts[most]) most = k;
    --counts[most];
    counts[i] = 1;
  }
}

namespace {

/// The kind that coincidence depends on (as the flattener sees it): point, hard or
/// volume range, each matte or not.
int coincidentKind(const DeepSample& s) {
  const int matte = s.flags.matte() ? 3 : 0;
  return s.isPoint() ? matte : matte + (s.flags.hardSurface() ? 1 : 2);
}

bool sameRange(const DeepSample& x, const DeepSample& y) {
  return x.z == y.z && x.zBack == y.zBack && coincidentKind(x) == coincidentKind(y);
}

/// The cells of run [first, last) of scratch.order, each with the run members covering it,
/// and the classes of cells covered by the same members. Returns the number of classes.
size_t cellClasses(const ClusteredPixel& out, size_t first, size_t last, CoincidentScratch& s) {
  s.cellStart.assign(65, 0);
  s.cellMembers.clear();
  for (int c = 0; c < 64; ++c) {
    s.cellStart[static_cast<size_t>(c)] = s.cellMembers.size();
    for (size_t k = first; k < last; ++k)
      if (out.samples[s.order[k]].mask.test(c)) s.cellMembers.push_back(s.order[k]);
  }
  s.cellStart[64] = s.cellMembers.size();
  s.classMask.clear();
  s.classOfCell.assign(64, -1);
  auto members = [&](int c) { return std::make_pair(s.cellStart[c], s.cellStart[c + 1]); };
  for (int c = 0; c < 64; ++c) {
    const auto [b, e] = members(c);
    if (b == e) continue;
    for (int d = 0; d < c && s.classOfCell[c] < 0; ++d) {
      const auto [db, de] = members(d);
      if (s.classOfCell[d] >= 0 && de - db == e - b &&
          std::equal(s.cellMembers.begin() + db, s.cellMembers.begin() + de, s.cellMembers.begin() + b))
        s.classOfCell[c] = s.classOfCell[d];
    }
    if (s.classOfCell[c] < 0) {
      s.classOfCell[c] = static_cast<int>(s.classMask.size());
      s.classMask.push_back(0);
    }
    s.classMask[static_cast<size_t>(s.classOfCell[c])] |= uint64_t{1} << c;
  }
  return s.classMask.size();
}

/// The pieces of one class of cells (mask) covered by members [b, e) of cellMembers:
/// per object, one sample summing its members; ADDITIVE with counts adding up to 256
/// when there are several objects. Records each member's piece in `pairs`.
void classPieces(uint64_t mask, size_t b, size_t e, std::vector<double>& shares, CoincidentScratch& s,
                 ClusteredPixel& out) {
  const size_t firstPiece = out.samples.size();
  for (size_t k = b; k < e; ++k) {
    const size_t m = s.cellMembers[k];
    size_t piece = firstPiece;
    while (piece < out.samples.size() && out.objectIds[piece] != out.objectIds[m]) ++piece;
    const DeepSample src = out.samples[m];
    if (piece == out.samples.size()) {
      DeepSample d = src;
      d.mask = SubpixelMask(mask);
      d.r = d.g = d.b = d.a = 0.0f;
      d.flags = src.flags.withCoverageCount(0).withAdditive(false);
      out.samples.push_back(d);
      out.objectIds.push_back(out.objectIds[m]);
      shares.push_back(0.0);
    }
    DeepSample& d = out.samples[piece];
    d.r += src.r, d.g += src.g, d.b += src.b, d.a = std::min(1.0f, d.a + src.a);
    shares[piece] += shares[m];
    s.pairNext.push_back(s.pairHead[m]);
    s.pairHead[m] = static_cast<int32_t>(s.pairs.size());
    s.pairs.push_back({mask, static_cast<int32_t>(piece)});
  }
  const size_t pieces = out.samples.size() - firstPiece;
  if (pieces < 2) return;
  s.objectCount.resize(pieces);
  coincidentCounts(shares.data() + firstPiece, pieces, s.objectCount.data());
  for (size_t p = 0; p < pieces; ++p) {
    DeepSample& d = out.samples[firstPiece + p];
    d.flags = d.flags.withCoverageCount(s.objectCount[p]);
  }
}

/// Removes the replaced samples, keeps the order of the rest (pieces last) and points
/// each fragment of a replaced sample at the piece holding its cell.
void compactPieces(const Fragment* fragments, size_t before, std::vector<double>& shares, CoincidentScratch& s,
                   ClusteredPixel& out) {
  const std::vector<uint8_t>& replaced = s.replaced;
  std::vector<int32_t>& newIndex = s.newIndex;
  const size_t total = out.samples.size();
  newIndex.assign(total, -1);
  size_t kept = 0;
  for (size_t k = 0; k < total; ++k) {
    if (k < before && replaced[k]) continue;
    newIndex[k] = static_cast<int32_t>(kept);
    out.samples[kept] = out.samples[k];
    out.objectIds[kept] = out.objectIds[k];
    shares[kept] = shares[k];
    ++kept;
  }
  out.samples.resize(kept);
  out.objectIds.resize(kept);
  shares.resize(kept);
  for (size_t i = 0; i < out.fragmentSample.size(); ++i) {
    int32_t& v = out.fragmentSample[i];
    if (v < 0) continue;
    const size_t k = static_cast<size_t>(v);
    if (!(k < before && replaced[k])) {
      v = newIndex[k];
      continue;
    }
    for (int32_t p = s.pairHead[k]; p >= 0; p = s.pairNext[static_cast<size_t>(p)]) {
      const auto& [mask, piece] = s.pairs[static_cast<size_t>(p)];
      if ((mask >> fragments[i].cell) & 1u) v = newIndex[static_cast<size_t>(piece)];
    }
  }
}

/// n > 1: a share's flags: plain, its kind only (hard surface, matte). A share is a
/// visibility share, not a coverage fraction: each sample is one more layer of the
/// cell's "over" chain (docs/clustering.md), which plain samples are in the contract and
/// in OpenDCX alike. Coincident shares are resolved afterwards (resolveCoincidentShares).
SampleFlags shareFlags(SampleFlags f) { return f.withCoverageCount(0).withAdditive(false); }

/// n > 1: a volume (or hard range) fragment cut at every depth boundary of its
/// cell (bounds[0..boundCount)), each piece weighted by its ray's share of the
/// cell at the piece's front. Coincident pieces of different rays are ADDITIVE
/// and sum, so every sub-interval carries exactly the mean of the rays (docs/clustering.md).
void emitRangePieces(const Fragment& f, size_t index, const float* bounds, size_t boundCount, const CellRays& rays,
                     std::vector<double>& shares, ClusteredPixel& out) {
  const double n = rays.raysPerCell();
  for (size_t k = 0; k + 1 < boundCount; ++k) {
    const double b0 = bounds[k], b1 = bounds[k + 1];
    if (b0 < f.z || b1 > f.zBack) continue;
    const double f0 = holdoutFactor(f, b0), f1 = holdoutFactor(f, b1);
    if (f0 <= 0.0) break;
    const double mean = rays.meanHoldoutBehind(f.cell, b0);
    const double own = rays.holdoutBehind(f.cell, f.ray, b0);
    if (mean <= 0.0 || own <= 0.0) continue;
    const double w = own / (n * mean);
    DeepSample s;
    s.z = bounds[k];
    s.zBack = bounds[k + 1];
    s.mask = SubpixelMask(uint64_t{1} << f.cell);
    s.r = static_cast<float>((cumulativeValue(f, f.r, b1) - cumulativeValue(f, f.r, b0)) / f0 * w);
    s.g = static_cast<float>((cumulativeValue(f, f.g, b1) - cumulativeValue(f, f.g, b0)) / f0 * w);
    s.b = static_cast<float>((cumulativeValue(f, f.b, b1) - cumulativeValue(f, f.b, b0)) / f0 * w);
    s.a = static_cast<float>((1.0 - f1 / f0) * w);
    s.flags = shareFlags(f.flags);
    if (out.fragmentSample[index] < 0) out.fragmentSample[index] = static_cast<int32_t>(out.samples.size());
    out.samples.push_back(s);
    out.objectIds.push_back(f.objectId);
    shares.push_back(w);
  }
}

/// n > 1: the sorted unique depth boundaries (z and zBack) of each cell's fragments.
void collectCellBounds(const Fragment* fragments, size_t count, UnclusteredScratch& scratch) {
  scratch.boundStart.assign(65, 0);
  for (size_t i = 0; i < count; ++i) scratch.boundStart[fragments[i].cell + 1] += 2;
  for (size_t c = 0; c < 64; ++c) scratch.boundStart[c + 1] += scratch.boundStart[c];
  scratch.bounds.resize(2 * count);
  scratch.boundEnd.assign(scratch.boundStart.begin(), scratch.boundStart.end() - 1);
  for (size_t i = 0; i < count; ++i) {
    size_t& end = scratch.boundEnd[fragments[i].cell];
    scratch.bounds[end++] = fragments[i].z;
    scratch.bounds[end++] = fragments[i].zBack;
  }
  for (size_t c = 0; c < 64; ++c) {
    float* first = scratch.bounds.data() + scratch.boundStart[c];
    float* last = scratch.bounds.data() + scratch.boundEnd[c];
    std::sort(first, last);
    scratch.boundEnd[c] = static_cast<size_t>(std::unique(first, last) - scratch.bounds.data());
  }
}

/// The sample of a point fragment (or of any fragment when n = 1) and its share of the
/// cell; share 0 when it is hidden.
double wholeSample(const Fragment& f, size_t i, bool singleRay, const CellRays& rays, DeepSample& s) {
  s.z = f.z;
  s.zBack = f.zBack;
  s.mask = SubpixelMask(uint64_t{1} << f.cell);
  if (singleRay) {
    // The cell's only ray: its fragments composite in the cell exactly as along the ray.
    s.r = f.r, s.g = f.g, s.b = f.b, s.a = f.a;
    s.flags = f.flags;
    return 1.0;
  }
  const double w = rays.share(i);
  if (w <= 0.0) return 0.0;  // hidden behind opaque fragments on every ray of the cell
  s.r = static_cast<float>(f.r * w), s.g = static_cast<float>(f.g * w);
  s.b = static_cast<float>(f.b * w), s.a = static_cast<float>(clampAlpha(f.a) * w);
  // Plain; coincident shares of one cell must sum (the chain of docs/clustering.md), never
  // merge by OpenEXR's rule: resolveCoincidentShares() sums them afterwards.
  s.flags = shareFlags(f.flags);
  return w;
}

}  // namespace

void resolveCoincidentShares(const Fragment* fragments, std::vector<double>& shares, CoincidentScratch& s,
                             ClusteredPixel& out) {
  const size_t before = out.samples.size();
  s.order.resize(before);
  for (size_t k = 0; k < before; ++k) s.order[k] = k;
  std::sort(s.order.begin(), s.order.end(), [&](size_t x, size_t y) {
    const DeepSample& a = out.samples[x];
    const DeepSample& b = out.samples[y];
    return std::make_tuple(a.z, a.zBack, coincidentKind(a), x) < std::make_tuple(b.z, b.zBack, coincidentKind(b), y);
  });
  s.replaced.assign(before, 0);
  s.pairs.clear();
  s.pairNext.clear();
  s.pairHead.assign(before, -1);
  for (size_t first = 0; first < before;) {
    size_t last = first + 1;
    uint64_t seen = out.samples[s.order[first]].mask.bits();
    bool shared = false;
    for (; last < before && sameRange(out.samples[s.order[first]], out.samples[s.order[last]]); ++last) {
      const uint64_t m = out.samples[s.order[last]].mask.bits();
      shared = shared || (seen & m) != 0;
      seen |= m;
    }
    if (shared) {
      const size_t classes = cellClasses(out, first, last, s);
      for (size_t c = 0; c < classes; ++c) {
        const int cell = __builtin_ctzll(s.classMask[c]);
        classPieces(s.classMask[c], s.cellStart[cell], s.cellStart[cell + 1], shares, s, out);
      }
      for (size_t k = first; k < last; ++k) s.replaced[s.order[k]] = 1;
    }
    first = last;
  }
  if (!s.pairs.empty()) compactPieces(fragments, before, shares, s, out);
}

void sortByDepth(ClusteredPixel& out, SortScratch& scratch) {
  const size_t n = out.samples.size();
  std::vector<size_t>& idx = scratch.order;
  idx.resize(n);
  for (size_t k = 0; k < n; ++k) idx[k] = k;
  // A stable sort by depth, written as a sort on (depth, index): std::stable_sort
  // would allocate its buffer on every call.
  std::sort(idx.begin(), idx.end(), [&](size_t x, size_t y) {
    const DeepSample& sx = out.samples[x];
    const DeepSample& sy = out.samples[y];
    if (sampleDepthLess(sx, sy)) return true;
    if (sampleDepthLess(sy, sx)) return false;
    return x < y;
  });
  scratch.samples.assign(out.samples.begin(), out.samples.end());
  scratch.objectIds.assign(out.objectIds.begin(), out.objectIds.end());
  scratch.newIndex.resize(n);
  for (size_t k = 0; k < n; ++k) {
    scratch.newIndex[idx[k]] = static_cast<int32_t>(k);
    out.samples[k] = scratch.samples[idx[k]];
    out.objectIds[k] = scratch.objectIds[idx[k]];
  }
  for (int32_t& v : out.fragmentSample)
    if (v >= 0) v = scratch.newIndex[static_cast<size_t>(v)];
}

void unclusteredPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings, CellRays& rays,
                      UnclusteredScratch& scratch, SortScratch& sortScratch, ClusteredPixel& out) {
  std::vector<size_t>& order = scratch.order;
  order.resize(count);
  for (size_t i = 0; i < count; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t x, size_t y) { return fragmentLess(fragments[x], fragments[y]); });
  const bool singleRay = settings.raysPerCell == 1;
  out.samples.reserve(count);
  out.objectIds.reserve(count);
  out.fragmentSample.assign(count, -1);
  scratch.shares.clear();
  if (!singleRay) {
    collectCellBounds(fragments, count, scratch);
    rays.reset(fragments, count, settings.raysPerCell);
  }
  for (size_t i : order) {
    const Fragment& f = fragments[i];
    if (!singleRay && f.z < f.zBack) {
      const size_t first = scratch.boundStart[f.cell];
      emitRangePieces(f, i, scratch.bounds.data() + first, scratch.boundEnd[f.cell] - first, rays, scratch.shares,
                      out);
      continue;
    }
    DeepSample s;
    const double share = wholeSample(f, i, singleRay, rays, s);
    if (share <= 0.0) continue;
    out.fragmentSample[i] = static_cast<int32_t>(out.samples.size());
    out.samples.push_back(s);
    out.objectIds.push_back(f.objectId);
    scratch.shares.push_back(share);
  }
  if (singleRay) return;
  // n > 1: coincident shares summed, then (range pieces start at cut depths) (z, zBack)
  // order restored, ties in construction order.
  resolveCoincidentShares(fragments, scratch.shares, scratch.coincident, out);
  sortByDepth(out, sortScratch);
}

}  // namespace deepref::deep::detail
