// The synthetic test vectors of docs/deep-format.md section 6 as small deep
// images, so that tests, `deepref testcase` and the regression harness all use
// one definition of each case. Each case carries the flattened RGBA (and front
// depth) the contract expects for every pixel. Those values are typed in from
// the contract's table (or, for `pattern`, from testdata/opendcx/README.md),
// never computed by our flattener: they are what the flattener is checked against.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "deep/image.h"

namespace deepref::deep {

struct TestCase {
  std::string name;         ///< e.g. "overlapA"
  std::string description;  ///< one line: the samples and what the case pins
  DeepImage image;          ///< 4x4 with every pixel alike (pattern: 8x1), data = display window
  /// True when the file should be written as plain OpenEXR 2.0 (no mask or
  /// flags channels): the legacy cases, whose coverage is folded into alpha.
  bool plainOpenExr = false;
  /// Expected flattened R, G, B, A, Z of every pixel, row-major over the data
  /// window (Z: nearest non-matte sample with alpha > 0, section 5).
  std::vector<std::array<double, 5>> expected;
};

/// Names of every case, in the contract's order: overlapA, overlapB, legacyA,
/// legacyB, partial, matte, matteleft, volumes, logsplit, linsplit, hardhard,
/// mixed, additive, additiveflags0, pattern.
std::vector<std::string> testCaseNames();

/// Builds case `name` (exact, case-sensitive). Throws deepref::Error listing
/// the known names for anything else.
TestCase makeTestCase(const std::string& name);

}  // namespace deepref::deep
