// Texture texels at source precision, decoded on lookup: 8-bit sRGB through a
// 256-entry table (the same float values a decode-at-load gave), 16-bit and
// linear channels by division. Thread safe (the table is built once).
#include <array>
#include <cmath>

#include "renderer/scene/scene.h"

namespace deepref::renderer {
namespace {

const std::array<float, 256>& srgbTable() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (size_t i = 0; i < 256; ++i) t[i] = srgbToLinear(float(i) / 255.0f);
    return t;
  }();
  return table;
}

}  // namespace

float srgbToLinear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

size_t Texture::texelCount() const {
  const size_t n = width > 0 && height > 0 ? size_t(width) * size_t(height) : 0;
  const size_t have = bytesPerChannel > 0 ? bytes.size() / (4 * size_t(bytesPerChannel)) : texels.size();
  return have >= n ? n : 0;
}

glm::vec4 Texture::texel(size_t index) const {
  if (bytesPerChannel == 0) return texels[index];
  glm::vec4 out;
  if (bytesPerChannel == 1) {
    const uint8_t* p = &bytes[index * 4];
    for (int c = 0; c < 4; ++c) out[c] = srgb && c < 3 ? srgbTable()[p[c]] : float(p[c]) / 255.0f;
    return out;
  }
  const uint8_t* p = &bytes[index * 8];
  for (int c = 0; c < 4; ++c) {
    const float v = float(unsigned(p[2 * c]) | (unsigned(p[2 * c + 1]) << 8)) / 65535.0f;
    out[c] = srgb && c < 3 ? srgbToLinear(v) : v;
  }
  return out;
}

}  // namespace deepref::renderer
