#include "python/subpixels.h"

#include <tbb/parallel_for.h>

#include <string>
#include <vector>

#include "common/error.h"
#include "deep/flatten.h"

namespace deepref::python {

namespace {

constexpr int kN = deep::SubpixelMask::kSize;
constexpr size_t kMaxCells = size_t{1} << 24;

deep::Box2i scaled(const deep::Box2i& b) {
  return {b.minX * kN, b.minY * kN, b.maxX * kN + kN - 1, b.maxY * kN + kN - 1};
}

}  // namespace

deep::FlatImage flattenSubpixels(const deep::DeepImage& image) {
  const size_t cells = image.pixelCount() * deep::SubpixelMask::kBits;
  if (cells > kMaxCells)
    throw Error("subpixel view of a " + std::to_string(image.width()) + "x" + std::to_string(image.height()) +
                " image would hold " + std::to_string(cells) + " cells (limit " + std::to_string(kMaxCells) +
                "); use a smaller image");
  deep::FlatImage out(scaled(image.dataWindow()), scaled(image.displayWindow()), {"R", "G", "B", "A", "Z"});
  const deep::Box2i& w = image.dataWindow();
  tbb::parallel_for(w.minY, w.maxY + 1, [&](int y) {
    std::vector<deep::DeepSample> covering;
    for (int x = w.minX; x <= w.maxX; ++x) {
      const deep::ConstPixelRef p = image.pixel(x, y);
      for (int bit = 0; bit < deep::SubpixelMask::kBits; ++bit) {
        covering.clear();
        for (size_t i = 0; i < p.count; ++i) {
          if (!p.samples[i].mask.covers(bit)) continue;
          covering.push_back(p.samples[i]);
          covering.back().mask = deep::SubpixelMask::empty();  // covers all of this one cell
        }
        const deep::FlatPixel f = deep::flattenPixel(covering.data(), covering.size());
        const int cx = x * kN + bit % kN, cy = y * kN + (kN - 1 - bit / kN);
        const float v[5] = {f.r, f.g, f.b, f.a, f.z};
        for (size_t c = 0; c < 5; ++c) out.at(cx, cy, c) = v[c];
      }
    }
  });
  return out;
}

}  // namespace deepref::python
