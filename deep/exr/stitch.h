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
#include <functional>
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

/// The steps of stitchParts an observer is told of. Every part is opened once
/// (an ExrInput: one descriptor, its header checked and pinned) just before it
/// is checked, and that one input serves every later step (its kind, its
/// header against the first part's, its rows); the path is never opened again.
enum class StitchStep {
  kPartOpened,    ///< part `index` is opened, not yet checked
  kPartsChecked,  ///< every part is checked (index = parts.size()); the output is not yet begun
};
using StitchObserver = std::function<void(StitchStep step, size_t index)>;

/// Files a stitch needs open besides its parts (the output, the standard streams, the
/// libraries'), the margin stitchParts keeps under the open-file limit.
inline constexpr uint64_t kStitchSpareFiles = 16;

/// Stitches `parts` (all deep scanline, or all flat scanline) into `outPath`.
/// Every part is held open from its check to the end, so the process's open-file
/// limit (RLIMIT_NOFILE, `ulimit -n`) must allow parts.size() + kStitchSpareFiles:
/// otherwise one line naming the limit, before any part is opened.
/// Throws deepref::Error, one line naming the part, for a part that is
/// unreadable, truncated or damaged, of another kind, size, channel set,
/// compression or header (a different fingerprint: another scene or other
/// settings), outside the display window or overlapping another part, and
/// for pixels no part covers; nothing is left at `outPath` then.
/// `bandRows` rows are assembled at a time.
/// `observer` (may be empty) is called after each step; whatever happens to the
/// parts' paths from then on, the files opened are the ones checked and stitched.
StitchSummary stitchParts(const std::vector<std::string>& parts, const std::string& outPath, int bandRows = 16,
                          const StitchObserver& observer = {});

}  // namespace deepref::deep::exr
