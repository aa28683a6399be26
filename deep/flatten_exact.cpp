// The depth sweep of the exact flattener: integrates, for the samples covering
// one subpixel, C = sum_j integral dc_j(z) prod_{k != j} (1 - a_k(z)) (and A
// likewise) piece by piece between consecutive sample boundaries. See
// docs/flattening.md for the derivation of every formula used here.
#include <algorithm>
#include <cmath>
#include <cstring>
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
  if (__builtin_expect(lambda == 0.0, 0)) return m;
  if (__builtin_expect(std::fabs(lambda) < kSeriesBelow, 1)) {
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

/// Two lanes of four (r, g, b and the alpha added): loads and stores of 16 bytes only, so that
/// a value written as a pair is read back as one (no store-forwarding stall), and the lane-wise
/// products and sums are the very scalar operations, in the same order, bit for bit.
inline Pair loadPair(const double* p) {
  Pair v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline Pair splat(double x) { return Pair{x, x}; }

/// The state of the sweep between boundaries. T: product of the final factors
/// (1 - alpha) of points passed and hard samples closed, and of every volume's
/// factor up to the current depth. The open samples, in two lists in subset order, in
/// FlattenScratch's arrays (sized once per subset). Open hard samples' factors are linear in
/// depth and kept apart from T. The sums of the open volumes' densities and rates are formed
/// again (from 0, in list order: the same bits) only after the open volumes changed.
struct Sweep {
  double T = 1.0;
  Pair accRg = {0.0, 0.0}, accBa = {0.0, 0.0};  ///< the result so far
  size_t next = 0;  ///< first sample of the subset not yet started
  double nextZ = 0.0;  ///< its z (while next < n)
  size_t volumes = 0, hards = 0;
  double nextBack = std::numeric_limits<double>::infinity();  ///< the nearest zBack of the open samples (+inf when none is open)
  bool volumesChanged = false;
  double density = 0.0;                          ///< sum of the open volumes' densities
  Pair rateRg = {0.0, 0.0}, rateBa = {0.0, 0.0};  ///< sum of their rates
  OpenVolume* vol = nullptr;
  OpenHard* hard = nullptr;
};

/// Sizes the scratch arrays for a subset of n samples and points the sweep at them.
void openSweep(FlattenScratch& s, size_t n, Sweep& sweep) {
  if (s.openVolumes.size() < n) {
    s.openVolumes.resize(n);
    s.openHards.resize(n);
    for (std::vector<double>* a : {&s.hardDx, &s.hardF0, &s.hardF1, &s.hardIntegrals}) a->resize(n);
  }
  sweep.vol = s.openVolumes.data();
  sweep.hard = s.openHards.data();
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
    if (sweep.vol[i].back <= d) continue;
    nextBack = std::min(nextBack, sweep.vol[i].back);
    if (keep != i) sweep.vol[keep] = sweep.vol[i];
    ++keep;
  }
  sweep.volumesChanged |= keep != sweep.volumes;
  sweep.volumes = keep;
  keep = 0;
  for (size_t i = 0; i < sweep.hards; ++i) {
    const PreparedSample& p = *sweep.hard[i].p;
    if (p.zBack <= d) {
      sweep.T *= 1.0 - p.alpha;
      continue;
    }
    nextBack = std::min(nextBack, p.zBack);
    sweep.hard[keep++] = sweep.hard[i];
  }
  sweep.hards = keep;
  sweep.nextBack = nextBack;
}

/// The product of the first `count` open hard samples' factors at the sweep's depth.
double openHardFactors(const Sweep& sweep, size_t count) {
  double hardAtD = 1.0;
  for (size_t i = 0; i < count; ++i) hardAtD *= sweep.hard[i].f;
  return hardAtD;
}

/// The steps at one boundary: the points there merged into one, and the opaque
/// volumes starting there (a step just behind the points, the limit alpha -> 1,
/// shared by density 1/(zBack - z)). A single point is used as it is; pointAlpha and
/// pointEmit hold the merge once a second one comes. opaqueEmit is set when haveOpaque is.
struct Steps {
  const PreparedSample* point = nullptr;
  bool morePoints = false;  ///< other points at the boundary, to merge into `point`
  bool merged = false;
  bool haveOpaque = false;
  double pointAlpha = 0.0, opaqueWeight = 0.0;
  double pointEmit[4], opaqueEmit[4];
};

/// Merges every point of v[begin, end) but the steps' first into it (OpenEXR's rule, in canonical
/// order). Out of line and rare (coincident points): the sweep keeps its registers.
__attribute__((noinline)) void mergeMorePoints(const PreparedSample* const* v, size_t begin, size_t end, Steps& st) {
  st.pointAlpha = st.point->alpha;
  std::copy(st.point->emit, st.point->emit + 4, st.pointEmit);
  st.merged = true;
  for (size_t i = begin; i < end; ++i) {
    const PreparedSample& p = *v[i];
    if (p.kind == SampleKind::kPoint && &p != st.point) mergeCoincident(st.pointAlpha, st.pointEmit, p.alpha, p.emit);
  }
}

/// Adds an opaque volume starting at the boundary to the steps.
void addOpaque(const PreparedSample& p, Steps& st) {
  if (!st.haveOpaque) std::fill(st.opaqueEmit, st.opaqueEmit + 4, 0.0), st.haveOpaque = true;
  const double density = 1.0 / (p.zBack - p.z);
  st.opaqueWeight += density;
  for (int c = 0; c < 4; ++c) st.opaqueEmit[c] += density * p.emit[c];
}

/// Opens a volume (section 3): its density and rates per unit depth.
void openVolume(const PreparedSample& p, Sweep& sweep) {
  OpenVolume& o = sweep.vol[sweep.volumes++];
  o.back = p.zBack;
  o.density = p.u * p.invLength;
  const Pair rate = splat(p.v * p.invLength);
  o.rateRg = rate * loadPair(p.emit);
  o.rateBa = rate * loadPair(p.emit + 2);
  sweep.volumesChanged = true;
  sweep.nextBack = std::min(sweep.nextBack, p.zBack);
}

/// Starts every sample with z <= d: points and opaque volumes into the steps, others into
/// the open lists (a hard sample with its fraction and factor at d), nextBack updated.
void startSamples(const PreparedSample* const* v, size_t n, double d, Sweep& sweep, Steps& st) {
  const size_t begin = sweep.next;
  for (; sweep.next < n && v[sweep.next]->z <= d; ++sweep.next) {
    const PreparedSample& p = *v[sweep.next];
    if (p.kind == SampleKind::kPoint) {
      st.morePoints |= st.point != nullptr;  // merged below, out of line: no call in this loop
      if (st.point == nullptr) st.point = &p;
    } else if (__builtin_expect(p.kind == SampleKind::kVolume && p.alpha >= 1.0, 0)) {
      addOpaque(p, st);
    } else if (p.kind == SampleKind::kVolume) {
      openVolume(p, sweep);
    } else {
      OpenHard& o = sweep.hard[sweep.hards++];
      o.p = &p;
      o.x = sweepFraction(p, d);
      o.f = hardTransmissionAt(p.alpha, o.x);
      sweep.nextBack = std::min(sweep.nextBack, p.zBack);
    }
  }
  if (sweep.next < n) sweep.nextZ = v[sweep.next]->z;
  if (__builtin_expect(st.morePoints, 0)) mergeMorePoints(v, begin, sweep.next, st);
}

/// Adds the steps' emission seen through T and the open hard factors, and applies their absorption.
void applySteps(const Steps& st, double hardAtD, Sweep& sweep) {
  if (st.point != nullptr) {
    const Pair t = splat(sweep.T * hardAtD);
    const double* emit = st.merged ? st.pointEmit : st.point->emit;
    sweep.accRg += t * loadPair(emit);
    sweep.accBa += t * loadPair(emit + 2);
    sweep.T *= 1.0 - (st.merged ? st.pointAlpha : st.point->alpha);
  }
  if (__builtin_expect(st.haveOpaque, 0) && st.opaqueWeight > 0.0) {
    const Pair t = splat(sweep.T * hardAtD / st.opaqueWeight);
    sweep.accRg += t * loadPair(st.opaqueEmit);
    sweep.accBa += t * loadPair(st.opaqueEmit + 2);
    sweep.T = 0.0;
  }
}

/// The sums of the open volumes' densities and rates, from 0 in list order.
void sumVolumes(Sweep& sweep) {
  double density = 0.0;
  Pair rg = {0.0, 0.0}, ba = {0.0, 0.0};
  for (size_t i = 0; i < sweep.volumes; ++i) {
    density += sweep.vol[i].density;
    rg += sweep.vol[i].rateRg;
    ba += sweep.vol[i].rateBa;
  }
  sweep.density = density;
  sweep.rateRg = rg;
  sweep.rateBa = ba;
  sweep.volumesChanged = false;
}

/// Two or more open hard samples over [d0, d1] (Gauss-Legendre): their emission weights added
/// to (addRg, addBa), which hold the volumes' already; returns the integral of every factor.
double integrateHards(double d1, double lambda, double h, FlattenScratch& s, Sweep& sweep, Pair& addRg, Pair& addBa) {
  double *hardDx = s.hardDx.data(), *f0 = s.hardF0.data(), *f1 = s.hardF1.data(), *without = s.hardIntegrals.data();
  for (size_t i = 0; i < sweep.hards; ++i) {
    OpenHard& o = sweep.hard[i];
    const double x1 = openFraction(*o.p, d1);
    hardDx[i] = x1 - o.x;
    f0[i] = o.f;
    f1[i] = hardTransmissionAt(o.p->alpha, x1);
    o.x = x1;
    o.f = f1[i];
  }
  double all = 0.0;
  integrateHardFactors(lambda, sweep.hards, f0, f1, all, without, s.suffix);
  const Pair volumeWeight = splat(h * all);
  addRg = volumeWeight * sweep.rateRg;
  addBa = volumeWeight * sweep.rateBa;
  for (size_t i = 0; i < sweep.hards; ++i) {
    const Pair weight = splat(hardDx[i] * without[i]);
    addRg += weight * loadPair(sweep.hard[i].p->emit);
    addBa += weight * loadPair(sweep.hard[i].p->emit + 2);
  }
  return all;
}

/// Integrates the open samples over [d0, d1] and moves T to d1. The open volumes' depth
/// fractions all grow by (d1 - d0) times their 1/(zBack - z): lambda = -(d1 - d0) times the sum of
/// their densities; an open hard sample's fraction moves from d0 to d1. With no open hard
/// sample the integral is m0, with one f0 m0 + (f1 - f0) m1 (section 3), else Gauss-Legendre.
/// dc = colour/alpha * da and da = u * dx * (own factor): a volume emits colour u/alpha per unit
/// of its fraction, times the integral of every factor (its own included).
void integrateOpen(double d0, double d1, FlattenScratch& s, Sweep& sweep) {
  const double h = d1 - d0;
  if (sweep.volumesChanged) sumVolumes(sweep);
  const double lambda = -h * sweep.density;
  const IntervalMoments m = intervalMoments(lambda);
  Pair addRg, addBa;
  if (sweep.hards == 0) {
    const Pair volumeWeight = splat(h * m.m0);
    addRg = volumeWeight * sweep.rateRg;
    addBa = volumeWeight * sweep.rateBa;
  } else if (__builtin_expect(sweep.hards == 1, 1)) {  // one linear factor: m1 = integral of t e^(lambda t)
    OpenHard& o = sweep.hard[0];
    const double x1 = openFraction(*o.p, d1), dx = x1 - o.x;
    const double f0 = o.f, f1 = hardTransmissionAt(o.p->alpha, x1);
    o.x = x1;
    o.f = f1;
    const Pair volumeWeight = splat(h * (f0 * m.m0 + (f1 - f0) * m.m1)), weight = splat(dx * m.m0);
    addRg = volumeWeight * sweep.rateRg + weight * loadPair(o.p->emit);
    addBa = volumeWeight * sweep.rateBa + weight * loadPair(o.p->emit + 2);
  } else {
    integrateHards(d1, lambda, h, s, sweep, addRg, addBa);
  }
  const Pair t = splat(sweep.T);
  sweep.accRg += t * addRg;
  sweep.accBa += t * addBa;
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

SubpixelResult flattenSubset(FlattenScratch& s, size_t count) {
  std::vector<const PreparedSample*>& refs = s.refs;
  if (s.subsetAdditive) {  // the additive grouping edits its samples: a copy of the subset's
    std::vector<PreparedSample>& subset = s.subset;
    subset.clear();
    for (size_t i = 0; i < count; ++i) subset.push_back(*refs[i]);
    if (formAdditiveGroups(subset)) return flattenGrouped(subset);
    refs.clear();
    for (const PreparedSample& p : subset) refs.push_back(&p);
    count = refs.size();
  }
  const PreparedSample* const* v = refs.data();
  const size_t n = count;
  if (s.subsetPointsOnly) return flattenPoints(v, n);  // the additive grouping keeps every kind
  Sweep sweep;
  openSweep(s, n, sweep);
  // The boundaries in depth order, each once: the next is the nearer of the next sample's z
  // (the subset is in canonical, z-first order) and the nearest zBack of the open samples.
  // At each boundary only the work it needs: closing when some open sample ends there, starting
  // when some sample starts there, the steps when a point or opaque volume is among those.
  double d = v[0]->z;
  sweep.nextZ = d;
  for (;;) {
    if (d >= sweep.nextBack) closeEnded(d, sweep);
    if (sweep.next < n && sweep.nextZ <= d) {
      const size_t hardsAtD = sweep.hards;  // the steps are seen through those open before d only
      Steps st;
      startSamples(v, n, d, sweep, st);
      if (st.point != nullptr || st.haveOpaque) applySteps(st, openHardFactors(sweep, hardsAtD), sweep);
    }
    if (__builtin_expect(sweep.T == 0.0, 0)) break;  // nothing behind can show
    const bool open = sweep.volumes + sweep.hards > 0;
    if (sweep.next == n && !open) break;
    const double d1 = sweep.next < n ? std::min(sweep.nextZ, sweep.nextBack) : sweep.nextBack;
    if (open) integrateOpen(d, d1, s, sweep);
    d = d1;
  }
  SubpixelResult result;
  std::memcpy(result.rgba, &sweep.accRg, sizeof sweep.accRg);
  std::memcpy(result.rgba + 2, &sweep.accBa, sizeof sweep.accBa);
  return result;
}

}  // namespace deepref::deep::detail
