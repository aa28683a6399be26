// Properties of the exact flattener that must hold for any input: invariance
// to sample order, exactness of splitting a sample in two, alpha bounds and
// the closed-form total alpha, matte holdout, the subpixel grouping against a
// plain per-subpixel loop, and determinism across thread counts.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "deep/flatten.h"
#include "tests/test_support.h"

namespace {

using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::FlatPixel;
using deepref::deep::flattenImage;
using deepref::deep::flattenPixel;
using deepref::deep::SampleFlags;
using deepref::deep::SubpixelMask;

/// A random pixel of points, volumes and hard surfaces, some masked, some
/// coincident, with alphas including 0 and 1. `withFlags` adds matte and additive samples.
std::vector<DeepSample> randomPixel(std::mt19937& rng, bool withFlags, bool withMasks) {
  std::uniform_int_distribution<int> count(1, 7), kind(0, 2), depthStep(0, 6), choice(0, 9);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const uint64_t masks[] = {0, ~uint64_t{0}, 0x0F0F0F0F0F0F0F0Full, 0xF0F0F0F0F0F0F0F0ull, 0x00000000FFFFFFFFull,
                            0x5555555555555555ull, 0x8000000000000001ull};
  std::vector<DeepSample> v(static_cast<size_t>(count(rng)));
  for (DeepSample& s : v) {
    s.z = 1.0f + 0.5f * depthStep(rng);  // a coarse grid, so coincidences happen
    const int k = kind(rng);
    s.zBack = k == 0 ? s.z : s.z + 0.5f * (1 + depthStep(rng));
    const int c = choice(rng);
    s.a = c == 0 ? 0.0f : (c == 1 ? 1.0f : unit(rng));
    s.r = s.a * unit(rng);
    s.g = s.a * unit(rng);
    s.b = c == 0 ? 0.2f : s.a * unit(rng);  // an emissive zero-alpha sample now and then
    uint32_t flags = k == 2 ? SampleFlags::kHardSurface : 0;
    if (withFlags && choice(rng) == 0) flags |= SampleFlags::kMatte;
    if (withFlags && choice(rng) < 2) flags |= SampleFlags::kAdditive;
    s.flags = SampleFlags(flags);
    if (withMasks) s.mask = SubpixelMask(masks[std::uniform_int_distribution<int>(0, 6)(rng)]);
  }
  return v;
}

FlatPixel flatten(const std::vector<DeepSample>& v) { return flattenPixel(v.data(), v.size()); }

TEST(FlattenPixel, MatchesADirectNumericalIntegrationOfTheDefinition) {
  // Overlapping volumes and hard surfaces (no steps), integrated straight from section 5:
  // C = sum_j int dc_j/dz prod_{k != j} (1 - a_k(z)) dz by the midpoint rule, 4000 steps a piece.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<DeepSample> v(2 + trial % 4);
    for (DeepSample& s : v) {
      s.z = 1.0f + 2.0f * unit(rng);
      s.zBack = s.z + 0.25f + 1.5f * unit(rng);
      s.flags = SampleFlags(unit(rng) < 0.5f ? SampleFlags::kHardSurface : 0);
      s.a = s.flags.hardSurface() && unit(rng) < 0.2f ? 1.0f : 0.05f + 0.9f * unit(rng);
      s.r = s.a * unit(rng);
      s.g = s.a * unit(rng);
      s.b = s.a * unit(rng);
    }
    auto frac = [](const DeepSample& s, double z) { return std::clamp((z - s.z) / (s.zBack - s.z), 0.0, 1.0); };
    auto cumAlpha = [&](const DeepSample& s, double z) {
      const double x = frac(s, z);
      return s.flags.hardSurface() ? s.a * x : 1.0 - std::pow(1.0 - s.a, x);
    };
    auto density = [&](const DeepSample& s, double z) {  // d a(z) / dz
      if (z < s.z || z > s.zBack) return 0.0;
      const double len = s.zBack - s.z;
      if (s.flags.hardSurface()) return s.a / len;
      return -std::log(1.0 - s.a) / len * std::pow(1.0 - s.a, frac(s, z));
    };
    // The integrand jumps at every Z and ZBack, so integrate piece by piece between them.
    std::vector<double> cuts;
    for (const DeepSample& s : v) {
      cuts.push_back(s.z);
      cuts.push_back(s.zBack);
    }
    std::sort(cuts.begin(), cuts.end());
    double want[4] = {0, 0, 0, 0};
    const int steps = 4000;
    for (size_t piece = 0; piece + 1 < cuts.size(); ++piece) {
      const double h = (cuts[piece + 1] - cuts[piece]) / steps;
      for (int i = 0; i < steps; ++i) {
        const double z = cuts[piece] + (i + 0.5) * h;
        for (size_t j = 0; j < v.size(); ++j) {
          double through = 1.0;
          for (size_t k = 0; k < v.size(); ++k)
            if (k != j) through *= 1.0 - cumAlpha(v[k], z);
          const double da = density(v[j], z) * h * through;  // dc = (c/alpha) da for both kinds
          want[0] += v[j].r / v[j].a * da;
          want[1] += v[j].g / v[j].a * da;
          want[2] += v[j].b / v[j].a * da;
          want[3] += da;
        }
      }
    }
    const FlatPixel p = flattenPixel(v.data(), v.size());
    EXPECT_NEAR(p.r, want[0], 3e-7) << "trial " << trial;
    EXPECT_NEAR(p.g, want[1], 3e-7) << "trial " << trial;
    EXPECT_NEAR(p.b, want[2], 3e-7) << "trial " << trial;
    EXPECT_NEAR(p.a, want[3], 3e-7) << "trial " << trial;
  }
}

TEST(FlattenPixel, VolumeAndHardSurfaceOnOneRangeMatchTheirClosedFormInLongDouble) {
  // A volume (alpha a, colour cv) and a hard surface (alpha b, colour ch) on the same range:
  // one interval, lambda = -u with u = -ln(1 - a). From section 5, with t the depth fraction,
  //   C = cv (u/a) integral e^(-u t) (1 - b t) dt + ch integral e^(-u t) dt
  //     = cv (u/a) (m0 - b m1) + ch m0,  m0 = (1 - e^-u)/u,  m1 = (1 - e^-u (1 + u))/u^2,
  // evaluated here in long double (for u < 1e-3 by their series), for optical depths from 1e-6
  // to 16, on both sides of the flattener's switch from series to exp() at |lambda| = 1.
  std::mt19937 rng(1215);
  std::uniform_real_distribution<double> logU(std::log(1e-6), std::log(16.0));
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  int small = 0, large = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    DeepSample volume, hard;
    volume.z = hard.z = 1.0f + unit(rng);
    volume.zBack = hard.zBack = volume.z + 0.5f + unit(rng);
    volume.a = static_cast<float>(-std::expm1(-std::exp(logU(rng))));
    if (!(volume.a > 0.0f && volume.a < 1.0f)) continue;
    hard.a = unit(rng);
    hard.flags = SampleFlags(SampleFlags::kHardSurface);
    volume.r = volume.a * unit(rng);
    hard.r = hard.a * unit(rng);
    const long double a = volume.a, b = hard.a;
    const long double u = -log1pl(-a);
    small += u < 1.0L;
    large += u >= 1.0L;
    long double m0 = 0, m1 = 0;
    if (u < 1e-3L) {
      long double term = 1;  // (-u)^n / n!
      for (int n = 0; n < 12; ++n) {
        m0 += term / (n + 1);
        m1 += term / (n + 2);
        term *= -u / (n + 1);
      }
    } else {
      m0 = -expm1l(-u) / u;
      m1 = (1 - expl(-u) * (1 + u)) / (u * u);
    }
    const long double r = volume.r * (u / a) * (m0 - b * m1) + hard.r * m0;
    const long double alpha = 1 - (1 - a) * (1 - b);
    const FlatPixel p = flatten({volume, hard});
    EXPECT_NEAR(p.r, static_cast<double>(r), 1.2e-7 * static_cast<double>(r) + 1e-30) << "trial " << trial << " u " << static_cast<double>(u);
    EXPECT_NEAR(p.a, static_cast<double>(alpha), 1.2e-7 * static_cast<double>(alpha)) << "trial " << trial;
  }
  EXPECT_GT(small, 500);  // the series side was exercised
  EXPECT_GT(large, 200);  // and the exp() side
}

TEST(FlattenPixel, IsInvariantToSampleOrder) {
  std::mt19937 rng(20150808);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<DeepSample> v = randomPixel(rng, true, true);
    const FlatPixel before = flatten(v);
    std::shuffle(v.begin(), v.end(), rng);
    const FlatPixel after = flatten(v);
    // The canonical order makes the result bit-identical, not merely close.
    EXPECT_EQ(before.r, after.r) << "trial " << trial;
    EXPECT_EQ(before.g, after.g) << "trial " << trial;
    EXPECT_EQ(before.b, after.b) << "trial " << trial;
    EXPECT_EQ(before.a, after.a) << "trial " << trial;
    EXPECT_EQ(before.z, after.z) << "trial " << trial;
  }
}

TEST(FlattenPixel, SortedPixelsTakeTheUnsortedPathsAnswerBitForBit) {
  // A pixel already in the flattener's canonical order is used as stored (no sort, no copy);
  // the same samples in reverse order go through the sort. Depths distinct, so that sorting by
  // (z, zBack) alone is the canonical order, and every pixel takes the fast path once.
  std::mt19937 rng(1812);
  int sortedPixels = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<DeepSample> v = randomPixel(rng, true, true);
    for (size_t i = 0; i < v.size(); ++i) {
      const float thickness = v[i].zBack - v[i].z;
      v[i].z = 1.0f + 0.25f * static_cast<float>(i) + 0.01f * static_cast<float>(trial % 7);
      v[i].zBack = v[i].z + thickness;
    }
    std::sort(v.begin(), v.end(), [](const DeepSample& x, const DeepSample& y) { return x.z < y.z; });
    const FlatPixel sorted = flatten(v);
    std::reverse(v.begin(), v.end());
    const FlatPixel reversed = flatten(v);
    sortedPixels += v.size() > 1;
    EXPECT_EQ(sorted.r, reversed.r) << "trial " << trial;
    EXPECT_EQ(sorted.g, reversed.g) << "trial " << trial;
    EXPECT_EQ(sorted.b, reversed.b) << "trial " << trial;
    EXPECT_EQ(sorted.a, reversed.a) << "trial " << trial;
    EXPECT_EQ(sorted.z, reversed.z) << "trial " << trial;
  }
  EXPECT_GT(sortedPixels, 1000);
}

TEST(FlattenPixel, SmallPixelsSortedInlineGiveTheStdSortPathsAnswerBitForBit) {
  // Pixels of up to 16 samples are put in canonical order by an inlined insertion sort, larger
  // ones by std::sort (after is_sorted). Points of alpha 0 and colour 0 behind every sample
  // change nothing (each adds T * 0 and multiplies T by 1, after every range has closed) but
  // push a pixel past 16 samples: stored first, out of order, they send it through std::sort.
  // No additive samples: their grouped sweep integrates over every range between boundaries.
  std::mt19937 rng(1616);
  int coincident = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    std::vector<DeepSample> v = randomPixel(rng, false, true);
    std::shuffle(v.begin(), v.end(), rng);
    for (size_t i = 1; i < v.size(); ++i) coincident += v[i].z == v[0].z;
    std::vector<DeepSample> padded;
    for (int k = 0; k < 17; ++k) {
      DeepSample nothing;
      nothing.z = nothing.zBack = 1e30f * static_cast<float>(17 - k);  // descending: unsorted
      padded.push_back(nothing);
    }
    padded.insert(padded.end(), v.begin(), v.end());
    ASSERT_LE(v.size(), 16u);
    ASSERT_GT(padded.size(), 16u);
    const FlatPixel a = flatten(v), b = flatten(padded);
    const float av[5] = {a.r, a.g, a.b, a.a, a.z}, bv[5] = {b.r, b.g, b.b, b.a, b.z};
    EXPECT_EQ(0, std::memcmp(av, bv, sizeof av)) << "trial " << trial << ": " << a.r << " " << a.a << " vs " << b.r << " " << b.a;
  }
  EXPECT_GT(coincident, 100);  // equal depths, where the two sorts' tie-breaking matters, happened
}

/// Splits volume or hard sample s at depth zMid into two adjacent samples that
/// together have the same a(z) and c(z) (derivation in the test below).
std::pair<DeepSample, DeepSample> split(const DeepSample& s, float zMid) {
  const double x = (static_cast<double>(zMid) - s.z) / (static_cast<double>(s.zBack) - s.z);
  double a1, a2, scale1, scale2;  // colour scales: c1 = c * scale1, c2 = c * scale2
  if (s.flags.hardSurface()) {
    a1 = s.a * x;
    a2 = s.a * (1 - x) / (1 - a1);
    scale1 = x;
    scale2 = (1 - x) / (1 - a1);
  } else {
    a1 = -std::expm1(x * std::log1p(-static_cast<double>(s.a)));
    a2 = -std::expm1((1 - x) * std::log1p(-static_cast<double>(s.a)));
    scale1 = a1 / s.a;
    scale2 = (1 - scale1) / (1 - a1);
  }
  DeepSample front = s, back = s;
  front.zBack = back.z = zMid;
  front.a = static_cast<float>(a1);
  back.a = static_cast<float>(a2);
  front.r = static_cast<float>(s.r * scale1);
  back.r = static_cast<float>(s.r * scale2);
  front.g = front.b = back.g = back.b = 0.0f;
  return {front, back};
}

TEST(FlattenPixel, SplittingASampleInTwoChangesNothing) {
  // Front piece over [Z, Zm]: its a and c are the original's at Zm (volume: 1-(1-a)^x,
  // c a1/a; hard: a x, c x). The back piece must give 1 - a(z) = (1 - a1)(1 - a2(z)) and
  // c(z) = c1 + (1 - a1) c2(z): volume a2 = 1-(1-a)^(1-x); hard a2 = a(1-x)/(1-a x), which is
  // linear again in the back piece's own fraction, so both splits are exact.
  const uint32_t kinds[] = {0, SampleFlags::kHardSurface};
  for (uint32_t kind : kinds) {
    DeepSample s;
    s.z = 1.0f;
    s.zBack = 3.0f;
    s.a = 0.7f;
    s.r = 0.6f;
    s.flags = SampleFlags(kind);
    DeepSample crossing;  // overlaps both pieces, of the other kind
    crossing.z = 1.5f;
    crossing.zBack = 4.0f;
    crossing.a = 0.8f;
    crossing.b = 0.5f;
    crossing.flags = SampleFlags(kind ^ SampleFlags::kHardSurface);
    DeepSample inside;  // a point inside the back piece
    inside.z = inside.zBack = 2.5f;
    inside.a = 0.4f;
    inside.g = 0.3f;
    const auto [front, back] = split(s, 1.75f);
    const FlatPixel whole = flatten({s, crossing, inside});
    const FlatPixel halves = flatten({front, back, crossing, inside});
    EXPECT_NEAR(whole.r, halves.r, 2e-7) << "kind " << kind;
    EXPECT_NEAR(whole.g, halves.g, 2e-7) << "kind " << kind;
    EXPECT_NEAR(whole.b, halves.b, 2e-7) << "kind " << kind;
    EXPECT_NEAR(whole.a, halves.a, 2e-7) << "kind " << kind;
  }
}

TEST(FlattenPixel, AlphaStaysInTheUnitIntervalAndEqualsOneMinusTheProduct) {
  std::mt19937 rng(64);
  for (int trial = 0; trial < 500; ++trial) {
    const std::vector<DeepSample> v = randomPixel(rng, false, true);
    const FlatPixel p = flatten(v);
    EXPECT_GE(p.a, 0.0f);
    EXPECT_LE(p.a, 1.0f);
    // Without matte or additive samples, each subpixel's A is 1 - prod (1 - alpha_k)
    // over the samples covering it (section 5); the pixel averages the 64 subpixels.
    double expected = 0.0;
    for (int bit = 0; bit < 64; ++bit) {
      double t = 1.0;
      for (const DeepSample& s : v)
        if (s.mask.covers(bit)) t *= 1.0 - s.a;
      expected += (1.0 - t) / 64.0;
    }
    EXPECT_NEAR(p.a, expected, 1e-6) << "trial " << trial;
  }
}

TEST(FlattenPixel, MatteCoveringEverythingGivesZero) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    std::vector<DeepSample> v = randomPixel(rng, true, true);
    DeepSample matte;
    matte.z = matte.zBack = 0.5f;  // in front of every random sample (z >= 1)
    matte.a = 1.0f;
    matte.r = matte.g = matte.b = 0.7f;  // a matte's own colour never shows
    matte.flags = SampleFlags(SampleFlags::kMatte | SampleFlags::kHardSurface);
    v.push_back(matte);
    const FlatPixel p = flatten(v);
    EXPECT_EQ(p.r, 0.0f);
    EXPECT_EQ(p.g, 0.0f);
    EXPECT_EQ(p.b, 0.0f);
    EXPECT_EQ(p.a, 0.0f);
  }
}

TEST(FlattenPixel, GroupedSubpixelsEqualAPlainLoopOverAll64) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 200; ++trial) {
    const std::vector<DeepSample> v = randomPixel(rng, true, true);
    double expected[4] = {0, 0, 0, 0};
    for (int bit = 0; bit < 64; ++bit) {
      std::vector<DeepSample> covering;
      for (DeepSample s : v) {
        if (!s.mask.covers(bit)) continue;
        s.mask = SubpixelMask::full();
        covering.push_back(s);
      }
      const FlatPixel q = flatten(covering);
      expected[0] += q.r / 64.0;
      expected[1] += q.g / 64.0;
      expected[2] += q.b / 64.0;
      expected[3] += q.a / 64.0;
    }
    const FlatPixel p = flatten(v);
    EXPECT_NEAR(p.r, expected[0], 1e-6) << "trial " << trial;
    EXPECT_NEAR(p.g, expected[1], 1e-6) << "trial " << trial;
    EXPECT_NEAR(p.b, expected[2], 1e-6) << "trial " << trial;
    EXPECT_NEAR(p.a, expected[3], 1e-6) << "trial " << trial;
  }
}

TEST(FlattenPixel, SurvivesHostileValues) {
  // Random bit patterns: NaN, infinities, denormals, huge and negative values everywhere.
  std::mt19937 rng(666);
  auto anyFloat = [&]() {
    const uint32_t bits = static_cast<uint32_t>(rng());
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return f;
  };
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<DeepSample> v(1 + rng() % 6);
    for (DeepSample& s : v) {
      s.z = anyFloat();
      s.zBack = rng() % 2 ? anyFloat() : s.z + std::fabs(anyFloat());
      s.a = rng() % 2 ? anyFloat() : static_cast<float>(rng() % 1000) / 999.0f;
      s.r = anyFloat();
      s.g = 0.5f;
      s.b = 0.25f;
      s.mask = SubpixelMask((static_cast<uint64_t>(rng()) << 32) | rng());
      s.flags = SampleFlags(static_cast<uint32_t>(rng()));
    }
    const FlatPixel p = flattenPixel(v.data(), v.size());
    const FlatPixel legacy = deepref::deep::flattenPixelLegacy(v.data(), v.size());
    EXPECT_TRUE(p.a >= 0.0f && p.a <= 1.0f) << "trial " << trial << " alpha " << p.a;
    EXPECT_TRUE(legacy.a >= 0.0f && legacy.a <= 1.0f) << "trial " << trial << " alpha " << legacy.a;
    EXPECT_FALSE(std::isnan(p.z)) << "trial " << trial;
  }
}

TEST(FlattenPixel, PointsOnlyPixelsGiveTheGeneralSweepsAnswerBitForBit) {
  // A pixel of points alone takes a shorter loop than one with thick samples. A hard sample of
  // alpha 0 and colour 0 behind every point changes nothing (it emits 0 and lets everything
  // through), but sends the pixel through the general sweep: both must agree to the bit.
  std::mt19937 rng(77);
  std::uniform_int_distribution<int> count(1, 9), depthStep(0, 4), choice(0, 9);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const uint64_t masks[] = {0, ~uint64_t{0}, 0x0F0F0F0F0F0F0F0Full, 0x00000000FFFFFFFFull, 0x8000000000000001ull};
  int coincident = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<DeepSample> v(static_cast<size_t>(count(rng)));
    for (DeepSample& s : v) {
      s.z = s.zBack = 1.0f + 0.5f * depthStep(rng);  // a coarse grid: coincident points happen
      const int c = choice(rng);
      s.a = c == 0 ? 0.0f : (c == 1 ? 1.0f : unit(rng));
      s.r = s.a * unit(rng);
      s.g = s.a * unit(rng);
      s.b = s.a * unit(rng);
      if (choice(rng) == 0) s.flags = SampleFlags(SampleFlags::kMatte);
      s.mask = SubpixelMask(masks[std::uniform_int_distribution<int>(0, 4)(rng)]);
    }
    for (size_t i = 1; i < v.size(); ++i) coincident += v[i].z == v[0].z;
    std::vector<DeepSample> withHard = v;
    DeepSample nothing;
    nothing.z = 10.0f;
    nothing.zBack = 11.0f;
    nothing.flags = SampleFlags(SampleFlags::kHardSurface);
    withHard.push_back(nothing);
    const FlatPixel a = flatten(v), b = flatten(withHard);
    const float av[5] = {a.r, a.g, a.b, a.a, a.z}, bv[5] = {b.r, b.g, b.b, b.a, b.z};
    EXPECT_EQ(0, std::memcmp(av, bv, sizeof av)) << "trial " << trial << ": " << a.r << " " << a.a << " vs " << b.r << " " << b.a;
  }
  EXPECT_GT(coincident, 100);  // the merge of coincident points was exercised
}

TEST(FlattenImage, IsBitIdenticalWhateverTheThreadCount) {
  std::mt19937 rng(2026);
  const int w = 37, h = 23;
  std::vector<std::vector<DeepSample>> pixels;
  for (int i = 0; i < w * h; ++i) pixels.push_back(randomPixel(rng, true, true));
  const DeepImage image = DeepImage::fromPixels(Box2i{5, -3, 5 + w - 1, -3 + h - 1}, pixels);
  std::vector<float> single;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    single = flattenImage(image).data;
  }
  const deepref::deep::FlatImage many = flattenImage(image);
  ASSERT_EQ(many.channels, (std::vector<std::string>{"R", "G", "B", "A", "Z"}));
  EXPECT_EQ(many.dataWindow, image.dataWindow());
  ASSERT_EQ(single.size(), many.data.size());
  EXPECT_EQ(0, std::memcmp(single.data(), many.data.data(), single.size() * sizeof(float)));
  // And each pixel is flattenPixel's answer.
  const FlatPixel p = flatten(pixels[w + 3]);
  EXPECT_EQ(many.at(5 + 3, -2, 0), p.r);
  EXPECT_EQ(many.at(5 + 3, -2, 3), p.a);
}

}  // namespace
