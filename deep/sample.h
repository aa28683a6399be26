// One masked deep sample: depth range, premultiplied colour and alpha, the
// subpixel mask and the flags. AOV and ID channels live beside the samples in
// DeepImage (see image.h) so that this struct stays small and fixed.
#pragma once

#include "deep/flags.h"
#include "deep/mask.h"

namespace deepref::deep {

struct DeepSample {
  float z = 0.0f;      ///< front depth: camera-space distance along the view axis
  float zBack = 0.0f;  ///< back depth; z >= zBack means a point at z
  float r = 0.0f;      ///< premultiplied colour
  float g = 0.0f;
  float b = 0.0f;
  float a = 0.0f;      ///< alpha in [0,1] of each subpixel the sample covers
  SubpixelMask mask;   ///< all bits off = covers every subpixel (legacy)
  SampleFlags flags;

  /// True for a point sample (z >= zBack, or a NaN range).
  bool isPoint() const { return !(z < zBack); }
};

/// Orders samples by (z, zBack): the order OpenEXR's "sorted" deepImageState means.
inline bool sampleDepthLess(const DeepSample& x, const DeepSample& y) {
  return x.z < y.z || (x.z == y.z && x.zBack < y.zBack);
}

}  // namespace deepref::deep
