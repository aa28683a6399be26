// The VDB pre-check (renderer/volume/openvdb/vdb_precheck.h) on valid files: every
// kind `deepref makevdb` writes, with every compression OpenVDB offers, full
// and half floats, and a file of two grids where the second is an instance of
// the first. Each passes the walk, loads, and loads the same grid as its
// blosc full-float twin; the walk's node counts match the analysis of the
// grid's shape; its memory estimate bounds what OpenVDB allocated.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/memory_budget.h"
#include "renderer/volume/vdb_grid.h"
#include "renderer/volume/vdb_make.h"
#include "renderer/volume/openvdb/vdb_precheck.h"
#include "tests/test_support.h"

using namespace deepref;
using namespace deepref::renderer::volume;

namespace {

std::string write(const std::string& dir, const MakeVdbOptions& o, const std::string& name) {
  const std::string path = dir + "/" + name + ".vdb";
  writeVdbFile(o, path);
  return path;
}

/// Values at a fixed set of index-space points through the grid.
std::vector<float> probe(const VdbGrid& grid, int n) {
  std::vector<float> out;
  for (int i = 0; i < 64; ++i) {
    const glm::dvec3 p(-0.1 * n + 1.2 * n * ((i * 7) % 64) / 63.0, -0.05 * n + 1.1 * n * ((i * 13) % 64) / 63.0,
                       n * i / 63.0);
    out.push_back(grid.value(p));
  }
  return out;
}

}  // namespace

TEST(VdbPrecheck, EveryKindCompressionAndHalfFloatPassesAndLoadsTheSameGrid) {
  const std::string dir = deepref::testing::scratchDir("vdb_precheck_kinds");
  for (const std::string kind : {"box", "sphere", "cloud", "sheet"}) {
    for (const int n : {8, 33}) {
      MakeVdbOptions o;
      o.kind = kind;
      o.resolution = n;
      const auto reference = VdbGrid::load(write(dir, o, "reference"), "density", "test");
      const std::vector<float> expected = probe(*reference, n);
      for (const std::string compression : {"blosc", "zip", "mask", "none"}) {
        for (const bool half : {false, true}) {
          SCOPED_TRACE(kind + " " + std::to_string(n) + " " + compression + (half ? " half" : ""));
          o.compression = compression;
          o.halfFloat = half;
          const std::string path = write(dir, o, "variant");
          const VdbPrecheck pre = precheckVdbFile(path, "density", "test");
          EXPECT_TRUE(pre.found);
          EXPECT_EQ(pre.halfFloat, half);
          const auto grid = VdbGrid::load(path, "density", "test");
          EXPECT_EQ(grid->activeVoxels(), reference->activeVoxels());
          EXPECT_GE(pre.memoryBytes, grid->memoryBytes());
          EXPECT_LE(pre.memoryBytes, 2 * grid->memoryBytes() + (uint64_t{1} << 20));
          const std::vector<float> got = probe(*grid, n);
          for (size_t i = 0; i < got.size(); ++i) {
            if (half) EXPECT_NEAR(got[i], expected[i], 1e-3f * (1.0f + std::fabs(expected[i]))) << i;
            else EXPECT_EQ(got[i], expected[i]) << i;
          }
        }
      }
    }
  }
}

TEST(VdbPrecheck, NodeCountsOfABoxMatchItsShape) {
  // makevdb's box of N voxels a side fills indices 0 .. N-1, and index 0 starts a
  // node of every level: ceil(N/8)^3 leaves (8^3 voxels), ceil(N/128)^3 lower
  // nodes (128^3), one upper node (4096^3), one root child and no root tile.
  const std::string dir = deepref::testing::scratchDir("vdb_precheck_counts");
  for (const int n : {8, 20, 136}) {
    MakeVdbOptions o;
    o.resolution = n;
    const VdbPrecheck pre = precheckVdbFile(write(dir, o, "box"), "density", "test");
    const uint64_t leaves = uint64_t((n + 7) / 8), lower = uint64_t((n + 127) / 128);
    EXPECT_EQ(pre.leaves, leaves * leaves * leaves) << n;
    EXPECT_EQ(pre.lowerNodes, lower * lower * lower) << n;
    EXPECT_EQ(pre.upperNodes, 1u) << n;
    EXPECT_EQ(pre.rootTiles, 0u) << n;
    EXPECT_FALSE(pre.instance);
  }
}

TEST(VdbPrecheck, AnInstancedSecondGridLoadsAsTheFirst) {
  const std::string dir = deepref::testing::scratchDir("vdb_precheck_instance");
  MakeVdbOptions o;
  o.kind = "cloud";
  o.resolution = 24;
  o.instanceName = "copy";
  const std::string path = write(dir, o, "two");
  const VdbPrecheck first = precheckVdbFile(path, "density", "test");
  const VdbPrecheck second = precheckVdbFile(path, "copy", "test");
  EXPECT_TRUE(first.found);
  EXPECT_TRUE(second.found);
  EXPECT_FALSE(first.instance);
  EXPECT_TRUE(second.instance);
  EXPECT_EQ(second.leaves, first.leaves);  // the parent's tree is walked for the instance
  EXPECT_FALSE(precheckVdbFile(path, "smoke", "test").found);
  const auto a = VdbGrid::load(path, "density", "test");
  const auto b = VdbGrid::load(path, "copy", "test");
  EXPECT_EQ(a->activeVoxels(), b->activeVoxels());
  EXPECT_EQ(probe(*a, 24), probe(*b, 24));
  EXPECT_GE(second.memoryBytes, b->memoryBytes());
}

TEST(VdbPrecheck, TheEstimateIsHeldToTheBudgetBeforeReading) {
  // A 128^3 box: 4096 leaves of 2 KB values each, so well over 8 MB; under a
  // 4 MB budget the loader refuses it with the estimate's size.
  const std::string dir = deepref::testing::scratchDir("vdb_precheck_budget");
  MakeVdbOptions o;
  o.resolution = 128;
  const std::string path = write(dir, o, "big");
  const VdbPrecheck pre = precheckVdbFile(path, "density", "test");
  EXPECT_EQ(pre.leaves, 4096u);
  EXPECT_GT(pre.memoryBytes, 4096u * 512u * 4u);
  const uint64_t saved = memoryBudget();
  setMemoryBudget(uint64_t{4} << 20, false);
  try {
    VdbGrid::load(path, "density", "test");
    ADD_FAILURE() << "loaded over the budget";
  } catch (const Error& e) {
    // The estimate plus the file's private copy, which the pre-check and OpenVDB both read
    // (common/file_snapshot.h).
    const uint64_t needs = pre.memoryBytes + uint64_t(std::filesystem::file_size(path));
    EXPECT_NE(std::string(e.what()).find("needs " + formatBytes(needs)), std::string::npos) << e.what();
  }
  setMemoryBudget(saved, false);
}

TEST(VdbPrecheck, DelayedLoadSizesMarkedAbsentAreReadAsOpenVdbReadsThem) {
  // DelayedLoadMetadata writes 0xffffffff as its compressed-sizes array's size when it
  // has none; OpenVDB 10 then reads no array and skips the rest of the item's bytes
  // (checked with the ASan fuzz_vdb of main, which has no pre-check: no allocation of
  // 4 GiB). A makevdb box of 8^3 voxels: count 1, a raw one-byte mask, then that size.
  const std::string dir = deepref::testing::scratchDir("vdb_precheck_sentinel");
  MakeVdbOptions o;
  o.resolution = 8;
  const std::string path = write(dir, o, "box");
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t item = bytes.find("__delayedload");
  ASSERT_NE(item, std::string::npos);
  const size_t sizes = item + 13 + 4 + 4 + 4 + 1;  // after the item's size, the count, the mask's size, the mask
  uint32_t value = 0;
  std::memcpy(&value, &bytes[sizes], 4);
  ASSERT_EQ(value, 0u) << "the layout changed";
  value = 0xffffffffu;
  std::memcpy(&bytes[sizes], &value, 4);
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << bytes;
  }
  EXPECT_TRUE(precheckVdbFile(path, "density", "test").found);
  EXPECT_EQ(VdbGrid::load(path, "density", "test")->activeVoxels(), 512u);
}
