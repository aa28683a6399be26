#include "deep/defocus.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/pixel_work.h"

namespace deepref::deep {

namespace {

// One output sample bound for target pixel `target` (index in the output window).
struct Splat {
  size_t target;
  DeepSample sample;
  size_t source;  // index of the source sample in image.allSamples(), for AOVs and ids
};

// Number of lattice points (dx, dy) with dx^2 + dy^2 <= r2.
long discCount(long reach, double r2) {
  long n = 0;
  for (long dy = -reach; dy <= reach; ++dy)
    for (long dx = -reach; dx <= reach; ++dx)
      if (static_cast<double>(dx * dx + dy * dy) <= r2) ++n;
  return n;
}

// Integer weights, in 1/256 of a subpixel, of the disc's lattice offsets (row-major over
// [-reach, reach]^2, 0 outside the disc): offset k of n gets floor(256(k+1)/n) - floor(256k/n),
// so they sum to exactly 256 and the coverage counts of every splat landing on one target
// subpixel of a fully covered surface add up to exactly 256 (docs/deep-format.md section 4).
// A disc of more than 256 points cannot give each one a whole count: the same formula then
// gives 256 of its points weight 1 and the others 0, spread evenly in row-major order (every
// n/256-th point), so the counts still sum to 256 and every weight is a whole 1/256.
//
// An ADDITIVE source sample of count c (weight c/256, docs/deep-format.md section 5) spreads
// its c counts instead of 256 (weights floor(c(k+1)/n) - floor(ck/n), summing to c): each
// splat's count is then the whole number of counts it receives, its colour and alpha the
// source's times count / c, and the splats of a partial-coverage group of full coverage
// still add up to exactly 256 per target subpixel (the group fills it once, as before).
std::vector<int> discWeights(long reach, double r2, long n, long total) {
  const long side = 2 * reach + 1;
  std::vector<int> w(static_cast<size_t>(side * side), 0);
  long k = 0;
  for (long dy = -reach; dy <= reach; ++dy)
    for (long dx = -reach; dx <= reach; ++dx) {
      if (static_cast<double>(dx * dx + dy * dy) > r2) continue;
      w[static_cast<size_t>((dy + reach) * side + dx + reach)] =
          static_cast<int>((total * (k + 1)) / n - (total * k) / n);
      ++k;
    }
  return w;
}

// Sum of the weights of the source subpixels (in `bits`) whose offset to target subpixel
// (cx, cy) (relative to the source pixel's first subpixel, rows down) lies in the disc.
long splatWeight(uint64_t bits, long cx, long cy, long reach, const std::vector<int>& weights) {
  const long side = 2 * reach + 1;
  long sum = 0;
  for (long row = 0; row < 8; ++row) {  // source rows, top down
    const long dy = row - cy;
    if (dy < -reach || dy > reach) continue;
    const uint64_t rowBits = (bits >> ((7 - row) * 8)) & 0xFFu;
    for (long col = 0; col < 8; ++col) {
      const long dx = col - cx;
      if (!((rowBits >> col) & 1u) || dx < -reach || dx > reach) continue;
      sum += weights[static_cast<size_t>((dy + reach) * side + dx + reach)];
    }
  }
  return sum;
}

// Splats sample `s` (source pixel (px, py), absolute) with subpixel radius R into `out`.
// Each target subpixel's share is its integer weight / total (discWeights: total = 256, or an
// additive source's count), so the coverage count written is exact.
void splatSample(const DeepSample& s, size_t sourceIndex, int px, int py, double radius, int levels,
                 const Box2i& outWindow, std::vector<Splat>& out) {
  const uint64_t bits = s.mask.isEmpty() ? ~uint64_t{0} : s.mask.bits();
  // Subpixel lattice: absolute column X = 8*px + sx, row Y = 8*py + (7 - sy) (rows down).
  const long reach = static_cast<long>(std::floor(radius));
  const double r2 = radius * radius;
  const long n = discCount(reach, r2);
  // Counts to spread: 256, or an additive source's own count (its weight in 1/256).
  const long total = s.flags.additive() && s.flags.coverageCount() > 0 ? s.flags.coverageCount() : 256;
  const std::vector<int> weights = discWeights(reach, r2, n, total);
  const double denominator = static_cast<double>(total);
  // Weights over the target region [8px - reach, 8px + 7 + reach]^2, relative.
  const long side = 8 + 2 * reach;
  std::map<std::pair<int, int>, std::map<long, uint64_t>> groups;  // target pixel -> weight -> mask
  for (long ty = 0; ty < side; ++ty)
    for (long tx = 0; tx < side; ++tx) {
      const long cx = tx - reach, cy = ty - reach;  // relative to the source pixel's first subpixel
      const long count = n == 1 ? (((bits >> ((7 - cy) * 8 + cx)) & 1u) ? 256 : 0)
                                : splatWeight(bits, cx, cy, reach, weights);
      if (count == 0) continue;
      const long ax = 8L * px + cx, ay = 8L * py + cy;  // absolute subpixel column and row
      const long tpx = ax >= 0 ? ax / 8 : -((-ax + 7) / 8), tpy = ay >= 0 ? ay / 8 : -((-ay + 7) / 8);
      const int sx = static_cast<int>(ax - 8 * tpx), sy = 7 - static_cast<int>(ay - 8 * tpy);
      groups[{static_cast<int>(tpy), static_cast<int>(tpx)}][count] |= uint64_t{1} << (sy * 8 + sx);
    }
  for (auto& [pixel, byCount] : groups) {
    const size_t target = static_cast<size_t>(pixel.first - outWindow.minY) * outWindow.width() +
                          static_cast<size_t>(pixel.second - outWindow.minX);
    // Quantised shares: subpixels whose count falls in one of `levels` equal bands of
    // (0, max] share one sample carrying their mean share (energy stays exact).
    std::map<long, std::pair<uint64_t, long>> banded;  // key -> (mask, sum of counts)
    const long maxCount = byCount.rbegin()->first;
    for (const auto& [count, mask] : byCount) {
      const long key = levels > 0 && static_cast<long>(byCount.size()) > levels
                           ? (count * levels + maxCount - 1) / maxCount
                           : count;
      banded[key].first |= mask;
      banded[key].second += count * __builtin_popcountll(mask);
    }
    for (const auto& [key, group] : banded) {
      const uint64_t mask = group.first;
      DeepSample d = s;
      const double share = static_cast<double>(group.second) / __builtin_popcountll(mask) / denominator;
      if (n == 1) {
        d.mask = (s.mask.isEmpty() && mask == ~uint64_t{0}) ? s.mask : SubpixelMask(mask);
      } else {
        d.mask = SubpixelMask(mask);
        d.r = static_cast<float>(s.r * share);
        d.g = static_cast<float>(s.g * share);
        d.b = static_cast<float>(s.b * share);
        d.a = static_cast<float>(s.a * share);
        // The splat's count: its share of the source's `total` counts (exact unless banded).
        const int c = static_cast<int>(std::lround(share * static_cast<double>(total)));
        d.flags = c < 256 ? s.flags.withCoverageCount(std::clamp(c, 1, 255)) : s.flags.withAdditive(true);
      }
      out.push_back({target, d, sourceIndex});
    }
  }
}

// Moves the additive splats of one surface in a pixel to a common depth (see
// LensSettings::surfaceTolerance). `w` is sorted by depth.
void snapSurfaces(PixelWork& w, double tolerance) {
  if (tolerance <= 0.0 || w.size() < 2) return;
  auto kind = [](const DeepSample& s) {
    return (s.isPoint() ? 0 : (s.flags.hardSurface() ? 1 : 2)) + (s.flags.matte() ? 3 : 0);
  };
  // One sweep front to back: each kind's current lead takes the following splats
  // within tolerance of its depth; the first one beyond starts a new lead.
  long lead[6] = {-1, -1, -1, -1, -1, -1};
  bool moved = false;
  for (size_t k = 0; k < w.size(); ++k) {
    DeepSample& s = w.samples[k];
    if (!s.flags.additive()) continue;
    const int kd = kind(s);
    if (lead[kd] >= 0) {
      const DeepSample& l = w.samples[static_cast<size_t>(lead[kd])];
      const double limit = tolerance * std::fabs(l.z);
      if (s.z - l.z <= limit && (l.isPoint() || std::fabs(s.zBack - l.zBack) <= limit)) {
        moved = moved || s.z != l.z || s.zBack != l.zBack;
        s.z = l.z;
        s.zBack = l.zBack;
        continue;
      }
    }
    lead[kd] = static_cast<long>(k);
  }
  if (moved) w.sort();
}

}  // namespace

double cocDiameterPixels(const LensSettings& lens, double z, int displayWidth) {
  const double f = lens.focalLengthMm, s = lens.focusDistance * lens.unitMm;
  if (!(lens.fStop > 0) || !(f > 0) || !(lens.sensorWidthMm > 0) || !(lens.unitMm > 0) || displayWidth <= 0)
    throw Error("defocus: f-stop, focal length, sensor width, unit and image width must be positive");
  if (!(s > f)) throw Error("defocus: the focus distance must be beyond the focal length");
  if (!(z > 0) || !std::isfinite(z)) throw Error("defocus: depth " + std::to_string(z) + " is not in front of the lens");
  const double zm = z * lens.unitMm;
  const double cocMm = f * f * std::fabs(zm - s) / (lens.fStop * zm * (s - f));
  const double pixelMm = lens.sensorWidthMm / displayWidth;
  return std::min(cocMm / pixelMm, std::max(0.0, lens.maxCocPixels));
}

DeepImage defocusImage(const DeepImage& image, const LensSettings& lens, DefocusStats* stats,
                       const std::function<void(double)>& progress) {
  const int displayWidth = image.displayWindow().width() > 0 ? image.displayWindow().width() : image.width();
  cocDiameterPixels(lens, lens.focusDistance, displayWidth);  // validates the settings
  const Box2i& in = image.dataWindow();
  double largest = 0.0;
  for (size_t p = 0; p < image.pixelCount(); ++p) {
    const ConstPixelRef px = image.pixel(p);
    for (size_t i = 0; i < px.count; ++i) {
      const DeepSample& s = px.samples[i];
      if (!(s.z > 0) || !std::isfinite(s.z)) {
        const int x = in.minX + static_cast<int>(p % static_cast<size_t>(image.width()));
        const int y = in.minY + static_cast<int>(p / static_cast<size_t>(image.width()));
        throw Error("defocus: pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") sample " +
                    std::to_string(i) + " has depth " + std::to_string(s.z) + ", not in front of the lens");
      }
      largest = std::max(largest, cocDiameterPixels(lens, s.z, displayWidth));
    }
  }
  const double maxRadius = 4.0 * largest;  // subpixels
  const int grow = maxRadius < 0.5 ? 0 : static_cast<int>(std::ceil(std::floor(maxRadius) / 8.0));
  const Box2i out = in.isEmpty() ? in : Box2i{in.minX - grow, in.minY - grow, in.maxX + grow, in.maxY + grow};

  std::vector<std::vector<Splat>> rows(static_cast<size_t>(image.height()));
  std::atomic<int> done{0};
  tbb::parallel_for(0, image.height(), [&](int row) {
    const int y = in.minY + row;
    for (int x = in.minX; x <= in.maxX; ++x) {
      const size_t pixel = image.pixelIndex(x, y);
      const ConstPixelRef px = image.pixel(pixel);
      for (size_t i = 0; i < px.count; ++i) {
        const double radius = 4.0 * cocDiameterPixels(lens, px.samples[i].z, displayWidth);  // subpixels
        splatSample(px.samples[i], image.firstSample(pixel) + i, x, y, radius < 0.5 ? 0.0 : radius,
                    lens.shareLevels, out, rows[static_cast<size_t>(row)]);
      }
    }
    const int finished = ++done;
    if (progress && (finished % 16 == 0 || finished == image.height()))
      progress(static_cast<double>(finished) / image.height());
  });

  const size_t ne = image.layout().extraChannels.size(), ni = image.layout().idChannels.size();
  DeepImage shape(out, image.displayWindow(), image.layout());
  std::vector<PixelWork> work(shape.pixelCount(), PixelWork(ne, ni));
  for (const std::vector<Splat>& row : rows)
    for (const Splat& s : row)
      work[s.target].push(s.sample, ne ? image.allExtras().data() + s.source * ne : nullptr,
                          ni ? image.allIds().data() + s.source * ni : nullptr);
  tbb::parallel_for(size_t{0}, work.size(), [&](size_t i) {
    work[i].sort();
    snapSurfaces(work[i], lens.surfaceTolerance);
  });
  shape.attributes() = image.attributes();
  shape.idManifest() = image.idManifest();
  DeepImage result = assemble(shape, work);
  if (stats) {
    stats->inputSamples = image.totalSamples();
    stats->outputSamples = result.totalSamples();
    stats->largestCocPixels = largest;
  }
  return result;
}

}  // namespace deepref::deep
