#include "renderer/volume/vdb_grid.h"

#include <filesystem>

#include "common/error.h"
#include "common/memory_budget.h"
#include "renderer/volume/vdb_plugin.h"

// The grid is checked, read and marched by the OpenVDB plugin (vdb_plugin.h);
// this side holds what the plugin returns.

namespace deepref::renderer::volume {

struct VdbGrid::Impl {
  std::unique_ptr<detail::GridData> data;
};

VdbGrid::VdbGrid() : impl_(std::make_unique<Impl>()) {}
VdbGrid::~VdbGrid() = default;

std::shared_ptr<const VdbGrid> VdbGrid::load(const std::string& path, const std::string& gridName,
                                             const std::string& where) {
  const std::string what = where + ": " + quotedName(path);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(what + ": no such VDB file (or not a regular file)");
  const detail::VdbPlugin& plugin = detail::vdbPlugin(what);
  detail::GridSummary s;
  std::string error;
  std::unique_ptr<detail::GridData> data = plugin.load(path, gridName, what, memoryBudget(), s, error);
  if (!data) throw Error(error);
  std::shared_ptr<VdbGrid> out(new VdbGrid());
  out->indexToLocal_ = s.indexToLocal;
  out->indexMin_ = s.indexMin;
  out->indexMax_ = s.indexMax;
  out->activeVoxels_ = s.activeVoxels;
  out->memoryBytes_ = s.memoryBytes;
  out->voxelSize_ = s.voxelSize;
  out->maxValue_ = s.maxValue;
  out->impl_->data = std::move(data);
  return out;
}

float VdbGrid::value(const glm::dvec3& p) const { return empty() ? 0.0f : impl_->data->value(p); }

void VdbGrid::march(const glm::dvec3& origin, const glm::dvec3& direction, double tBegin, double tEnd, double dt,
                    std::vector<DensityStep>& out) const {
  if (!empty()) impl_->data->march(origin, direction, tBegin, tEnd, dt, out);
}

}  // namespace deepref::renderer::volume
