// Checks the invariants of a deep image: finite values, alpha in [0,1], sane
// depths (Z <= ZBack or a point, no NaN), known flag bits, and the claimed sort
// order when the image says it is tidy. Used by tests, by `deepref check`, and
// after every read in debug builds.
//
// Decisions: every depth must be finite, ZBack included. OpenDCX writes
// ZBack = +inf only in its flattened output (a known bug), never in samples, and
// an infinitely thick volume has no depth at which its opacity lies (the
// flattener treats one as a point at Z). A point is stored with ZBack == Z;
// ZBack < Z is reported. "Non-overlapping" (tidy) is judged per subpixel, as
// masks make it: two samples overlap when their masks share a subpixel (a mask
// of 0 covers all) and the later one starts before the earlier one ends
// (OpenEXR's rule Z_next >= ZBack_prev).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "deep/image.h"

namespace deepref::deep {

struct ValidationIssue {
  int x = 0, y = 0;      ///< absolute pixel coordinates
  int sample = -1;       ///< sample index within the pixel, -1 for a pixel-level issue
  std::string message;   ///< what is wrong, with the offending values
};

struct ValidationReport {
  std::vector<ValidationIssue> issues;  ///< the first `maxIssues` found
  size_t issueCount = 0;                ///< every issue found
  bool ok() const { return issueCount == 0; }
};

/// Validates every sample of `image`; keeps at most `maxIssues` issue texts.
ValidationReport validate(const DeepImage& image, size_t maxIssues = 100);

}  // namespace deepref::deep
