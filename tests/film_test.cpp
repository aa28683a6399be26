// renderer/film: the beauty of rays with one fragment (the film's written-out case)
// against compositeRay() of the same fragment, bit for bit: opaque, partly transparent,
// alpha 0, below 0 and above 1, mattes, volume pieces, -0 colours; and addComposites()
// against endRays() over the same rays.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "renderer/film.h"

namespace {

using deepref::deep::Fragment;
using deepref::deep::SampleFlags;

uint32_t bitsOf(float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

TEST(PixelFilm, OneFragmentRaysCompositeAsCompositeRay) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float alphas[] = {1.0f, 0.5f, 0.0f, -0.25f, 1.5f, 1e-30f};
  const uint32_t flags[] = {SampleFlags::kHardSurface, SampleFlags::kHardSurface | SampleFlags::kMatte, 0u,
                            SampleFlags::kMatte};
  deepref::deep::ClusterSettings settings;
  deepref::renderer::PixelFilm film(settings);
  for (int pixel = 0; pixel < 200; ++pixel) {
    film.begin();
    double sum[4] = {0, 0, 0, 0};
    float nearest = 0.0f;
    bool hasZ = false;
    for (int cell = 0; cell < 64; ++cell) {
      const size_t first = film.fragments().size();
      if (u(rng) < 0.8f) {
        Fragment f;
        f.cell = static_cast<uint8_t>(cell);
        f.z = 1.0f + u(rng);
        f.flags = SampleFlags(flags[rng() % 4]);
        f.zBack = f.flags.hardSurface() ? f.z : f.z + u(rng);
        f.a = alphas[rng() % 6];
        f.r = u(rng) < 0.1f ? -0.0f : f.a * u(rng), f.g = f.a * u(rng), f.b = f.a * u(rng);
        film.fragments().push_back(f);
        const deepref::renderer::RayComposite c = deepref::renderer::compositeRay(&f, 1);
        sum[0] += c.r, sum[1] += c.g, sum[2] += c.b, sum[3] += c.a;
        if (c.hasZ) nearest = hasZ ? std::min(nearest, c.z) : c.z, hasZ = true;
      }
      film.endRay(first);
    }
    deepref::renderer::FilmPixel out;
    film.finish(64, out);
    for (int c = 0; c < 4; ++c)
      ASSERT_EQ(bitsOf(out.beauty[c]), bitsOf(static_cast<float>(sum[c] / 64.0))) << "pixel " << pixel << " channel " << c;
    ASSERT_EQ(bitsOf(out.beauty[4]), bitsOf(hasZ ? nearest : std::numeric_limits<float>::infinity())) << pixel;
  }
}

// addComposites() of each ray's compositeRay() against endRays() over the same fragments:
// the same beauty bit for bit. Rays of 0 to 5 fragments, hard surfaces and volume pieces.
TEST(PixelFilm, AddedCompositesGiveTheBeautyOfEndRays) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  deepref::deep::ClusterSettings settings;
  deepref::renderer::PixelFilm byRays(settings), byComposites(settings);
  for (int pixel = 0; pixel < 100; ++pixel) {
    byRays.begin();
    byComposites.begin();
    std::vector<size_t> ends;
    std::vector<deepref::renderer::RayComposite> composites;
    for (int ray = 0; ray < 64; ++ray) {
      const size_t first = byRays.fragments().size();
      for (size_t k = rng() % 6; k > 0; --k) {
        Fragment f;
        f.cell = static_cast<uint8_t>(ray);
        f.z = 1.0f + static_cast<float>(k) * u(rng);
        f.flags = SampleFlags((rng() % 3 ? SampleFlags::kHardSurface : 0u) | (rng() % 4 ? 0u : SampleFlags::kMatte));
        f.zBack = f.flags.hardSurface() ? f.z : f.z + u(rng);
        f.a = u(rng);
        f.r = f.a * u(rng), f.g = f.a * u(rng), f.b = f.a * u(rng);
        byRays.fragments().push_back(f);
        byComposites.fragments().push_back(f);
      }
      ends.push_back(byRays.fragments().size());
      composites.push_back(deepref::renderer::compositeRay(byRays.fragments().data() + first, ends.back() - first));
    }
    byRays.endRays(0, ends.data(), ends.size());
    byComposites.addComposites(composites.data(), composites.size());
    deepref::renderer::FilmPixel a, b;
    byRays.finish(64, a);
    byComposites.finish(64, b);
    for (int c = 0; c < 5; ++c) ASSERT_EQ(bitsOf(a.beauty[c]), bitsOf(b.beauty[c])) << "pixel " << pixel << " channel " << c;
  }
}

}  // namespace
