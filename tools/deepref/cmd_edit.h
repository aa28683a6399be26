// The driver of the read-edit-write commands (surface-type, matte, premult):
// each is IN.exr, exactly one of two mode switches, an optional --where
// selection, and -o OUT.exr. The driver declares those, reads the input,
// builds the selector, applies the command's edit, writes the result
// atomically and prints the count line "WHAT N of M samples -> OUT.exr".
#pragma once

#include <functional>
#include <string>

#include "deep/edit.h"
#include "deep/image.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

struct EditSwitch {
  std::string name;  ///< e.g. "--hard"
  std::string help;
};

struct EditCommandSpec {
  std::string synopsis, description;
  EditSwitch first, second;  ///< exactly one of them is given
  std::string whereHelp = "only samples with these ids";
  bool whereWithSecond = true;  ///< false: --where is a usage error with the second switch
};

/// Applies the edit chosen by `first` (the first switch, else the second) to
/// the samples `where` selects; returns the count line before " -> OUT.exr".
using Edit = std::function<std::string(deep::DeepImage& image, bool first, const deep::SampleSelector& where)>;

/// Declares IN.exr, the two switches, --where and -o on `app`; the runner does the rest.
Runner declareEditCommand(CLI::App& app, const EditCommandSpec& spec, Edit edit);

}  // namespace deepref::cli
