// Internal to renderer/volume: the interface between the VDB module, which has
// no OpenVDB in it, and the OpenVDB plugin (renderer/volume/openvdb/, built as
// the loadable module libdeepref_openvdb.so), which holds every use of OpenVDB.
//
// Linking libopenvdb costs every process about 48 ms of dynamic relocation at
// start (61,444 relocations; docs/volumes.md "The OpenVDB plugin"), whether it
// reads a grid or not, so the plugin is loaded with dlopen on the first VDB
// grid read or written and kept for the life of the process. Both sides are
// built by this project with the same compiler, so C++ types cross the
// interface; exceptions do not: each plugin call catches everything and returns
// the message.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/volume/vdb_grid.h"
#include "renderer/volume/vdb_make.h"

namespace deepref::renderer::volume::detail {

/// Raised when the plugin and the code loading it are not of one build.
inline constexpr int kVdbPluginAbi = 1;
/// The exported function returning the plugin's VdbPlugin.
inline constexpr const char* kVdbPluginEntry = "deepref_vdb_plugin";

/// A grid read by the plugin: its lookups (VdbGrid::value and march say what they do).
class GridData {
 public:
  virtual ~GridData() = default;
  virtual float value(const glm::dvec3& indexPoint) const = 0;
  virtual void march(const glm::dvec3& origin, const glm::dvec3& direction, double tBegin, double tEnd, double dt,
                     std::vector<DensityStep>& out) const = 0;
};

/// What VdbGrid keeps of a grid read (its fields, documented there).
struct GridSummary {
  glm::dmat4 indexToLocal{1.0};
  glm::dvec3 indexMin{0.0}, indexMax{0.0};
  uint64_t activeVoxels = 0, memoryBytes = 0;
  double voxelSize = 1.0;
  float maxValue = 0.0f;
};

struct VdbPlugin {
  int abi = kVdbPluginAbi;
  const char* version = "";  ///< the project version the plugin was built as
  /// Reads and checks float grid `gridName` of `path` (already walked by
  /// precheckVdbFile) with `budget` as the memory budget; messages start with
  /// `what`. Returns null and sets `error` (one line) when it fails.
  std::unique_ptr<GridData> (*load)(const std::string& path, const std::string& gridName, const std::string& what,
                                    uint64_t budget, GridSummary& summary, std::string& error) = nullptr;
  /// Writes the grid of `options` (already checked) to `path`. Returns false and sets `error` when it fails.
  bool (*write)(const MakeVdbOptions& options, const std::string& path, std::string& error) = nullptr;
};

/// The plugin's entry point: extern "C" const VdbPlugin* deepref_vdb_plugin();
using VdbPluginEntryFunction = const VdbPlugin* (*)();

/// The plugin, loaded on the first call (thread safe) from the file the
/// environment variable DEEPREF_OPENVDB_PLUGIN names when it is set, else the
/// first of: the folders beside the binary holding this code where an installed
/// executable or Python module finds it, the build tree, the installed library
/// folder; a candidate of another build (abi or version) is passed over. Throws
/// deepref::Error starting with `what` and naming every place looked at when
/// none loads.
const VdbPlugin& vdbPlugin(const std::string& what);

}  // namespace deepref::renderer::volume::detail
