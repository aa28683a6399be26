// The structural pre-check of a .vdb file, run by
// VdbGrid::load before OpenVDB reads a byte of it (docs/volumes.md, "Damaged
// files"). OpenVDB 10 trusts the sizes and counts it reads: a compressed
// chunk's size is allocated before it looks at the data, a string length is
// allocated and filled, a "negative" (uncompressed) chunk is read into a
// buffer of the node's size whatever its length, and node counts and masks
// create nodes whose memory far exceeds the file's bytes. This walk reads,
// with its own code, exactly the bytes io::File::open(false),
// readGridMetadata(name) and readGrid(name) of OpenVDB 10 will read for the
// wanted grid (and its instance parent), checks every length, count and offset
// against the bytes left, every chunk size against what OpenVDB expects, and
// adds up the memory OpenVDB will allocate (from the node classes' sizes), so
// the caller can hold it to the memory budget before OpenVDB allocates it.
#pragma once

#include <cstdint>
#include <string>

namespace deepref::renderer::volume {

struct VdbPrecheck {
  bool found = false;     ///< false: no grid of that name (the caller lets OpenVDB list the grids)
  bool halfFloat = false;  ///< the grid's values are stored as 16-bit halves
  bool instance = false;   ///< the grid shares the tree of another grid of the file
  uint64_t rootTiles = 0, upperNodes = 0, lowerNodes = 0, leaves = 0;
  /// An upper bound of what OpenVDB allocates while it opens the file and reads
  /// the grid: the nodes, their buffers, the metadata and the largest temporary.
  uint64_t memoryBytes = 0;
};

/// Walks `path` as OpenVDB 10 will read grid `gridName` of it. Throws
/// deepref::Error, one line starting with `what` (and naming the grid and the
/// byte offset), for a file OpenVDB could not read safely: not a VDB file, a
/// file version outside 222..224 (the versions modelled here), a stream
/// without grid offsets, a length, count or offset beyond the file, a chunk
/// size that does not match what OpenVDB expects, a metadata or map type whose
/// size is not known, a grid that is not a float grid, nodes at unaligned,
/// duplicate or far-away (beyond +-2^30) coordinates, or masks that disagree.
/// Does not check the memory budget (the caller does, with memoryBytes).
VdbPrecheck precheckVdbFile(const std::string& path, const std::string& gridName, const std::string& what);

}  // namespace deepref::renderer::volume
