#include "deep/flatten.h"

#include <tbb/parallel_for.h>

#include <string>
#include <vector>

#include "common/error.h"

namespace deepref::deep {

namespace {

constexpr int kN = SubpixelMask::kSize;

Box2i scaled(const Box2i& b) {
  return {b.minX * kN, b.minY * kN, b.maxX * kN + kN - 1, b.maxY * kN + kN - 1};
}

}  // namespace

FlatPixel flattenSubpixel(const DeepSample* samples, size_t count, int bit, std::vector<DeepSample>& scratch) {
  scratch.clear();
  for (size_t i = 0; i < count; ++i) {
    if (!samples[i].mask.covers(bit)) continue;
    scratch.push_back(samples[i]);
    scratch.back().mask = SubpixelMask::empty();  // covers all of this one cell
  }
  return flattenPixel(scratch.data(), scratch.size());
}

FlatImage flattenSubpixels(const DeepImage& image) {
  const size_t cells = image.pixelCount() * SubpixelMask::kBits;
  if (cells > kMaxSubpixelCells)
    throw Error("subpixel view of a " + std::to_string(image.width()) + "x" + std::to_string(image.height()) +
                " image would hold " + std::to_string(cells) + " cells (limit " + std::to_string(kMaxSubpixelCells) +
                "); use a smaller image");
  FlatImage out(scaled(image.dataWindow()), scaled(image.displayWindow()), {"R", "G", "B", "A", "Z"});
  const Box2i& w = image.dataWindow();
  tbb::parallel_for(w.minY, w.maxY + 1, [&](int y) {
    std::vector<DeepSample> covering;
    for (int x = w.minX; x <= w.maxX; ++x) {
      const ConstPixelRef p = image.pixel(x, y);
      for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
        const FlatPixel f = flattenSubpixel(p.samples, p.count, bit, covering);
        const int cx = x * kN + bit % kN, cy = y * kN + (kN - 1 - bit / kN);
        const float v[5] = {f.r, f.g, f.b, f.a, f.z};
        for (size_t c = 0; c < 5; ++c) out.at(cx, cy, c) = v[c];
      }
    }
  });
  return out;
}

}  // namespace deepref::deep
