// Per-cell maths of sample collapsing: canonical fragment order, input
// checks, each fragment's share of its cell, and the unclustered output.
#include <algorithm>
#include <array>
#include <memory>
#include <cmath>
#include <sstream>
#include <tuple>

#include "deep/cluster.h"
#include "deep/cluster_detail.h"
#include "common/error.h"

namespace deepref::deep::detail {
namespace {

double clampAlpha(float a) { return a < 0.0f ? 0.0 : (a > 1.0f ? 1.0 : static_cast<double>(a)); }

/// The factor (1 - a_p(z)) by which fragment p holds out what lies at depth z
/// (strictly in front of z for a point), as the flattener of deep-format.md
/// section 5 defines a_p(z): a step for points, log for volumes, linear for hard ranges.
double holdoutFactor(const Fragment& p, double z) {
  const double a = clampAlpha(p.a);
  if (!(p.z < p.zBack)) return p.z < z ? 1.0 - a : 1.0;
  const double x = std::clamp((z - p.z) / (static_cast<double>(p.zBack) - p.z), 0.0, 1.0);
  if (p.flags.hardSurface()) return 1.0 - a * x;
  if (x <= 0.0) return 1.0;
  if (a >= 1.0) return 0.0;
  return std::exp(x * std::log1p(-a));
}

/// As holdoutFactor(), but just behind z: a point at z already counts.
double holdoutFactorBehind(const Fragment& p, double z) {
  if (!(p.z < p.zBack)) return p.z <= z ? 1.0 - clampAlpha(p.a) : 1.0;
  return holdoutFactor(p, z);
}

/// The colour (or alpha) a range fragment with channel value v has put in front
/// of depth z, composited alone: v x for hard ranges, v a(z)/alpha for volumes.
double cumulativeValue(const Fragment& p, double v, double z) {
  const double x = std::clamp((z - p.z) / (static_cast<double>(p.zBack) - p.z), 0.0, 1.0);
  const double a = clampAlpha(p.a);
  if (p.flags.hardSurface() || a <= 0.0) return v * x;
  return v * (1.0 - holdoutFactor(p, z)) / a;
}

bool rayOrderLess(const Fragment& x, const Fragment& y) {
  return std::tie(x.z, x.zBack, x.hit) < std::tie(y.z, y.zBack, y.hit);
}

std::string describe(const Fragment& f, size_t index) {
  std::ostringstream s;
  s << "clusterPixel: fragment " << index << " (cell " << int(f.cell) << ", ray " << int(f.ray)
    << ", hit " << f.hit << ", z " << f.z << ", zBack " << f.zBack << ")";
  return s.str();
}

}  // namespace

bool fragmentLess(const Fragment& x, const Fragment& y) {
  const uint32_t xf = x.flags.bits(), yf = y.flags.bits();
  return std::tie(x.z, x.zBack, x.cell, x.ray, x.hit, x.objectId, x.primId, xf, x.r, x.g, x.b, x.a, x.nx,
                  x.ny, x.nz) < std::tie(y.z, y.zBack, y.cell, y.ray, y.hit, y.objectId, y.primId, yf, y.r,
                                         y.g, y.b, y.a, y.nx, y.ny, y.nz);
}

void checkFragments(const Fragment* fragments, size_t count, int raysPerCell) {
  if (raysPerCell < 1 || raysPerCell > 256) {
    throw Error("clusterPixel: raysPerCell " + std::to_string(raysPerCell) + " outside 1..256");
  }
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

std::vector<double> cellShares(const Fragment* fragments, size_t count, int raysPerCell) {
  std::vector<double> shares(count, 0.0);
  const size_t n = static_cast<size_t>(raysPerCell);
  // Fragment indices per (cell, ray), each list in the ray's front-to-back order.
  std::vector<std::vector<size_t>> lists(64 * n);
  for (size_t i = 0; i < count; ++i) lists[fragments[i].cell * n + fragments[i].ray].push_back(i);
  for (auto& list : lists) {
    std::sort(list.begin(), list.end(),
              [&](size_t x, size_t y) { return rayOrderLess(fragments[x], fragments[y]); });
  }
  for (size_t cell = 0; cell < 64; ++cell) {
    for (size_t ray = 0; ray < n; ++ray) {
      const std::vector<size_t>& own = lists[cell * n + ray];
      double ownHoldout = 1.0;  // H of this ray in front of the current fragment
      for (size_t k = 0; k < own.size(); ++k) {
        const Fragment& f = fragments[own[k]];
        double sum = ownHoldout;
        for (size_t other = 0; other < n; ++other) {
          if (other == ray) continue;
          double h = 1.0;
          for (size_t p : lists[cell * n + other]) h *= holdoutFactor(fragments[p], f.z);
          sum += h;
        }
        // s = H_r / (n * Havg) = H_r / sum over rays.
        shares[own[k]] = sum > 0.0 ? ownHoldout / sum : 0.0;
        ownHoldout *= 1.0 - clampAlpha(f.a);
      }
    }
  }
  return shares;
}

CellRays::CellRays(const Fragment* fragments, size_t count, int raysPerCell)
    : fragments_(fragments), n_(static_cast<size_t>(raysPerCell)), lists_(64 * n_), own_(count, 1.0) {
  for (size_t i = 0; i < count; ++i) lists_[fragments[i].cell * n_ + fragments[i].ray].push_back(i);
  for (auto& list : lists_) {
    std::sort(list.begin(), list.end(),
              [&](size_t x, size_t y) { return rayOrderLess(fragments[x], fragments[y]); });
    double h = 1.0;
    for (size_t i : list) {
      own_[i] = h;
      h *= 1.0 - clampAlpha(fragments[i].a);
    }
  }
}

double CellRays::meanHoldout(int cell, double z) const {
  double sum = 0.0;
  for (size_t ray = 0; ray < n_; ++ray) {
    double h = 1.0;
    for (size_t p : lists_[static_cast<size_t>(cell) * n_ + ray]) h *= holdoutFactor(fragments_[p], z);
    sum += h;
  }
  return sum / static_cast<double>(n_);
}

double CellRays::holdoutBehind(int cell, int ray, double z) const {
  double h = 1.0;
  for (size_t p : lists_[static_cast<size_t>(cell) * n_ + static_cast<size_t>(ray)])
    h *= holdoutFactorBehind(fragments_[p], z);
  return h;
}

double CellRays::meanHoldoutBehind(int cell, double z) const {
  double sum = 0.0;
  for (size_t ray = 0; ray < n_; ++ray) sum += holdoutBehind(cell, static_cast<int>(ray), z);
  return sum / static_cast<double>(n_);
}

int coverageCountForShare(double share) {
  const long c = std::lround(share * 256.0);
  if (c >= 256) return 0;
  return c < 1 ? 1 : static_cast<int>(c);
}

namespace {

/// n > 1: a volume (or hard range) fragment cut at every depth boundary of its
/// cell, each piece weighted by its ray's share of the cell at the piece's
/// front. Coincident pieces of different rays are ADDITIVE and sum, so every
/// sub-interval carries exactly the mean of the rays (docs/clustering.md).
void emitRangePieces(const Fragment& f, size_t index, const std::vector<float>& bounds, const CellRays& rays,
                     ClusteredPixel& out) {
  const double n = rays.raysPerCell();
  for (size_t k = 0; k + 1 < bounds.size(); ++k) {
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
    s.flags = f.flags.withCoverageCount(coverageCountForShare(w)).withAdditive(true);
    if (out.fragmentSample[index] < 0) out.fragmentSample[index] = static_cast<int32_t>(out.samples.size());
    out.samples.push_back(s);
    out.objectIds.push_back(f.objectId);
  }
}

}  // namespace

/// One sample per fragment (ClusterSettings::enabled == false).
void unclusteredPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                      ClusteredPixel& out) {
  std::vector<size_t> order(count);
  for (size_t i = 0; i < count; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t x, size_t y) { return fragmentLess(fragments[x], fragments[y]); });
  const bool singleRay = settings.raysPerCell == 1;
  const std::vector<double> shares =
      singleRay ? std::vector<double>() : cellShares(fragments, count, settings.raysPerCell);
  out.samples.reserve(count);
  out.objectIds.reserve(count);
  out.fragmentSample.assign(count, -1);
  // n > 1: the depth boundaries of each cell, where range fragments are cut.
  std::vector<std::vector<float>> bounds(singleRay ? 0 : 64);
  std::unique_ptr<CellRays> rays;
  if (!singleRay) {
    for (size_t i = 0; i < count; ++i) {
      bounds[fragments[i].cell].push_back(fragments[i].z);
      bounds[fragments[i].cell].push_back(fragments[i].zBack);
    }
    for (auto& b : bounds) {
      std::sort(b.begin(), b.end());
      b.erase(std::unique(b.begin(), b.end()), b.end());
    }
    rays = std::make_unique<CellRays>(fragments, count, settings.raysPerCell);
  }
  for (size_t i : order) {
    const Fragment& f = fragments[i];
    if (!singleRay && f.z < f.zBack) {
      emitRangePieces(f, i, bounds[f.cell], *rays, out);
      continue;
    }
    DeepSample s;
    s.z = f.z;
    s.zBack = f.zBack;
    s.mask = SubpixelMask(uint64_t{1} << f.cell);
    if (singleRay) {
      // The cell's only ray: its fragments composite in the cell exactly as along the ray.
      s.r = f.r, s.g = f.g, s.b = f.b, s.a = f.a;
      s.flags = f.flags;
    } else {
      const double w = shares[i];
      if (w <= 0.0) continue;  // hidden behind opaque fragments on every ray of the cell
      s.r = static_cast<float>(f.r * w), s.g = static_cast<float>(f.g * w);
      s.b = static_cast<float>(f.b * w), s.a = static_cast<float>(clampAlpha(f.a) * w);
      // ADDITIVE even at full weight: coincident shares of one cell must sum (the chain
      // of docs/clustering.md), never merge by OpenEXR's rule.
      s.flags = f.flags.withCoverageCount(coverageCountForShare(w)).withAdditive(true);
    }
    out.fragmentSample[i] = static_cast<int32_t>(out.samples.size());
    out.samples.push_back(s);
    out.objectIds.push_back(f.objectId);
  }
  if (singleRay) return;  // already in (z, zBack) order
  // Range pieces start at cut depths: restore (z, zBack) order, ties in construction order.
  std::vector<size_t> idx(out.samples.size());
  for (size_t k = 0; k < idx.size(); ++k) idx[k] = k;
  std::stable_sort(idx.begin(), idx.end(),
                   [&](size_t x, size_t y) { return sampleDepthLess(out.samples[x], out.samples[y]); });
  std::vector<int32_t> newIndex(idx.size());
  ClusteredPixel sorted;
  for (size_t k : idx) {
    newIndex[k] = static_cast<int32_t>(sorted.samples.size());
    sorted.samples.push_back(out.samples[k]);
    sorted.objectIds.push_back(out.objectIds[k]);
  }
  sorted.fragmentSample = out.fragmentSample;
  for (int32_t& v : sorted.fragmentSample)
    if (v >= 0) v = newIndex[static_cast<size_t>(v)];
  out = std::move(sorted);
}

}  // namespace deepref::deep::detail
