// The clustering error bound (deep::clusterPixelBounded, docs/clustering.md
// "The error bound"): pixels built so that plain clustering misses the bound
// (overlapping transparent surfaces, a volume crossing a surface, colours that
// vary across the pixel) and random fragment sets, all compared with the
// per-ray beauty of tests/cluster_synthetic.h (written independently of deep/).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "deep/cluster.h"
#include "deep/flatten.h"
#include "tests/cluster_synthetic.h"

namespace deepref {
namespace {

using deep::Fragment;
using deep::SampleFlags;

Fragment surface(int cell, uint16_t hit, float z, float r, float g, float b, float a) {
  Fragment f;
  f.cell = static_cast<uint8_t>(cell);
  f.hit = hit;
  f.z = f.zBack = z;
  f.r = r, f.g = g, f.b = b, f.a = a;
  f.nz = 1.0f;
  f.objectId = 1;
  f.flags = SampleFlags(SampleFlags::kHardSurface);
  return f;
}

double largestError(const deep::FlatPixel& f, const testing::Rgba& want) {
  return std::max({std::fabs(f.r - want.r), std::fabs(f.g - want.g), std::fabs(f.b - want.b),
                   std::fabs(f.a - want.a)});
}

/// Plain clustering misses `bound` on `fragments`; the bounded clustering holds it
/// against the independent per-ray beauty and says it refined the pixel.
void expectRefinedWithin(const std::vector<Fragment>& fragments, deep::ClusterSettings settings, float bound) {
  settings.maxError = bound;
  const testing::Rgba want = testing::perRayBeauty(fragments, settings.raysPerCell);
  deep::ClusteredPixel plain;
  deep::clusterPixel(fragments.data(), fragments.size(), settings, plain);
  const double before = largestError(deep::flattenPixel(plain.samples.data(), plain.samples.size()), want);
  EXPECT_GT(before, bound) << "the case must defeat plain clustering";
  const float target[4] = {float(want.r), float(want.g), float(want.b), float(want.a)};
  deep::ClusteredPixel out;
  const deep::BoundOutcome o = deep::clusterPixelBounded(fragments.data(), fragments.size(), settings, target, out);
  const double after = largestError(deep::flattenPixel(out.samples.data(), out.samples.size()), want);
  // 1e-7: the target is the beauty rounded to float, as the film stores it.
  EXPECT_LE(after, bound + 1e-7) << "before " << before << ", level " << o.level;
  EXPECT_GT(o.level, 0);
  EXPECT_EQ(o.firstSamples, plain.samples.size());
  EXPECT_GT(out.samples.size(), plain.samples.size());
  EXPECT_LT(out.samples.size(), fragments.size() + 1);  // never more than unclustered (n = 1)
}

// A transparent film over a transparent backdrop 2% behind it (one cluster each):
// the film's alpha and the backdrop's colour vary together across the cells, so
// the mean of the products is not the product of the means.
TEST(ClusterBound, OverlappingTransparentSurfaces) {
  std::vector<Fragment> f;
  for (int cell = 0; cell < 64; ++cell) {
    const float t = (cell % 8) / 7.0f;  // 0 .. 1 across the pixel
    const float a = 0.3f + 0.04f * t, back = 0.5f + 0.04f * t;
    f.push_back(surface(cell, 0, 2.0f, 0.2f * a, 0.2f * a, 0.2f * a, a));
    f.push_back(surface(cell, 1, 2.04f, back * 0.6f, 0.1f, 0.6f * (1 - back), 0.6f));
  }
  expectRefinedWithin(f, deep::ClusterSettings{}, 1e-4f);
  deep::ClusterSettings loose;
  loose.colorTolerance = 0.3f;
  for (Fragment& x : f) x.r *= (x.hit == 1 ? 1.0f + 0.9f * (x.cell % 8) / 7.0f : 1.0f);
  expectRefinedWithin(f, loose, 1e-3f);
}

// A fog slab [1, 3] in front of an opaque wall whose depth runs through it across
// the pixel: each cell's fog piece ends at the wall, the pieces cluster into one
// range sample, and the walls inside that range cut it where no cell's fog does.
TEST(ClusterBound, VolumeCrossingASurface) {
  std::vector<Fragment> f;
  for (int cell = 0; cell < 64; ++cell) {
    const float wall = 1.6f + 1.2f * (cell % 8) / 7.0f;
    Fragment fog;
    fog.cell = static_cast<uint8_t>(cell);
    fog.z = 1.0f, fog.zBack = wall;
    fog.a = 1.0f - std::exp(-0.8f * (wall - 1.0f));
    fog.r = fog.g = fog.b = 0.8f * fog.a;
    fog.objectId = 2;
    f.push_back(fog);
    f.push_back(surface(cell, 1, wall, 0.9f, 0.2f, 0.1f, 1.0f));
  }
  expectRefinedWithin(f, deep::ClusterSettings{}, 1e-3f);
}

// A half-transparent surface over an opaque one, both lit so that colour and
// alpha change across the pixel within the colour tolerance, with four rays per cell.
TEST(ClusterBound, ColoursVaryingAcrossThePixelFourRaysPerCell) {
  std::vector<Fragment> f;
  for (int cell = 0; cell < 64; ++cell)
    for (int ray = 0; ray < 4; ++ray) {
      const float t = ((cell % 8) * 4 + ray) / 31.0f, s = (cell / 8) / 7.0f;
      const float a = 0.5f + 0.045f * t;
      Fragment front = surface(cell, 0, 3.0f + 0.01f * s, a * (0.6f + 0.04f * s), a * 0.3f, a * 0.2f, a);
      Fragment back = surface(cell, 1, 3.1f, 0.7f + 0.045f * t, 0.2f, 0.1f + 0.04f * s, 1.0f);
      front.ray = back.ray = static_cast<uint8_t>(ray);
      f.push_back(front), f.push_back(back);
    }
  deep::ClusterSettings settings;
  settings.raysPerCell = 4;
  expectRefinedWithin(f, settings, 1e-4f);
}

// Random fragment sets (surfaces, mattes, volumes, several rays per cell): the
// bound holds on every one, at the default and at 1e-4, and maxError 0 gives
// the unclustered output.
TEST(ClusterBound, HoldsOnRandomPixels) {
  const std::vector<testing::SyntheticOptions> kinds = [] {
    std::vector<testing::SyntheticOptions> k(4);
    k[1].volumes = k[1].mattes = true;
    k[2].raysPerCell = 4, k[2].quantiseDepths = true;
    k[3].raysPerCell = 2, k[3].unalignedVolumes = true;
    return k;
  }();
  int refined = 0;
  for (size_t kind = 0; kind < kinds.size(); ++kind)
    for (uint32_t seed = 1; seed <= 20; ++seed)
      for (float bound : {1e-3f, 1e-4f}) {
        const std::vector<Fragment> f = testing::syntheticFragments(seed, kinds[kind]);
        deep::ClusterSettings settings;
        settings.raysPerCell = kinds[kind].raysPerCell;
        settings.colorTolerance = 0.2f;  // loose, so that the first clustering often misses
        settings.maxError = bound;
        const testing::Rgba want = testing::perRayBeauty(f, settings.raysPerCell);
        const float target[4] = {float(want.r), float(want.g), float(want.b), float(want.a)};
        deep::ClusteredPixel out;
        const deep::BoundOutcome o = deep::clusterPixelBounded(f.data(), f.size(), settings, target, out);
        const double e = largestError(deep::flattenPixel(out.samples.data(), out.samples.size()), want);
        // Unclustered output (level 4) is exact only to float round-off.
        EXPECT_LE(e, bound + (o.level == 4 ? 1e-6 : 1e-7)) << "kind " << kind << " seed " << seed;
        refined += o.level > 0;
      }
  EXPECT_GT(refined, 20) << "the random sets must exercise the refinement";
}

TEST(ClusterBound, ZeroBoundGivesTheUnclusteredOutput) {
  const std::vector<Fragment> f = testing::syntheticFragments(7, testing::SyntheticOptions{});
  deep::ClusterSettings settings;
  settings.maxError = 0.0f;
  deep::ClusterSettings off = settings;
  off.enabled = false;
  deep::ClusteredPixel bounded, unclustered;
  const float target[4] = {0, 0, 0, 0};
  deep::clusterPixelBounded(f.data(), f.size(), settings, target, bounded);
  deep::clusterPixel(f.data(), f.size(), off, unclustered);
  ASSERT_EQ(bounded.samples.size(), unclustered.samples.size());
  EXPECT_EQ(bounded.samples.size(), f.size());
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(bounded.samples[i].z, unclustered.samples[i].z);
}

// Depth bands: an opaque plane tilted across the pixel (depth 4.0 to 4.063, one cluster
// at the default 5% tolerance) becomes one sample without bands and, with bands of
// 0.5% of z (0.02 here), samples no wider than a band that still cover every cell once.
TEST(ClusterBound, DepthBandsLimitEachHardSurfaceRange) {
  std::vector<Fragment> f;
  for (int cell = 0; cell < 64; ++cell) f.push_back(surface(cell, 0, 4.0f + 0.009f * (cell % 8), 0.5f, 0.5f, 0.5f, 1.0f));
  deep::ClusterSettings settings;
  deep::ClusteredPixel out;
  deep::clusterPixel(f.data(), f.size(), settings, out);
  ASSERT_EQ(out.samples.size(), 1u);
  EXPECT_NEAR(out.samples[0].zBack - out.samples[0].z, 0.063f, 1e-6f);
  settings.depthBand = 0.005f;
  deep::clusterPixel(f.data(), f.size(), settings, out);
  // Columns k at 4.0 + 0.009 k fall in bands floor(0.009 k / 0.02): {0,1,2} {3,4} {5,6} {7},
  // 8 rows each; sorted by depth.
  ASSERT_EQ(out.samples.size(), 4u);
  const int cells[4] = {24, 16, 16, 8};
  uint64_t covered = 0;
  for (size_t k = 0; k < 4; ++k) {
    const deep::DeepSample& s = out.samples[k];
    EXPECT_LE(s.zBack - s.z, 0.005f * 4.0f);
    EXPECT_EQ(covered & s.mask.bits(), 0u);
    covered |= s.mask.bits();
    EXPECT_EQ(s.mask.count(), cells[k]);
  }
  EXPECT_EQ(covered, ~uint64_t{0});
}

}  // namespace
}  // namespace deepref
