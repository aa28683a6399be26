// Merging deep images: the basic deep compositing operation. Every input's
// samples are gathered per pixel into one image whose channel set is the union
// of the inputs' (matched by full name) and whose samples are sorted by depth,
// keeping masks, flags and ids, so that flattening the result composites the
// inputs exactly. `tidy` additionally splits overlapping volumes into
// non-overlapping pieces in OpenEXR's sense; see docs/toolset.md for what it
// does with hard surfaces. Pure functions, deterministic, thread safe.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "deep/image.h"

namespace deepref::deep {

struct MergeOptions {
  /// Split overlapping volumes and points into non-overlapping pieces (see tidyImage()).
  bool tidy = false;
  /// An id that names different objects in two inputs is renumbered in the later
  /// input instead of being an error (see mergeImages()).
  bool remapIds = false;
};

/// One id of one input renumbered by MergeOptions::remapIds.
struct IdRemap {
  size_t input = 0;      ///< index of the input whose id was renumbered
  std::string channel;   ///< id channel, e.g. "objectid"
  uint32_t from = 0, to = 0;
  std::string name;      ///< the object's name in that input's manifest
  std::string clashWith; ///< the name `from` has in an earlier input
};

/// Counts of what merge and tidy did, for reports.
struct MergeStats {
  size_t inputSamples = 0;
  size_t outputSamples = 0;
  size_t splitSamples = 0;        ///< volume samples cut into pieces by tidy
  size_t mergedPieces = 0;        ///< coincident pieces combined by tidy
  size_t overlappingPixels = 0;   ///< pixels whose samples still overlap in depth after tidy
  std::vector<IdRemap> remappedIds; ///< ids renumbered by MergeOptions::remapIds, in input and id order
};

/// Merges any number of images (none may be null). Data window: the union of
/// the data windows of the inputs that hold at least one sample (of all inputs
/// when none does); display window: the union of all display windows. Extra and
/// ID channels: the union by full name, sorted by name; an input lacking one
/// contributes 0. Samples of a pixel are sorted by (z, zBack) with a total
/// tie-break on every other value, so the result does not depend on input order.
/// `names` (optional, one per input) label inputs in error messages; a NaN depth
/// throws deepref::Error naming the input and pixel. The result is marked tidy
/// when no two samples of any pixel overlap in depth.
///
/// Ids are never relabelled silently. Id manifests are united input by input; an
/// id that an earlier input's manifest gives one name and a later input's another
/// throws deepref::Error naming the id, both names and both inputs, unless
/// options.remapIds: then the later input's id becomes the id its name already has
/// in an earlier input (the smallest, if several), or else the next value above it
/// (wrapping past 2^32-1, skipping 0) that no input uses in its manifest or pixels
/// and no earlier renumbering took; each renumbering is listed in stats->remappedIds.
/// Ids without a manifest entry are kept as they are. A channel's hash scheme is
/// kept when every input holding that channel records the same one and none of its
/// ids was renumbered; otherwise it becomes DeepImage::kHashNone.
DeepImage mergeImages(const std::vector<const DeepImage*>& inputs, const MergeOptions& options = {},
                      const std::vector<std::string>& names = {}, MergeStats* stats = nullptr);

/// OpenEXR-style tidy of an image, per subpixel class: the subpixels of a pixel
/// are grouped by the set of samples covering them; within each group every
/// volumetric (flag bit 0 clear), non-additive sample is split at every other
/// sample's depth boundaries with log interpolation, and coincident pieces with
/// equal flags, AOVs and ids are combined with OpenEXR's merge rule. Hard-surface
/// and additive samples are kept whole (splitting them is not exact). Flattening
/// the result gives the same pixels as flattening the input. Throws on NaN depths.
DeepImage tidyImage(const DeepImage& image, MergeStats* stats = nullptr);

/// True when every pixel's samples are sorted by (z, zBack) and no two of them
/// overlap in depth (a point touching a volume's end does not overlap it).
bool isNonOverlapping(const DeepImage& image);

/// Sorts each pixel's samples (and their AOV and ID values) by (z, zBack), ties
/// broken by every other value so the order is unique. Throws on NaN depths.
void sortSamples(DeepImage& image, const std::string& name = "image");

}  // namespace deepref::deep
