#include "deep/mask.h"

#include <algorithm>
#include <cmath>

namespace deepref::deep {

SubpixelMask SubpixelMask::fromRasterPosition(float fx, float fy) {
  const int sx = std::clamp(static_cast<int>(std::floor(fx * kSize)), 0, kSize - 1);
  const int sy = kSize - 1 - std::clamp(static_cast<int>(std::floor(fy * kSize)), 0, kSize - 1);
  return cell(sx, sy);
}

}  // namespace deepref::deep
