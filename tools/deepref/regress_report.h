// The outputs of `deepref regress`: one row per suite case (our exact
// flattening against an external compositor's), rendered as a terminal table,
// a Markdown report and a PNG contact sheet (ours | theirs | difference).
#pragma once

#include <string>
#include <vector>

#include "deep/compare.h"
#include "deep/flat_image.h"

namespace deepref::cli {

struct RegressCase {
  std::string name;
  std::string input;        ///< the deep file given to the compositor
  std::string description;  ///< one line
  std::string error;        ///< non-empty when the compositor or reading its output failed
  deep::FlatImage ours, theirs;
  deep::CompareSummary summary;
  bool agrees = false;      ///< no error and maxAbs <= the threshold
  int status = 0;           ///< the case's CompareStatus (compare_status.h)
  float oursAtWorst[4] = {0, 0, 0, 0}, theirsAtWorst[4] = {0, 0, 0, 0};  ///< RGBA at the worst pixel
};

/// The table printed to stdout: case, max abs diff, mean, worst pixel, verdict.
std::string regressTable(const std::vector<RegressCase>& cases, double threshold);

/// Writes DIR/report.md: the command, the threshold, the table, and for each
/// differing case our and their RGBA at its worst pixel.
void writeRegressMarkdown(const std::string& path, const std::string& compositor, const std::string& suite,
                          const std::vector<RegressCase>& cases, double threshold, const std::string& sheetName);

/// Writes the contact sheet: one row per case, tiles of ours, theirs and the
/// absolute difference (heat ramp, white = 0.5 or more), labelled.
void writeContactSheet(const std::string& path, const std::vector<RegressCase>& cases);

}  // namespace deepref::cli
