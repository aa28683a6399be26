// Sample statistics of a deep image for `deepref info`: how many samples, how
// they spread over pixels, their depth range, masks and flags. One pass over
// the samples; the text and JSON outputs both print this one struct.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "deep/image.h"

namespace deepref::cli {

struct ImageStats {
  /// Buckets of samples per pixel: 0, 1, 2, 3, 4, 5-8, 9-16, 17+.
  static constexpr size_t kBuckets = 8;
  static const std::array<const char*, kBuckets> kBucketLabels;

  size_t pixels = 0;
  size_t totalSamples = 0;
  uint32_t minPerPixel = 0, maxPerPixel = 0;
  double meanPerPixel = 0.0;
  std::array<size_t, kBuckets> histogram{};

  /// Finite depths only; `haveZ` / `haveZBack` are false when no sample has one.
  bool haveZ = false, haveZBack = false;
  float zMin = 0, zMax = 0, zBackMin = 0, zBackMax = 0;
  size_t nonFiniteDepths = 0;  ///< samples whose Z or ZBack is NaN or infinite
  size_t pointSamples = 0;     ///< Z >= ZBack
  size_t volumeSamples = 0;    ///< Z < ZBack

  size_t maskEmpty = 0;     ///< mask 0: no subpixel information (covers all)
  size_t maskNonEmpty = 0;  ///< any bit set
  size_t maskFull = 0;      ///< all 64 bits set

  size_t hardSurface = 0, volumetric = 0, matte = 0, additive = 0;
  size_t partial = 0;        ///< a partial-coverage count is set (0xFF00)
  size_t unknownFlags = 0;   ///< bits outside SampleFlags::kKnownBits
};

/// Bucket index of a pixel holding `count` samples.
size_t histogramBucket(uint32_t count);

/// Gathers the statistics of every sample of `image`. Pure and thread safe.
ImageStats computeStats(const deep::DeepImage& image);

}  // namespace deepref::cli
