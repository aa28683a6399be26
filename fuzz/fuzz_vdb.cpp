// libFuzzer target: the VDB loader (renderer::volume::VdbGrid::load, the only
// OpenVDB reader) on arbitrary bytes as an in-memory file, grid "density";
// a grid that loads is marched along a few fixed rays, so the tree it built
// is walked too. Seeds: `deepref makevdb` grids (tools/fuzz.sh vdb).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/error.h"
#include "fuzz/fuzz_support.h"
#include "renderer/volume/vdb_grid.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const deepref::fuzz::MemoryFile file(data, size);
  try {
    const auto grid = deepref::renderer::volume::VdbGrid::load(file.path(), "density", "fuzz");
    std::vector<deepref::renderer::volume::DensityStep> steps;
    const glm::dvec3 mid = 0.5 * (grid->indexMin() + grid->indexMax());
    for (int axis = 0; axis < 3; ++axis) {
      glm::dvec3 dir(0.3, 0.2, 0.1);
      dir[axis] = 1.0;
      steps.clear();
      grid->march(mid - 1e3 * dir, dir, 0.0, 2e3, 0.5, steps);
    }
    (void)grid->value(mid);
  } catch (const deepref::Error&) {
    // rejected cleanly
  }
  return 0;
}
