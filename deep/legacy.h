// The legacy export: a masked deep image turned into the plain OpenEXR 2.0
// form that compositors without subpixel-mask support read (Nuke's stock deep
// nodes, oiiotool, OpenEXR's CompositeDeepScanLine). Such a reader has no mask,
// so each sample's coverage is folded into its alpha and colour, exactly the
// contract's "same, legacy" row (docs/deep-format.md section 6: two
// half-covering opaque samples become alpha 0.5 each). Writing both forms of a
// render lets a user see what the masks fix. See docs/clustering.md, "Legacy export".
#pragma once

#include <cstddef>
#include <vector>

#include "deep/image.h"
#include "deep/pixel_work.h"
#include "deep/sample.h"

namespace deepref::deep {

/// What toLegacy() did, for reports.
struct LegacyStats {
  size_t inputSamples = 0;
  size_t outputSamples = 0;
  size_t mattesBlackened = 0;  ///< matte samples written as black holdouts
  size_t additiveSummed = 0;   ///< coincident additive samples summed into another one
};

/// The contract's additive groups (docs/deep-format.md section 5) as a plain "over" chain,
/// for the samples of one subpixel (or of subpixels covered by the same additive samples),
/// fed in depth order. Consecutive additive samples form groups that close once their
/// weights reach kAdditiveGroupFull (a weight below the alpha counts as the alpha). Member j
/// of a group stands beside the members in front of it, not behind them: its group lets
/// 1 - A through in front of it (A: the alphas of those members), so for "over" it becomes
/// colour and alpha / (1 - A), plain (ADDITIVE and count cleared). The chain's factors then
/// telescope, prod (1 - alpha') = 1 - sum alpha, and every member is seen through every other
/// sample as in the group rule: exact for points and for hard members that do not overlap
/// in depth; overlapping hard and volume members are approximated. A sample that would take
/// its group past 1 starts the next group whole (the contract splits it). Non-additive
/// samples pass unchanged.
class AdditiveChain {
 public:
  /// Sample s, of coverage weight `summed` (the weights of coincident samples summed into it).
  DeepSample apply(const DeepSample& s, double summed);
  DeepSample apply(const DeepSample& s) { return apply(s, s.flags.coverageWeight()); }

 private:
  double filled_ = 1.0;  ///< the open group's weight (1: none open)
  double alpha_ = 0.0;   ///< the open group's summed alpha
};

/// Pixel p with its additive groups as plain "over" chains (AdditiveChain), per class of
/// subpixels covered by the same additive samples (a sample covering several classes is
/// written once per class, its AOVs and ids copied); the other samples unchanged. Used where
/// the groups of two files would otherwise meet (holdout's mattes, merge). Output sorted.
void additiveGroupsAsChains(ConstPixelRef p, PixelWork& out);

/// One sample in legacy form: colour and alpha times the mask's coverage
/// (count/64; 1 for an empty mask), mask 0, flags 0. A matte keeps its folded
/// alpha with black colour: it still hides what is behind it for a plain
/// reader, which however counts its alpha (it has no way to say "holds out").
DeepSample foldCoverage(const DeepSample& sample);

/// The legacy form of a whole image: every sample folded with foldCoverage();
/// coincident ADDITIVE samples of one pixel with equal depth range, mask and
/// ids are first summed into one (as the masked flattener sums them; a plain
/// "over" would not), keeping the first one's AOV values; then the additive
/// groups of docs/deep-format.md section 5 are turned into an "over" chain (a
/// member's colour and alpha divided by what its group lets through in front of
/// it: exact for points whose masks are full or 0, docs/clustering.md "Legacy export"). Pixels come out
/// sorted by (z, zBack), ties in input order. Windows, channels, ids, manifest,
/// attributes are kept; the result is tidy when the input is. Thread safe.
DeepImage toLegacy(const DeepImage& image, LegacyStats* stats = nullptr);

}  // namespace deepref::deep
