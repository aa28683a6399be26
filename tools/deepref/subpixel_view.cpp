#include "tools/deepref/subpixel_view.h"

#include <string>
#include <vector>

#include "common/error.h"
#include "deep/flatten.h"

namespace deepref::cli {

namespace {

constexpr int kN = deep::SubpixelMask::kSize;

deep::Box2i scaled(const deep::Box2i& b) {
  return {b.minX * kN, b.minY * kN, b.maxX * kN + kN - 1, b.maxY * kN + kN - 1};
}

}  // namespace

deep::FlatImage flattenSubpixels(const deep::DeepImage& image) {
  const size_t cells = image.pixelCount() * deep::SubpixelMask::kBits;
  if (cells > kMaxSubpixelCells)
    throw Error("subpixel view of a " + std::to_string(image.width()) + "x" + std::to_string(image.height()) +
                " image would hold " + std::to_string(cells) + " cells (limit " + std::to_string(kMaxSubpixelCells) +
                "); use a smaller image");
  deep::FlatImage out(scaled(image.dataWindow()), scaled(image.displayWindow()), {"R", "G", "B", "A", "Z"});
  std::vector<deep::DeepSample> covering;
  const deep::Box2i& w = image.dataWindow();
  for (int y = w.minY; y <= w.maxY; ++y) {
    for (int x = w.minX; x <= w.maxX; ++x) {
      const deep::ConstPixelRef p = image.pixel(x, y);
      for (int bit = 0; bit < deep::SubpixelMask::kBits; ++bit) {
        covering.clear();
        for (size_t i = 0; i < p.count; ++i) {
          if (!p.samples[i].mask.covers(bit)) continue;
          covering.push_back(p.samples[i]);
          covering.back().mask = deep::SubpixelMask::empty();  // now covers "all" of this one cell
        }
        const deep::FlatPixel f = deep::flattenPixel(covering.data(), covering.size());
        const int sx = bit % kN, sy = bit / kN;
        const int cx = x * kN + sx, cy = y * kN + (kN - 1 - sy);
        out.at(cx, cy, 0) = f.r;
        out.at(cx, cy, 1) = f.g;
        out.at(cx, cy, 2) = f.b;
        out.at(cx, cy, 3) = f.a;
        out.at(cx, cy, 4) = f.z;
      }
    }
  }
  return out;
}

}  // namespace deepref::cli
