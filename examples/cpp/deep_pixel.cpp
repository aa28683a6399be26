// deep_pixel FILE.exr X Y: reads a deep OpenEXR file with deepref, prints the
// samples of pixel (X, Y) (absolute coordinates, y down) and the pixel
// flattened with the exact masked flattener and the legacy "over".
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: deep_pixel FILE.exr X Y\n");
    return 2;
  }
  try {
    using namespace deepref::deep;
    const DeepImage image = exr::readDeep(argv[1]);
    const int x = std::atoi(argv[2]), y = std::atoi(argv[3]);
    if (!image.dataWindow().contains(x, y)) {
      std::fprintf(stderr, "deep_pixel: (%d, %d) is outside the data window\n", x, y);
      return 1;
    }
    const ConstPixelRef p = image.pixel(x, y);
    std::printf("%s: %dx%d, %zu samples; pixel (%d, %d): %zu samples\n", argv[1], image.width(), image.height(),
                image.totalSamples(), x, y, p.count);
    for (size_t i = 0; i < p.count; ++i) {
      const DeepSample& s = p.samples[i];
      std::printf("  %zu: z %g zback %g rgba (%g, %g, %g, %g) mask %016llx (%d/64) flags 0x%x\n", i, s.z, s.zBack, s.r,
                  s.g, s.b, s.a, static_cast<unsigned long long>(s.mask.bits()), s.mask.count(), s.flags.bits());
    }
    const FlatPixel exact = flattenPixel(p.samples, p.count);
    const FlatPixel legacy = flattenPixelLegacy(p.samples, p.count);
    std::printf("exact  %g %g %g %g z %g\n", exact.r, exact.g, exact.b, exact.a, exact.z);
    std::printf("legacy %g %g %g %g z %g\n", legacy.r, legacy.g, legacy.b, legacy.a, legacy.z);
    return 0;
  } catch (const deepref::Error& e) {
    std::fprintf(stderr, "deep_pixel: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "deep_pixel: error: %s\n", e.what());
    return 1;
  }
}
