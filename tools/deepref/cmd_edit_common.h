// Shared plumbing of the flag-editing commands (surface-type, matte, premult):
// read a deep file, apply an edit, write it back atomically, report a count.
#pragma once

#include <string>

#include "deep/edit.h"
#include "deep/image.h"

namespace deepref::cli {

/// The selector of a `--where CHANNEL=ID,...` option ("" selects every sample).
inline deep::SampleSelector selectorFor(const std::string& where, const deep::DeepImage& image) {
  return where.empty() ? deep::SampleSelector{} : deep::SampleSelector::parse(where, image);
}

}  // namespace deepref::cli
