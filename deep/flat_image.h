// A flat (one value per channel per pixel) float image: what flattening a deep
// image produces, and what beauty renders and flat EXR files hold.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "deep/image.h"

namespace deepref::deep {

struct FlatImage {
  Box2i dataWindow;
  Box2i displayWindow;
  std::vector<std::string> channels;  ///< e.g. {"R","G","B","A","Z"}
  std::vector<float> data;            ///< pixel-major: channels.size() values per pixel, rows of the data window

  FlatImage() = default;
  /// A zero-filled image with the given windows and channels.
  FlatImage(Box2i data, Box2i display, std::vector<std::string> names)
      : dataWindow(data), displayWindow(display), channels(std::move(names)),
        data(static_cast<size_t>(data.width()) * data.height() * channels.size(), 0.0f) {}

  int width() const { return dataWindow.width(); }
  int height() const { return dataWindow.height(); }
  size_t channelCount() const { return channels.size(); }
  /// Index of channel `name` (full name match), or -1.
  int channelIndex(const std::string& name) const {
    for (size_t i = 0; i < channels.size(); ++i)
      if (channels[i] == name) return static_cast<int>(i);
    return -1;
  }
  /// Value of channel c at absolute pixel (x, y) of the data window (no bounds check).
  float& at(int x, int y, size_t c) {
    return data[(static_cast<size_t>(y - dataWindow.minY) * width() + (x - dataWindow.minX)) * channels.size() + c];
  }
  float at(int x, int y, size_t c) const {
    return data[(static_cast<size_t>(y - dataWindow.minY) * width() + (x - dataWindow.minX)) * channels.size() + c];
  }
};

}  // namespace deepref::deep
