#include "deep/pixel_work.h"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <string>

#include "common/error.h"

namespace deepref::deep {

namespace {

// -1, 0, 1 comparison of two floats' bit patterns.
int compareBits(float a, float b) {
  const uint32_t x = SubpixelMask::floatBits(a), y = SubpixelMask::floatBits(b);
  return x < y ? -1 : (x > y ? 1 : 0);
}

// Applies permutation `order` (new position -> old index) to one pixel's arrays.
template <typename T>
void permute(T* values, size_t width, const std::vector<size_t>& order) {
  if (width == 0) return;
  std::vector<T> copy(values, values + order.size() * width);
  for (size_t i = 0; i < order.size(); ++i)
    std::copy_n(copy.data() + order[i] * width, width, values + i * width);
}

std::vector<size_t> sortedOrder(const DeepSample* s, const float* e, const uint32_t* ids, size_t n, size_t ne,
                                size_t ni) {
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return sampleTotalLess(s[a], e + a * ne, ids + a * ni, s[b], e + b * ne, ids + b * ni, ne, ni);
  });
  return order;
}

}  // namespace

bool sampleTotalLess(const DeepSample& x, const float* xe, const uint32_t* xi, const DeepSample& y,
                     const float* ye, const uint32_t* yi, size_t extraCount, size_t idCount) {
  if (x.z != y.z) return x.z < y.z;
  if (x.zBack != y.zBack) return x.zBack < y.zBack;
  const float xs[] = {x.z, x.zBack, x.a, x.r, x.g, x.b};
  const float ys[] = {y.z, y.zBack, y.a, y.r, y.g, y.b};
  for (int i = 0; i < 6; ++i)
    if (int c = compareBits(xs[i], ys[i])) return c < 0;
  if (x.flags.bits() != y.flags.bits()) return x.flags.bits() < y.flags.bits();
  if (x.mask.bits() != y.mask.bits()) return x.mask.bits() < y.mask.bits();
  for (size_t c = 0; c < extraCount; ++c)
    if (int d = compareBits(xe[c], ye[c])) return d < 0;
  for (size_t c = 0; c < idCount; ++c)
    if (xi[c] != yi[c]) return xi[c] < yi[c];
  return false;
}

void PixelWork::push(const DeepSample& s, const float* extraValues, const uint32_t* idValues) {
  samples.push_back(s);
  for (size_t c = 0; c < extraCount; ++c) extras.push_back(extraValues ? extraValues[c] : 0.0f);
  for (size_t c = 0; c < idCount; ++c) ids.push_back(idValues ? idValues[c] : 0u);
}

void PixelWork::pushPixel(ConstPixelRef p) {
  if (p.extraCount != extraCount || p.idCount != idCount)
    throw Error("PixelWork: channel layout mismatch (" + std::to_string(p.extraCount) + " AOVs and " +
                std::to_string(p.idCount) + " ids, expected " + std::to_string(extraCount) + " and " +
                std::to_string(idCount) + ")");
  for (size_t s = 0; s < p.count; ++s) push(p.samples[s], p.extras + s * extraCount, p.ids + s * idCount);
}

bool PixelWork::sameChannels(size_t i, size_t k) const {
  for (size_t c = 0; c < extraCount; ++c)
    if (SubpixelMask::floatBits(extras[i * extraCount + c]) != SubpixelMask::floatBits(extras[k * extraCount + c])) return false;
  for (size_t c = 0; c < idCount; ++c)
    if (ids[i * idCount + c] != ids[k * idCount + c]) return false;
  return true;
}

void PixelWork::sort() {
  if (samples.size() < 2) return;
  const std::vector<size_t> order =
      sortedOrder(samples.data(), extras.data(), ids.data(), samples.size(), extraCount, idCount);
  permute(samples.data(), 1, order);
  permute(extras.data(), extraCount, order);
  permute(ids.data(), idCount, order);
}

void sortPixel(PixelRef p) {
  if (p.count < 2) return;
  const std::vector<size_t> order = sortedOrder(p.samples, p.extras, p.ids, p.count, p.extraCount, p.idCount);
  permute(p.samples, 1, order);
  permute(p.extras, p.extraCount, order);
  permute(p.ids, p.idCount, order);
}

DeepImage assemble(const DeepImage& like, const std::vector<PixelWork>& pixels) {
  DeepImage out(like.dataWindow(), like.displayWindow(), like.layout());
  if (pixels.size() != out.pixelCount())
    throw Error("assemble: " + std::to_string(pixels.size()) + " pixels for a " + std::to_string(out.width()) +
                "x" + std::to_string(out.height()) + " data window");
  std::vector<uint32_t> counts(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) counts[i] = static_cast<uint32_t>(pixels[i].size());
  out.setSampleCounts(counts);
  const size_t ne = like.layout().extraChannels.size(), ni = like.layout().idChannels.size();
  for (size_t i = 0; i < pixels.size(); ++i) {
    const PixelWork& w = pixels[i];
    if (w.extraCount != ne || w.idCount != ni) throw Error("assemble: pixel channel layout differs from the image's");
    PixelRef p = out.pixel(i);
    std::copy(w.samples.begin(), w.samples.end(), p.samples);
    std::copy(w.extras.begin(), w.extras.end(), p.extras);
    std::copy(w.ids.begin(), w.ids.end(), p.ids);
  }
  out.attributes() = like.attributes();
  out.idManifest() = like.idManifest();
  return out;
}

}  // namespace deepref::deep
