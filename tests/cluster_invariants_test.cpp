// Clustering (sample collapsing) invariants on synthetic fragments: coverage
// is never lost, no sample holds two fragments of one ray, the cap holds, best
// fit beats first fit, the result does not depend on input order, and simple
// cases collapse to the sample a person would write down.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <set>

#include "deep/cluster.h"
#include "deep/flatten.h"
#include "tests/cluster_synthetic.h"
#include "tests/test_support.h"

namespace deepref::deep {
namespace {

using testing::flattenClustered;
using testing::perRayBeauty;
using testing::SyntheticOptions;
using testing::syntheticFragments;

ClusterSettings clustered(int raysPerCell, int maxSamples = 0) {
  ClusterSettings s;
  s.raysPerCell = raysPerCell;
  s.maxSamples = maxSamples;
  return s;
}

uint64_t inputCells(const std::vector<Fragment>& fragments) {
  uint64_t bits = 0;
  for (const Fragment& f : fragments) bits |= uint64_t{1} << f.cell;
  return bits;
}

uint64_t outputCells(const ClusteredPixel& p) {
  uint64_t bits = 0;
  for (const DeepSample& s : p.samples) bits |= s.mask.bits();
  return bits;
}

std::vector<SyntheticOptions> variedOptions() {
  std::vector<SyntheticOptions> all;
  for (int n : {1, 4}) {
    for (int variant = 0; variant < 3; ++variant) {
      SyntheticOptions o;
      o.raysPerCell = n;
      o.volumes = variant == 1;
      o.mattes = variant == 2;
      o.quantiseDepths = variant == 2;
      all.push_back(o);
    }
  }
  return all;
}

TEST(ClusterPixel, NeverLosesCoverage) {
  for (const SyntheticOptions& o : variedOptions()) {
    for (int cap : {0, 1, 2, 5}) {
      for (uint32_t seed = 1; seed <= 8; ++seed) {
        const std::vector<Fragment> fragments = syntheticFragments(seed, o);
        ClusteredPixel out;
        clusterPixel(fragments.data(), fragments.size(), clustered(o.raysPerCell, cap), out);
        EXPECT_EQ(outputCells(out), inputCells(fragments))
            << "n " << o.raysPerCell << " cap " << cap << " seed " << seed;
      }
    }
  }
}

TEST(ClusterPixel, NeverPutsTwoFragmentsOfOneRayInOneSample) {
  for (const SyntheticOptions& o : variedOptions()) {
    for (uint32_t seed = 1; seed <= 8; ++seed) {
      const std::vector<Fragment> fragments = syntheticFragments(seed, o);
      ClusteredPixel out;
      clusterPixel(fragments.data(), fragments.size(), clustered(o.raysPerCell), out);
      ASSERT_EQ(out.fragmentSample.size(), fragments.size());
      std::set<std::tuple<int32_t, int, int>> seen;  // (sample, cell, ray)
      for (size_t i = 0; i < fragments.size(); ++i) {
        const int32_t s = out.fragmentSample[i];
        if (s < 0) continue;
        ASSERT_LT(static_cast<size_t>(s), out.samples.size());
        EXPECT_TRUE(out.samples[s].mask.test(fragments[i].cell));
        EXPECT_TRUE(seen.insert({s, fragments[i].cell, fragments[i].ray}).second)
            << "sample " << s << " holds two fragments of cell " << int(fragments[i].cell) << " ray "
            << int(fragments[i].ray) << " (seed " << seed << ")";
      }
    }
  }
}

TEST(ClusterPixel, KeepsTheFrontSurfaceAndBackFaceOfOneRayApart) {
  // One ray through a thin two-sided surface: two hits 0.001 apart, same object,
  // normal and colour. Every tolerance would join them; the one-ray rule must not.
  Fragment front;
  front.z = front.zBack = 5.0f, front.a = 0.5f, front.r = 0.25f, front.nz = 1.0f, front.objectId = 3;
  front.flags = SampleFlags(SampleFlags::kHardSurface);
  Fragment back = front;
  back.hit = 1, back.z = back.zBack = 5.001f;
  const Fragment in[] = {front, back};
  ClusteredPixel out;
  clusterPixel(in, 2, clustered(1), out);
  EXPECT_EQ(out.samples.size(), 2u);
}

TEST(ClusterPixel, RespectsTheSampleCap) {
  for (const SyntheticOptions& o : variedOptions()) {
    for (int cap : {1, 2, 3, 6}) {
      for (uint32_t seed = 1; seed <= 6; ++seed) {
        const std::vector<Fragment> fragments = syntheticFragments(seed, o);
        ClusteredPixel out;
        clusterPixel(fragments.data(), fragments.size(), clustered(o.raysPerCell, cap), out);
        EXPECT_LE(out.samples.size(), static_cast<size_t>(cap)) << "seed " << seed;
        EXPECT_EQ(out.samples.size(), out.objectIds.size());
      }
    }
  }
}

TEST(ClusterPixel, ChoosesTheBestFitNotTheFirstFit) {
  // P (cell 0, z 10, normal 0 deg, grey 0.00) and Q (cell 1, z 10.02, normal
  // 20 deg, grey 0.08) stay apart: their colours differ by 0.08 > 0.05. F (cell 2,
  // z 10.05, normal 18 deg, grey 0.04) fits both. Distances (depth/(0.05 z) +
  // angle/30 + colour/0.05): to P 0.1 + 0.6 + 0.8 = 1.5, to Q 0.06 + 0.067 + 0.8
  // = 0.93. First fit (P was made first) would take P; best fit takes Q.
  auto make = [](int cell, float z, float degrees, float grey) {
    Fragment f;
    f.cell = static_cast<uint8_t>(cell);
    f.z = f.zBack = z;
    const float rad = degrees * static_cast<float>(M_PI) / 180.0f;
    f.nx = std::sin(rad), f.nz = std::cos(rad);
    f.r = f.g = f.b = grey, f.a = 1.0f;
    f.objectId = 1;
    f.flags = SampleFlags(SampleFlags::kHardSurface);
    return f;
  };
  const Fragment in[] = {make(0, 10.0f, 0, 0.0f), make(1, 10.02f, 20, 0.08f), make(2, 10.05f, 18, 0.04f)};
  ClusteredPixel out;
  clusterPixel(in, 3, clustered(1), out);
  ASSERT_EQ(out.samples.size(), 2u);
  EXPECT_NE(out.fragmentSample[0], out.fragmentSample[1]);
  EXPECT_EQ(out.fragmentSample[2], out.fragmentSample[1]);
  EXPECT_EQ(out.samples[out.fragmentSample[1]].mask.bits(), 0b110u);
}

TEST(ClusterPixel, DecidesTheNormalLimitByTheAngleRightAtTheLimit) {
  // Two fragments of one surface (cells 0 and 1, same depth and colour), normals
  // (0, 0, 1) and (x, 0, z) as floats, the limit the float nearest their angle: the
  // angle (acos of the cosine in double, in degrees; numpy) is above the limit by
  // 3.5e-10 and 2.3e-9 degrees in the first two cases (two samples) and below it by
  // 2.6e-9 and 1.0e-9 in the last two (one sample). The cosines are 3e-12 to 2.4e-11
  // from cos(limit), inside the clustering's cosine margin (1e-9), so these decisions
  // are the ones made by the angle itself, not by the cosine shortcut.
  struct Case {
    float x, z, limit;
    size_t samples;
  };
  const Case cases[] = {{0.49522907f, 0.86876243f, 29.684856414794922f, 2},
                        {0.48983926f, 0.87181276f, 29.33001708984375f, 2},
                        {0.5177134f, 0.8555541f, 31.178997039794922f, 1},
                        {0.64218795f, 0.76654726f, 39.955162048339844f, 1}};
  for (const Case& c : cases) {
    Fragment in[2];
    for (int k = 0; k < 2; ++k) {
      in[k].cell = static_cast<uint8_t>(k);
      in[k].z = in[k].zBack = 5.0f;
      in[k].r = in[k].g = in[k].b = 0.5f, in[k].a = 1.0f;
      in[k].objectId = 1;
      in[k].flags = SampleFlags(SampleFlags::kHardSurface);
    }
    in[0].nz = 1.0f;
    in[1].nx = c.x, in[1].nz = c.z;
    ClusterSettings s = clustered(1);
    s.normalAngleDegrees = c.limit;
    ClusteredPixel out;
    clusterPixel(in, 2, s, out);
    EXPECT_EQ(out.samples.size(), c.samples) << "limit " << c.limit;
  }
}

TEST(ClusterPixel, CanonicalOrderTakesMinusZeroDepthAsZero) {
  // Two hard fragments of different objects at depth -0 (cell 5, object 1) and +0 (cell 3,
  // object 2): equal depths, so the canonical order is by cell, and the samples (equal
  // depths too, kept in the clusters' order) come out object 2 first. An order that put
  // -0 before +0 would give object 1 first.
  Fragment in[2];
  in[0].cell = 5, in[0].z = in[0].zBack = -0.0f, in[0].objectId = 1;
  in[1].cell = 3, in[1].z = in[1].zBack = 0.0f, in[1].objectId = 2;
  for (Fragment& f : in) {
    f.r = f.g = f.b = 0.5f, f.a = 1.0f, f.nz = 1.0f;
    f.flags = SampleFlags(SampleFlags::kHardSurface);
  }
  ClusteredPixel out;
  clusterPixel(in, 2, clustered(1), out);
  ASSERT_EQ(out.objectIds.size(), 2u);
  EXPECT_EQ(out.objectIds[0], 2u);
  EXPECT_EQ(out.objectIds[1], 1u);
}

TEST(ClusterPixel, GivesIdenticalOutputForShuffledInput) {
  for (const SyntheticOptions& o : variedOptions()) {
    std::vector<Fragment> fragments = syntheticFragments(42, o);
    ClusteredPixel a;
    clusterPixel(fragments.data(), fragments.size(), clustered(o.raysPerCell, 4), a);
    std::mt19937 rng(5);
    for (int round = 0; round < 3; ++round) {
      std::shuffle(fragments.begin(), fragments.end(), rng);
      ClusteredPixel b;
      clusterPixel(fragments.data(), fragments.size(), clustered(o.raysPerCell, 4), b);
      ASSERT_EQ(a.samples.size(), b.samples.size());
      for (size_t i = 0; i < a.samples.size(); ++i) {
        EXPECT_TRUE(deepref::testing::sameSampleBits(a.samples[i], b.samples[i])) << i;
        EXPECT_EQ(a.objectIds[i], b.objectIds[i]);
      }
    }
  }
}

TEST(ClusterPixel, CollapsesATiltedOpaquePlaneIntoOneHardSample) {
  // 64 cells, z = 10 + 0.01 sx (a 0.07 range, well inside 5% of 10), one colour.
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell) {
    Fragment f;
    f.cell = static_cast<uint8_t>(cell);
    f.z = f.zBack = 10.0f + 0.01f * static_cast<float>(cell % 8);
    f.r = 0.2f, f.g = 0.4f, f.b = 0.6f, f.a = 1.0f, f.nz = 1.0f, f.objectId = 4;
    f.flags = SampleFlags(SampleFlags::kHardSurface);
    fragments.push_back(f);
  }
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), clustered(1), out);
  ASSERT_EQ(out.samples.size(), 1u);
  const DeepSample& s = out.samples[0];
  EXPECT_TRUE(s.mask.isFull());
  EXPECT_EQ(s.z, 10.0f);
  EXPECT_EQ(s.zBack, 10.07f);
  EXPECT_EQ(s.flags.bits(), SampleFlags::kHardSurface);
  EXPECT_EQ(out.objectIds[0], 4u);
  const FlatPixel p = flattenClustered(out);
  EXPECT_NEAR(p.r, 0.2, 1e-6);
  EXPECT_NEAR(p.b, 0.6, 1e-6);
  EXPECT_NEAR(p.a, 1.0, 1e-6);
}

TEST(ClusterPixel, PartialCoverageWithFourRaysPerCell) {
  // Left half of the pixel: ray 0 of each cell hits opaque red at z 1, rays 1..3
  // opaque blue at z 2; right half: all four rays hit blue. Per-ray beauty:
  // left 1/4 red + 3/4 blue, right blue: (0.125, 0, 0.875, 1).
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell) {
    const bool left = kLeftHalfMask.test(cell);
    for (int ray = 0; ray < 4; ++ray) {
      Fragment f;
      f.cell = static_cast<uint8_t>(cell), f.ray = static_cast<uint8_t>(ray), f.a = 1.0f, f.nz = 1.0f;
      f.flags = SampleFlags(SampleFlags::kHardSurface);
      if (left && ray == 0) {
        f.z = f.zBack = 1.0f, f.r = 1.0f, f.objectId = 1;
      } else {
        f.z = f.zBack = 2.0f, f.b = 1.0f, f.objectId = 2;
      }
      fragments.push_back(f);
    }
  }
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), clustered(4), out);
  const FlatPixel p = flattenClustered(out);
  EXPECT_NEAR(p.r, 0.125, 1e-6);
  EXPECT_NEAR(p.g, 0.0, 1e-6);
  EXPECT_NEAR(p.b, 0.875, 1e-6);
  EXPECT_NEAR(p.a, 1.0, 1e-6);
  // Red: one plain sample over the left half with a share of 1/4 of each cell (a layer of
  // the cells' "over" chain, docs/clustering.md); blue: one full sample (left: its three
  // rays' shares of 1/3 sum to 1). Nothing coincides, so nothing is ADDITIVE.
  ASSERT_EQ(out.samples.size(), 2u);
  EXPECT_EQ(out.samples[0].mask, kLeftHalfMask);
  EXPECT_EQ(out.samples[0].flags.coverageCount(), 0);
  EXPECT_FALSE(out.samples[0].flags.additive());
  EXPECT_FALSE(out.samples[1].flags.additive());
  EXPECT_FLOAT_EQ(out.samples[0].a, 0.25f);
  EXPECT_EQ(out.objectIds[0], 1u);
  EXPECT_TRUE(out.samples[1].mask.isFull());
  EXPECT_EQ(out.samples[1].flags.coverageCount(), 0);
  EXPECT_FLOAT_EQ(out.samples[1].a, 1.0f);
  EXPECT_EQ(out.objectIds[1], 2u);
}

TEST(ClusterPixel, GivesFullWeightToACellWhoseRaysHitOneSurfaceAtDifferentDepths) {
  // Four rays per cell all hit one opaque tilted plane, each at its own depth
  // (z = 10 + 0.001 (4 cell + ray)). Every ray sees the plane: the cell is the
  // plane's colour at alpha 1, so the one full sample must be (0.2, 0.4, 0.6, 1).
  // (Summing the per-fragment chain shares 1/4 + 1/3 + 1/2 + 1 would give 2.08.)
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell) {
    for (int ray = 0; ray < 4; ++ray) {
      Fragment f;
      f.cell = static_cast<uint8_t>(cell), f.ray = static_cast<uint8_t>(ray);
      f.z = f.zBack = 10.0f + 0.001f * static_cast<float>(4 * (cell % 8) + ray);
      f.r = 0.2f, f.g = 0.4f, f.b = 0.6f, f.a = 1.0f, f.nz = 1.0f, f.objectId = 4;
      f.flags = SampleFlags(SampleFlags::kHardSurface);
      fragments.push_back(f);
    }
  }
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), clustered(4), out);
  ASSERT_EQ(out.samples.size(), 1u);
  EXPECT_TRUE(out.samples[0].mask.isFull());
  EXPECT_EQ(out.samples[0].flags.coverageCount(), 0);
  EXPECT_NEAR(out.samples[0].r, 0.2, 1e-6);
  EXPECT_NEAR(out.samples[0].b, 0.6, 1e-6);
  EXPECT_NEAR(out.samples[0].a, 1.0, 1e-6);
}

TEST(ClusterPixel, FlagsMattesAndVolumesAndKeepsObjectsApart) {
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell) {
    Fragment f;
    f.cell = static_cast<uint8_t>(cell), f.a = 1.0f, f.nz = 1.0f;
    f.z = f.zBack = 3.0f;
    f.flags = SampleFlags(SampleFlags::kHardSurface | (cell < 32 ? SampleFlags::kMatte : 0));
    f.objectId = cell < 32 ? 10 : 11;
    Fragment v;
    v.cell = f.cell, v.hit = 1, v.z = 1.0f, v.zBack = 2.0f, v.a = 0.3f, v.r = 0.3f, v.objectId = 12;
    v.hit = 0, f.hit = 1;
    fragments.push_back(v);
    fragments.push_back(f);
  }
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), clustered(1), out);
  ASSERT_EQ(out.samples.size(), 3u);
  EXPECT_EQ(out.samples[0].flags.bits(), 0u);  // the volume, in front
  EXPECT_EQ(out.samples[0].z, 1.0f);
  EXPECT_EQ(out.samples[0].zBack, 2.0f);
  EXPECT_TRUE(out.samples[0].mask.isFull());
  EXPECT_EQ(out.objectIds[0], 12u);
  std::set<std::pair<uint32_t, uint32_t>> rest = {{out.samples[1].flags.bits(), out.objectIds[1]},
                                                  {out.samples[2].flags.bits(), out.objectIds[2]}};
  EXPECT_EQ(rest, (std::set<std::pair<uint32_t, uint32_t>>{{3u, 10u}, {1u, 11u}}));
  // Exact value: volume 0.3 over the right half's opaque black surface; the matte
  // half holds out: colour 0.3, alpha 0.3 + 0.7 * 0.5 = 0.65.
  const FlatPixel p = flattenClustered(out);
  EXPECT_NEAR(p.r, 0.3, 1e-6);
  EXPECT_NEAR(p.a, 0.65, 1e-6);
}

TEST(ClusterPixel, FlattensCloseToTheBeautyOnSyntheticPixels) {
  // Clustering averages colours within its tolerances, so the error is bounded
  // by about the colour tolerance times the covered fraction; on these
  // pixels it must stay below it (and the unclustered path is exact, above).
  SyntheticOptions o;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    const std::vector<Fragment> fragments = syntheticFragments(seed, o);
    ClusteredPixel out;
    ClusterSettings s = clustered(1);
    clusterPixel(fragments.data(), fragments.size(), s, out);
    const FlatPixel p = flattenClustered(out);
    const testing::Rgba want = perRayBeauty(fragments, 1);
    EXPECT_NEAR(p.a, want.a, s.colorTolerance) << seed;
    EXPECT_NEAR(p.r, want.r, s.colorTolerance) << seed;
  }
}

}  // namespace
}  // namespace deepref::deep
