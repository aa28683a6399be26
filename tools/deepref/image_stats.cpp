#include "tools/deepref/image_stats.h"

#include <algorithm>
#include <cmath>

namespace deepref::cli {

const std::array<const char*, ImageStats::kBuckets> ImageStats::kBucketLabels = {"0", "1", "2",   "3",
                                                                                 "4", "5-8", "9-16", "17+"};

size_t histogramBucket(uint32_t count) {
  if (count <= 4) return count;
  if (count <= 8) return 5;
  if (count <= 16) return 6;
  return 7;
}

ImageStats computeStats(const deep::DeepImage& image) {
  ImageStats s;
  s.pixels = image.pixelCount();
  s.totalSamples = image.totalSamples();
  const std::vector<uint32_t>& counts = image.sampleCounts();
  if (!counts.empty()) {
    s.minPerPixel = *std::min_element(counts.begin(), counts.end());
    s.maxPerPixel = *std::max_element(counts.begin(), counts.end());
    for (uint32_t c : counts) ++s.histogram[histogramBucket(c)];
  }
  s.meanPerPixel = s.pixels ? static_cast<double>(s.totalSamples) / static_cast<double>(s.pixels) : 0.0;

  for (const deep::DeepSample& x : image.allSamples()) {
    const bool zFinite = std::isfinite(x.z), zBackFinite = std::isfinite(x.zBack);
    if (!zFinite || !zBackFinite) ++s.nonFiniteDepths;
    if (zFinite) {
      s.zMin = s.haveZ ? std::min(s.zMin, x.z) : x.z;
      s.zMax = s.haveZ ? std::max(s.zMax, x.z) : x.z;
      s.haveZ = true;
    }
    if (zBackFinite) {
      s.zBackMin = s.haveZBack ? std::min(s.zBackMin, x.zBack) : x.zBack;
      s.zBackMax = s.haveZBack ? std::max(s.zBackMax, x.zBack) : x.zBack;
      s.haveZBack = true;
    }
    if (x.isPoint()) ++s.pointSamples;
    else ++s.volumeSamples;

    if (x.mask.isEmpty()) ++s.maskEmpty;
    else ++s.maskNonEmpty;
    if (x.mask.isFull()) ++s.maskFull;

    const deep::SampleFlags f = x.flags;
    if (f.hardSurface()) ++s.hardSurface;
    else ++s.volumetric;
    if (f.matte()) ++s.matte;
    if (f.additive()) ++s.additive;
    if (f.coverageCount() > 0) ++s.partial;
    if (f.bits() & ~deep::SampleFlags::kKnownBits) ++s.unknownFlags;
  }
  return s;
}

}  // namespace deepref::cli
