// Flattening every subpixel of a deep image on its own (flatten(...,
// subpixels=True)): the same view as `deepref flatten --subpixels`, which lives
// in tools/ and so cannot be linked here; tests/python checks the two agree.
#pragma once

#include "deep/flat_image.h"
#include "deep/image.h"

namespace deepref::python {

/// Each subpixel (sx, sy) of pixel (x, y) flattened alone with the exact flattener
/// (the samples whose mask covers it) at (8x + sx, 8y + 7 - sy); R, G, B, A, Z;
/// windows scaled by 8. Throws deepref::Error past 2**24 cells. Parallel over rows.
deep::FlatImage flattenSubpixels(const deep::DeepImage& image);

}  // namespace deepref::python
