// clusterPixel()'s fast path for the common pixel (one hard surface of one object,
// one fragment per cell, everything joining one cluster) against the general best-fit
// clustering it short-cuts: on many random and adversarial pixels (edges of the depth,
// colour and normal tolerances, two objects, two hits on one ray, mattes, volumes,
// -0 depths, alpha below and above 1, depth bands, the sample cap, the error bound's
// tightened tolerances, several rays per cell) the two outputs must be the same bit
// for bit whenever the fast path takes the pixel, and clusterPixel() must equal the
// general path on every pixel.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <numeric>
#include <random>
#include <tuple>
#include <vector>

#include "common/error.h"
#include "deep/cluster.h"

namespace deepref::deep {
namespace {

uint32_t bitsOf(float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

/// Empty when a and b are the same bit for bit, else what differs first.
std::string difference(const ClusteredPixel& a, const ClusteredPixel& b) {
  if (a.samples.size() != b.samples.size())
    return "sample count " + std::to_string(a.samples.size()) + " vs " + std::to_string(b.samples.size());
  for (size_t k = 0; k < a.samples.size(); ++k) {
    const DeepSample& x = a.samples[k];
    const DeepSample& y = b.samples[k];
    const float fx[6] = {x.z, x.zBack, x.r, x.g, x.b, x.a}, fy[6] = {y.z, y.zBack, y.r, y.g, y.b, y.a};
    for (int c = 0; c < 6; ++c)
      if (bitsOf(fx[c]) != bitsOf(fy[c])) return "sample " + std::to_string(k) + " field " + std::to_string(c);
    if (x.mask.bits() != y.mask.bits()) return "sample " + std::to_string(k) + " mask";
    if (x.flags.bits() != y.flags.bits()) return "sample " + std::to_string(k) + " flags";
  }
  if (a.objectIds != b.objectIds) return "object ids";
  if (a.fragmentSample != b.fragmentSample) return "fragmentSample";
  return "";
}

struct Case {
  std::vector<Fragment> fragments;
  ClusterSettings settings;
};

/// A pixel near the fast path's edges, from `seed`.
Case randomCase(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  auto pick = [&](std::initializer_list<float> v) { return *(v.begin() + rng() % v.size()); };
  auto chance = [&](float p) { return u(rng) < p; };
  Case c;
  ClusterSettings& s = c.settings;
  const float tighten = pick({1.0f, 4.0f, 32.0f});  // clusterPixelBounded's refinement levels
  s.depthTolerance = pick({0.05f, 0.01f, 0.0f}) / tighten;
  s.colorTolerance = pick({0.05f, 0.2f, 0.0f}) / tighten;
  s.volumeEndTolerance = tighten > 1.0f ? s.depthTolerance : 0.0f;
  s.normalAngleDegrees = pick({30.0f, 30.0f, 10.0f, 0.0f, 90.0f, 179.0f});
  s.depthBand = pick({0.0f, 0.0f, 0.002f, 0.02f});
  s.maxSamples = static_cast<int>(pick({0.0f, 0.0f, 1.0f, 2.0f}));
  s.raysPerCell = chance(0.1f) ? 2 : 1;

  std::vector<int> cells(64);
  std::iota(cells.begin(), cells.end(), 0);
  std::shuffle(cells.begin(), cells.end(), rng);
  const int count = chance(0.05f) ? 0 : 1 + static_cast<int>(rng() % 64);
  const float base = pick({1.0f, 3.5f, 0.0f, 1e-7f, 250.0f});
  const float depthSpread = base * s.depthTolerance * pick({0.0f, 0.5f, 0.99f, 1.0f, 1.01f, 2.0f}) +
                            (chance(0.1f) ? 1e-6f : 0.0f);
  const float colorSpread = s.colorTolerance * pick({0.0f, 0.3f, 0.999f, 1.0f, 1.001f, 3.0f});
  const float halfLimit = 0.5f * s.normalAngleDegrees * 3.14159265f / 180.0f;
  const float spreadAngle = halfLimit * pick({0.0f, 0.3f, 0.9f, 0.999f, 1.0f, 1.01f, 2.0f});
  const float alpha = pick({1.0f, 1.0f, 0.5f, 1.25f, 0.0f, -0.0f, -0.25f});
  const float rgb[3] = {u(rng), u(rng), u(rng)};
  const float theta = 3.14159265f * u(rng), phi = 6.2831853f * u(rng);
  const float axis[3] = {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
  const uint32_t hard = SampleFlags::kHardSurface;
  const uint32_t kind = chance(0.05f) ? 0u : (chance(0.05f) ? hard | SampleFlags::kMatte : hard);
  for (int i = 0; i < count; ++i) {
    Fragment f;
    f.cell = static_cast<uint8_t>(cells[static_cast<size_t>(i)]);
    f.ray = s.raysPerCell > 1 && chance(0.5f) ? 1 : 0;
    f.z = base + depthSpread * (chance(0.2f) ? pick({0.0f, 1.0f}) : u(rng));
    if (base == 0.0f && chance(0.5f)) f.z = -f.z;  // -0 among +0
    f.zBack = kind == 0 || chance(0.1f) ? f.z + depthSpread * u(rng) : f.z;
    if (kind == 0) f.zBack = f.z + 0.5f;
    const float a = alpha == 0.5f ? 0.2f + 0.8f * u(rng) : alpha;
    const float dc = colorSpread * (chance(0.2f) ? pick({0.0f, 1.0f}) : u(rng));
    f.r = rgb[0] * a + dc, f.g = rgb[1] * a, f.b = rgb[2] * a - dc, f.a = a;
    // A normal spreadAngle (at most) away from the axis, of about unit length.
    const float t = spreadAngle * (chance(0.2f) ? 1.0f : u(rng)), p = 6.2831853f * u(rng);
    float side[3] = {axis[1], -axis[0], 0.0f};
    if (std::fabs(axis[2]) > 0.9f) side[0] = 0.0f, side[1] = axis[2], side[2] = -axis[1];
    const float sl = std::sqrt(side[0] * side[0] + side[1] * side[1] + side[2] * side[2]);
    const float up[3] = {axis[1] * side[2] - axis[2] * side[1], axis[2] * side[0] - axis[0] * side[2],
                         axis[0] * side[1] - axis[1] * side[0]};
    const float length = chance(0.02f) ? pick({0.0f, 3.0f, 0.3f}) : 1.0f + 1e-4f * (u(rng) - 0.5f);
    float n[3];
    for (int k = 0; k < 3; ++k)
      n[k] = length * (std::cos(t) * axis[k] + std::sin(t) * (std::cos(p) * side[k] / sl + std::sin(p) * up[k] / sl));
    f.nx = n[0], f.ny = n[1], f.nz = n[2];
    f.objectId = 7;
    f.primId = rng() % 4;
    f.flags = SampleFlags(kind);
    c.fragments.push_back(f);
  }
  if (count > 0 && chance(0.08f)) c.fragments[rng() % c.fragments.size()].objectId = 8;
  if (count > 0 && chance(0.05f)) c.fragments[rng() % c.fragments.size()].flags = SampleFlags(hard | SampleFlags::kMatte);
  if (count > 0 && chance(0.08f)) {  // a second hit on one ray, behind
    Fragment f = c.fragments[rng() % c.fragments.size()];
    f.hit = 1;
    f.z = f.zBack = f.z + depthSpread * 0.5f;
    c.fragments.push_back(f);
  }
  if (count > 0 && chance(0.1f)) {  // -0 in a channel: 0 + v makes it +0 in the sums
    Fragment& f = c.fragments[rng() % c.fragments.size()];
    (chance(0.5f) ? f.r : f.a) = -0.0f;
  }
  if (chance(0.5f)) {
    std::shuffle(c.fragments.begin(), c.fragments.end(), rng);
  } else {  // as traced: cell by cell, a ray's hits in order (the fast path sums in this order)
    std::stable_sort(c.fragments.begin(), c.fragments.end(), [](const Fragment& x, const Fragment& y) {
      return std::tie(x.cell, x.ray, x.hit) < std::tie(y.cell, y.ray, y.hit);
    });
  }
  return c;
}

/// Whether the fragments come in strictly increasing cell order (the fast path's sum then
/// takes them in their own order, else through a table by cell).
bool inCellOrder(const std::vector<Fragment>& fragments) {
  for (size_t i = 1; i < fragments.size(); ++i)
    if (fragments[i].cell <= fragments[i - 1].cell) return false;
  return true;
}

TEST(ClusterFastPath, GivesTheGeneralPathsBytesOnRandomAndAdversarialPixels) {
  int taken = 0, declined = 0, takenInCellOrder = 0, takenOutOfOrder = 0;
  ClusteredPixel fast, general, full;
  for (uint32_t seed = 1; seed <= 40000; ++seed) {
    const Case c = randomCase(seed);
    const Fragment* f = c.fragments.data();
    const size_t n = c.fragments.size();
    cluster_paths::general(f, n, c.settings, general);
    clusterPixel(f, n, c.settings, full);
    ASSERT_EQ(difference(full, general), "") << "clusterPixel, seed " << seed;
    if (cluster_paths::singleSurface(f, n, c.settings, fast)) {
      ++taken;
      if (n > 1) ++(inCellOrder(c.fragments) ? takenInCellOrder : takenOutOfOrder);
      ASSERT_EQ(difference(fast, general), "") << "fast path, seed " << seed;
      ASSERT_LE(general.samples.size(), 1u) << "seed " << seed;
    } else {
      ++declined;
      EXPECT_TRUE(fast.samples.empty());
    }
  }
  // Both sides of the fast path's conditions are exercised many times.
  EXPECT_GT(taken, 3000);
  EXPECT_GT(declined, 8000);
  EXPECT_GT(takenInCellOrder, 500);
  EXPECT_GT(takenOutOfOrder, 500) << takenInCellOrder;
}

// The canonical order (keys of depth and cell/ray/hit, the full fragment order for ties):
// the general path's output must not
// depend on the order fragments come in, also with many fragments equal in depth and
// cell (another hit of the same ray) that differ in colour, object or normal.
TEST(ClusterCanonicalOrder, GeneralPathIsTheSameForEveryInputOrder) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  ClusteredPixel first, other;
  for (int pixel = 0; pixel < 300; ++pixel) {
    std::vector<Fragment> fragments;
    const int count = 20 + static_cast<int>(rng() % 200);
    for (int i = 0; i < count; ++i) {
      Fragment f;
      if (!fragments.empty() && u(rng) < 0.3f) {
        f = fragments[rng() % fragments.size()];  // the same depth and cell, another hit
        f.hit = static_cast<uint16_t>(i);
        f.r = u(rng) * 0.5f, f.objectId = 1 + rng() % 3, f.nx = u(rng);
      } else {
        f.cell = static_cast<uint8_t>(rng() % 64);
        f.hit = static_cast<uint16_t>(i);  // each fragment its own hit of its cell's ray, as traced
        const float coarse = 1.0f + static_cast<float>(rng() % 8) * 0.25f;  // ties in depth
        f.z = u(rng) < 0.2f ? (u(rng) < 0.5f ? 0.0f : -0.0f) : (u(rng) < 0.5f ? coarse : 1.0f + 2.0f * u(rng));
        f.zBack = u(rng) < 0.3f ? f.z + (u(rng) < 0.5f ? 0.5f : u(rng)) : f.z;
        f.a = u(rng) < 0.5f ? 1.0f : 0.5f;
        f.r = f.a * u(rng), f.g = f.a * 0.5f, f.b = 0.25f * f.a;
        f.nz = 1.0f, f.nx = 0.1f * u(rng);
        f.objectId = 1 + rng() % 3;
        f.flags = SampleFlags(f.zBack > f.z && u(rng) < 0.5f ? 0u : SampleFlags::kHardSurface);
      }
      fragments.push_back(f);
    }
    ClusterSettings settings;
    settings.maxSamples = static_cast<int>(rng() % 3) * 4;
    cluster_paths::general(fragments.data(), fragments.size(), settings, first);
    for (int order = 0; order < 4; ++order) {
      std::vector<size_t> perm(fragments.size());
      std::iota(perm.begin(), perm.end(), size_t{0});
      std::shuffle(perm.begin(), perm.end(), rng);
      std::vector<Fragment> shuffled;
      for (size_t i : perm) shuffled.push_back(fragments[i]);
      cluster_paths::general(shuffled.data(), shuffled.size(), settings, other);
      other.fragmentSample.clear(), first.fragmentSample.clear();  // indexed by input position
      ASSERT_EQ(difference(other, first), "") << "pixel " << pixel << " order " << order;
    }
  }
}

/// The canonical order written out independently: std::sort with the full comparison.
std::vector<size_t> referenceOrder(const std::vector<Fragment>& f) {
  std::vector<size_t> order(f.size());
  std::iota(order.begin(), order.end(), size_t{0});
  const auto key = [&](size_t i) {
    const Fragment& x = f[i];
    return std::make_tuple(x.z + 0.0f, x.zBack + 0.0f, x.cell, x.ray, x.hit, x.objectId, x.primId, x.flags.bits(), x.r,
                           x.g, x.b, x.a, x.nx, x.ny, x.nz, i);
  };
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  return order;
}

// Pixels of 10 to 400 fragments, none hidden (alpha below 1), so that the order holds them
// all: visibleOrder's keyed sort against the reference, with ties in depth, -0 and +0, and
// fragments equal in depth, cell, ray and hit (ties of everything the keys hold) that differ
// elsewhere.
TEST(ClusterCanonicalOrder, IsTheFullComparisonsOrder) {
  std::mt19937 rng(78);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<size_t> order;
  for (int pixel = 0; pixel < 400; ++pixel) {
    std::vector<Fragment> fragments;
    const int count = 10 + static_cast<int>(rng() % 390);
    for (int i = 0; i < count; ++i) {
      Fragment f;
      if (!fragments.empty() && u(rng) < 0.2f) {
        f = fragments[rng() % fragments.size()];
        f.r = 0.5f * u(rng), f.objectId = rng() % 3;
      } else {
        f.cell = static_cast<uint8_t>(rng() % 64);
        f.hit = static_cast<uint16_t>(rng() % 3);
        const float coarse = 1.0f + static_cast<float>(rng() % 4) * 0.5f;
        f.z = u(rng) < 0.1f ? (u(rng) < 0.5f ? 0.0f : -0.0f) : (u(rng) < 0.5f ? coarse : 100.0f * u(rng));
        f.zBack = u(rng) < 0.5f ? f.z : f.z + (u(rng) < 0.5f ? 0.5f : u(rng));
        f.a = 0.5f * u(rng), f.r = f.a;
        f.flags = SampleFlags(SampleFlags::kHardSurface);
      }
      fragments.push_back(f);
    }
    cluster_paths::canonicalOrder(fragments.data(), fragments.size(), 1, order);
    ASSERT_EQ(order, referenceOrder(fragments)) << "pixel " << pixel << " of " << count << " fragments";
  }
}

// The radix sort of the canonical order (taken from 48 visible fragments on) against the
// reference comparison sort, on pixels built at its edges: every fragment a surface (zBack
// = z: zBack's bytes are skipped) or all but one, keys equal in every byte it sorts (the
// same cell, ray, hit and depth), depths that differ only in one byte (low or high, sign
// and exponent), -0 and +0, infinities and negative depths, hit indices above 255, several
// rays per cell, input in (cell, ray, hit) order or not, and counts on both sides of the
// threshold.
TEST(ClusterCanonicalOrder, RadixOrderIsTheComparisonOrderOnAdversarialPixels) {
  std::mt19937 rng(79);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<size_t> order;
  int radixPixels = 0;
  for (int pixel = 0; pixel < 3000; ++pixel) {
    const int shape = pixel % 6;
    const int rays = pixel % 7 == 0 ? 3 : 1;
    const int count = pixel % 5 == 0 ? 46 + static_cast<int>(rng() % 5) : 1 + static_cast<int>(rng() % 300);
    const float base = std::initializer_list<float>{3.5f, 1.0f, -2.0f, 0.0f, 1e30f}.begin()[rng() % 5];
    std::vector<Fragment> fragments;
    for (int i = 0; i < count; ++i) {
      Fragment f;
      f.cell = static_cast<uint8_t>(shape == 1 ? rng() % 2 : rng() % 64);
      f.ray = static_cast<uint8_t>(rng() % static_cast<uint32_t>(rays));
      f.hit = static_cast<uint16_t>(shape == 2 ? rng() % 600 : rng() % 4);
      uint32_t bits;
      std::memcpy(&bits, &base, sizeof bits);
      if (shape == 3) bits ^= rng() % 4;                   // only the lowest byte differs
      if (shape == 4) bits ^= (rng() % 3) << 24;           // only the highest byte: sign, exponent
      if (shape == 0 || shape == 2) bits += rng() % 100000;
      std::memcpy(&f.z, &bits, sizeof bits);
      if (shape == 5) f.z = std::initializer_list<float>{0.0f, -0.0f, INFINITY, -INFINITY, 1.0f}.begin()[rng() % 5];
      if (shape == 1 && u(rng) < 0.5f) f.z = base;  // many keys alike in every sorted byte
      f.zBack = f.z;
      f.a = 0.5f * u(rng), f.r = f.a, f.objectId = rng() % 3, f.primId = rng() % 2;
      f.flags = SampleFlags(SampleFlags::kHardSurface);
      fragments.push_back(f);
    }
    if (pixel % 3 == 0) {  // one range fragment: zBack's bytes count again
      Fragment& f = fragments[rng() % fragments.size()];
      if (std::isfinite(f.z)) f.zBack = std::nextafter(f.z, INFINITY);
    }
    if (pixel % 11 == 0) fragments.push_back(fragments[rng() % fragments.size()]);  // an exact duplicate
    if (pixel % 4 == 1) {  // in (cell, ray, hit) order, as traced: the sort skips those bytes
      std::stable_sort(fragments.begin(), fragments.end(), [](const Fragment& x, const Fragment& y) {
        return std::tie(x.cell, x.ray, x.hit) < std::tie(y.cell, y.ray, y.hit);
      });
    }
    radixPixels += fragments.size() >= 48;
    cluster_paths::canonicalOrder(fragments.data(), fragments.size(), rays, order);
    ASSERT_EQ(order, referenceOrder(fragments)) << "pixel " << pixel << " of " << fragments.size() << " fragments";
  }
  EXPECT_GT(radixPixels, 2000);
}

/// A pixel as traced (cells, then rays, then hits in increasing order; `rays` rays per cell),
/// broken in one of eight ways chosen by `pixel`: none; two neighbours swapped; a fragment
/// repeated in place; -0 and +0 depths on one ray; one check failed (a NaN depth, zBack < z,
/// a cell or ray out of range, a colour not finite); hits of one ray out of depth order;
/// opaque and over-opaque hits hiding the hits behind them (with alpha -0.25).
std::vector<Fragment> tracedPixel(int pixel, int rays, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const int way = pixel % 8;
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell) {
    for (int ray = 0; ray < rays; ++ray) {
      if (u(rng) < 0.2f) continue;  // a ray without hits
      float z = 1.0f + u(rng);
      const int hits = 1 + static_cast<int>(rng() % 4);
      for (int hit = 0; hit < hits; ++hit) {
        Fragment f;
        f.cell = static_cast<uint8_t>(cell), f.ray = static_cast<uint8_t>(ray), f.hit = static_cast<uint16_t>(hit);
        f.z = z, f.zBack = u(rng) < 0.3f ? z + 0.1f * u(rng) : z;
        z = f.zBack + (u(rng) < 0.3f ? 0.0f : 0.2f * u(rng));  // ties in depth: the hit orders them
        f.a = way == 7 ? std::initializer_list<float>{1.0f, 1.25f, 0.5f, -0.25f}.begin()[rng() % 4] : 0.5f * u(rng);
        f.r = f.g = f.b = 0.5f * u(rng);
        f.nz = 1.0f, f.objectId = 1 + rng() % 2;
        f.flags = SampleFlags(f.zBack > f.z ? 0u : SampleFlags::kHardSurface);
        fragments.push_back(f);
      }
    }
  }
  if (fragments.size() < 2) return fragments;
  const size_t at = rng() % (fragments.size() - 1);
  const float nan = std::nanf("");
  if (way == 1) std::swap(fragments[at], fragments[at + 1]);
  if (way == 2) fragments.insert(fragments.begin() + static_cast<long>(at), fragments[at]);
  if (way == 3) fragments[at].z = fragments[at].zBack = -0.0f, fragments[at + 1].z = fragments[at + 1].zBack = 0.0f;
  if (way == 4) {
    const std::vector<std::function<void(Fragment&)>> checks = {
        [&](Fragment& f) { f.z = nan; },     [&](Fragment& f) { f.zBack = nan; },
        [](Fragment& f) { f.zBack = -1.0f; }, [](Fragment& f) { f.cell = 64; },
        [&](Fragment& f) { f.ray = static_cast<uint8_t>(rays); }, [](Fragment& f) { f.g = INFINITY; },
        [&](Fragment& f) { f.a = nan; }};
    checks[rng() % checks.size()](fragments[at]);
  }
  if (way == 5 && fragments[at + 1].hit > 0) fragments[at + 1].z = fragments[at + 1].zBack = fragments[at].z - 0.01f;
  return fragments;
}

/// What tracedOrder() must take, written out from its contract: every fragment passes the
/// checks, and each comes after the one before it in a later list or later on the same ray.
bool isTracedAndValid(const std::vector<Fragment>& fragments, int rays) {
  for (size_t i = 0; i < fragments.size(); ++i) {
    const Fragment& f = fragments[i];
    if (f.cell >= 64 || f.ray >= rays || std::isnan(f.z) || std::isnan(f.zBack) || f.zBack < f.z) return false;
    if (!std::isfinite(f.r) || !std::isfinite(f.g) || !std::isfinite(f.b) || !std::isfinite(f.a)) return false;
    if (i == 0) continue;
    const Fragment& p = fragments[i - 1];
    const int list = f.cell * rays + f.ray, previous = p.cell * rays + p.ray;
    if (list < previous) return false;
    if (list == previous && !(std::tie(p.z, p.zBack, p.hit) < std::tie(f.z, f.zBack, f.hit))) return false;
  }
  return true;
}

/// The reference order without the fragments hidden behind an opaque earlier hit of their
/// own ray (in traced order the earlier hits of a ray are the fragments before it).
std::vector<size_t> visibleReferenceOrder(const std::vector<Fragment>& fragments) {
  std::vector<bool> hidden(fragments.size(), false);
  for (size_t i = 1; i < fragments.size(); ++i) {
    const Fragment& f = fragments[i];
    const Fragment& p = fragments[i - 1];
    hidden[i] = p.cell == f.cell && p.ray == f.ray && (hidden[i - 1] || p.a >= 1.0f);
  }
  std::vector<size_t> order;
  for (size_t i : referenceOrder(fragments))
    if (!hidden[i]) order.push_back(i);
  return order;
}

// The general path's one pass for traced input (the checks, the rays' lists and the sort
// keys together) takes exactly the pixels in traced order that pass the checks, and gives
// the reference order of their visible fragments: on traced pixels with one to three rays
// per cell, each broken in one way (neighbours swapped, a repeat, -0 and +0, each check
// failed, a ray's hits out of order, opaque hits).
TEST(ClusterCanonicalOrder, TracedPassTakesTracedPixelsAndGivesTheReferenceOrder) {
  std::mt19937 rng(80);
  std::vector<size_t> order, canonical;
  int taken = 0, declined = 0;
  for (int pixel = 0; pixel < 4000; ++pixel) {
    const int rays = 1 + pixel % 3;
    const std::vector<Fragment> fragments = tracedPixel(pixel, rays, rng);
    const bool traced = cluster_paths::tracedOrder(fragments.data(), fragments.size(), rays, order);
    ASSERT_EQ(traced, isTracedAndValid(fragments, rays)) << "pixel " << pixel;
    if (!traced) {
      ++declined;
      continue;
    }
    ++taken;
    ASSERT_EQ(order, visibleReferenceOrder(fragments)) << "pixel " << pixel;
    cluster_paths::canonicalOrder(fragments.data(), fragments.size(), rays, canonical);
    ASSERT_EQ(order, canonical) << "pixel " << pixel;
  }
  EXPECT_GT(taken, 1500);
  EXPECT_GT(declined, 1000);
}

/// A pixel of stacked layers as the tracer gives them: each ray of each cell meets up to
/// seven layers (surfaces, mattes, volume pieces; one to three objects), in depth order ray
/// by ray or shuffled, with depth, colour and normal spreads around the tolerances.
Case layeredCase(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  auto pick = [&](std::initializer_list<float> v) { return *(v.begin() + rng() % v.size()); };
  Case c;
  ClusterSettings& s = c.settings;
  const float tighten = pick({1.0f, 4.0f, 32.0f});
  s.depthTolerance = 0.05f / tighten, s.colorTolerance = pick({0.05f, 0.2f}) / tighten;
  s.volumeEndTolerance = tighten > 1.0f ? s.depthTolerance : 0.0f;
  s.normalAngleDegrees = pick({30.0f, 10.0f});
  s.depthBand = pick({0.0f, 0.0f, 0.0f, 0.002f});
  s.maxSamples = static_cast<int>(pick({0.0f, 0.0f, 1.0f, 2.0f, 3.0f}));
  s.raysPerCell = u(rng) < 0.15f ? 2 : 1;
  const int layers = 1 + static_cast<int>(rng() % 7);
  const float spread = pick({0.0f, 0.5f, 1.0f, 3.0f});
  const float coverage = pick({1.0f, 0.9f, 0.5f});
  struct Layer { float z, thick, alpha, rgb[3], n[3]; uint32_t object, kind; };
  std::vector<Layer> stack;
  float z = 1.0f + 3.0f * u(rng);
  for (int l = 0; l < layers; ++l) {
    Layer y;
    y.z = z, z += pick({0.01f, 0.1f, 0.5f}) * z;
    y.kind = u(rng) < 0.1f ? 0u : (u(rng) < 0.1f ? SampleFlags::kHardSurface | SampleFlags::kMatte : SampleFlags::kHardSurface);
    y.thick = y.kind == 0 ? 0.05f * y.z : 0.0f;
    y.alpha = pick({0.5f, 0.5f, 1.0f, 0.3f});
    for (float& v : y.rgb) v = u(rng);
    const float t = u(rng);
    y.n[0] = std::sin(t), y.n[1] = 0.0f, y.n[2] = std::cos(t);
    y.object = 1 + rng() % 3;
    stack.push_back(y);
  }
  for (int cell = 0; cell < 64; ++cell) {
    for (int ray = 0; ray < s.raysPerCell; ++ray) {
      uint16_t hit = 0;
      for (const Layer& y : stack) {
        if (u(rng) >= coverage) continue;
        Fragment f;
        f.cell = static_cast<uint8_t>(cell), f.ray = static_cast<uint8_t>(ray), f.hit = hit++;
        f.z = y.z * (1.0f + s.depthTolerance * spread * (u(rng) - 0.5f));
        f.zBack = f.z + y.thick;
        const float a = y.alpha, dc = s.colorTolerance * spread * (u(rng) - 0.5f);
        f.r = y.rgb[0] * a + dc, f.g = y.rgb[1] * a, f.b = y.rgb[2] * a, f.a = a;
        if (y.kind != 0) f.nx = y.n[0] + 0.1f * spread * u(rng), f.ny = y.n[1], f.nz = y.n[2];
        f.objectId = y.object, f.primId = rng() % 8;
        f.flags = SampleFlags(y.kind);
        c.fragments.push_back(f);
      }
    }
  }
  if (u(rng) < 0.2f) {  // channels of far apart exponents within the colour tolerance: sums that round
    for (Fragment& f : c.fragments) f.r = pick({0.04f, 1e-20f, 3e-12f, 0.01f}) * (1.0f + u(rng)), f.g = 0.0f;
  }
  if (u(rng) < 0.3f) std::shuffle(c.fragments.begin(), c.fragments.end(), rng);
  return c;
}

// The general path's shortcuts (the radix sort of the canonical order, the one-ray coverage
// group) against the same path without them, bit for bit: stacked layers as traced (up to
// 448 fragments, caps that merge clusters sharing cells, depth bands, mattes, volumes, two
// rays per cell) and the fast path's adversarial pixels.
TEST(ClusterShortcuts, GiveTheReferencePathsBytesOnRandomAndAdversarialPixels) {
  ClusteredPixel fast, reference;
  size_t fragments = 0;
  for (uint32_t seed = 1; seed <= 6000; ++seed) {
    const Case c = seed % 2 ? layeredCase(seed) : randomCase(seed);
    fragments += c.fragments.size();
    cluster_paths::general(c.fragments.data(), c.fragments.size(), c.settings, fast);
    cluster_paths::generalReference(c.fragments.data(), c.fragments.size(), c.settings, reference);
    ASSERT_EQ(difference(fast, reference), "") << "seed " << seed;
  }
  EXPECT_GT(fragments, 200000u);
}

/// 64 cells of one flat opaque surface, as a person writes the sample down.
TEST(ClusterFastPath, OneOpaqueSurfaceIsOneFullSample) {
  std::vector<Fragment> fragments;
  for (int cell = 63; cell >= 0; --cell) {
    Fragment f;
    f.cell = static_cast<uint8_t>(cell);
    f.z = f.zBack = 2.0f + 0.0001f * static_cast<float>(cell % 8);  // 2 .. 2.0007
    f.r = 0.25f, f.g = 0.5f, f.b = 0.75f, f.a = 1.0f;
    f.nz = 1.0f;
    f.objectId = 3;
    f.flags = SampleFlags(SampleFlags::kHardSurface);
    fragments.push_back(f);
  }
  ClusteredPixel out;
  ASSERT_TRUE(cluster_paths::singleSurface(fragments.data(), fragments.size(), ClusterSettings{}, out));
  ASSERT_EQ(out.samples.size(), 1u);
  const DeepSample& s = out.samples[0];
  EXPECT_EQ(s.z, 2.0f);
  EXPECT_EQ(s.zBack, 2.0f + 0.0001f * 7.0f);
  EXPECT_EQ(s.mask.bits(), ~uint64_t{0});
  EXPECT_EQ(s.r, 0.25f);
  EXPECT_EQ(s.g, 0.5f);
  EXPECT_EQ(s.b, 0.75f);
  EXPECT_EQ(s.a, 1.0f);
  EXPECT_EQ(s.flags.bits(), SampleFlags::kHardSurface);  // coverage count 0: full cells
  EXPECT_EQ(out.objectIds, std::vector<uint32_t>{3});
  EXPECT_EQ(out.fragmentSample, std::vector<int32_t>(64, 0));
  // Two objects, or two hits on one ray, are the general path's.
  fragments[5].objectId = 4;
  EXPECT_FALSE(cluster_paths::singleSurface(fragments.data(), fragments.size(), ClusterSettings{}, out));
  fragments[5].objectId = 3;
  fragments.push_back(fragments[0]);
  fragments.back().hit = 1;
  EXPECT_FALSE(cluster_paths::singleSurface(fragments.data(), fragments.size(), ClusterSettings{}, out));
}

/// Every fragment breakage clusterPixel() must reject, one field each, and ray `badRay`.
std::vector<std::function<void(Fragment&)>> breakages(uint8_t badRay) {
  const float nan = std::nanf(""), inf = INFINITY;
  return {
      [=](Fragment& f) { f.ray = badRay; }, [](Fragment& f) { f.cell = 64; },
      [](Fragment& f) { f.cell = 255; },    [=](Fragment& f) { f.z = nan; },
      [=](Fragment& f) { f.zBack = nan; },  [=](Fragment& f) { f.z = f.zBack = nan; },
      [](Fragment& f) { f.zBack = 1.0f; },  [=](Fragment& f) { f.r = inf; },
      [=](Fragment& f) { f.g = -inf; },     [=](Fragment& f) { f.b = nan; },
      [=](Fragment& f) { f.a = inf; },      [=](Fragment& f) { f.a = -nan; },
  };
}

/// Each breakage of one fragment of `good` (the first, one in the middle, the last) must
/// throw, naming that fragment.
void expectEveryBreakageRejected(const std::vector<Fragment>& good, const ClusterSettings& settings) {
  ClusteredPixel out;
  const auto broken = breakages(static_cast<uint8_t>(settings.raysPerCell));
  for (size_t k = 0; k < broken.size(); ++k) {
    for (size_t at : {size_t{0}, good.size() / 2, good.size() - 1}) {
      std::vector<Fragment> bad = good;
      broken[k](bad[at]);
      try {
        clusterPixel(bad.data(), bad.size(), settings, out);
        ADD_FAILURE() << "breakage " << k << " at " << at << ": no error";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("fragment " + std::to_string(at) + " "), std::string::npos)
            << "breakage " << k << " at " << at << ": " << e.what();
      }
    }
  }
}

/// 64 cells of one flat surface at depth 2, `rays` rays each.
std::vector<Fragment> flatSurface(int rays) {
  std::vector<Fragment> fragments;
  for (int cell = 0; cell < 64; ++cell) {
    for (int ray = 0; ray < rays; ++ray) {
      Fragment f;
      f.cell = static_cast<uint8_t>(cell), f.ray = static_cast<uint8_t>(ray);
      f.z = f.zBack = 2.0f;
      f.r = 0.25f, f.g = 0.5f, f.b = 0.75f, f.a = 1.0f;
      f.nz = 1.0f;
      f.flags = SampleFlags(SampleFlags::kHardSurface);
      fragments.push_back(f);
    }
  }
  return fragments;
}

// clusterPixel() checks the fast path's pixels inside the fast path's own pass, and the
// others in one pass without a branch per test before the naming loop: a pixel but for one
// bad fragment (each check of clusterPixel()'s contract, in every colour lane) must throw,
// naming that fragment, whether it would be the fast path's, the general path's (two
// objects) or have two rays per cell; a valid pixel at the edges of the checks (infinite
// depths, a range fragment, -0) must give the general path's output.
TEST(ClusterFastPath, BadFragmentsAreRejectedOnEveryPath) {
  const std::vector<Fragment> good = flatSurface(1);
  ClusteredPixel out, general;
  ASSERT_TRUE(cluster_paths::singleSurface(good.data(), good.size(), ClusterSettings{}, out));
  expectEveryBreakageRejected(good, ClusterSettings{});
  std::vector<Fragment> twoObjects = good;
  for (size_t i = 0; i < twoObjects.size(); i += 2) twoObjects[i].objectId = 9;
  ASSERT_FALSE(cluster_paths::singleSurface(twoObjects.data(), twoObjects.size(), ClusterSettings{}, out));
  expectEveryBreakageRejected(twoObjects, ClusterSettings{});
  ClusterSettings twoRays;
  twoRays.raysPerCell = 2;
  expectEveryBreakageRejected(flatSurface(2), twoRays);
  const float inf = INFINITY;
  const std::vector<std::function<void(Fragment&)>> edges = {
      [&](Fragment& f) { f.z = -inf; },           [&](Fragment& f) { f.zBack = inf; },
      [&](Fragment& f) { f.z = f.zBack = inf; },  [&](Fragment& f) { f.z = f.zBack = -inf; },
      [](Fragment& f) { f.zBack = 2.01f; },       [](Fragment& f) { f.r = -0.0f, f.a = -0.0f; },
  };
  for (size_t k = 0; k < edges.size(); ++k) {
    std::vector<Fragment> edge = good;
    edges[k](edge[17]);
    clusterPixel(edge.data(), edge.size(), ClusterSettings{}, out);
    cluster_paths::general(edge.data(), edge.size(), ClusterSettings{}, general);
    EXPECT_EQ(difference(out, general), "") << "edge " << k;
  }
}

}  // namespace
}  // namespace deepref::deep
