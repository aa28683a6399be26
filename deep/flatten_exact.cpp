// The depth sweep of the exact flattener: integrates, for the samples covering
// one subpixel, C = sum_j integral dc_j(z) prod_{k != j} (1 - a_k(z)) (and A
// likewise) piece by piece between consecutive sample boundaries. See
// docs/flattening.md for the derivation of every formula used here.
#include <algorithm>
#include <cmath>
#include <limits>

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
constexpr int kMomentTerms = 20;  // |lambda| < 1: the first term left out is below 1e-19 of the sum
constexpr double kSeriesBelow = 1.0;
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
  // No volume open (hard samples only): the series' value at 0 exactly (1, 1/2, 1), without it.
  if (lambda == 0.0) return m;
  if (std::fabs(lambda) < kSeriesBelow) {
    // Both series at once, by Estrin's scheme (short dependency chains): no cancellation.
    const Pair l = {lambda, lambda}, l2 = l * l, l4 = l2 * l2, l8 = l4 * l4, l16 = l8 * l8;
    const Pair* c = kMoments.c;
    Pair p[kMomentTerms / 2];
    for (int k = 0; k < kMomentTerms / 2; ++k) p[k] = c[2 * k] + c[2 * k + 1] * l;
    const Pair q0 = p[0] + p[1] * l2, q1 = p[2] + p[3] * l2, q2 = p[4] + p[5] * l2, q3 = p[6] + p[7] * l2;
    const Pair q4 = p[8] + p[9] * l2;
    const Pair sum = ((q0 + q1 * l4) + (q2 + q3 * l4) * l8) + q4 * l16;
    m.m0 = sum[0];
    m.m1 = sum[1];
    m.exp = 1.0 + lambda * m.m0;  // e^lambda = 1 + lambda m0: no exp() call
    return m;
  }
  m.exp = std::exp(lambda);
  // |lambda| >= 1: e^lambda - 1 and e^lambda (lambda - 1) + 1 lose at most 3 bits to cancellation.
  const double inverse = 1.0 / lambda;
  m.m0 = (m.exp - 1.0) * inverse;
  m.m1 = (m.exp * (lambda - 1.0) + 1.0) * inverse * inverse;
  return m;
}

/// For t in [0,1] over one depth interval with two or more open hard samples: `all` = integral
/// of e^(lambda t) prod_k g_k(t), and without[j] = the same without g_j, where
/// g_k(t) = f0[k] + (f1[k] - f0[k]) t are the open hard samples' factors: 8-node Gauss-Legendre
/// on pieces short enough for about 1e-13 (exact when lambda == 0 and degree <= 15). With none
/// or one hard factor the sweep uses the closed forms of intervalMoments() instead.
void integrateHardFactors(double lambda, size_t hardCount, const double* f0, const double* f1, double& all,
                          double* without, std::vector<double>& suffix) {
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

/// The state of the sweep between boundaries. T: product of the final factors
/// (1 - alpha) of points passed and hard samples closed, and of every volume's
/// factor up to the current depth. The open samples, in two lists in subset order, in
/// FlattenScratch's arrays (sized once per subset): each open volume's zBack, optical depth and
/// emission per unit depth (openVolume), each open hard sample and its depth fraction at the
/// sweep's depth. Open hard samples' factors are linear in depth and kept apart from T.
struct Sweep {
  double T = 1.0;
  size_t next = 0;  ///< first sample of the subset not yet started
  size_t volumes = 0, hards = 0;
  double nextBack = std::numeric_limits<double>::infinity();  ///< the nearest zBack of the open samples (+inf when none is open)
  double *volBack = nullptr, *volDensity = nullptr, *volRate = nullptr;
  const PreparedSample** hard = nullptr;
  double* hardX = nullptr;
  double acc[4] = {0.0, 0.0, 0.0, 0.0};  ///< the result so far
};

/// Sizes the scratch arrays for a subset of n samples and points the sweep at them.
void openSweep(FlattenScratch& s, size_t n, Sweep& sweep) {
  if (s.hard.size() < n) {
    s.hard.resize(n);
    s.volRate.resize(4 * n);
    for (std::vector<double>* a : {&s.hardX, &s.hardDx, &s.volBack, &s.volDensity, &s.hardF0, &s.hardF1, &s.hardIntegrals})
      a->resize(n);
  }
  sweep.volBack = s.volBack.data();
  sweep.volDensity = s.volDensity.data();
  sweep.volRate = s.volRate.data();
  sweep.hard = s.hard.data();
  sweep.hardX = s.hardX.data();
}

/// Position x in [0,1] of depth d > z inside an open hard sample p: exactly 1 at and behind
/// zBack (sweepFraction without the test for d <= z).
inline double openFraction(const PreparedSample& p, double d) {
  return d >= p.zBack ? 1.0 : std::min(1.0, (d - p.z) * p.invLength);
}

/// Drops the open samples that end at or before d (a hard one's whole factor moves into T) and
/// sets nextBack to the nearest zBack of those remaining. Called only when d >= nextBack.
void closeEnded(double d, Sweep& sweep) {
  size_t keep = 0;
  double nextBack = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < sweep.volumes; ++i) {
    if (sweep.volBack[i] <= d) continue;
    nextBack = std::min(nextBack, sweep.volBack[i]);
    if (keep != i) {
      sweep.volBack[keep] = sweep.volBack[i];
      sweep.volDensity[keep] = sweep.volDensity[i];
      for (int c = 0; c < 4; ++c) sweep.volRate[4 * keep + c] = sweep.volRate[4 * i + c];  // inline, no memmove call
    }
    ++keep;
  }
  sweep.volumes = keep;
  keep = 0;
  for (size_t i = 0; i < sweep.hards; ++i) {
    const PreparedSample& p = *sweep.hard[i];
    if (p.zBack <= d) {
      sweep.T *= 1.0 - p.alpha;
      continue;
    }
    nextBack = std::min(nextBack, p.zBack);
    sweep.hard[keep] = sweep.hard[i];
    sweep.hardX[keep++] = sweep.hardX[i];
  }
  sweep.hards = keep;
  sweep.nextBack = nextBack;
}

/// The product of the first `count` open hard samples' factors at the sweep's depth (their fractions).
double openHardFactors(const Sweep& sweep, size_t count) {
  double hardAtD = 1.0;
  for (size_t i = 0; i < count; ++i) hardAtD *= hardTransmissionAt(sweep.hard[i]->alpha, sweep.hardX[i]);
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

/// Opens a volume: between two boundaries its depth fraction grows linearly, by (d1 - d0) / (zBack - z),
/// so its optical depth and emission per unit depth are constants of the sweep (section 3).
void openVolume(const PreparedSample& p, Sweep& sweep) {
  const size_t i = sweep.volumes++;
  sweep.volBack[i] = p.zBack;
  sweep.volDensity[i] = p.u * p.invLength;
  const double rate = p.v * p.invLength;
  for (int c = 0; c < 4; ++c) sweep.volRate[4 * i + c] = rate * p.emit[c];
}

/// Starts every sample with z <= d: points and opaque volumes into the steps, others into
/// the open lists (a hard sample with its fraction at d), nextBack updated.
void startSamples(const PreparedSample* const* v, size_t n, double d, Sweep& sweep, Steps& st) {
  for (; sweep.next < n && v[sweep.next]->z <= d; ++sweep.next) {
    const PreparedSample& p = *v[sweep.next];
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
    } else if (p.kind == SampleKind::kVolume) {
      openVolume(p, sweep);
      sweep.nextBack = std::min(sweep.nextBack, p.zBack);
    } else {
      sweep.hard[sweep.hards] = &p;
      sweep.hardX[sweep.hards++] = sweepFraction(p, d);
      sweep.nextBack = std::min(sweep.nextBack, p.zBack);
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

/// Integrates the open samples over [d0, d1] and moves T to d1. The open volumes' depth
/// fractions all grow by (d1 - d0) times their 1/(zBack - z): lambda = -(d1 - d0) times the sum of
/// their densities; an open hard sample's fraction moves from d0 to d1 (computed once per
/// boundary). With no open hard sample the integral is m0, with one f0 m0 + (f1 - f0) m1
/// (section 3), else Gauss-Legendre.
void integrateOpen(double d0, double d1, FlattenScratch& s, Sweep& sweep) {
  const double h = d1 - d0;
  double density = 0.0;
  double rate[4] = {0.0, 0.0, 0.0, 0.0};
  for (size_t i = 0; i < sweep.volumes; ++i) {
    density += sweep.volDensity[i];
    for (int c = 0; c < 4; ++c) rate[c] += sweep.volRate[4 * i + c];
  }
  const double lambda = -h * density;
  double *hardDx = s.hardDx.data(), *f0 = s.hardF0.data(), *f1 = s.hardF1.data(), *without = s.hardIntegrals.data();
  for (size_t i = 0; i < sweep.hards; ++i) {
    const PreparedSample& p = *sweep.hard[i];
    const double x0 = sweep.hardX[i], x1 = openFraction(p, d1);
    hardDx[i] = x1 - x0;
    sweep.hardX[i] = x1;
    f0[i] = hardTransmissionAt(p.alpha, x0);
    f1[i] = hardTransmissionAt(p.alpha, x1);
  }
  const IntervalMoments m = intervalMoments(lambda);
  double all = m.m0;
  if (sweep.hards == 1) {  // one linear factor: m1 = integral of t e^(lambda t)
    all = f0[0] * m.m0 + (f1[0] - f0[0]) * m.m1;
    without[0] = m.m0;
  } else if (sweep.hards > 1) {
    integrateHardFactors(lambda, sweep.hards, f0, f1, all, without, s.suffix);
  }
  // dc = colour/alpha * da and da = u * dx * (own factor): a volume emits colour u/alpha per unit of
  // its fraction, times the integral of every factor (its own included).
  const double volumeWeight = h * all;
  double add[4];
  for (int c = 0; c < 4; ++c) add[c] = volumeWeight * rate[c];
  for (size_t i = 0; i < sweep.hards; ++i) {
    const double weight = hardDx[i] * without[i];
    for (int c = 0; c < 4; ++c) add[c] += weight * sweep.hard[i]->emit[c];
  }
  for (int c = 0; c < 4; ++c) sweep.acc[c] += sweep.T * add[c];
  sweep.T *= m.exp;
}

/// The sweep of a subset of points only (no additive sample), in canonical (z) order: at each
/// depth the points there merged, seen through T, then T times their 1 - alpha. The same
/// arithmetic as the general sweep (where every open-hard factor is 1), without its bookkeeping.
SubpixelResult flattenPoints(const PreparedSample* const* v, size_t n) {
  SubpixelResult result;
  double T = 1.0;
  for (size_t i = 0; i < n;) {
    const double d = v[i]->z;
    double alpha = v[i]->alpha, emit[4];
    std::copy(v[i]->emit, v[i]->emit + 4, emit);
    for (++i; i < n && v[i]->z <= d; ++i) mergeCoincident(alpha, emit, v[i]->alpha, v[i]->emit);
    for (int c = 0; c < 4; ++c) result.rgba[c] += T * emit[c];
    T *= 1.0 - alpha;
    if (T == 0.0) break;  // nothing behind can show
  }
  return result;
}

}  // namespace

SubpixelResult flattenSubset(FlattenScratch& s) {
  std::vector<const PreparedSample*>& refs = s.refs;
  if (s.subsetAdditive) {  // the additive grouping edits its samples: a copy of the subset's
    std::vector<PreparedSample>& subset = s.subset;
    subset.clear();
    for (const PreparedSample* p : refs) subset.push_back(*p);
    if (formAdditiveGroups(subset)) return flattenGrouped(subset);
    refs.clear();
    for (const PreparedSample& p : subset) refs.push_back(&p);
  }
  const PreparedSample* const* v = refs.data();
  const size_t n = refs.size();
  if (s.subsetPointsOnly) return flattenPoints(v, n);  // the additive grouping keeps every kind
  SubpixelResult result;
  Sweep sweep;
  openSweep(s, n, sweep);
  // The boundaries in depth order, each once: the next is the nearer of the next sample's z
  // (the subset is in canonical, z-first order) and the nearest zBack of the open samples.
  // At each boundary only the work it needs: closing when some open sample ends there, starting
  // when some sample starts there, the steps when a point or opaque volume is among those.
  double d = v[0]->z;
  for (;;) {
    if (d >= sweep.nextBack) closeEnded(d, sweep);
    if (sweep.next < n && v[sweep.next]->z <= d) {
      const size_t hardsAtD = sweep.hards;  // the steps are seen through those open before d only
      Steps st;
      startSamples(v, n, d, sweep, st);
      if (st.havePoint || st.haveOpaque) applySteps(st, openHardFactors(sweep, hardsAtD), sweep);
    }
    if (sweep.T == 0.0) break;  // nothing behind can show
    const bool open = sweep.volumes + sweep.hards > 0;
    if (sweep.next == n && !open) break;
    const double d1 = sweep.next < n ? std::min(v[sweep.next]->z, sweep.nextBack) : sweep.nextBack;
    if (open) integrateOpen(d, d1, s, sweep);
    d = d1;
  }
  std::copy(sweep.acc, sweep.acc + 4, result.rgba);
  return result;
}

}  // namespace deepref::deep::detail
