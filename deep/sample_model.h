// The physics of one deep sample, in one place (deepref's counterpart of
// OpenEXR's ImfDeepCompositing): how a point, volume or hard sample builds up
// alpha and colour with depth (docs/deep-format.md section 5), the
// transmission it leaves, optical depth, cutting a volume at depths,
// OpenEXR's rule for merging coincident samples, and the Gauss-Legendre rule
// the integrators use. The flattener, merge/tidy, holdout, clustering and the
// renderer's film all call these instead of writing the formulas out.
//
// Every function is pure and thread safe. Their arithmetic (double precision,
// operation order, clamps) is part of the contract: every deepref output is
// bit-for-bit stable across refactors, so an expression here must not be
// "simplified", and a caller needing another rounding order gets its own
// named variant (the coincident merge has three, one per caller's form).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "deep/fragment.h"
#include "deep/sample.h"

namespace deepref::deep {

/// How a sample's cumulative alpha grows with depth (docs/deep-format.md section 5).
enum class SampleKind : uint8_t {
  kPoint,   ///< a step at z
  kVolume,  ///< a(z) = 1 - (1 - alpha)^x over [z, zBack] (flag bit 0 clear)
  kHard,    ///< a(z) = alpha * x over [z, zBack] (flag bit 0 set)
};

/// The kind of a stored sample or fragment: a point when !(z < zBack) (a NaN
/// range included), otherwise hard or volume by the hard-surface flag.
inline SampleKind kindOf(float z, float zBack, SampleFlags flags) {
  if (!(z < zBack)) return SampleKind::kPoint;
  return flags.hardSurface() ? SampleKind::kHard : SampleKind::kVolume;
}

/// What the depth functions below need of a sample, in double precision.
struct SampleShape {
  SampleKind kind = SampleKind::kPoint;
  double z = 0.0;
  double zBack = 0.0;  ///< unused for points
  double alpha = 0.0;  ///< the caller's alpha (clamped or not, as it chooses)
};

/// The shape of a stored sample, alpha as stored (not clamped).
inline SampleShape shapeOf(const DeepSample& s) { return {kindOf(s.z, s.zBack, s.flags), s.z, s.zBack, s.a}; }

/// The shape of a fragment with the given (already sanitised) alpha.
inline SampleShape shapeOf(const Fragment& f, double alpha) { return {kindOf(f.z, f.zBack, f.flags), f.z, f.zBack, alpha}; }

/// Whether a point sample lying exactly at the query depth counts as in front of it.
enum class PointAtDepth : uint8_t {
  kBehind,   ///< strictly in front of the depth: a point at the depth does not count yet
  kInFront,  ///< just behind the depth: a point at the depth counts
};

/// Position x in [0,1] of `depth` inside [z, zBack] (zBack > z): clamp((depth - z)/(zBack - z), 0, 1).
inline double depthFraction(double z, double zBack, double depth) {
  return std::clamp((depth - z) / (zBack - z), 0.0, 1.0);
}

/// A volume's cumulative alpha at fraction x of its range: 1 - (1 - alpha)^x as
/// -expm1(x ln(1 - alpha)) (log1p); for alpha >= 1 it is 1 once x > 0 and 0 at x = 0.
double volumeAlphaAt(double alpha, double x);

/// A volume's transmission at fraction x of its range: (1 - alpha)^x as
/// exp(x ln(1 - alpha)) (log1p); 1 for x <= 0, 0 for alpha >= 1 once x > 0.
double volumeTransmissionAt(double alpha, double x);

/// A hard sample's transmission at fraction x of its range: 1 - alpha x.
inline double hardTransmissionAt(double alpha, double x) { return 1.0 - alpha * x; }

/// a(depth): the part of the sample's alpha lying in front of `depth`: a step
/// for a point, alpha x for a hard sample, volumeAlphaAt() for a volume.
double alphaInFront(const SampleShape& s, double depth, PointAtDepth point);

/// The factor 1 - a(depth) by which the sample holds out what lies at `depth`;
/// for a volume computed directly as volumeTransmissionAt() (not 1 - alpha).
double transmissionInFront(const SampleShape& s, double depth, PointAtDepth point);

/// c(depth) for a channel of premultiplied value `value` composited alone:
/// value x for a hard sample (or a volume of alpha <= 0), value a(depth)/alpha
/// for a volume (as value (1 - transmission) / alpha), a step for a point.
double colourInFront(const SampleShape& s, double value, double depth, PointAtDepth point);

/// d c(depth) / d depth for a channel of premultiplied value 1 composited alone,
/// inside a volume or hard sample's range: 1/(zBack - z) for a hard sample or a
/// volume of alpha <= 0, v (1 - alpha)^x / (zBack - z) for a volume (0 for a point).
double colourRateAt(const SampleShape& s, double depth);

/// ADDITIVE samples (docs/deep-format.md sections 4 and 5). In one subpixel, an
/// additive sample of weight w stands for a fraction w of the subpixel, side by
/// side with the other additive samples of its group; its stored colour and alpha
/// are those of the fraction times w. In depth order, consecutive additive samples
/// form groups that close once their weights reach kAdditiveGroupFull (counts that
/// sum to 256: weights are multiples of 1/256, so half a count of tolerance cannot
/// be missed by quantisation nor reached by a group short of one count).
constexpr double kAdditiveGroupFull = 1.0 - 1.0 / 512.0;

/// An additive sample's alpha inside its own fraction: min(1, alpha / w) (alpha when w <= 0).
inline double additiveFractionAlpha(double alpha, double weight) {
  return weight > 0.0 ? std::min(1.0, alpha / weight) : alpha;
}

/// What a group of additive samples lets through at a depth: 1 - sum_i w_i a_i(depth),
/// a_i the cumulative alpha of member i inside its fraction (shape alpha = fraction
/// alpha). Never below 0. `shapes` and `weights` hold `count` members.
double additiveGroupTransmission(const SampleShape* shapes, const double* weights, size_t count, double depth,
                                 PointAtDepth point);

/// Largest alpha treated as not yet opaque where an optical depth must stay finite.
constexpr double kAlmostOpaque = 1.0 - 1e-12;

/// Optical depth u = -ln(1 - alpha) of an alpha (by log1p); +inf for alpha >= 1 (NaN stays NaN).
double opticalDepth(double alpha);
/// The same in single precision (log1pf), for float settings.
float opticalDepth(float alpha);

/// v = u / alpha, a volume's colour weight per unit of alpha; 1 when alpha is not > 0 (the limit).
inline double opticalDepthPerAlpha(double alpha, double u) { return alpha > 0.0 ? u / alpha : 1.0; }

/// The inverse of opticalDepth(): alpha = 1 - e^-u as -expm1(-u).
inline double alphaOfOpticalDepth(double u) { return -std::expm1(-u); }

/// The transmission e^-u of an optical depth.
inline double transmissionOfOpticalDepth(double u) { return std::exp(-u); }

/// One piece of a volume sample cut at depths, by log interpolation.
struct VolumePiece {
  double alpha = 0.0;        ///< the piece's alpha
  double colourScale = 0.0;  ///< factor on the sample's premultiplied colour
  bool interpolated = false;  ///< false for the limits alpha <= 0 and alpha >= 1 (see volumePiece())
};

/// The piece [z0, z1] of a volume sample over [z, zBack] of alpha `alpha`,
/// x = (z1 - z0)/(zBack - z): alpha' = 1 - (1 - alpha)^x and colour scale
/// alpha'/alpha. Limits: alpha <= 0 gives alpha' 0 and scale x (uniform
/// emission); alpha >= 1 gives alpha' 1 and scale 1 (all of it in any piece).
VolumePiece volumePiece(double alpha, double z, double zBack, double z0, double z1);

/// Alpha of two coincident samples merged: a1 + a2 - a1 a2.
inline double mergedAlpha(double a1, double a2) { return a1 + a2 - a1 * a2; }

/// Emission form: merges sample 2 (alpha a2, emission e2: r, g, b and emitted
/// alpha) into sample 1, written to (a1, e1). Both opaque: the mean; one
/// opaque: that one; else (e1 v1 + e2 v2) alpha/(u1 + u2), colours adding when both alphas are 0.
void mergeCoincident(double& a1, double e1[4], double a2, const double e2[4]);

/// Weights form: the merged colour is c1 first + c2 second. Both opaque: 1/2 each;
/// one opaque: 1 and 0; else v_k scale with scale = alpha/(u1 + u2) (1 when u1 + u2 is 0).
struct CoincidentWeights {
  double alpha = 0.0;  ///< mergedAlpha(a1, a2)
  double first = 0.0, second = 0.0;
};
CoincidentWeights coincidentWeights(double a1, double a2);

/// Share form: folds one more coincident sample (alpha a2) into a merge that
/// holds some sample s. `alpha` is the merge's alpha so far (s's own alpha to
/// start) and becomes the new merged alpha; `share` (1 to start) is the part of
/// the merged colour that is s's: halved when both are opaque, 0 when only the
/// new one is, unchanged when only the merge so far is, else times v1 alpha/(u1 + u2).
void foldCoincidentShare(double& alpha, double& share, double a2);

/// OpenEXR's merge of any number of coincident volume pieces over one depth
/// range, one piece at a time: alpha 1 - prod(1 - a_k), piece k's part of it
/// u_k/U (U = sum of u_k). Matte pieces absorb but emit nothing.
class CoincidentVolumes {
 public:
  /// Adds a piece of premultiplied colour (r, g, b) and alpha `alpha` (clamped to [0, kAlmostOpaque]).
  void add(double r, double g, double b, double alpha, bool matte);
  /// prod(1 - a_k): what the pieces let through.
  double transmission() const { return keep_; }
  /// U, the pieces' total optical depth.
  double opticalDepth() const { return opticalDepth_; }
  /// sum of u_k c_k/a_k over emitting pieces (channel 0..2), and their u_k (channel 3).
  double weighted(int channel) const { return weighted_[channel]; }
  /// (1 - prod(1 - a_k)) / U: multiplies weighted() into merged colour and alpha; only when U > 0.
  double share() const { return (1.0 - keep_) / opticalDepth_; }

 private:
  double opticalDepth_ = 0.0, keep_ = 1.0;
  double weighted_[4] = {0.0, 0.0, 0.0, 0.0};
};

constexpr int kGaussLegendrePoints = 8;

/// The Gauss-Legendre rule with kGaussLegendrePoints nodes, mapped to [0,1]
/// (weights sum to 1; exact for polynomials of degree <= 15). Nodes in
/// DECREASING order (node[0] nearest 1), as computed.
struct GaussLegendreRule {
  double node[kGaussLegendrePoints];
  double weight[kGaussLegendrePoints];
};

/// The rule, computed once (Newton's method on the Legendre polynomial, no typed-in constants). Thread safe.
const GaussLegendreRule& gaussLegendreRule();

}  // namespace deepref::deep
