// The depth sweep of the exact flattener: integrates, for the samples covering
// one subpixel, C = sum_j integral dc_j(z) prod_{k != j} (1 - a_k(z)) (and A
// likewise) piece by piece between consecutive sample boundaries. See
// docs/flattening.md for the derivation of every formula used here.
#include <algorithm>
#include <cmath>

#include "deep/flatten_detail.h"

namespace deepref::deep::detail {
namespace {

/// Position x in [0,1] of depth d inside a volume or hard sample p: exactly 0 at and before z,
/// exactly 1 at and behind zBack, (d - z) / (zBack - z) between (a multiplication by invLength).
double sweepFraction(const PreparedSample& p, double d) {
  if (d >= p.zBack) return 1.0;
  return d <= p.z ? 0.0 : std::min(1.0, (d - p.z) * p.invLength);
}


/// Taylor coefficients, lambda^n for n = 0 .. kMomentTerms - 1, of m0 = sum lambda^n / (n + 1)! and
/// m1 = sum lambda^n / (n! (n + 2)), as pairs (lane 0: m0, lane 1: m1).
constexpr int kMomentTerms = 12;  // |lambda| < 1/8: the first term left out is below 3e-21 of the sum
constexpr double kSeriesBelow = 0.125;
using Pair = double __attribute__((vector_size(16)));
struct MomentCoefficients {
  Pair c[kMomentTerms];
  constexpr MomentCoefficients() : c() {
    double factorial = 1.0;  // n!
    for (int n = 0; n < kMomentTerms; ++n) {
      if (n > 0) factorial *= n;
      c[n] = Pair{1.0 / (factorial * (n + 1)), 1.0 / (factorial * (n + 2))};
    }
  }
};
constexpr MomentCoefficients kMoments;

/// The closed forms of one sweep interval for t in [0,1]: m0 = integral of e^(lambda t),
/// m1 = integral of t e^(lambda t), and e^lambda (docs/flattening.md, section 3).
struct IntervalMoments {
  double m0 = 1.0, m1 = 0.5, exp = 1.0;
};

inline IntervalMoments intervalMoments(double lambda) {
  IntervalMoments m;
  if (std::fabs(lambda) < kSeriesBelow) {
    // Both series at once, by Estrin's scheme (short dependency chains): no cancellation.
    const Pair l = {lambda, lambda}, l2 = l * l, l4 = l2 * l2, l8 = l4 * l4;
    const Pair* c = kMoments.c;
    const Pair p01 = c[0] + c[1] * l, p23 = c[2] + c[3] * l, p45 = c[4] + c[5] * l, p67 = c[6] + c[7] * l;
    const Pair p89 = c[8] + c[9] * l, p1011 = c[10] + c[11] * l;
    const Pair sum = (p01 + p23 * l2) + (p45 + p67 * l2) * l4 + (p89 + p1011 * l2) * l8;
    m.m0 = sum[0];
    m.m1 = sum[1];
    m.exp = 1.0 + lambda * m.m0;  // e^lambda = 1 + lambda m0: no exp() call
    return m;
  }
  m.exp = std::exp(lambda);
  // |lambda| >= 1/8: e^lambda - 1 and e^lambda (lambda - 1) + 1 lose at most 9 bits to cancellation.
  const double inverse = 1.0 / lambda;
  m.m0 = (m.exp - 1.0) * inverse;
  m.m1 = (m.exp * (lambda - 1.0) + 1.0) * inverse * inverse;
  return m;
}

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
  // v is in canonical order, so the fronts come sorted; the (few) backs of ranges are sorted
  // by insertion on the side, then both lists are merged, each value once.
  constexpr size_t kSmall = 64;
  double backs[kSmall];
  size_t backCount = 0;
  bounds.clear();
  for (const PreparedSample& p : v) {
    if (p.kind == SampleKind::kPoint) continue;
    if (backCount == kSmall) {  // many ranges: sort them all
      for (const PreparedSample& q : v) bounds.push_back(q.z), bounds.push_back(q.zBack);
      std::sort(bounds.begin(), bounds.end());
      bounds.erase(std::unique(bounds.begin(), bounds.end()), bounds.end());
      return;
    }
    size_t k = backCount++;
    for (; k > 0 && backs[k - 1] > p.zBack; --k) backs[k] = backs[k - 1];
    backs[k] = p.zBack;
  }
  bounds.resize(v.size() + backCount);
  double* out = bounds.data();
  size_t n = 0, i = 0, j = 0;
  while (i < v.size() || j < backCount) {
    const bool front = j == backCount || (i < v.size() && v[i].z <= backs[j]);
    const double d = front ? v[i++].z : backs[j++];
    if (n == 0 || out[n - 1] != d) out[n++] = d;
  }
  bounds.resize(n);
}

/// The state of the sweep between boundaries. T: product of the final factors
/// (1 - alpha) of points passed and hard samples closed, and of every volume's
/// factor up to the current depth. Open hard samples' factors are linear in
/// depth and kept apart (FlattenScratch::active).
struct Sweep {
  double T = 1.0;
  size_t next = 0;  ///< first sample of the subset not yet started
  double acc[4] = {0.0, 0.0, 0.0, 0.0};  ///< the result so far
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
      s.x.push_back(sweepFraction(p, d));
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
    const double x0 = s.x[i], x1 = sweepFraction(p, d1);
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
  double add[4] = {0.0, 0.0, 0.0, 0.0};  // in registers: nothing below writes memory
  for (size_t i = 0; i < open; ++i) {
    const PreparedSample& p = v[s.active[i]];
    // dc = colour/alpha * da and da = u * dx * (own factor): weight u/alpha for a volume.
    const double weight = p.kind == SampleKind::kVolume ? p.v * s.dx[i] * all : s.dx[i] * s.hardIntegrals[h++];
    for (int c = 0; c < 4; ++c) add[c] += weight * p.emit[c];
  }
  for (int c = 0; c < 4; ++c) sweep.acc[c] += sweep.T * add[c];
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
  std::copy(sweep.acc, sweep.acc + 4, result.rgba);
  return result;
}

}  // namespace deepref::deep::detail
