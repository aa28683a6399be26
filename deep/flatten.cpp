// The per-pixel drivers of flatten.h: sanitising and ordering a pixel's
// samples, grouping its 64 subpixels by the set of samples covering them, the
// legacy in-order "over", and the parallel loop over an image.
#include "deep/flatten.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "deep/flatten_detail.h"

namespace deepref::deep {
namespace detail {
namespace {

/// A strict weak order on doubles that tolerates NaN (NaN sorts last, equal to NaN).
int compareTotal(double a, double b) {
  const bool na = std::isnan(a), nb = std::isnan(b);
  if (na || nb) return na == nb ? 0 : (na ? 1 : -1);
  return a < b ? -1 : (b < a ? 1 : 0);
}

/// The canonical order: depth range first, then every other field, so that the
/// result cannot depend on the order samples were stored in, and coincident
/// additive samples of one kind are adjacent.
inline bool canonicalLess(const PreparedSample& x, const PreparedSample& y) {
  // Prepared depths are never NaN (a NaN z drops the sample, a NaN zBack makes it a point at z).
  if (x.z != y.z) return x.z < y.z;
  if (x.zBack != y.zBack) return x.zBack < y.zBack;
  if (x.kind != y.kind) return x.kind < y.kind;
  if (x.matte != y.matte) return x.matte < y.matte;
  if (x.additive != y.additive) return x.additive < y.additive;
  if (x.flags != y.flags) return x.flags < y.flags;
  if (int c = compareTotal(x.alpha, y.alpha)) return c < 0;
  for (int i = 0; i < 3; ++i)
    if (int c = compareTotal(x.emit[i], y.emit[i])) return c < 0;
  return x.mask < y.mask;
}

/// Up to 16 elements, libstdc++'s std::sort is this insertion sort and nothing else (its
/// introsort loop only runs above 16): the same order, equal elements included, inlined. On a
/// sorted pixel it makes n - 1 comparisons and moves nothing, as is_sorted would.
constexpr size_t kInsertionSortMax = 16;
void insertionSort(const PreparedSample** v, size_t n) {
  for (size_t i = 1; i < n; ++i) {
    const PreparedSample* value = v[i];
    if (canonicalLess(*value, *v[0])) {
      std::copy_backward(v, v + i, v + i + 1);
      v[0] = value;
      continue;
    }
    size_t j = i;
    for (; canonicalLess(*value, *v[j - 1]); --j) v[j] = v[j - 1];
    v[j] = value;
  }
}

/// The number of set bits, inline (without -mpopcnt, __builtin_popcountll is a library call).
inline int bitCount(uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}

FlattenScratch& threadScratch() {
  thread_local FlattenScratch scratch;
  return scratch;
}

}  // namespace

float preparePixel(const DeepSample* samples, size_t count, FlattenScratch& scratch) {
  std::vector<PreparedSample>& out = scratch.unsorted;
  out.clear();
  float depth = std::numeric_limits<float>::infinity();
  for (size_t i = 0; i < count; ++i) {
    const DeepSample& s = samples[i];
    if (std::isnan(s.z)) continue;
    PreparedSample& p = out.emplace_back();  // built in place
    p.z = s.z;
    p.alpha = s.a > 0.0f ? std::min(1.0, static_cast<double>(s.a)) : 0.0;  // NaN -> 0
    p.matte = s.flags.matte();
    p.additive = s.flags.additive();
    p.flags = s.flags.bits();
    p.weight = p.additive ? static_cast<double>(s.flags.coverageWeight()) : 1.0;
    p.mask = s.mask.bits();
    // A NaN or infinite end leaves only z as a place: a point there.
    const bool point = s.isPoint() || !std::isfinite(s.z) || !std::isfinite(s.zBack);
    p.kind = point ? SampleKind::kPoint : kindOf(s.z, s.zBack, s.flags);
    p.zBack = point ? p.z : static_cast<double>(s.zBack);
    if (p.kind == SampleKind::kVolume) p.updateOpticalDepth();  // only a volume's sweep reads u and v
    if (p.kind != SampleKind::kPoint) p.invLength = 1.0 / (p.zBack - p.z);
    if (!p.matte) {
      p.emit[0] = s.r;
      p.emit[1] = s.g;
      p.emit[2] = s.b;
      p.emit[3] = p.alpha;
      if (p.alpha > 0.0) depth = std::min(depth, s.z);
    }
  }
  // The canonical order as pointers into `unsorted` (the samples are not copied again): as
  // stored when already in that order (stored files usually are sorted by depth), else sorted
  // (a lambda, so that the comparison is inlined).
  std::vector<const PreparedSample*>& sorted = scratch.prepared;
  const size_t n = out.size();
  sorted.resize(n);
  const PreparedSample* first = out.data();
  const PreparedSample** to = sorted.data();
  for (size_t i = 0; i < n; ++i) to[i] = first + i;  // locals: the stores cannot move out's bounds
  auto less = [](const PreparedSample& x, const PreparedSample& y) { return canonicalLess(x, y); };
  if (n <= kInsertionSortMax) {
    insertionSort(to, n);  // std::sort's order, and a sorted pixel left as it is
  } else if (!std::is_sorted(out.begin(), out.end(), less)) {
    std::sort(sorted.begin(), sorted.end(), [](const PreparedSample* x, const PreparedSample* y) { return canonicalLess(*x, *y); });
  }
  return depth;
}

}  // namespace detail

FlatPixel flattenPixel(const DeepSample* samples, size_t count) {
  detail::FlattenScratch& scratch = detail::threadScratch();
  FlatPixel result;
  result.z = detail::preparePixel(samples, count, scratch);
  const std::vector<const detail::PreparedSample*>& prepared = scratch.prepared;
  if (prepared.empty()) return result;

  // Partition the 64 subpixels into groups covered by the same samples: each
  // partial mask splits every group in two. All masks full or 0: one group.
  uint64_t groups[SubpixelMask::kBits];
  size_t groupCount = 1;
  groups[0] = ~uint64_t{0};
  uint64_t lastMask = 0;
  for (const detail::PreparedSample* sample : prepared) {
    const detail::PreparedSample& p = *sample;
    if (p.mask == 0 || p.mask == ~uint64_t{0} || p.mask == lastMask) continue;
    lastMask = p.mask;
    const size_t before = groupCount;
    for (size_t g = 0; g < before; ++g) {
      const uint64_t inside = groups[g] & p.mask, outside = groups[g] & ~p.mask;
      if (inside != 0 && outside != 0) {
        groups[g] = inside;
        groups[groupCount++] = outside;
      }
    }
  }

  // Each group's samples written without a branch per sample (whether a sample covers the group
  // is the pixel's data, not predictable): every pointer stored, the count advanced by 0 or 1.
  double sum[4] = {0.0, 0.0, 0.0, 0.0};
  const size_t n = prepared.size();
  std::vector<const detail::PreparedSample*>& refs = scratch.refs;
  const detail::PreparedSample* const* in = prepared.data();  // a local: the stores below cannot move it
  for (size_t g = 0; g < groupCount; ++g) {
    const uint64_t bit = groupCount > 1 ? uint64_t{1} << __builtin_ctzll(groups[g]) : ~uint64_t{0};
    if (refs.size() < n) refs.resize(n);  // grown only (each subset's length is passed on)
    const detail::PreparedSample** out = refs.data();
    size_t count = 0;
    bool additive = false, extent = false;
    for (size_t i = 0; i < n; ++i) {
      const detail::PreparedSample& p = *in[i];
      const bool covers = p.mask == 0 || (p.mask & bit) != 0;
      out[count] = &p;
      count += covers;
      additive |= covers & p.additive;
      extent |= covers & (p.kind != SampleKind::kPoint);
    }
    if (count == 0) continue;
    scratch.subsetAdditive = additive;
    scratch.subsetPointsOnly = !extent;
    const detail::SubpixelResult r = detail::flattenSubset(scratch, count);
    const double weight = static_cast<double>(detail::bitCount(groups[g])) / SubpixelMask::kBits;
    for (int c = 0; c < 4; ++c) sum[c] += weight * r.rgba[c];
  }
  result.r = static_cast<float>(sum[0]);
  result.g = static_cast<float>(sum[1]);
  result.b = static_cast<float>(sum[2]);
  result.a = static_cast<float>(sum[3]);
  return result;
}

FlatPixel flattenPixelLegacy(const DeepSample* samples, size_t count) {
  thread_local std::vector<DeepSample> sorted;
  sorted.clear();
  for (size_t i = 0; i < count; ++i)
    if (!std::isnan(samples[i].z)) sorted.push_back(samples[i]);
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const DeepSample& x, const DeepSample& y) { return x.z < y.z; });
  FlatPixel result;
  double rgba[4] = {0.0, 0.0, 0.0, 0.0};
  double transmittance = 1.0;
  for (const DeepSample& s : sorted) {
    const double alpha = s.a > 0.0f ? std::min(1.0, static_cast<double>(s.a)) : 0.0;
    if (alpha > 0.0) result.z = std::min(result.z, s.z);
    if (transmittance <= 0.0) continue;
    rgba[0] += transmittance * s.r;
    rgba[1] += transmittance * s.g;
    rgba[2] += transmittance * s.b;
    rgba[3] += transmittance * alpha;
    transmittance *= 1.0 - alpha;
  }
  result.r = static_cast<float>(rgba[0]);
  result.g = static_cast<float>(rgba[1]);
  result.b = static_cast<float>(rgba[2]);
  result.a = static_cast<float>(rgba[3]);
  return result;
}

FlatImage flattenImage(const DeepImage& image, FlattenMode mode) {
  const bool dcx = mode == FlattenMode::kOpenDcx;
  std::vector<std::string> names{"R", "G", "B", "A", "Z"};
  if (dcx) names.push_back("ZBack");
  FlatImage flat(image.dataWindow(), image.displayWindow(), names);
  const size_t stride = names.size();
  const int width = image.width();
  tbb::parallel_for(tbb::blocked_range<int>(0, image.height()), [&](const tbb::blocked_range<int>& rows) {
    for (int row = rows.begin(); row != rows.end(); ++row) {
      for (int col = 0; col < width; ++col) {
        const size_t index = static_cast<size_t>(row) * width + col;
        const ConstPixelRef px = image.pixel(index);
        float* out = flat.data.data() + index * stride;
        if (dcx) {
          const OpenDcxPixel p = flattenPixelOpenDcx(px.samples, px.count);
          const float v[6] = {p.r, p.g, p.b, p.a, p.z, p.zBack};
          std::copy(v, v + 6, out);
          continue;
        }
        const FlatPixel p = mode == FlattenMode::kExact ? flattenPixel(px.samples, px.count)
                                                        : flattenPixelLegacy(px.samples, px.count);
        out[0] = p.r;
        out[1] = p.g;
        out[2] = p.b;
        out[3] = p.a;
        out[4] = p.z;
      }
    }
  });
  return flat;
}

}  // namespace deepref::deep
