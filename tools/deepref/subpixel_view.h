// A magnified view of what the masks say: every subpixel of every pixel
// flattened on its own, so an 8x8 mask becomes 8x8 visible cells. This is how
// `deepref flatten --subpixels` draws the README's overlap figure and how a
// developer sees which subpixels a sample really covers after compositing.
#pragma once

#include <cstddef>

#include "deep/flat_image.h"
#include "deep/image.h"

namespace deepref::cli {

/// Largest subpixel image flattenSubpixels() builds (8W x 8H cells), to keep memory bounded.
inline constexpr size_t kMaxSubpixelCells = size_t{1} << 24;

/// Flattens each subpixel alone with the exact flattener (the samples whose
/// mask covers it, as docs/deep-format.md section 5 does before averaging).
/// Subpixel (sx, sy) of pixel (x, y) lands at (8x + sx, 8y + 7 - sy) (sy counts
/// from the bottom, rows from the top); channels R, G, B, A, Z; both windows
/// scaled by 8. The mean of a pixel's 64 cells is its flattened value.
/// Throws deepref::Error when the result would exceed kMaxSubpixelCells.
deep::FlatImage flattenSubpixels(const deep::DeepImage& image);

}  // namespace deepref::cli
