// Flattening: turning a deep pixel into one RGBA value. `flattenPixel` is the
// exact masked flattener of docs/deep-format.md section 5 (per subpixel,
// points / log volumes / linear hard surfaces, matte holdout, additive and
// coincident-sample merging). `flattenPixelLegacy` is the plain in-order
// "over" of OpenEXR's CompositeDeepScanLine and `oiiotool --flatten`, kept as
// the reference that shows what the masks fix. Pure functions, thread safe.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "deep/flat_image.h"
#include "deep/image.h"
#include "deep/sample.h"

namespace deepref::deep {

struct FlatPixel {
  float r = 0.0f, g = 0.0f, b = 0.0f, a = 0.0f;
  /// Nearest Z of any non-matte sample with alpha > 0; +infinity when there is none.
  float z = std::numeric_limits<float>::infinity();
};

enum class FlattenMode {
  kExact,   ///< the contract's masked flattener
  kLegacy,  ///< plain "over" in (Z) order; masks and flags ignored, as a mask-unaware reader does
  kOpenDcx, ///< what OpenDCX 2.2.2's DeepPixel::flatten shows (flatten_opendcx.cpp); adds a ZBack channel
};

/// One pixel as OpenDCX 2.2.2 flattens it: RGBA, its ZFront and ZBack (+inf where it has none).
struct OpenDcxPixel {
  float r = 0.0f, g = 0.0f, b = 0.0f, a = 0.0f;
  float z = std::numeric_limits<float>::infinity();
  float zBack = std::numeric_limits<float>::infinity();
};

/// OpenDCX 2.2.2's DeepPixel::flatten(Mask_RGBA, out, INTERP_AUTO), reproduced from its documented
/// behaviour (docs/flattening.md section 9): its four-step approximation of hard/hard and
/// volume/hard overlaps, stored order for coincident samples, matte colour added, its ADDITIVE
/// rule and its ZBack. Samples as stored (any order). Thread safe.
OpenDcxPixel flattenPixelOpenDcx(const DeepSample* samples, size_t count);

/// Why OpenDCX 2.2.2 may show a pixel differently from the exact flattener: the rules of
/// docs/deep-format.md section 7, in this order of precedence.
enum class OpenDcxDeparture {
  kNone,            ///< OpenDCX computes the contract's value (to float rounding)
  kMatteColour,     ///< a matte sample stores colour, which OpenDCX adds (writers avoid it)
  kCoincidentOrder, ///< coincident non-additive samples share a subpixel: OpenDCX composites them in stored order
  kOverlap,         ///< a hard sample overlaps another thick sample in depth: OpenDCX's four-step approximation
  kAdditive,        ///< ADDITIVE or partial-coverage samples: OpenDCX's own additive rule
};
const char* openDcxDepartureName(OpenDcxDeparture d);

/// The first rule of OpenDcxDeparture that applies to this pixel (samples as stored), judged
/// per subpixel on the samples that cover it. kNone means OpenDCX must agree with
/// flattenPixel() within float rounding.
OpenDcxDeparture openDcxDeparture(const DeepSample* samples, size_t count);

/// Exact flattening of one pixel (docs/flattening.md). Samples may be in any order and
/// the result is bit-identical for every order; NaN Z drops a sample, alpha is clamped
/// to [0,1] (NaN -> 0), a NaN or infinite ZBack makes a point at Z, all on a private
/// copy (the input is not modified). Thread safe; no heap allocation once warmed up.
FlatPixel flattenPixel(const DeepSample* samples, size_t count);

/// Legacy flattening of one pixel: stable sort by Z, then front-to-back "over" of
/// whole samples, masks, flags and ZBack ignored (z: nearest Z with alpha > 0, mattes
/// included). Unlike OpenEXR's single-source CompositeDeepScanLine and `oiiotool
/// --flatten`, which keep the stored order, it sorts first; on sorted files they agree.
FlatPixel flattenPixelLegacy(const DeepSample* samples, size_t count);

/// Flattens every pixel (tbb::parallel_for over rows). The result has the deep image's
/// windows and channels R, G, B, A, Z (kOpenDcx: R, G, B, A, Z, ZBack). Bit-identical whatever
/// the thread count.
FlatImage flattenImage(const DeepImage& image, FlattenMode mode = FlattenMode::kExact);

/// One subpixel alone: the samples of a pixel whose mask covers subpixel `bit`, their masks
/// cleared (each now covers all of this one cell), through the exact flattener. `scratch`
/// is storage reused between calls. flattenSubpixels() and the explorer call it.
FlatPixel flattenSubpixel(const DeepSample* samples, size_t count, int bit, std::vector<DeepSample>& scratch);

/// Largest subpixel image flattenSubpixels() builds (8W x 8H cells), to keep memory bounded.
inline constexpr size_t kMaxSubpixelCells = size_t{1} << 24;

/// What the masks say, magnified: each subpixel flattened alone with the exact flattener
/// (the samples whose mask covers it, as docs/deep-format.md section 5 does before
/// averaging). Subpixel (sx, sy) of pixel (x, y) lands at (8x + sx, 8y + 7 - sy) (sy counts
/// from the bottom, rows from the top); channels R, G, B, A, Z; both windows scaled by 8.
/// The mean of a pixel's 64 cells is its flattened value. tbb::parallel_for over rows,
/// bit-identical whatever the thread count. Throws deepref::Error past kMaxSubpixelCells.
FlatImage flattenSubpixels(const DeepImage& image);

}  // namespace deepref::deep
