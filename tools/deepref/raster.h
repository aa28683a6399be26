// A small RGB canvas for the toolset's pictures (heatmap legends, per-sample
// mask tiles, regression contact sheets): filled rectangles, nearest-neighbour
// blits of flat images, and text in a built-in 3x5 pixel font (digits, A-Z and
// a little punctuation, drawn at an integer scale), saved through tools/common/png.h.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "deep/flat_image.h"

namespace deepref::cli {

using Rgb8 = std::array<uint8_t, 3>;

class Canvas {
 public:
  /// A width x height canvas filled with `background`. Throws deepref::Error for sizes outside 1..16384.
  Canvas(int width, int height, Rgb8 background = {0, 0, 0});

  int width() const { return width_; }
  int height() const { return height_; }
  /// Fills [x, x+w) x [y, y+h), clipped to the canvas.
  void fill(int x, int y, int w, int h, Rgb8 color);
  /// Draws `text` with its top-left corner at (x, y), each font pixel `scale` pixels
  /// wide; letters are drawn upper-case, unknown characters as a blank. Clipped.
  void text(int x, int y, const std::string& text, int scale, Rgb8 color);
  /// The width in pixels that text() uses for `text` at `scale` (4 font columns per character).
  static int textWidth(const std::string& text, int scale) { return static_cast<int>(text.size()) * 4 * scale; }
  /// Draws the R, G, B (and A) of `image`'s data window at (x, y), each pixel a
  /// zoom x zoom block: sRGB of the premultiplied colour over a checkerboard where A < 1.
  void blit(int x, int y, const deep::FlatImage& image, int zoom);
  /// The colour at (x, y); (x, y) must lie on the canvas.
  Rgb8 pixel(int x, int y) const {
    const size_t i = (static_cast<size_t>(y) * width_ + x) * 3;
    return {rgb_[i], rgb_[i + 1], rgb_[i + 2]};
  }
  /// Writes the canvas as an 8-bit RGB PNG (atomically).
  void save(const std::string& path) const;

 private:
  int width_, height_;
  std::vector<uint8_t> rgb_;
};

/// Formats a number compactly for labels: up to `digits` significant digits, no trailing zeros.
std::string shortNumber(double v, int digits = 3);

}  // namespace deepref::cli
