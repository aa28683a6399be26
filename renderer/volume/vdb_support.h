// Internal to renderer/volume: what the loader and the writer share.
#pragma once

#include <string>

#include <openvdb/openvdb.h>

namespace deepref::renderer::volume::detail {

/// openvdb::initialize(), once per process (thread safe).
void initializeOpenVdb();
/// "grids 'density', 'temperature'" (at most eight names, escaped) or "no grids".
std::string gridList(openvdb::io::File& file);

}  // namespace deepref::renderer::volume::detail
