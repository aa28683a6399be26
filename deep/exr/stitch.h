// Assembling the parts of one image, rendered apart (`deepref render --crop`
// or `--tile`, docs/farm.md), into the file a single render would have written,
// byte for byte: deep scanline parts into one deep file, flat beauty parts into
// one flat file. Every part must carry the whole image's display window, its
// own data window, and the same header otherwise (the renderer's
// "deepref/fingerprint" of scene and settings among its attributes); the parts
// must tile the display window exactly. The output is streamed in bands of
// rows, reading only the parts that cross the band, so memory grows with a
// band, not with the image; it appears only when complete.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "deep/image.h"

namespace deepref::deep::exr {

struct StitchSummary {
  bool deep = true;        ///< deep parts (else flat)
  size_t parts = 0;
  Box2i displayWindow;
  uint64_t samples = 0;    ///< deep samples written (deep parts)
};

/// Stitches `parts` (all deep scanline, or all flat scanline) into `outPath`.
/// Throws deepref::Error, one line naming the part, for a part that is
/// unreadable, truncated or damaged, of another kind, size, channel set,
/// compression or header (a different fingerprint: another scene or other
/// settings), outside the display window or overlapping another part, and
/// for pixels no part covers; nothing is left at `outPath` then.
/// `bandRows` rows are assembled at a time.
StitchSummary stitchParts(const std::vector<std::string>& parts, const std::string& outPath, int bandRows = 16);

}  // namespace deepref::deep::exr
