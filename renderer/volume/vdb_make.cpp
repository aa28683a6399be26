#include "renderer/volume/vdb_make.h"

#include "common/error.h"
#include "renderer/volume/vdb_plugin.h"

// The grid is built and written by the OpenVDB plugin (vdb_plugin.h); the options are checked here first.

namespace deepref::renderer::volume {

namespace {

void checkOptions(const MakeVdbOptions& o) {
  if (o.kind != "box" && o.kind != "sphere" && o.kind != "cloud" && o.kind != "sheet")
    throw Error("makevdb: kind must be box, sphere, cloud or sheet (got " + quotedName(o.kind) + ")");
  if (o.resolution < 1 || o.resolution > 1024)
    throw Error("makevdb: resolution must be in 1..1024 (got " + std::to_string(o.resolution) + ")");
  if (!(o.voxelSize > 0.0) || !(o.voxelSize < 1e6)) throw Error("makevdb: voxel size must be in (0, 1e6)");
  if (!(o.density >= 0.0f) || !(o.density < 1e30f)) throw Error("makevdb: density must be in [0, 1e30)");
  if (o.gridName.empty()) throw Error("makevdb: the grid name must not be empty");
  if (o.halfFloat && o.valueType != "float") throw Error("makevdb: --half needs a float grid");
  if (o.compression != "blosc" && o.compression != "zip" && o.compression != "mask" && o.compression != "none")
    throw Error("makevdb: compression must be blosc, zip, mask or none (got " + quotedName(o.compression) + ")");
  if (o.valueType != "float" && o.valueType != "vec3" && o.valueType != "int")
    throw Error("makevdb: value type must be float, vec3 or int (got " + quotedName(o.valueType) + ")");
  if (o.instanceName == o.gridName) throw Error("makevdb: the instance needs another name than the grid");
}

}  // namespace

void writeVdbFile(const MakeVdbOptions& o, const std::string& path) {
  checkOptions(o);
  std::string error;
  if (!detail::vdbPlugin("makevdb").write(o, path, error)) throw Error(error);
}

}  // namespace deepref::renderer::volume
