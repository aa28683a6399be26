// The depth sweep of the exact flattener: integrates, for the samples covering
// one subpixel, C = sum_j integral dc_j(z) prod_{k != j} (1 - a_k(z)) (and A
// likewise) piece by piece between consecutive sample boundaries. See
// docs/flattening.md for the derivation of every formula used here.
#include <algorithm>
#include <cmath>

#include "deep/flatten_detail.h"

namespace deepref::deep::detail {
namespace {

/// Position x in [0,1] of depth d inside a volume or hard sample: exactly 0 at and before z,
/// exactly 1 at and behind zBack, (d - z) / (zBack - z) between (a multiplication by invLength).
double fraction(const PreparedSample& p, double d) {
  if (d >= p.zBack) return 1.0;
  return d <= p.z ? 0.0 : std::min(1.0, (d - p.z) * p.invLength);
}

/// Taylor coefficients, lambda^n for n = 0 .. kMomentTerms - 1, of m0 = sum lambda^n / (n + 1)! and
/// m1 = sum lambda^n / (n! (n + 2)), as pairs (lane 0: m0, lane 1: m1).
constexpr int kMomentTerms = 16;  // |lambda| < 0.5: the first term left out is below 5e-21 of the sum
using Pair = double __attribute__((vector_size(16)));
struct MomentCoefficients {
  double m0[kMomentTerms], m1[kMomentTerms];
  constexpr MomentCoefficients() : m0(), m1() {
    double factorial = 1.0;  // n!
    for (int n = 0; n < kMomentTerms; ++n) {
      if (n > 0) factorial *= n;
      m0[n] = 1.0 / (factorial * (n + 1));
      m1[n] = 1.0 / (factorial * (n + 2));
    }
  }
};
constexpr MomentCoefficients kMoments;

}  // namespace

IntervalMoments intervalMoments(double lambda) {
  IntervalMoments m;
  if (std::fabs(lambda) < 0.5) {
    // Both series at once, in lambda^2 (even and odd halves in parallel): no transcendental, no division.
    const double l2 = lambda * lambda;
    Pair even = {kMoments.m0[kMomentTerms - 2], kMoments.m1[kMomentTerms - 2]};
    Pair odd = {kMoments.m0[kMomentTerms - 1], kMoments.m1[kMomentTerms - 1]};
    for (int n = kMomentTerms - 4; n >= 0; n -= 2) {
      even = even * l2 + Pair{kMoments.m0[n], kMoments.m1[n]};
      odd = odd * l2 + Pair{kMoments.m0[n + 1], kMoments.m1[n + 1]};
    }
    const Pair sum = even + odd * lambda;
    m.m0 = sum[0];
    m.m1 = sum[1];
    m.exp = 1.0 + lambda * m.m0;  // e^lambda = 1 + lambda m0
    return m;
  }
  // |lambda| >= 0.5: e^lambda - 1 and e^lambda (lambda - 1) + 1 keep at least a tenth of their terms.
  m.exp = std::exp(lambda);
  m.m0 = (m.exp - 1.0) / lambda;
  m.m1 = (m.exp * (lambda - 1.0) + 1.0) / (lambda * lambda);
  return m;
}

namespace {

/// For t in [0,1] over one depth interval: `all` = integral of
/// e^(lambda t) prod_k g_k(t), and without[j] = the same without g_j, where
/// g_k(t) = f0[k] + (f1[k] - f0[k]) t are the open hard samples' factors.
/// Closed form with none or one hard factor; otherwise 8-node Gauss-Legendre on
/// pieces short enough for about 1e-13 (exact when lambda == 0 and degree <= 15).
/// `expLambda` = e^lambda, computed once here for the caller's T.
void integrateInterval(double lambda, size_t hardCount, const double* f0, const double* f1, double& all,
                       double* without, std::vector<double>& suffix, double& expLambda) {
  const IntervalMoments moments = intervalMoments(lambda);
  expLambda = moments.exp;
  if (hardCount == 0) {
    all = moments.m0;
    return;
  }
  if (hardCount == 1) {  // one linear factor: f0 m0 + (f1 - f0) m1, m1 = integral of t e^(lambda t)
    all = f0[0] * moments.m0 + (f1[0] - f0[0]) * moments.m1;
    without[0] = moments.m0;
    return;
  }
  const GaussLegendreRule& rule = gaussLegendreRule();
  // Pieces: the integrand is a polynomial (the hard factors) times e^(lambda t). What
  // limits 8-node accuracy is how far its logarithm varies over a piece: |lambda| plus
  // |log(f1/f0)| of each gently varying factor. A steep factor (ratio below 1/4, e.g. an
  // opaque hard sample near its end) is better seen as a linear term, which the rule
  // integrates exactly while the degree stays within 15; past 7 of them, shorter pieces
  // shrink the error on the remaining high-degree part.
  double variation = std::fabs(lambda);
  size_t steep = 0;
  for (size_t k = 0; k < hardCount; ++k) {
    const double lo = std::min(f0[k], f1[k]), hi = std::max(f0[k], f1[k]);
    if (lo >= 0.25 * hi && lo > 0.0) {
      variation += std::log(hi / lo);
    } else {
      ++steep;
    }
  }
  const size_t pieces = std::max<size_t>({1, static_cast<size_t>(std::ceil(variation / 4.0)), (steep + 6) / 7});
  suffix.resize(hardCount + 1);
  all = 0.0;
  std::fill(without, without + hardCount, 0.0);
  for (size_t piece = 0; piece < pieces; ++piece) {
    for (int q = 0; q < kGaussLegendrePoints; ++q) {
      const double t = (static_cast<double>(piece) + rule.node[q]) / static_cast<double>(pieces);
      const double w =
          rule.weight[q] / static_cast<double>(pieces) * (lambda == 0.0 ? 1.0 : std::exp(lambda * t));
      suffix[hardCount] = 1.0;
      for (size_t k = hardCount; k-- > 0;) suffix[k] = suffix[k + 1] * (f0[k] + (f1[k] - f0[k]) * t);
      all += w * suffix[0];
      double prefix = 1.0;
      for (size_t j = 0; j < hardCount; ++j) {
        without[j] += w * prefix * suffix[j + 1];
        prefix *= f0[j] + (f1[j] - f0[j]) * t;
      }
    }
  }
}

/// The sorted unique depth boundaries of the samples: every z, and every zBack of a range.
void collectBounds(const std::vector<PreparedSample>& v, std::vector<double>& bounds) {
  bounds.clear();
  for (const PreparedSample& p : v) {
    bounds.push_back(p.z);
    if (p.kind != SampleKind::kPoint) bounds.push_back(p.zBack);
  }
  std::sort(bounds.begin(), bounds.end());
  bounds.erase(std::unique(bounds.begin(), bounds.end()), bounds.end());
}

/// The state of the sweep between boundaries. T: product of the final factors
/// (1 - alpha) of points passed and hard samples closed, and of every volume's
/// factor up to the current depth. Open hard samples' factors are linear in
/// depth and kept apart (FlattenScratch::active).
struct Sweep {
  double T = 1.0;
  size_t next = 0;  ///< first sample of the subset not yet started
  double* acc = nullptr;
};

/// Drops the open samples that end at or before d (a hard one's whole factor moves into T) and
/// returns the product of the remaining open hard samples' factors at d (their fractions `x`).
/// `x` (each open sample's fraction at the current depth) is compacted alike.
double closeEnded(const std::vector<PreparedSample>& v, double d, FlattenScratch& s, Sweep& sweep) {
  size_t keep = 0;
  double hardAtD = 1.0;
  for (size_t i = 0; i < s.active.size(); ++i) {
    const size_t idx = s.active[i];
    const PreparedSample& p = v[idx];
    const bool hard = p.kind == SampleKind::kHard;
    if (p.zBack <= d) {
      if (hard) sweep.T *= 1.0 - p.alpha;
      continue;
    }
    if (hard) hardAtD *= hardTransmissionAt(p.alpha, s.x[i]);
    s.x[keep] = s.x[i];
    s.active[keep++] = idx;
  }
  s.active.resize(keep);
  s.x.resize(keep);
  return hardAtD;
}

/// The steps at one boundary: the points there merged into one, and the opaque
/// volumes starting there (a step just behind the points, the limit alpha -> 1,
/// shared by density 1/(zBack - z)). The emission arrays are set when their flag is.
struct Steps {
  bool havePoint = false;
  bool haveOpaque = false;
  double pointAlpha = 0.0, opaqueWeight = 0.0;
  double pointEmit[4], opaqueEmit[4];
};

/// Starts every sample with z <= d: points and opaque volumes into the steps, others into
/// `active` with their fraction at d.
void startSamples(const std::vector<PreparedSample>& v, double d, FlattenScratch& s, Sweep& sweep, Steps& st) {
  for (; sweep.next < v.size() && v[sweep.next].z <= d; ++sweep.next) {
    const PreparedSample& p = v[sweep.next];
    if (p.kind == SampleKind::kPoint) {
      if (!st.havePoint) {
        st.pointAlpha = p.alpha;
        std::copy(p.emit, p.emit + 4, st.pointEmit);
        st.havePoint = true;
      } else {
        mergeCoincident(st.pointAlpha, st.pointEmit, p.alpha, p.emit);
      }
    } else if (p.kind == SampleKind::kVolume && p.alpha >= 1.0) {
      if (!st.haveOpaque) std::fill(st.opaqueEmit, st.opaqueEmit + 4, 0.0), st.haveOpaque = true;
      const double density = 1.0 / (p.zBack - p.z);
      st.opaqueWeight += density;
      for (int c = 0; c < 4; ++c) st.opaqueEmit[c] += density * p.emit[c];
    } else {
      s.active.push_back(sweep.next);
      s.x.push_back(fraction(p, d));
    }
  }
}

/// Adds the steps' emission seen through T and the open hard factors, and applies their absorption.
void applySteps(const Steps& st, double hardAtD, Sweep& sweep) {
  if (st.havePoint) {
    const double t = sweep.T * hardAtD;
    for (int c = 0; c < 4; ++c) sweep.acc[c] += t * st.pointEmit[c];
    sweep.T *= 1.0 - st.pointAlpha;
  }
  if (st.haveOpaque && st.opaqueWeight > 0.0) {
    const double t = sweep.T * hardAtD / st.opaqueWeight;
    for (int c = 0; c < 4; ++c) sweep.acc[c] += t * st.opaqueEmit[c];
    sweep.T = 0.0;
  }
}

/// Integrates the open samples over [d, d1] and moves T to d1; each open sample's
/// fraction `x` moves from d to d1 (computed once per boundary).
void integrateOpen(const std::vector<PreparedSample>& v, double d1, FlattenScratch& s, Sweep& sweep) {
  double lambda = 0.0;
  const size_t open = s.active.size();
  if (s.dx.size() < open) s.dx.resize(open), s.hardF0.resize(open), s.hardF1.resize(open), s.hardIntegrals.resize(open);
  size_t hardCount = 0;
  for (size_t i = 0; i < open; ++i) {
    const PreparedSample& p = v[s.active[i]];
    const double x0 = s.x[i], x1 = fraction(p, d1);
    s.x[i] = x1;
    s.dx[i] = x1 - x0;
    if (p.kind == SampleKind::kVolume) {
      lambda -= p.u * s.dx[i];
    } else {
      s.hardF0[hardCount] = hardTransmissionAt(p.alpha, x0);
      s.hardF1[hardCount++] = hardTransmissionAt(p.alpha, x1);
    }
  }
  double all = 0.0, expLambda = 0.0;
  integrateInterval(lambda, hardCount, s.hardF0.data(), s.hardF1.data(), all, s.hardIntegrals.data(), s.suffix,
                    expLambda);
  size_t h = 0;
  for (size_t i = 0; i < open; ++i) {
    const PreparedSample& p = v[s.active[i]];
    // dc = colour/alpha * da and da = u * dx * (own factor): weight u/alpha for a volume.
    const double weight = p.kind == SampleKind::kVolume ? p.v * s.dx[i] * all : s.dx[i] * s.hardIntegrals[h++];
    for (int c = 0; c < 4; ++c) sweep.acc[c] += sweep.T * weight * p.emit[c];
  }
  sweep.T *= expLambda;
}

/// The sweep of a subset of points only (no additive sample), in canonical (z) order: at each
/// depth the points there merged, seen through T, then T times their 1 - alpha. The same
/// arithmetic as the general sweep (where every open-hard factor is 1), without its bookkeeping.
SubpixelResult flattenPoints(const std::vector<PreparedSample>& v) {
  SubpixelResult result;
  double T = 1.0;
  for (size_t i = 0; i < v.size();) {
    const double d = v[i].z;
    double alpha = v[i].alpha, emit[4];
    std::copy(v[i].emit, v[i].emit + 4, emit);
    for (++i; i < v.size() && v[i].z <= d; ++i) mergeCoincident(alpha, emit, v[i].alpha, v[i].emit);
    for (int c = 0; c < 4; ++c) result.rgba[c] += T * emit[c];
    T *= 1.0 - alpha;
    if (T == 0.0) break;  // nothing behind can show
  }
  return result;
}

}  // namespace

SubpixelResult flattenSubset(FlattenScratch& s) {
  std::vector<PreparedSample>& v = s.subset;
  if (s.subsetAdditive && formAdditiveGroups(v)) return flattenGrouped(v);
  if (std::all_of(v.begin(), v.end(), [](const PreparedSample& p) { return p.kind == SampleKind::kPoint; }))
    return flattenPoints(v);
  SubpixelResult result;
  collectBounds(v, s.bounds);
  Sweep sweep;
  sweep.acc = result.rgba;
  s.active.clear();
  s.x.clear();
  for (size_t b = 0; b < s.bounds.size(); ++b) {
    const double d = s.bounds[b];
    const double hardAtD = closeEnded(v, d, s, sweep);
    Steps st;
    startSamples(v, d, s, sweep, st);
    applySteps(st, hardAtD, sweep);
    if (sweep.T == 0.0) break;  // nothing behind can show
    if (b + 1 == s.bounds.size() || s.active.empty()) continue;
    integrateOpen(v, s.bounds[b + 1], s, sweep);
  }
  return result;
}

}  // namespace deepref::deep::detail
