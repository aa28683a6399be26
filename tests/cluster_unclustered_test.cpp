// The unclustered path of deep::clusterPixel (one sample per fragment): it must
// flatten to the per-ray beauty, for one ray per cell and for several.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "deep/cluster.h"
#include "common/error.h"
#include "deep/flatten.h"
#include "tests/cluster_synthetic.h"
#include "tests/test_support.h"

namespace deepref::deep {
namespace {

using testing::flattenClustered;
using testing::perRayBeauty;
using testing::Rgba;
using testing::SyntheticOptions;
using testing::syntheticFragments;

ClusterSettings unclustered(int raysPerCell) {
  ClusterSettings s;
  s.enabled = false;
  s.raysPerCell = raysPerCell;
  return s;
}

void expectFlatNear(const FlatPixel& got, const Rgba& want, double tolerance, const std::string& what) {
  EXPECT_NEAR(got.r, want.r, tolerance) << what;
  EXPECT_NEAR(got.g, want.g, tolerance) << what;
  EXPECT_NEAR(got.b, want.b, tolerance) << what;
  EXPECT_NEAR(got.a, want.a, tolerance) << what;
}

TEST(ClusterPixelUnclustered, MakesOneSamplePerFragmentWithItsCellBit) {
  Fragment f;
  f.cell = 37, f.z = 2.5f, f.zBack = 2.5f, f.r = 0.1f, f.g = 0.2f, f.b = 0.3f, f.a = 0.4f;
  f.objectId = 7, f.flags = SampleFlags(SampleFlags::kHardSurface);
  Fragment v = f;
  v.cell = 2, v.z = 1.0f, v.zBack = 1.5f, v.flags = SampleFlags(), v.objectId = 8;
  const Fragment in[] = {f, v};
  ClusteredPixel out;
  clusterPixel(in, 2, unclustered(1), out);
  ASSERT_EQ(out.samples.size(), 2u);
  // Sorted by z: the volume piece (z 1) first.
  EXPECT_EQ(out.samples[0].mask.bits(), uint64_t{1} << 2);
  EXPECT_EQ(out.samples[0].z, 1.0f);
  EXPECT_EQ(out.samples[0].zBack, 1.5f);
  EXPECT_EQ(out.samples[0].flags.bits(), 0u);
  EXPECT_EQ(out.objectIds[0], 8u);
  EXPECT_EQ(out.samples[1].mask.bits(), uint64_t{1} << 37);
  EXPECT_EQ(out.samples[1].a, 0.4f);
  EXPECT_EQ(out.samples[1].b, 0.3f);
  EXPECT_EQ(out.samples[1].flags.bits(), SampleFlags::kHardSurface);
  EXPECT_EQ(out.objectIds[1], 7u);
  EXPECT_EQ(out.fragmentSample, (std::vector<int32_t>{1, 0}));
}

TEST(ClusterPixelUnclustered, FlattensToPerRayBeautyWithOneRayPerCell) {
  SyntheticOptions o;
  o.volumes = true;
  o.mattes = true;
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const std::vector<Fragment> fragments = syntheticFragments(seed, o);
    ClusteredPixel out;
    clusterPixel(fragments.data(), fragments.size(), unclustered(1), out);
    EXPECT_EQ(out.samples.size(), fragments.size());
    expectFlatNear(flattenClustered(out), perRayBeauty(fragments, 1), 1e-6, "seed " + std::to_string(seed));
  }
}

TEST(ClusterPixelUnclustered, FlattensToPerRayBeautyWithFourRaysPerCell) {
  // Rays of one cell hit different surfaces at different depths, and (depths on
  // a grid) also coincide; shares must make the flattened cell their mean.
  SyntheticOptions o;
  o.raysPerCell = 4;
  o.quantiseDepths = true;
  o.mattes = true;
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const std::vector<Fragment> fragments = syntheticFragments(seed, o);
    ClusteredPixel out;
    clusterPixel(fragments.data(), fragments.size(), unclustered(4), out);
    expectFlatNear(flattenClustered(out), perRayBeauty(fragments, 4), 1e-6, "seed " + std::to_string(seed));
  }
}

TEST(ClusterPixelUnclustered, FlattensAlignedVolumePiecesWithFourRaysPerCell) {
  SyntheticOptions o;
  o.raysPerCell = 4;
  o.volumes = true;
  for (uint32_t seed = 100; seed <= 110; ++seed) {
    const std::vector<Fragment> fragments = syntheticFragments(seed, o);
    ClusteredPixel out;
    clusterPixel(fragments.data(), fragments.size(), unclustered(4), out);
    expectFlatNear(flattenClustered(out), perRayBeauty(fragments, 4), 1e-6, "seed " + std::to_string(seed));
  }
}

TEST(ClusterPixelUnclustered, FlattensUnalignedVolumePiecesWithFourRaysPerCell) {
  // Each ray's slab starts and ends at its own depths and other rays' surfaces
  // lie inside it: the pieces are cut at every depth boundary of the cell.
  SyntheticOptions o;
  o.raysPerCell = 4;
  o.maxHits = 2;
  o.unalignedVolumes = true;
  for (uint32_t seed = 200; seed <= 210; ++seed) {
    const std::vector<Fragment> fragments = syntheticFragments(seed, o);
    ClusteredPixel out;
    clusterPixel(fragments.data(), fragments.size(), unclustered(4), out);
    expectFlatNear(flattenClustered(out), perRayBeauty(fragments, 4), 1e-6, "seed " + std::to_string(seed));
    for (size_t i = 1; i < out.samples.size(); ++i)
      ASSERT_FALSE(sampleDepthLess(out.samples[i], out.samples[i - 1])) << i;
  }
}

TEST(ClusterPixelUnclustered, PartialCoverageWithFourRaysPerCell) {
  // Cell 0 only: ray 0 hits opaque red at z 1, rays 1..3 opaque blue at z 2.
  // Per-ray mean of the cell: 1/4 red + 3/4 blue, alpha 1; the pixel is that / 64.
  std::vector<Fragment> fragments;
  for (int ray = 0; ray < 4; ++ray) {
    Fragment f;
    f.cell = 0, f.ray = static_cast<uint8_t>(ray), f.a = 1.0f;
    f.flags = SampleFlags(SampleFlags::kHardSurface);
    if (ray == 0) {
      f.z = f.zBack = 1.0f, f.r = 1.0f, f.objectId = 1;
    } else {
      f.z = f.zBack = 2.0f, f.b = 1.0f, f.objectId = 2;
    }
    fragments.push_back(f);
  }
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), unclustered(4), out);
  const FlatPixel p = flattenClustered(out);
  EXPECT_NEAR(p.r, 0.25 / 64, 1e-7);
  EXPECT_NEAR(p.g, 0.0, 1e-7);
  EXPECT_NEAR(p.b, 0.75 / 64, 1e-7);
  EXPECT_NEAR(p.a, 1.0 / 64, 1e-7);
  // The red hit's share is a quarter of the cell: a plain sample (a visibility share is one
  // layer of the cell's "over" chain, not a coverage fraction; docs/clustering.md), colour and
  // alpha times 1/4.
  ASSERT_EQ(out.samples.size(), 2u);
  EXPECT_EQ(out.samples[0].z, 1.0f);
  EXPECT_FALSE(out.samples[0].flags.additive());
  EXPECT_EQ(out.samples[0].flags.coverageCount(), 0);
  EXPECT_FLOAT_EQ(out.samples[0].a, 0.25f);
  // Each blue hit: H = 1 on its ray against a cell mean of 3/4 in front of z 2, so a share
  // of 1/3. The three coincide in one cell and are of one object: summed into one plain
  // sample of alpha 1 (the contract would merge three plain samples by OpenEXR's rule, and
  // OpenDCX composites coincident ones in stored order), which holds all three fragments.
  EXPECT_EQ(out.samples[1].z, 2.0f);
  EXPECT_FLOAT_EQ(out.samples[1].a, 1.0f);
  EXPECT_FLOAT_EQ(out.samples[1].b, 1.0f);
  EXPECT_FALSE(out.samples[1].flags.additive());
  EXPECT_EQ(out.samples[1].flags.coverageCount(), 0);
  for (size_t i = 0; i < fragments.size(); ++i) EXPECT_EQ(out.fragmentSample[i], fragments[i].ray == 0 ? 0 : 1) << i;
}

TEST(ClusterPixelUnclustered, CoincidentSharesOfDifferentObjectsGetCountsSummingTo256) {
  // Cell 5 only, 3 rays: each hits another object (red, green, blue, opaque) at z 2. The
  // cell is the rays' mean (1/3, 1/3, 1/3, 1). The shares (1/3 each) coincide but cannot be
  // summed into one sample (three objects): they are ADDITIVE, with counts by largest
  // remainder of 256/3 = 85.33: 86, 85, 85 (the extra one to the first), adding up to exactly
  // 256, so the contract sums them (a group of weight 1) and OpenDCX, which adds additive
  // samples until their weights reach 1, closes the cell there too.
  std::vector<Fragment> fragments;
  for (int ray = 0; ray < 3; ++ray) {
    Fragment f;
    f.cell = 5, f.ray = static_cast<uint8_t>(ray), f.a = 1.0f, f.z = f.zBack = 2.0f;
    f.flags = SampleFlags(SampleFlags::kHardSurface);
    (ray == 0 ? f.r : ray == 1 ? f.g : f.b) = 1.0f;
    f.objectId = static_cast<uint32_t>(10 + ray);
    fragments.push_back(f);
  }
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), unclustered(3), out);
  ASSERT_EQ(out.samples.size(), 3u);
  int total = 0;
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_TRUE(out.samples[k].flags.additive()) << k;
    EXPECT_EQ(out.samples[k].flags.coverageCount(), out.objectIds[k] == 10 ? 86 : 85) << k;
    EXPECT_FLOAT_EQ(out.samples[k].a, 1.0f / 3.0f) << k;
    total += out.samples[k].flags.coverageCount();
  }
  EXPECT_EQ(total, 256);
  const FlatPixel p = flattenClustered(out);
  const double third = 1.0 / 3.0 / 64.0;
  expectFlatNear(p, Rgba{third, third, third, 1.0 / 64.0}, 1e-7, "exact");
  const OpenDcxPixel d = flattenPixelOpenDcx(out.samples.data(), out.samples.size());
  expectFlatNear(FlatPixel{d.r, d.g, d.b, d.a}, Rgba{third, third, third, 1.0 / 64.0}, 1e-7, "OpenDCX");
}

TEST(ClusterPixel, CoincidentClustersOfOneCellAreSummedOrCounted) {
  // Four rays per cell over the whole pixel, all at z 3. Rays 0, 1 see object 1, red on the
  // left half of the pixel and green on the right (two clusters, A and C, more than the colour
  // tolerance apart), rays 2, 3 see object 2, blue (one full cluster B). In every cell two
  // clusters of different objects coincide with shares 1/2, so B is cut in two pieces (left
  // with A, right with C) and each piece is ADDITIVE with count 128: 128 + 128 = 256 in every
  // cell. Left cells (0.5, 0, 0.5, 1), right cells (0, 0.5, 0.5, 1): pixel (0.25, 0.25, 0.5, 1).
  const SubpixelMask left(0x0F0F0F0F0F0F0F0Full);
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell)
    for (int ray = 0; ray < 4; ++ray) {
      Fragment f;
      f.cell = static_cast<uint8_t>(cell), f.ray = static_cast<uint8_t>(ray), f.a = 1.0f, f.nz = 1.0f;
      f.z = f.zBack = 3.0f;
      f.flags = SampleFlags(SampleFlags::kHardSurface);
      if (ray < 2) {
        f.objectId = 1;
        (left.test(cell) ? f.r : f.g) = 1.0f;
      } else {
        f.objectId = 2, f.b = 1.0f;
      }
      fragments.push_back(f);
    }
  ClusterSettings settings;
  settings.raysPerCell = 4;
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), settings, out);
  ASSERT_EQ(out.samples.size(), 4u);
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_TRUE(out.samples[k].flags.additive()) << k;
    EXPECT_EQ(out.samples[k].flags.coverageCount(), 128) << k;
    EXPECT_TRUE(out.samples[k].mask == left || out.samples[k].mask == SubpixelMask(~left.bits())) << k;
  }
  const FlatPixel p = flattenClustered(out);
  expectFlatNear(p, Rgba{0.25, 0.25, 0.5, 1.0}, 1e-6, "exact");
  const OpenDcxPixel d = flattenPixelOpenDcx(out.samples.data(), out.samples.size());
  expectFlatNear(FlatPixel{d.r, d.g, d.b, d.a}, Rgba{0.25, 0.25, 0.5, 1.0}, 1e-6, "OpenDCX");
  for (size_t i = 0; i < fragments.size(); ++i) {
    const int32_t k = out.fragmentSample[i];
    ASSERT_GE(k, 0);
    EXPECT_EQ(out.objectIds[static_cast<size_t>(k)], fragments[i].objectId) << i;
    EXPECT_TRUE(out.samples[static_cast<size_t>(k)].mask.test(fragments[i].cell)) << i;
  }
}

TEST(ClusterPixelUnclustered, OutputIsSortedAndIndependentOfInputOrder) {
  SyntheticOptions o;
  o.volumes = true;
  std::vector<Fragment> fragments = syntheticFragments(7, o);
  ClusteredPixel a, b;
  clusterPixel(fragments.data(), fragments.size(), unclustered(1), a);
  for (size_t i = 1; i < a.samples.size(); ++i)
    EXPECT_FALSE(sampleDepthLess(a.samples[i], a.samples[i - 1])) << i;
  std::reverse(fragments.begin(), fragments.end());
  clusterPixel(fragments.data(), fragments.size(), unclustered(1), b);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (size_t i = 0; i < a.samples.size(); ++i) {
    EXPECT_TRUE(deepref::testing::sameSampleBits(a.samples[i], b.samples[i])) << i;
    EXPECT_EQ(a.objectIds[i], b.objectIds[i]) << i;
  }
}

TEST(ClusterPixel, RejectsBadFragmentsWithAnError) {
  Fragment f;
  f.z = f.zBack = 1.0f;
  ClusteredPixel out;
  ClusterSettings s = unclustered(2);
  f.ray = 2;  // raysPerCell is 2
  EXPECT_THROW(clusterPixel(&f, 1, s, out), Error);
  f.ray = 0, f.cell = 64;
  EXPECT_THROW(clusterPixel(&f, 1, s, out), Error);
  f.cell = 0, f.z = std::nanf("");
  EXPECT_THROW(clusterPixel(&f, 1, s, out), Error);
  f.z = 2.0f;  // zBack 1 in front of z 2
  EXPECT_THROW(clusterPixel(&f, 1, s, out), Error);
  f.z = 1.0f, f.a = INFINITY;
  s.enabled = true;
  EXPECT_THROW(clusterPixel(&f, 1, s, out), Error);
  try {
    f.a = 0.5f, f.cell = 200;
    clusterPixel(&f, 1, s, out);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cell 200"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace deepref::deep
