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
#include "deep/sample.h"

namespace deepref::deep {

/// What toLegacy() did, for reports.
struct LegacyStats {
  size_t inputSamples = 0;
  size_t outputSamples = 0;
  size_t mattesBlackened = 0;  ///< matte samples written as black holdouts
  size_t additiveSummed = 0;   ///< coincident additive samples summed into another one
};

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
