// The explorer page's HTML, CSS and JavaScript (tools/explore/web/), compiled
// into the executable by tools/explore/explore.cmake so that `deepref explore`
// works wherever the binary is, with no files to find at run time.
#pragma once

#include <cstddef>
#include <vector>

namespace deepref::cli::explore {

struct WebAsset {
  const char* name;            ///< file name in the output folder, e.g. "explorer.js"
  const unsigned char* data;   ///< the file's bytes, exactly as in the source tree
  size_t size;
};

/// Every file of tools/explore/web/, in name order.
const std::vector<WebAsset>& webAssets();

}  // namespace deepref::cli::explore
