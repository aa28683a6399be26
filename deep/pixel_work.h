// A growable buffer for one pixel's samples with their AOV and ID values, and
// the unique total sample order. Image operations (merge, tidy, holdout, edit,
// defocus) build each output pixel in a PixelWork, in parallel, and assemble
// the image from them afterwards, so results never depend on thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "deep/image.h"

namespace deepref::deep {

struct PixelWork {
  size_t extraCount = 0;
  size_t idCount = 0;
  std::vector<DeepSample> samples;
  std::vector<float> extras;   ///< size() * extraCount, sample-major
  std::vector<uint32_t> ids;   ///< size() * idCount, sample-major

  explicit PixelWork(size_t extras = 0, size_t idCount = 0) : extraCount(extras), idCount(idCount) {}

  size_t size() const { return samples.size(); }
  void clear() { samples.clear(); extras.clear(); ids.clear(); }
  /// Appends a sample; null `extraValues` / `idValues` append zeros.
  void push(const DeepSample& s, const float* extraValues = nullptr, const uint32_t* idValues = nullptr);
  /// Appends every sample of a pixel with the same channel layout.
  void pushPixel(ConstPixelRef p);
  const float* extrasOf(size_t i) const { return extras.data() + i * extraCount; }
  const uint32_t* idsOf(size_t i) const { return ids.data() + i * idCount; }
  /// True when samples i and k carry bit-identical AOV values and equal ids.
  bool sameChannels(size_t i, size_t k) const;
  /// Sorts into the unique total order of sampleTotalLess().
  void sort();
};

/// The unique sample order: (z, zBack) numerically, then every other value of
/// the sample, its AOVs and ids by bit pattern. NaN depths must be removed first.
bool sampleTotalLess(const DeepSample& x, const float* xe, const uint32_t* xi, const DeepSample& y,
                     const float* ye, const uint32_t* yi, size_t extraCount, size_t idCount);

/// Sorts one pixel of an image in place in the order of sampleTotalLess().
void sortPixel(PixelRef p);

/// Builds an image with `like`'s windows, layout, attributes and id manifest
/// from one PixelWork per pixel of its data window (row-major). Tidy flag clear.
DeepImage assemble(const DeepImage& like, const std::vector<PixelWork>& pixels);

}  // namespace deepref::deep
