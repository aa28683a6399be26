// OpenVDB volumes behind one module: the only code that includes OpenVDB
// (docs/architecture.md). A VdbGrid is one float grid read from a .vdb file,
// checked (type, transform, values, size against the memory budget) and held
// read-only; the renderer marches rays through it in index space over the
// grid's active leaves and tiles only (openvdb::math::VolumeHDDA skips the
// empty space), then voxel by voxel (openvdb::math::DDA) through runs of
// active voxels, with trilinear lookups over the active voxels (see value()),
// so nothing
// outside this folder sees an OpenVDB type. Every OpenVDB exception is caught
// here and becomes one deepref::Error naming the file and the grid.
// vdb_make.h writes the test grids of `deepref makevdb`.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace deepref::renderer::volume {

/// One step of a march: the ray parameter range [t0, t1] and the grid's value
/// at the step's midpoint (VdbGrid::value).
struct DensityStep {
  float t0 = 0.0f, t1 = 0.0f;
  float density = 0.0f;
};

/// At most this many steps per march of one ray through one grid (a ray holds
/// at most 4096 fragments anyway, renderer/ray_fragments.h).
constexpr int kMaxMarchSteps = 1 << 16;

class VdbGrid {
 public:
  /// Reads float grid `gridName` of `path`. `where` starts every message
  /// ("scene.json: volumes[0]"). Throws deepref::Error for a missing or
  /// unreadable file, a missing grid (the message lists the file's grids), a
  /// grid that is not a float grid, a non-linear or singular transform, a
  /// non-zero background, a value that is not finite, or a grid larger than
  /// the memory budget (checked from the file's metadata before reading, and
  /// again from the grid read). Thread safe.
  static std::shared_ptr<const VdbGrid> load(const std::string& path, const std::string& gridName,
                                             const std::string& where);
  ~VdbGrid();
  VdbGrid(const VdbGrid&) = delete;
  VdbGrid& operator=(const VdbGrid&) = delete;

  /// The grid's index-to-local transform (the file's, column vectors).
  const glm::dmat4& indexToLocal() const { return indexToLocal_; }
  /// Bounds, in index space, where a lookup can be non-zero: the cells of the
  /// active voxels' bounding box (voxel i fills [i - 1/2, i + 1/2]).
  glm::dvec3 indexMin() const { return indexMin_; }
  glm::dvec3 indexMax() const { return indexMax_; }
  bool empty() const { return activeVoxels_ == 0; }
  uint64_t activeVoxels() const { return activeVoxels_; }
  uint64_t memoryBytes() const { return memoryBytes_; }
  /// The smallest voxel edge in local units.
  double voxelSize() const { return voxelSize_; }
  /// The largest value of the grid (of every active voxel and tile).
  float maxValue() const { return maxValue_; }

  /// The march of the index-space ray origin + t * direction over [tBegin,
  /// tEnd]: each run of consecutive active voxels' cells it crosses (found in
  /// the grid's leaves and active tiles only) cut into equal steps of at most
  /// `dt`, appended to `out` in order, at most kMaxMarchSteps; steps whose
  /// value is 0 are left out. Run ends are exact cell faces, so a constant
  /// region is integrated exactly. Deterministic, thread safe.
  void march(const glm::dvec3& origin, const glm::dvec3& direction, double tBegin, double tEnd, double dt,
             std::vector<DensityStep>& out) const;
  /// The value at an index-space point: trilinear between the voxel centres
  /// around it, over the active ones only (inactive corners' weights left out,
  /// the others renormalised), so a region of constant value stays constant up
  /// to its cells' faces; 0 where no corner is active, negative values as 0.
  /// Thread safe.
  float value(const glm::dvec3& indexPoint) const;

  struct Impl;

 private:
  VdbGrid();
  std::unique_ptr<Impl> impl_;
  glm::dmat4 indexToLocal_{1.0};
  glm::dvec3 indexMin_{0.0}, indexMax_{0.0};
  uint64_t activeVoxels_ = 0, memoryBytes_ = 0;
  double voxelSize_ = 1.0;
  float maxValue_ = 0.0f;
};

}  // namespace deepref::renderer::volume
