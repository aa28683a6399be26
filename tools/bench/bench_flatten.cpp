// bench_flatten: how fast the exact masked flattener is next to the legacy
// in-order "over", on Weta's Leaves file (points, no masks) and on a synthetic
// 512x512 image with masks, volumes and intersecting hard surfaces. Prints
// pixels per second for each, the exact/legacy time ratio, and the exact
// flattener's samples per second per core two ways: total samples / (wall
// seconds x threads), and total samples / CPU seconds the process used (which a
// busy machine's other work does not inflate). No assertions.
//
//   bench_flatten [LEAVES.exr] [--threads N]
#include <sys/resource.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"

namespace {

using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::FlattenMode;
using deepref::deep::SampleFlags;
using deepref::deep::SubpixelMask;

/// 512x512, 6 samples a pixel: two intersecting hard surfaces on complementary
/// masks, a partial-mask volume, a full volume, a point inside it, a legacy point.
DeepImage syntheticImage() {
  const int size = 512;
  std::mt19937 rng(512);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const uint64_t masks[] = {0x0F0F0F0F0F0F0F0Full, 0x00000000FFFFFFFFull, 0x5555555555555555ull,
                            0x8000000000000001ull};
  std::vector<std::vector<DeepSample>> pixels(static_cast<size_t>(size) * size);
  for (auto& px : pixels) {
    const uint64_t m = masks[rng() % 4];
    auto make = [&](float z, float zBack, uint32_t flags, uint64_t mask) {
      DeepSample s;
      s.z = z;
      s.zBack = zBack;
      s.a = 0.2f + 0.8f * unit(rng);
      s.r = s.a * unit(rng);
      s.g = s.a * unit(rng);
      s.b = s.a * unit(rng);
      s.flags = SampleFlags(flags);
      s.mask = SubpixelMask(mask);
      px.push_back(s);
    };
    const float z = 1.0f + unit(rng);
    make(z, z + 1.0f, SampleFlags::kHardSurface, m);
    make(z + 0.5f, z + 1.5f, SampleFlags::kHardSurface, ~m);
    make(z + 0.2f, z + 2.0f, 0, m ^ 0x00FF00FF00FF00FFull);
    make(z - 0.5f, z + 3.0f, 0, ~uint64_t{0});
    make(z + 0.7f, z + 0.7f, SampleFlags::kHardSurface, 0);
    make(z + 4.0f, z + 4.0f, 0, 0);
  }
  return DeepImage::fromPixels(deepref::deep::Box2i::fromSize(size, size), pixels);
}

/// CPU seconds (user + system) this process has used so far, every thread included.
double cpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

/// Best of `runs` timings of flattenImage: wall seconds and CPU seconds (each the minimum over the runs).
struct Timing {
  double wall = 1e30, cpu = 1e30;
};

Timing timeFlatten(const DeepImage& image, FlattenMode mode, int runs) {
  Timing best;
  for (int i = 0; i < runs; ++i) {
    const double cpuStart = cpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    const deepref::deep::FlatImage flat = deepref::deep::flattenImage(image, mode);
    const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
    best.wall = std::min(best.wall, took.count());
    best.cpu = std::min(best.cpu, cpuSeconds() - cpuStart);
    if (flat.data.empty() && image.pixelCount() != 0) std::fprintf(stderr, "bench_flatten: empty result\n");
  }
  return best;
}

void report(const char* name, const DeepImage& image, int threads) {
  const int runs = 5;
  const Timing exact = timeFlatten(image, FlattenMode::kExact, runs);
  const Timing legacy = timeFlatten(image, FlattenMode::kLegacy, runs);
  const double pixels = static_cast<double>(image.pixelCount());
  const double samples = static_cast<double>(image.totalSamples());
  std::printf("%-28s %8zu px %9zu samples  exact %10.0f px/s (%.4f s)  legacy %10.0f px/s (%.4f s)  exact/legacy time %.2f\n",
              name, image.pixelCount(), image.totalSamples(), pixels / exact.wall, exact.wall, pixels / legacy.wall,
              legacy.wall, exact.wall / legacy.wall);
  std::printf("%-28s exact: %.2f M samples/s per core (wall, %d threads), %.2f M samples/s per CPU second (%.4f CPU s)\n",
              name, samples / (exact.wall * threads) * 1e-6, threads, samples / exact.cpu * 1e-6, exact.cpu);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::string leaves;
    int threads = 0;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--threads" && i + 1 < argc) {
        threads = std::atoi(argv[++i]);
      } else {
        leaves = arg;
      }
    }
    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0)
      limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
    if (threads <= 0) threads = tbb::this_task_arena::max_concurrency();
    std::fprintf(stderr, "bench_flatten: best of 5 runs each, %d threads\n", threads);
    if (!leaves.empty()) {
      std::fprintf(stderr, "bench_flatten: reading %s\n", leaves.c_str());
      report("Leaves (points, no masks)", deepref::deep::exr::readDeep(leaves), threads);
    }
    std::fprintf(stderr, "bench_flatten: building the synthetic 512x512 image\n");
    report("synthetic 512x512 masked", syntheticImage(), threads);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_flatten: error: %s\n", e.what());
    return 1;
  }
}
