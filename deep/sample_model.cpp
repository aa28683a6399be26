// The sample model of sample_model.h. Each formula is written once here; the
// operation order of each is what its callers have always computed.
#include "deep/sample_model.h"

namespace deepref::deep {

double volumeAlphaAt(double alpha, double x) {
  if (alpha >= 1.0) return x > 0.0 ? 1.0 : 0.0;
  return -std::expm1(x * std::log1p(-alpha));
}

double volumeTransmissionAt(double alpha, double x) {
  if (x <= 0.0) return 1.0;
  if (alpha >= 1.0) return 0.0;
  return std::exp(x * std::log1p(-alpha));
}

double opticalDepth(double alpha) {
  return alpha >= 1.0 ? std::numeric_limits<double>::infinity() : -std::log1p(-alpha);
}

float opticalDepth(float alpha) {
  return alpha >= 1.0f ? std::numeric_limits<float>::infinity() : -std::log1p(-alpha);
}

double alphaInFront(const SampleShape& s, double depth, PointAtDepth point) {
  if (s.kind == SampleKind::kPoint) {
    const bool counts = point == PointAtDepth::kInFront ? depth >= s.z : depth > s.z;
    return counts ? s.alpha : 0.0;
  }
  const double x = depthFraction(s.z, s.zBack, depth);
  if (s.kind == SampleKind::kHard) return s.alpha * x;
  return volumeAlphaAt(s.alpha, x);
}

double transmissionInFront(const SampleShape& s, double depth, PointAtDepth point) {
  if (s.kind == SampleKind::kPoint) {
    const bool counts = point == PointAtDepth::kInFront ? s.z <= depth : s.z < depth;
    return counts ? 1.0 - s.alpha : 1.0;
  }
  const double x = depthFraction(s.z, s.zBack, depth);
  if (s.kind == SampleKind::kHard) return hardTransmissionAt(s.alpha, x);
  return volumeTransmissionAt(s.alpha, x);
}

double colourInFront(const SampleShape& s, double value, double depth, PointAtDepth point) {
  if (s.kind == SampleKind::kPoint) {
    const bool counts = point == PointAtDepth::kInFront ? s.z <= depth : s.z < depth;
    return counts ? value : 0.0;
  }
  const double x = depthFraction(s.z, s.zBack, depth);
  if (s.kind == SampleKind::kHard || s.alpha <= 0.0) return value * x;
  return value * (1.0 - transmissionInFront(s, depth, point)) / s.alpha;
}

double colourRateAt(const SampleShape& s, double depth) {
  if (s.kind == SampleKind::kPoint) return 0.0;
  const double length = s.zBack - s.z;
  if (s.kind == SampleKind::kHard || s.alpha <= 0.0) return 1.0 / length;
  if (s.alpha >= 1.0) return 0.0;  // all of it at the front: a step, not a rate
  const double u = opticalDepth(s.alpha);
  return opticalDepthPerAlpha(s.alpha, u) * volumeTransmissionAt(s.alpha, depthFraction(s.z, s.zBack, depth)) /
         length;
}

double additiveGroupTransmission(const SampleShape* shapes, const double* weights, size_t count, double depth,
                                 PointAtDepth point) {
  double covered = 0.0;
  for (size_t i = 0; i < count; ++i) covered += weights[i] * alphaInFront(shapes[i], depth, point);
  return std::max(0.0, 1.0 - covered);
}

VolumePiece volumePiece(double alpha, double z, double zBack, double z0, double z1) {
  const double x = (z1 - z0) / (zBack - z);
  VolumePiece piece;
  if (alpha <= 0.0) {
    piece.alpha = 0.0;
    piece.colourScale = x;
  } else if (alpha >= 1.0) {
    piece.alpha = 1.0;
    piece.colourScale = 1.0;
  } else {
    piece.alpha = volumeAlphaAt(alpha, x);
    piece.colourScale = piece.alpha / alpha;
    piece.interpolated = true;
  }
  return piece;
}

namespace {

/// alpha/(u1 + u2), or 1 when both optical depths are 0 (the limit: the colours add).
double coincidentScale(double alpha, double u1, double u2) { return (u1 + u2) > 0.0 ? alpha / (u1 + u2) : 1.0; }

}  // namespace

void mergeCoincident(double& a1, double e1[4], double a2, const double e2[4]) {
  const double alpha = mergedAlpha(a1, a2);
  if (a1 >= 1.0 && a2 >= 1.0) {
    for (int c = 0; c < 4; ++c) e1[c] = 0.5 * (e1[c] + e2[c]);
  } else if (a2 >= 1.0) {
    for (int c = 0; c < 4; ++c) e1[c] = e2[c];
  } else if (a1 < 1.0) {
    const double u1 = opticalDepth(a1), u2 = opticalDepth(a2);
    const double v1 = opticalDepthPerAlpha(a1, u1), v2 = opticalDepthPerAlpha(a2, u2);
    const double scale = coincidentScale(alpha, u1, u2);
    for (int c = 0; c < 4; ++c) e1[c] = (e1[c] * v1 + e2[c] * v2) * scale;
  }  // else a1 == 1 alone: keep e1
  a1 = alpha;
}

CoincidentWeights coincidentWeights(double a1, double a2) {
  CoincidentWeights w;
  w.alpha = mergedAlpha(a1, a2);
  if (a1 >= 1.0 && a2 >= 1.0) {
    w.first = w.second = 0.5;
  } else if (a1 >= 1.0) {
    w.first = 1.0, w.second = 0.0;
  } else if (a2 >= 1.0) {
    w.first = 0.0, w.second = 1.0;
  } else {
    const double u1 = opticalDepth(a1), u2 = opticalDepth(a2);
    const double v1 = opticalDepthPerAlpha(a1, u1), v2 = opticalDepthPerAlpha(a2, u2);
    const double scale = coincidentScale(w.alpha, u1, u2);
    w.first = v1 * scale, w.second = v2 * scale;
  }
  return w;
}

void foldCoincidentShare(double& alpha, double& share, double a2) {
  const double a1 = alpha;
  const double merged = mergedAlpha(a1, a2);
  if (a1 >= 1.0 && a2 >= 1.0) {
    share *= 0.5;
  } else if (a2 >= 1.0) {
    share = 0.0;
  } else if (a1 < 1.0) {
    const double u1 = opticalDepth(a1), u2 = opticalDepth(a2);
    const double v1 = opticalDepthPerAlpha(a1, u1);
    share *= (u1 + u2) > 0.0 ? v1 * merged / (u1 + u2) : 1.0;
  }  // else only the merge so far is opaque: it keeps its colour
  alpha = merged;
}

void CoincidentVolumes::add(double r, double g, double b, double alpha, bool matte) {
  const double a = std::clamp(alpha, 0.0, kAlmostOpaque);
  const double u = deep::opticalDepth(a);
  opticalDepth_ += u;
  keep_ *= 1.0 - a;
  if (matte || a <= 0.0) return;
  weighted_[3] += u;
  weighted_[0] += r / a * u;
  weighted_[1] += g / a * u;
  weighted_[2] += b / a * u;
}

namespace {

/// Newton's method on the Legendre polynomial P_n from Chebyshev-like starting
/// points; nodes and weights mapped from [-1,1] to [0,1].
GaussLegendreRule computeGaussLegendre() {
  GaussLegendreRule rule{};
  const int n = kGaussLegendrePoints;
  for (int i = 0; i < n; ++i) {
    double x = std::cos(M_PI * (i + 0.75) / (n + 0.5));
    double derivative = 1.0;
    for (int iteration = 0; iteration < 100; ++iteration) {
      double p0 = 1.0, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      derivative = n * (x * p1 - p0) / (x * x - 1.0);
      const double step = p1 / derivative;
      x -= step;
      if (std::fabs(step) < 1e-17) break;
    }
    rule.node[i] = 0.5 * (x + 1.0);
    rule.weight[i] = 1.0 / ((1.0 - x * x) * derivative * derivative);
  }
  return rule;
}

}  // namespace

const GaussLegendreRule& gaussLegendreRule() {
  static const GaussLegendreRule rule = computeGaussLegendre();
  return rule;
}

}  // namespace deepref::deep
