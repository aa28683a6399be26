// Per-sample edits of a deep image, the paper's DeepSurfaceType, DeepMatte and
// DeepPremult nodes as library functions: switching samples between hard
// surface and volumetric interpolation, setting or clearing the matte flag
// (optionally only for samples with given ids), and folding subpixel-mask
// coverage into colour and alpha (a legacy-style sample that any plain OpenEXR
// flattener composites correctly on its own) and back again.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "deep/image.h"

namespace deepref::deep {

/// Which samples an edit touches: every sample, or those whose ID channel
/// `channel` (full name) holds one of `values`.
struct SampleSelector {
  std::string channel;           ///< empty: every sample
  std::vector<uint32_t> values;  ///< ids to select

  /// Parses "CHANNEL=V1,V2,..." where each V is a number or a name listed for
  /// CHANNEL in the image's id manifest. Throws deepref::Error naming `text` when
  /// the channel is not an ID channel of `image` or a value is unknown.
  static SampleSelector parse(const std::string& text, const DeepImage& image);
};

/// Sets (hard = true) or clears the hard-surface flag of the selected samples.
/// Returns how many samples were selected. Throws when the selector's channel is missing.
size_t setSurfaceType(DeepImage& image, bool hard, const SampleSelector& where = {});

/// AOV channels that keep a matte sample's colour while its R, G, B are written 0 (OpenDCX
/// adds a whole matte sample's stored colour to its result, so mattes are written black;
/// docs/deep-format.md section 3). Names OpenDCX does not alias (checked with dcxflat chans).
inline constexpr const char* kMatteColour[3] = {"deepref.matte.colourR", "deepref.matte.colourG",
                                                "deepref.matte.colourB"};

/// Sets or clears the matte flag of the selected samples. Setting moves a sample's colour
/// into the kMatteColour AOVs (added to the layout) and writes R = G = B = 0; alpha is kept
/// (a matte holds out by its alpha). Clearing restores the colour from those AOVs where
/// present (a file written before matte colour moved keeps its colour in R, G, B and is left
/// as it is) and drops the AOVs once no matte sample needs them. Returns the selected count.
size_t setMatte(DeepImage& image, bool matte, const SampleSelector& where = {});

/// Writes every matte sample of `image` black, its colour kept in the kMatteColour AOVs (as
/// setMatte(image, true) does for the samples already matte). Used by holdout and merge inputs.
void blackenMattes(DeepImage& image);

/// AOV channels in which premultiplyByCoverage() keeps each folded sample's mask words
/// (bits 0..31 and 32..63). OpenDCX matches channels by the last part of the name,
/// case-insensitively, so that part must be none of its own (checked with dcxflat chans).
inline constexpr const char* kPremultMaskSp1 = "deepref.premult.maskLow";
inline constexpr const char* kPremultMaskSp2 = "deepref.premult.maskHigh";
/// The names written before: OpenDCX read them as its mask channels. Still read by
/// unpremultiplyByCoverage().
inline constexpr const char* kPremultMaskSp1Old = "deepref.premult.sp1";
inline constexpr const char* kPremultMaskSp2Old = "deepref.premult.sp2";

struct PremultStats {
  size_t changed = 0;  ///< samples folded (or unfolded)
  size_t skipped = 0;  ///< samples that could not be: see each function
  size_t fillers = 0;  ///< zero samples closing an additive group: added by the fold, removed by the inverse
};

/// Folds coverage into every selected sample whose mask is partial (1..63 bits)
/// and that carries no ADDITIVE flag: colour and alpha times n/64, mask cleared
/// (covers the pixel), flags get ADDITIVE with coverage count 4n (weight n/64,
/// docs/deep-format.md section 3), and the old mask words go to the AOV channels
/// kPremultMaskSp1/2 (added to the layout). Full, empty and additive samples
/// are unchanged (additive ones counted as skipped). Folded samples are additive
/// groups' members (docs/deep-format.md section 5), side by side: where a folded
/// sample would join an open group whose members hold some of its subpixels (it
/// was behind them), a filler (a point at the last member's back depth, ADDITIVE
/// with the counts left to 256, no colour or alpha, stored mask 0) closes the
/// group first, so it composites behind them as the legacy form would.
PremultStats premultiplyByCoverage(DeepImage& image, const SampleSelector& where = {});

/// The inverse: every sample with a coverage count 4n and a stored mask of n
/// bits gets colour and alpha divided by n/64, its mask back and the ADDITIVE
/// flag and count cleared; the two AOV channels are removed (today's names, or
/// kPremultMaskSp1Old/2Old in files written before them). Samples with a
/// coverage count but no matching stored mask are left as they are (skipped);
/// the fold's fillers (zero ADDITIVE samples with a count, an empty mask and a
/// stored mask of 0) are removed.
PremultStats unpremultiplyByCoverage(DeepImage& image);

}  // namespace deepref::deep
