// The data behind a `deepref explore` page. Every number the page shows is
// computed here with the deep library (the exact and legacy flatteners, the
// per-subpixel flattening of `flatten --subpixels`, each sample's share of the
// flattened value) and formatted as `deepref inspect` prints it; the page's
// JavaScript only displays these strings and the 8-bit pictures made here, so
// the page cannot disagree with inspect.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/image.h"

namespace deepref::cli::explore {

/// Largest region (pixels) a page may show: the subpixel picture is 64 times larger.
inline constexpr size_t kMaxPixels = 65536;
/// Largest number of samples, over every input, inside the region.
inline constexpr size_t kMaxSamples = 200000;

struct Input {
  std::string path;                 ///< as given on the command line (shown on the page)
  deep::DeepImage image;
  deep::exr::DeepFileInfo info;     ///< header, for the channel list
};

/// Samples of `image` whose pixel lies inside `region`.
size_t samplesInRegion(const deep::DeepImage& image, const deep::Box2i& region);

/// The page's data as one JSON text: region, and for each input its pictures
/// (exact, legacy, samples-per-pixel; base64 RGBA8), header facts and, for each
/// pixel of the region inside its data window, the samples (inspect's words and
/// numbers), the flattened values, each sample's contribution, and the subpixel
/// groups (subpixels covered by the same samples) with their covering samples,
/// flattened value and colour; then, for each pair of inputs, the difference of
/// their exact flattened pixels. Numbers are strings as inspect prints them.
/// Every '<' is written as \u003c. Pixels are computed in parallel; the text is
/// deterministic.
std::string buildDataJson(const std::vector<Input>& inputs, const deep::Box2i& region);

}  // namespace deepref::cli::explore
