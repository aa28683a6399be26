// Internal to the OpenVDB plugin (renderer/volume/openvdb/): what its reader,
// writer and entry point (plugin.cpp) share. Each function throws
// deepref::Error; plugin.cpp turns that into the interface's messages
// (renderer/volume/vdb_plugin.h).
#pragma once

#include <memory>
#include <string>

#include <openvdb/openvdb.h>

#include "renderer/volume/vdb_plugin.h"

namespace deepref::renderer::volume::detail {

/// openvdb::initialize(), once per process (thread safe).
void initializeOpenVdb();
/// "grids 'density', 'temperature'" (at most eight names, escaped) or "no grids".
std::string gridList(openvdb::io::File& file);

/// VdbPlugin::load, throwing (the memory budget is the plugin's own copy, set by the caller).
std::unique_ptr<GridData> readGrid(const std::string& path, const std::string& gridName, const std::string& what,
                                   GridSummary& summary);
/// VdbPlugin::write, throwing.
void writeGrid(const MakeVdbOptions& options, const std::string& path);

}  // namespace deepref::renderer::volume::detail
