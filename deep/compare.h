// Comparing two deep images (sample counts, per-channel values after sorting,
// masks, flags, ids) or two flat images (channel values), the way idiff
// compares flat ones: maximum and mean absolute difference, the worst pixel,
// how many pixels differ and exceed the warn and fail thresholds, and a
// per-pixel difference image for pictures. Pure functions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "deep/flat_image.h"
#include "deep/image.h"

namespace deepref::deep {

struct CompareThresholds {
  double warn = 1e-6;  ///< differences above this warn (idiff's default)
  double fail = 1e-6;  ///< differences above this fail
};

enum class Verdict { kSame = 0, kWarn = 1, kFail = 2 };  ///< also the `deepref diff` exit status

struct CompareSummary {
  size_t pixels = 0;             ///< pixels compared: the union of both data windows
  size_t differingPixels = 0;    ///< any value or structural difference
  size_t pixelsOverWarn = 0;
  size_t pixelsOverFail = 0;
  double maxAbs = 0.0;           ///< largest absolute difference of any compared channel value
  double meanAbs = 0.0;          ///< mean absolute difference over every compared value
  int worstX = 0, worstY = 0;    ///< where maxAbs is (first such pixel in row order)
  std::string worstChannel;      ///< which channel
  // Structural differences (deep comparison only); any of them makes the verdict kFail.
  size_t countMismatchPixels = 0;  ///< pixels whose sample counts differ
  size_t maskMismatches = 0;       ///< sample pairs with different masks
  size_t flagMismatches = 0;       ///< sample pairs with different flags
  size_t idMismatches = 0;         ///< sample pairs with different values of a common ID channel
  std::vector<std::string> onlyInA, onlyInB;  ///< channels present in one image only
  /// Union data window; channel "diff" = the pixel's largest absolute
  /// difference, "structural" = 1 where counts, masks, flags or ids differ.
  FlatImage difference;

  bool structural() const {
    return countMismatchPixels || maskMismatches || flagMismatches || idMismatches || !onlyInA.empty() ||
           !onlyInB.empty();
  }
  /// kFail when structural() or maxAbs > fail, kWarn when maxAbs > warn, else kSame.
  Verdict verdict(const CompareThresholds& t) const;
};

/// Compares two deep images pixel by pixel over the union of their data
/// windows (a pixel outside a window has no samples). Each pixel's samples are
/// sorted in the unique total order first; then sample i of A is compared with
/// sample i of B: R, G, B, A, Z, ZBack and the AOVs both have (by full name).
/// Bit-identical values (NaN, infinity) differ by 0. Throws on NaN depths.
CompareSummary compareDeep(const DeepImage& a, const DeepImage& b, const CompareThresholds& t = {});

/// Compares two flat images over the union of their data windows (missing
/// pixels read as 0), on the channels both have among `channels` (by name;
/// empty: every channel both have). Channels in only one image are listed.
CompareSummary compareFlat(const FlatImage& a, const FlatImage& b, const CompareThresholds& t = {},
                           const std::vector<std::string>& channels = {});

}  // namespace deepref::deep
