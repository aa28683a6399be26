// clusterPixel() keeps its working buffers in a per-thread scratch, so that a
// warm film (renderer/film.h) allocates nothing per pixel: once a pixel has
// been clustered, clustering it again, or any pixel no larger, performs no
// heap allocation. Counted by replacing the global operator new in this
// test executable (its own binary, so no other test is affected).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "cluster_synthetic.h"
#include "deep/cluster.h"

namespace {
std::atomic<size_t> gAllocations{0};
}  // namespace

void* operator new(size_t size) {
  ++gAllocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace deepref::deep {
namespace {

size_t allocationsOfSecondRun(const std::vector<Fragment>& fragments, const ClusterSettings& settings) {
  ClusteredPixel out;
  clusterPixel(fragments.data(), fragments.size(), settings, out);  // warms the scratch and `out`
  const size_t before = gAllocations.load();
  clusterPixel(fragments.data(), fragments.size(), settings, out);
  return gAllocations.load() - before;
}

TEST(ClusterPixel, AllocatesNothingOnceWarm) {
  for (int rays : {1, 4}) {
    testing::SyntheticOptions o;
    o.raysPerCell = rays;
    o.volumes = true;
    o.mattes = true;
    const std::vector<Fragment> fragments = testing::syntheticFragments(7, o);
    ASSERT_FALSE(fragments.empty());
    ClusterSettings settings;
    settings.raysPerCell = rays;
    EXPECT_EQ(allocationsOfSecondRun(fragments, settings), 0u) << rays << " rays, clustered";
    settings.maxSamples = 2;  // the cap's cost matrix and merging
    EXPECT_EQ(allocationsOfSecondRun(fragments, settings), 0u) << rays << " rays, capped";
    settings.enabled = false;
    EXPECT_EQ(allocationsOfSecondRun(fragments, settings), 0u) << rays << " rays, unclustered";
  }
}

}  // namespace
}  // namespace deepref::deep
