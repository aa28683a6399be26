// Holding one deep image out by another: what is behind the holdout's samples
// disappears where they cover it. The paper's approach is non-destructive: the
// holdout's samples are marked matte and merged, so the cut happens exactly at
// flattening time, per subpixel, whatever is composited later. The destructive
// mode bakes the cut into the samples instead (Nuke's DeepMerge "holdout"):
// each sample is attenuated by the holdout's accumulated transmission in front
// of it, volumes being split at the holdout's depths. Pure, deterministic.
#pragma once

#include <cstddef>
#include <vector>

#include "deep/image.h"
#include "deep/merge.h"

namespace deepref::deep {

enum class HoldoutMode {
  kMatte,        ///< mark the holdout's samples matte (flag 0x02) and merge them in
  kDestructive,  ///< attenuate the input's samples; no holdout samples in the output
};

struct HoldoutStats {
  size_t inputSamples = 0;
  size_t outputSamples = 0;
  size_t removedSamples = 0;   ///< destructive: samples (or pieces) held out completely
  size_t splitSamples = 0;     ///< destructive: volume samples cut at holdout depths
  std::vector<IdRemap> remappedIds;  ///< matte: the holdout's ids renumbered (remapIds)
};

/// Returns the holdout's samples with the matte flag set (colour, alpha, depth,
/// mask and other flags kept, so they still hold out at flattening).
DeepImage markMatte(const DeepImage& holdout);

/// Holds `image` out by `holdout`. kMatte: merge(image, markMatte(holdout)) with
/// merge's window and channel rules. kDestructive: the output has `image`'s
/// windows and channels; per group of subpixels covered by the same holdout
/// samples, each sample's colour and alpha are multiplied by the holdout
/// transmission T(z) = prod_h (1 - a_h(z)) in front of it (a point meeting holdout
/// points at its own depth merges with them by OpenEXR's rule, as the flattener
/// does: opaque meets opaque keeps half); a volume's factor is T averaged over its
/// depth range weighted by its own opacity, log volumes being split at the
/// holdout's depth boundaries first. Samples attenuated to zero are dropped.
/// Flattened alone, the destructive result equals the matte result exactly when
/// no partial holdout (0 < alpha < 1) has two or more samples of `image` behind it
/// in one subpixel (see docs/toolset.md). Throws deepref::Error on NaN depths.
/// kMatte merges, so ids follow mergeImages(): an id naming different objects in
/// `image` and `holdout` is an error unless `remapIds`, which renumbers the
/// holdout's (listed in stats->remappedIds). kDestructive keeps `image`'s ids and manifest.
DeepImage holdoutImage(const DeepImage& image, const DeepImage& holdout, HoldoutMode mode,
                       HoldoutStats* stats = nullptr, bool remapIds = false);

}  // namespace deepref::deep
