// The OpenVDB plugin's writer of the test grids of `deepref makevdb` (vdb_make.h
// says what each kind is; the options are checked before they get here).
#include "renderer/volume/openvdb/openvdb_support.h"

#include <cmath>
#include <cstdint>

#include <openvdb/openvdb.h>

#include "common/error.h"

namespace deepref::renderer::volume {

namespace {

uint32_t hash3(int x, int y, int z, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B9u ^ uint32_t(x) * 0x85EBCA6Bu ^ uint32_t(y) * 0xC2B2AE35u ^ uint32_t(z) * 0x27D4EB2Fu;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return h;
}

double lattice(int x, int y, int z, uint32_t seed) { return double(hash3(x, y, z, seed) & 0xFFFFFFu) / double(0xFFFFFF); }

/// Value noise, trilinear between hashed lattice values, smoothstep weights; 0..1.
double valueNoise(double x, double y, double z, uint32_t seed) {
  const int ix = int(std::floor(x)), iy = int(std::floor(y)), iz = int(std::floor(z));
  auto s = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const double fx = s(x - ix), fy = s(y - iy), fz = s(z - iz);
  double v = 0.0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    v += (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz) * lattice(ix + dx, iy + dy, iz + dz, seed);
  }
  return v;
}

/// The kind's value at voxel (i, j, k) of an N^3 block (0 = inactive).
double kindValue(const MakeVdbOptions& o, int i, int j, int k) {
  const int n = o.resolution;
  const double cx = i + 0.5 - n / 2.0, cy = j + 0.5 - n / 2.0, cz = k + 0.5 - n / 2.0;
  const double r = std::sqrt(cx * cx + cy * cy + cz * cz) / (n / 2.0);  // 0 at the centre, 1 at the sphere
  if (o.kind == "box") return o.density;
  if (o.kind == "sheet") return j == n / 2 ? o.density : 0.0;
  if (o.kind == "sphere") return r < 1.0 ? o.density * (1.0 - r) : 0.0;
  // cloud: two octaves of value noise, thresholded, fading out towards the sphere
  const double f = 6.0 / n;
  const double noise = 0.65 * valueNoise(cx * f, cy * f, cz * f, o.seed) +
                       0.35 * valueNoise(cx * 2 * f, cy * 2 * f, cz * 2 * f, o.seed + 1);
  const double shape = noise - 0.35 - 0.6 * r * r;
  return shape > 0.0 ? o.density * std::min(1.0, shape * 4.0) : 0.0;
}

template <typename GridT, typename Convert>
openvdb::GridBase::Ptr buildGrid(const MakeVdbOptions& o, Convert convert) {
  typename GridT::Ptr grid = GridT::create();
  auto acc = grid->getAccessor();
  const int n = o.resolution;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const double v = kindValue(o, i, j, k);
        if (v > 0.0 || (o.kind == "box" && v == 0.0)) acc.setValue(openvdb::Coord(i, j, k), convert(v));
      }
  const double half = n * o.voxelSize / 2.0;
  openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(o.voxelSize);
  xf->postTranslate(openvdb::Vec3d(o.voxelSize / 2.0 - half));
  grid->setTransform(xf);
  grid->setName(o.gridName);
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  return grid;
}

uint32_t compressionFlags(const std::string& name) {
  using namespace openvdb::io;
  if (name == "blosc") return COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK;
  if (name == "zip") return COMPRESS_ZIP | COMPRESS_ACTIVE_MASK;
  if (name == "mask") return COMPRESS_ACTIVE_MASK;
  return COMPRESS_NONE;
}

}  // namespace

void detail::writeGrid(const MakeVdbOptions& o, const std::string& path) {
  detail::initializeOpenVdb();
  openvdb::GridBase::Ptr grid;
  if (o.valueType == "float") grid = buildGrid<openvdb::FloatGrid>(o, [](double v) { return float(v); });
  else if (o.valueType == "vec3") grid = buildGrid<openvdb::Vec3SGrid>(o, [](double v) { return openvdb::Vec3s(float(v)); });
  else if (o.valueType == "int") grid = buildGrid<openvdb::Int32Grid>(o, [](double v) { return int32_t(std::lround(v)); });
  else throw Error("makevdb: value type must be float, vec3 or int (got " + quotedName(o.valueType) + ")");
  grid->addStatsMetadata();
  if (o.halfFloat) grid->setSaveFloatAsHalf(true);  // (it adds a metadata item even when false)
  if (o.compression == "zip") grid->setGridClass(openvdb::GRID_UNKNOWN);  // OpenVDB never zips a fog volume
  openvdb::GridPtrVec grids{grid};
  if (!o.instanceName.empty()) {
    openvdb::GridBase::Ptr instance = grid->copyGrid();  // shares the tree
    instance->setName(o.instanceName);
    grids.push_back(instance);
  }
  try {
    openvdb::io::File file(path);
    file.setCompression(compressionFlags(o.compression));
    file.write(grids);
    file.close();
  } catch (const std::exception& e) {
    throw Error("makevdb: cannot write " + quotedName(path) + " (" + escapeText(e.what()) + ")");
  }
}

}  // namespace deepref::renderer::volume
