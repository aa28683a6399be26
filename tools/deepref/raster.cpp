#include "tools/deepref/raster.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <map>

#include "common/error.h"
#include "tools/common/png.h"

namespace deepref::cli {

namespace {

// Each glyph: five rows of three bits, top row first, bit 2 = left column.
const std::map<char, std::array<uint8_t, 5>>& font() {
  static const std::map<char, std::array<uint8_t, 5>> glyphs = {
      {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
      {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
      {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'A', {2, 5, 7, 5, 5}}, {'B', {6, 5, 6, 5, 6}},
      {'C', {3, 4, 4, 4, 3}}, {'D', {6, 5, 5, 5, 6}}, {'E', {7, 4, 6, 4, 7}}, {'F', {7, 4, 6, 4, 4}},
      {'G', {3, 4, 5, 5, 3}}, {'H', {5, 5, 7, 5, 5}}, {'I', {7, 2, 2, 2, 7}}, {'J', {1, 1, 1, 5, 2}},
      {'K', {5, 5, 6, 5, 5}}, {'L', {4, 4, 4, 4, 7}}, {'M', {5, 7, 7, 5, 5}}, {'N', {6, 5, 5, 5, 5}},
      {'O', {2, 5, 5, 5, 2}}, {'P', {6, 5, 6, 4, 4}}, {'Q', {2, 5, 5, 6, 3}}, {'R', {6, 5, 6, 5, 5}},
      {'S', {3, 4, 2, 1, 6}}, {'T', {7, 2, 2, 2, 2}}, {'U', {5, 5, 5, 5, 7}}, {'V', {5, 5, 5, 5, 2}},
      {'W', {5, 5, 7, 7, 5}}, {'X', {5, 5, 2, 5, 5}}, {'Y', {5, 5, 2, 2, 2}}, {'Z', {7, 1, 2, 4, 7}},
      {'.', {0, 0, 0, 0, 2}}, {'-', {0, 0, 7, 0, 0}}, {'+', {0, 2, 7, 2, 0}}, {'_', {0, 0, 0, 0, 7}},
      {'/', {1, 1, 2, 4, 4}}, {':', {0, 2, 0, 2, 0}}, {'(', {2, 4, 4, 4, 2}}, {')', {2, 1, 1, 1, 2}},
      {'=', {0, 7, 0, 7, 0}}, {'|', {2, 2, 2, 2, 2}}, {',', {0, 0, 0, 2, 4}}, {'#', {5, 7, 5, 7, 5}},
  };
  return glyphs;
}

}  // namespace

Canvas::Canvas(int width, int height, Rgb8 background) : width_(width), height_(height) {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    throw Error("picture size " + std::to_string(width) + "x" + std::to_string(height) + " is out of range");
  rgb_.resize(static_cast<size_t>(width) * height * 3);
  for (size_t i = 0; i < rgb_.size(); i += 3) std::copy(background.begin(), background.end(), rgb_.begin() + i);
}

void Canvas::fill(int x, int y, int w, int h, Rgb8 color) {
  const int x0 = std::max(x, 0), y0 = std::max(y, 0);
  const int x1 = std::min(x + w, width_), y1 = std::min(y + h, height_);
  for (int yy = y0; yy < y1; ++yy)
    for (int xx = x0; xx < x1; ++xx)
      std::copy(color.begin(), color.end(), rgb_.begin() + (static_cast<size_t>(yy) * width_ + xx) * 3);
}

void Canvas::text(int x, int y, const std::string& text, int scale, Rgb8 color) {
  for (size_t i = 0; i < text.size(); ++i) {
    const auto it = font().find(static_cast<char>(std::toupper(static_cast<unsigned char>(text[i]))));
    if (it == font().end()) continue;
    for (int row = 0; row < 5; ++row)
      for (int col = 0; col < 3; ++col)
        if (it->second[row] & (4 >> col))
          fill(x + (static_cast<int>(i) * 4 + col) * scale, y + row * scale, scale, scale, color);
  }
}

void Canvas::blit(int x, int y, const deep::FlatImage& image, int zoom) {
  const int r = image.channelIndex("R"), g = image.channelIndex("G"), b = image.channelIndex("B");
  const int a = image.channelIndex("A");
  for (int py = 0; py < image.height(); ++py)
    for (int px = 0; px < image.width(); ++px) {
      const int ix = image.dataWindow.minX + px, iy = image.dataWindow.minY + py;
      const float alpha = a >= 0 ? std::clamp(image.at(ix, iy, static_cast<size_t>(a)), 0.0f, 1.0f) : 1.0f;
      const float checker = ((px + py) % 2 == 0) ? 0.18f : 0.08f;  // linear grey behind transparency
      auto channel = [&](int c) {
        const float v = c >= 0 ? image.at(ix, iy, static_cast<size_t>(c)) : 0.0f;
        return linearToSrgb8(v + (1.0f - alpha) * checker);
      };
      fill(x + px * zoom, y + py * zoom, zoom, zoom, {channel(r), channel(g), channel(b)});
    }
}

void Canvas::save(const std::string& path) const { writePngRgba8(path, width_, height_, rgb_); }

std::string shortNumber(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

}  // namespace deepref::cli
