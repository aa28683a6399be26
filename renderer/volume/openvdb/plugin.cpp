// The OpenVDB plugin's entry point (renderer/volume/vdb_plugin.h): the one
// exported symbol of libdeepref_openvdb.so. Every call catches what the reader
// and writer throw and returns the message, so no exception crosses dlopen's
// boundary.
#include <new>

#include "common/error.h"
#include "common/memory_budget.h"
#include "renderer/volume/openvdb/openvdb_support.h"

#ifndef DEEPREF_VERSION
#error "DEEPREF_VERSION must be defined by the build (renderer/CMakeLists.txt)"
#endif

namespace deepref::renderer::volume::detail {

namespace {

std::unique_ptr<GridData> load(const std::string& path, const std::string& gridName, const std::string& what,
                               uint64_t budget, GridSummary& summary, std::string& error) {
  try {
    setMemoryBudget(budget, false);  // the plugin's own copy of common/ (atomic: concurrent loads set the same value)
    return readGrid(path, gridName, what, summary);
  } catch (const std::bad_alloc&) {
    error = what + ": grid " + quotedName(gridName) + ": out of memory while reading it";
  } catch (const std::exception& e) {
    error = e.what();
  }
  return nullptr;
}

bool write(const MakeVdbOptions& options, const std::string& path, std::string& error) {
  try {
    writeGrid(options, path);
    return true;
  } catch (const std::bad_alloc&) {
    error = "makevdb: out of memory while building the grid";
  } catch (const std::exception& e) {
    error = e.what();
  }
  return false;
}

const VdbPlugin kPlugin{kVdbPluginAbi, DEEPREF_VERSION, &load, &write};

}  // namespace

}  // namespace deepref::renderer::volume::detail

extern "C" __attribute__((visibility("default"))) const deepref::renderer::volume::detail::VdbPlugin*
deepref_vdb_plugin() {
  return &deepref::renderer::volume::detail::kPlugin;
}
