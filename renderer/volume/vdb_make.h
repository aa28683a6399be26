// Test grids written with the OpenVDB API, for `deepref makevdb`, the tests
// and the shipped VDB scene (no .vdb file is committed: they are made when
// needed). Every grid is centred on the origin of its local space, voxel
// centres at (i + 0.5) * voxelSize - resolution * voxelSize / 2, so the active
// voxels of a box of resolution N fill exactly [-N v / 2, N v / 2] on each axis.
#pragma once

#include <string>

namespace deepref::renderer::volume {

struct MakeVdbOptions {
  /// "box": constant `density` in N^3 voxels; "sphere": density * (1 - r / R)
  /// inside the sphere of radius R = N v / 2 (a ramp to 0 at the surface);
  /// "cloud": a noise cloud (`seed`) in that sphere, values 0..density;
  /// "sheet": one voxel thick (the voxels of y index N / 2), N x N.
  std::string kind = "box";
  int resolution = 32;          ///< N, voxels along an edge, 1..1024
  double voxelSize = 1.0 / 32;  ///< local units, > 0
  float density = 1.0f;         ///< >= 0
  unsigned seed = 0;            ///< of the cloud's noise
  std::string gridName = "density";
  /// "float" (a FloatGrid), or for broken-input tests "vec3" (Vec3SGrid) or "int" (Int32Grid), same shape.
  std::string valueType = "float";
  /// Stored as 16-bit halves (OpenVDB's saveFloatAsHalf; float grids only).
  bool halfFloat = false;
  /// How OpenVDB compresses the values: "blosc" (with active-mask compression,
  /// OpenVDB's default), "zip" (the same with zlib; OpenVDB does not zip fog
  /// volumes, so such a grid's class is left unknown), "mask" (active-mask
  /// compression only) or "none".
  std::string compression = "blosc";
  /// When not empty, a second grid of this name sharing the first grid's tree
  /// (OpenVDB writes it as an instance: its metadata and transform only).
  std::string instanceName;
};

/// Writes `path` (opened and truncated here: give it an AtomicOutputFile's
/// path) as a .vdb file holding one grid made as `options` says, with OpenVDB's
/// statistics metadata. Throws deepref::Error for an option out of range or a
/// failed write.
void writeVdbFile(const MakeVdbOptions& options, const std::string& path);

}  // namespace deepref::renderer::volume
