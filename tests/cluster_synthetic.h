// Synthetic fragment sets for the clustering tests, and the per-ray beauty
// written independently of deep/: every ray's own fragments composited front
// to back with plain "over" (mattes attenuate but add nothing), averaged over
// the pixel's 64 * n rays. This is what renderer.md step 8 calls the beauty.
#pragma once

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "deep/cluster.h"
#include "deep/flatten.h"
#include "deep/fragment.h"

namespace deepref::testing {

struct Rgba {
  double r = 0, g = 0, b = 0, a = 0;
};

/// Mean over all 64*raysPerCell rays of each ray's front-to-back composite.
inline Rgba perRayBeauty(const std::vector<deep::Fragment>& fragments, int raysPerCell) {
  Rgba sum;
  for (int cell = 0; cell < 64; ++cell) {
    for (int ray = 0; ray < raysPerCell; ++ray) {
      std::vector<deep::Fragment> own;
      for (const deep::Fragment& f : fragments)
        if (f.cell == cell && f.ray == ray) own.push_back(f);
      std::sort(own.begin(), own.end(), [](const deep::Fragment& x, const deep::Fragment& y) {
        return x.z < y.z || (x.z == y.z && x.hit < y.hit);
      });
      double t = 1.0;  // transmittance along this ray
      for (const deep::Fragment& f : own) {
        if (!f.flags.matte()) {
          sum.r += t * f.r, sum.g += t * f.g, sum.b += t * f.b, sum.a += t * f.a;
        }
        t *= 1.0 - f.a;
      }
    }
  }
  const double n = 64.0 * raysPerCell;
  return {sum.r / n, sum.g / n, sum.b / n, sum.a / n};
}

struct SyntheticOptions {
  int raysPerCell = 1;
  bool volumes = false;        ///< add volume pieces (aligned across the rays of a cell when n > 1)
  bool mattes = false;         ///< add matte surfaces at depths no other fragment has
  bool quantiseDepths = false; ///< surface depths on a grid of 0.5, so that rays of a cell coincide
  int maxHits = 3;
  /// Each ray gets its own volume slab (random start and length, cut in two
  /// pieces), so pieces of different rays overlap without lining up, and other
  /// rays' surfaces lie inside them.
  bool unalignedVolumes = false;
};

/// A random, reproducible fragment set: along each ray, hits in increasing
/// depth that never overlap each other; some rays see nothing.
inline std::vector<deep::Fragment> syntheticFragments(uint32_t seed, const SyntheticOptions& o) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<deep::Fragment> out;
  for (int cell = 0; cell < 64; ++cell) {
    // A volume slab shared by every ray of the cell (only its alpha differs).
    const bool slab = o.volumes && u(rng) < 0.5f;
    for (int ray = 0; ray < o.raysPerCell; ++ray) {
      const int hits = static_cast<int>(u(rng) * (o.maxHits + 1));
      float depth = 1.0f;
      uint16_t hit = 0;
      for (int h = 0; h < hits; ++h) {
        deep::Fragment f;
        f.cell = static_cast<uint8_t>(cell);
        f.ray = static_cast<uint8_t>(ray);
        f.hit = hit++;
        depth += 0.5f + u(rng);
        // On a grid of 0.5 the depths of one ray still increase strictly.
        f.z = f.zBack = o.quantiseDepths ? std::floor(2.0f * depth) / 2.0f : depth;
        f.a = h == hits - 1 && u(rng) < 0.5f ? 1.0f : 0.2f + 0.6f * u(rng);
        f.r = f.a * u(rng), f.g = f.a * u(rng), f.b = f.a * u(rng);
        f.nz = 1.0f;
        f.objectId = 1 + static_cast<uint32_t>(u(rng) * 2);
        f.flags = deep::SampleFlags(deep::SampleFlags::kHardSurface);
        if (o.mattes && u(rng) < 0.15f) {
          f.flags = f.flags.withMatte(true);
          f.objectId = 9;
          f.z = f.zBack = depth + 0.001f * (cell * 8 + ray) + 0.0003f;  // unique depth
        }
        if (slab && f.z > 5.0f) break;  // the slab comes later in depth order
        out.push_back(f);
      }
      if (o.unalignedVolumes && u(rng) < 0.7f) {
        const float start = depth + 0.1f + u(rng), length = 0.3f + 2.0f * u(rng);
        for (int piece = 0; piece < 2; ++piece) {
          deep::Fragment v;
          v.cell = static_cast<uint8_t>(cell);
          v.ray = static_cast<uint8_t>(ray);
          v.hit = hit++;
          v.z = start + 0.5f * length * piece, v.zBack = start + 0.5f * length * (piece + 1);
          v.a = 0.1f + 0.4f * u(rng);
          v.r = v.a * 0.3f, v.g = v.a * u(rng), v.b = v.a * 0.9f;
          v.objectId = 6;
          out.push_back(v);
        }
        // A surface behind the slab on some rays.
        if (u(rng) < 0.5f) {
          deep::Fragment f;
          f.cell = static_cast<uint8_t>(cell);
          f.ray = static_cast<uint8_t>(ray);
          f.hit = hit++;
          f.z = f.zBack = start + length + 0.01f + u(rng);
          f.a = 1.0f, f.r = 0.9f, f.g = 0.1f, f.b = 0.2f, f.nz = 1.0f, f.objectId = 2;
          f.flags = deep::SampleFlags(deep::SampleFlags::kHardSurface);
          out.push_back(f);
        }
      }
      if (slab) {
        deep::Fragment v;
        v.cell = static_cast<uint8_t>(cell);
        v.ray = static_cast<uint8_t>(ray);
        v.hit = hit++;
        v.z = 5.0f, v.zBack = 6.0f;
        v.a = 0.1f + 0.4f * u(rng);
        v.r = v.a * 0.8f, v.g = v.a * 0.5f, v.b = v.a * 0.2f;
        v.objectId = 5;
        out.push_back(v);
      }
    }
  }
  return out;
}

/// Flattens clustered output with the library's exact flattener.
inline deep::FlatPixel flattenClustered(const deep::ClusteredPixel& p) {
  return deep::flattenPixel(p.samples.data(), p.samples.size());
}

}  // namespace deepref::testing
