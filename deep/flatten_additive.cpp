// Additive groups in the exact flattener (docs/deep-format.md sections 4 and 5,
// docs/flattening.md "Additive groups"). In one subpixel, each group of
// additive samples is one independent unit: its members stand side by side in
// disjoint fractions w_i of the subpixel, so what the group lets through at a
// depth is 1 - sum_i w_i a_i(depth) (a_i: member i's cumulative alpha inside
// its fraction), and member i emits its stored (w-scaled) colour seen through
// every other unit. Coincident points are merged by OpenEXR's rule fraction by
// fraction. Everything is evaluated at absolute depths (no running product),
// with Gauss-Legendre quadrature over the ranges between sample boundaries.
#include <algorithm>
#include <cmath>

#include "deep/flatten_detail.h"

namespace deepref::deep::detail {
namespace {

bool coincidentAdditive(const PreparedSample& a, const PreparedSample& b) {
  return b.additive && b.z == a.z && b.zBack == a.zBack && b.kind == a.kind && b.matte == a.matte;
}

/// The units of one subpixel: every non-additive sample alone, then one per group.
struct GroupedSweep {
  const std::vector<PreparedSample>& v;
  std::vector<SampleShape> shape;  ///< per sample; a group member's is its fraction's shape
  std::vector<size_t> unitOf;      ///< per sample
  size_t independent = 0;          ///< units 0..independent-1 are single samples
  std::vector<size_t> sampleOf;    ///< per independent unit
  std::vector<std::vector<SampleShape>> memberShape;
  std::vector<std::vector<double>> memberWeight;
  std::vector<double> factor, prefix, suffix;  ///< per unit, at one depth
  double acc[4] = {0.0, 0.0, 0.0, 0.0};

  explicit GroupedSweep(const std::vector<PreparedSample>& samples);
  size_t units() const { return factor.size(); }
  /// factor[u] for every unit at `depth`, and the prefix/suffix products for without().
  void fill(double depth, PointAtDepth point);
  double without(size_t unit) const { return prefix[unit] * suffix[unit + 1]; }
  double all() const { return prefix[units()]; }
  /// The points (and opaque volumes) at d; false when nothing behind d can show.
  bool step(double d);
  void integrate(double d, double d1);
};

GroupedSweep::GroupedSweep(const std::vector<PreparedSample>& samples) : v(samples) {
  int groups = 0;
  for (const PreparedSample& p : v) {
    if (p.group < 0) sampleOf.push_back(&p - v.data());
    groups = std::max(groups, p.group + 1);
  }
  independent = sampleOf.size();
  memberShape.resize(groups);
  memberWeight.resize(groups);
  size_t next = 0;
  for (const PreparedSample& p : v) {
    SampleShape s{p.kind, p.z, p.zBack, p.alpha};
    if (p.group < 0) {
      unitOf.push_back(next++);
    } else {
      s.alpha = additiveFractionAlpha(p.alpha, p.weight);
      // An opaque volume in its fraction: all of it at the front, a point there.
      if (s.kind == SampleKind::kVolume && s.alpha >= 1.0) s = {SampleKind::kPoint, p.z, p.z, 1.0};
      unitOf.push_back(independent + p.group);
      memberShape[p.group].push_back(s);
      memberWeight[p.group].push_back(p.weight);
    }
    shape.push_back(s);
  }
  factor.resize(independent + groups);
  prefix.resize(units() + 1);
  suffix.resize(units() + 1);
}

void GroupedSweep::fill(double depth, PointAtDepth point) {
  for (size_t u = 0; u < independent; ++u) factor[u] = transmissionInFront(shape[sampleOf[u]], depth, point);
  for (size_t g = 0; g < memberShape.size(); ++g)
    factor[independent + g] = additiveGroupTransmission(memberShape[g].data(), memberWeight[g].data(),
                                                        memberShape[g].size(), depth, point);
  prefix[0] = 1.0;
  for (size_t u = 0; u < units(); ++u) prefix[u + 1] = prefix[u] * factor[u];
  suffix[units()] = 1.0;
  for (size_t u = units(); u-- > 0;) suffix[u] = suffix[u + 1] * factor[u];
}

/// One way a group's fraction can hold a point at the step's depth (or none).
struct Option {
  double weight = 0.0, alpha = 0.0;
  double emit[4] = {0.0, 0.0, 0.0, 0.0};
  bool none = false;
};

/// Sums over every combination of one option per group: the chosen points merged
/// with the independent ones (OpenEXR's rule, in that order), seen through `through`.
void addCombinations(const std::vector<std::vector<Option>>& options, size_t g, double weight, bool have,
                     double alpha, const double emit[4], double through, double acc[4]) {
  if (g == options.size()) {
    if (have)
      for (int c = 0; c < 4; ++c) acc[c] += through * weight * emit[c];
    return;
  }
  for (const Option& o : options[g]) {
    if (o.weight <= 0.0) continue;
    double a = alpha, e[4] = {emit[0], emit[1], emit[2], emit[3]};
    if (!o.none) {
      if (have) {
        mergeCoincident(a, e, o.alpha, o.emit);
      } else {
        a = o.alpha;
        std::copy(o.emit, o.emit + 4, e);
      }
    }
    addCombinations(options, g + 1, weight * o.weight, have || !o.none, a, e, through, acc);
  }
}

bool GroupedSweep::step(double d) {
  fill(d, PointAtDepth::kBehind);
  bool have = false;
  double alpha = 0.0, emit[4] = {0.0, 0.0, 0.0, 0.0};
  std::vector<std::vector<Option>> options(memberShape.size());
  double opaqueWeight = 0.0, opaqueEmit[4] = {0.0, 0.0, 0.0, 0.0};
  for (size_t i = 0; i < v.size(); ++i) {
    const SampleShape& s = shape[i];
    if (s.z != d) continue;
    const PreparedSample& p = v[i];
    if (s.kind == SampleKind::kVolume && p.group < 0 && s.alpha >= 1.0) {
      const double density = 1.0 / (s.zBack - s.z);
      opaqueWeight += density;
      for (int c = 0; c < 4; ++c) opaqueEmit[c] += density * p.emit[c];
    } else if (s.kind != SampleKind::kPoint) {
      continue;
    } else if (p.group < 0) {
      if (have) {
        mergeCoincident(alpha, emit, s.alpha, p.emit);
      } else {
        alpha = s.alpha;
        std::copy(p.emit, p.emit + 4, emit);
        have = true;
      }
    } else {
      Option o;
      o.weight = p.weight;
      o.alpha = s.alpha;
      for (int c = 0; c < 4; ++c) o.emit[c] = p.weight > 0.0 ? p.emit[c] / p.weight : 0.0;
      options[p.group].push_back(o);
    }
  }
  double through = 1.0;  // every unit without a point here (the independent points' factor is 1 before d)
  for (size_t g = 0, u = independent; g < options.size(); ++g, ++u) {
    if (options[g].empty()) {
      through *= factor[u];
      continue;
    }
    Option none;
    none.none = true;
    none.weight = factor[u];
    for (const Option& o : options[g]) none.weight -= o.weight;
    options[g].push_back(none);
  }
  for (size_t u = 0; u < independent; ++u) through *= factor[u];
  std::vector<std::vector<Option>> used;
  for (auto& o : options)
    if (!o.empty()) used.push_back(std::move(o));
  addCombinations(used, 0, 1.0, have, alpha, emit, through, acc);
  fill(d, PointAtDepth::kInFront);
  if (opaqueWeight > 0.0) {
    for (int c = 0; c < 4; ++c) acc[c] += all() * opaqueEmit[c] / opaqueWeight;
    return false;
  }
  return all() > 0.0;
}

void GroupedSweep::integrate(double d, double d1) {
  std::vector<size_t> open;
  double variation = 0.0;
  size_t linear = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const SampleShape& s = shape[i];
    if (s.kind == SampleKind::kPoint || s.z > d || s.zBack < d1) continue;
    if (s.kind == SampleKind::kVolume && s.alpha >= 1.0) continue;  // only independent ones: a step
    open.push_back(i);
    if (s.kind == SampleKind::kHard) {
      ++linear;
    } else {
      variation += opticalDepth(s.alpha) * (d1 - d) / (s.zBack - s.z);
    }
  }
  if (open.empty()) return;
  const size_t pieces = std::max<size_t>({1, static_cast<size_t>(std::ceil(variation / 2.0)), (linear + 13) / 14});
  const GaussLegendreRule& rule = gaussLegendreRule();
  for (size_t piece = 0; piece < pieces; ++piece) {
    for (int q = 0; q < kGaussLegendrePoints; ++q) {
      const double t = (static_cast<double>(piece) + rule.node[q]) / static_cast<double>(pieces);
      const double z = d + (d1 - d) * t;
      fill(z, PointAtDepth::kInFront);
      const double w = rule.weight[q] / static_cast<double>(pieces) * (d1 - d);
      for (size_t i : open) {
        const double r = w * colourRateAt(shape[i], z) * without(unitOf[i]);
        for (int c = 0; c < 4; ++c) acc[c] += r * v[i].emit[c];
      }
    }
  }
}

}  // namespace

namespace {

/// Coincident additive samples summed into one (alpha clamped to 1, weights added
/// and clamped to 1: together they fill their subpixels at most once).
void sumCoincidentAdditive(std::vector<PreparedSample>& v) {
  size_t out = 0;
  for (size_t i = 0; i < v.size();) {
    PreparedSample cur = v[i];
    size_t j = i + 1;
    if (cur.additive) {
      while (j < v.size() && coincidentAdditive(cur, v[j])) {
        for (int c = 0; c < 3; ++c) cur.emit[c] += v[j].emit[c];
        cur.alpha = std::min(1.0, cur.alpha + v[j].alpha);
        cur.weight += v[j].weight;
        ++j;
      }
      cur.weight = std::min(1.0, cur.weight);
      cur.emit[3] = cur.matte ? 0.0 : cur.alpha;
      cur.updateOpticalDepth();
    }
    v[out++] = cur;
    i = j;
  }
  v.resize(out);
}

/// Sample p with its weight cut to `part` (colour and alpha scaled alike: same fraction values).
PreparedSample weightPart(const PreparedSample& p, double part) {
  PreparedSample q = p;
  const double scale = part / p.weight;
  q.weight = part;
  q.alpha = p.alpha * scale;
  for (double& e : q.emit) e *= scale;
  q.updateOpticalDepth();
  return q;
}

}  // namespace

bool formAdditiveGroups(std::vector<PreparedSample>& v) {
  sumCoincidentAdditive(v);
  bool grouped = false, split = false;
  int group = -1;
  double filled = 1.0;
  size_t members = 0;
  std::vector<PreparedSample> parts;  // only when a sample crosses a group's end
  for (size_t i = 0; i < v.size(); ++i) {
    PreparedSample p = v[i];
    if (!p.additive) {
      if (split) parts.push_back(p);
      continue;
    }
    if (filled >= kAdditiveGroupFull) ++group, filled = 0.0, members = 0;
    p.weight = std::max(p.weight, p.alpha);  // quantised weights: alpha is exact, a fraction at least as large
    if (filled + p.weight > 1.0) {  // the part that fills the group closes it
      if (!split) parts.assign(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i)), split = true;
      PreparedSample first = weightPart(p, 1.0 - filled);
      first.group = group;
      parts.push_back(first);
      p = weightPart(p, p.weight - first.weight);
      ++group, filled = 0.0, members = 0;
      grouped = true;
    }
    p.group = group;
    filled += p.weight;
    ++members;
    if (members > 1 || (p.kind == SampleKind::kVolume && p.weight < 1.0)) grouped = true;
    if (split) parts.push_back(p);
    else v[i] = p;
  }
  if (split) v.swap(parts);
  return grouped;
}

SubpixelResult flattenGrouped(const std::vector<PreparedSample>& subset) {
  GroupedSweep sweep(subset);
  std::vector<double> bounds;
  for (const SampleShape& s : sweep.shape) {
    bounds.push_back(s.z);
    if (s.kind != SampleKind::kPoint) bounds.push_back(s.zBack);
  }
  std::sort(bounds.begin(), bounds.end());
  bounds.erase(std::unique(bounds.begin(), bounds.end()), bounds.end());
  for (size_t b = 0; b < bounds.size(); ++b) {
    if (!sweep.step(bounds[b])) break;
    if (b + 1 < bounds.size()) sweep.integrate(bounds[b], bounds[b + 1]);
  }
  SubpixelResult result;
  std::copy(sweep.acc, sweep.acc + 4, result.rgba);
  return result;
}

}  // namespace deepref::deep::detail
