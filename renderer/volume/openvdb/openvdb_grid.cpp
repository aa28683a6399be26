// The OpenVDB plugin's grids: read, checked and marched with OpenVDB (the
// interface is renderer/volume/vdb_plugin.h; VdbGrid in vdb_grid.h documents
// what each lookup does).
#include "renderer/volume/openvdb/openvdb_support.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <new>

#include <openvdb/math/DDA.h>
#include <openvdb/math/Ray.h>
#include <openvdb/openvdb.h>

#include "common/error.h"
#include "common/file_snapshot.h"
#include "common/memory_budget.h"
#include "renderer/volume/openvdb/vdb_precheck.h"

namespace deepref::renderer::volume {

using FloatTree = openvdb::FloatGrid::TreeType;
using RayT = openvdb::math::Ray<double>;
using Accessor = openvdb::tree::ValueAccessor<const FloatTree, false>;  // unregistered: cheap, per call
using Hdda = openvdb::math::VolumeHDDA<FloatTree, RayT, FloatTree::RootNodeType::ChildNodeType::LEVEL>;

namespace detail {

void initializeOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

std::string gridList(openvdb::io::File& file) {
  std::string names;
  int shown = 0;
  for (auto it = file.beginName(); it != file.endName(); ++it) {
    if (shown == 8) {
      names += ", ...";
      break;
    }
    names += (shown++ ? ", " : "") + quotedName(*it);
  }
  return names.empty() ? "no grids" : "grids " + names;
}

}  // namespace detail

namespace {

/// Refuses a grid the file's metadata says is over the memory budget, before reading it.
void checkMetadataSize(const openvdb::GridBase& meta, const std::string& what) {
  const auto bytes = meta.getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_MEM_BYTES);
  if (bytes && bytes->value() > 0) checkMemoryBudget(what, uint64_t(bytes->value()));
}

openvdb::FloatGrid::Ptr readFloatGrid(const FileSnapshot& snapshot, const std::string& gridName,
                                      const std::string& what) {
  // Every byte OpenVDB is about to read, checked by our own walk first, and
  // what it will allocate held to the budget (vdb_precheck.h). Both read the
  // same private copy of the file, so what was checked is what is read.
  const VdbPrecheck pre = precheckVdbFile(snapshot.path(), gridName, what);
  if (pre.found) checkMemoryBudget(what + ": grid " + quotedName(gridName), pre.memoryBytes + snapshot.size());
  openvdb::io::File file(snapshot.path());
  file.open(false);  // no delayed loading: every voxel is read (and checked) now, not while rendering
  if (!file.hasGrid(gridName))
    throw Error(what + ": no grid " + quotedName(gridName) + " (the file has " + detail::gridList(file) + ")");
  const openvdb::GridBase::Ptr meta = file.readGridMetadata(gridName);
  if (meta->type() != openvdb::FloatGrid::gridType())
    throw Error(what + ": grid " + quotedName(gridName) + " is a " + quotedName(meta->type()) +
                " grid, not a float grid (Tree_float_5_4_3)");
  checkMetadataSize(*meta, what + ": grid " + quotedName(gridName));
  openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(gridName));
  file.close();
  if (!grid) throw Error(what + ": grid " + quotedName(gridName) + " is not a float grid");
  return grid;
}

/// The transform must be affine and invertible, the values finite, the background 0.
void checkGrid(const openvdb::FloatGrid& grid, const std::string& what, float& maxValue) {
  const openvdb::math::Transform& xf = grid.transform();
  if (!xf.isLinear()) throw Error(what + ": the grid's transform is not linear (a frustum map is not supported)");
  const openvdb::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      if (!std::isfinite(m(i, j))) throw Error(what + ": the grid's transform is not finite");
  const double det = m.getMat3().det();
  if (!(std::fabs(det) > 1e-30) || !std::isfinite(det)) throw Error(what + ": the grid's transform is singular");
  if (grid.background() != 0.0f)
    throw Error(what + ": the grid's background is " + std::to_string(grid.background()) +
                ", not 0 (a fog volume's density is 0 outside its active voxels)");
  maxValue = 0.0f;
  for (auto it = grid.tree().cbeginValueAll(); it; ++it) {
    const float v = *it;
    if (!std::isfinite(v)) throw Error(what + ": the grid has a value that is not finite (" + std::to_string(v) + ")");
    if (it.isValueOn()) maxValue = std::max(maxValue, v);
  }
}

}  // namespace

namespace {

/// Trilinear over the active voxels only: the weights of inactive corners are
/// left out and the rest renormalised, so a constant region stays constant up
/// to the faces of its voxels' cells; 0 where no corner is active.
float activeTrilinear(const Accessor& acc, const openvdb::Vec3d& p) {
  const openvdb::Coord i0 = openvdb::Coord::floor(p);
  const openvdb::Vec3d f = p - i0.asVec3d();
  double sum = 0.0, weights = 0.0;
  using Leaf = FloatTree::LeafNodeType;
  constexpr int kLast = int(Leaf::DIM) - 1;
  if ((i0.x() & kLast) != kLast && (i0.y() & kLast) != kLast && (i0.z() & kLast) != kLast) {
    // The eight corners lie in one leaf (the common case): read it directly, same sums.
    if (const Leaf* leaf = acc.probeConstLeaf(i0)) {
      const openvdb::Index base = Leaf::coordToOffset(i0);
      for (int c = 0; c < 8; ++c) {
        const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
        const openvdb::Index o = base + (openvdb::Index(dx) << (2 * Leaf::LOG2DIM)) +
                                 (openvdb::Index(dy) << Leaf::LOG2DIM) + openvdb::Index(dz);
        if (!leaf->isValueOn(o)) continue;
        const double w = (dx ? f.x() : 1 - f.x()) * (dy ? f.y() : 1 - f.y()) * (dz ? f.z() : 1 - f.z());
        sum += w * leaf->getValue(o);
        weights += w;
      }
      return weights > 0.0 ? float(std::max(0.0, sum / weights)) : 0.0f;
    }
  }
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    float v = 0.0f;
    if (!acc.probeValue(i0.offsetBy(dx, dy, dz), v)) continue;
    const double w = (dx ? f.x() : 1 - f.x()) * (dy ? f.y() : 1 - f.y()) * (dz ? f.z() : 1 - f.z());
    sum += w * v;
    weights += w;
  }
  return weights > 0.0 ? float(std::max(0.0, sum / weights)) : 0.0f;
}

/// The ray's spans through leaves and active tiles (marcher coordinates).
void leafSpans(const FloatTree& tree, RayT ray, std::vector<RayT::TimeSpan>& spans) {
  Accessor acc(tree);
  Hdda hdda;
  hdda.hits(ray, acc, spans);
}

/// Steps of at most dt over the run [a, b] of active voxels, values looked up at their midpoints.
void emitRun(const Accessor& acc, const RayT& ray, double a, double b, double dt, double tShift, int& budget,
             std::vector<DensityStep>& out) {
  const int n = static_cast<int>(std::min<double>(std::ceil((b - a) / dt), budget));
  budget -= n;
  const double h = (b - a) / std::max(n, 1);
  for (int k = 0; k < n; ++k) {
    const double s0 = a + h * k, s1 = k + 1 == n ? b : a + h * (k + 1);
    const float v = activeTrilinear(acc, ray(0.5 * (s0 + s1)) - openvdb::Vec3d(0.5));
    if (v > 0.0f) out.push_back({float(s0 + tShift), float(s1 + tShift), v});
  }
}

}  // namespace

namespace {

class OpenVdbGrid final : public detail::GridData {
 public:
  OpenVdbGrid(openvdb::FloatGrid::ConstPtr grid, const openvdb::math::BBox<openvdb::Vec3d>& support)
      : grid_(std::move(grid)), support_(support) {}

  float value(const glm::dvec3& p) const override {
    Accessor acc(grid_->tree());
    return activeTrilinear(acc, openvdb::Vec3d(p.x, p.y, p.z));
  }

  void march(const glm::dvec3& origin, const glm::dvec3& direction, double tBegin, double tEnd, double dt,
             std::vector<DensityStep>& out) const override;

 private:
  openvdb::FloatGrid::ConstPtr grid_;
  openvdb::math::BBox<openvdb::Vec3d> support_;  ///< index space, in the marcher's coordinates (index + 1/2)
};

void OpenVdbGrid::march(const glm::dvec3& origin, const glm::dvec3& direction, double tBegin, double tEnd, double dt,
                        std::vector<DensityStep>& out) const {
  const double dirLength = glm::length(direction);
  if (!(tEnd > tBegin) || !(dt > 0.0) || !(dirLength > 0.0) || !std::isfinite(dirLength)) return;
  // OpenVDB's rays want positive times: parameter s = t - tBegin + 1; coordinates index + 1/2.
  const glm::dvec3 o = origin + (tBegin - 1.0) * direction + 0.5;
  RayT ray(openvdb::Vec3d(o.x, o.y, o.z), openvdb::Vec3d(direction.x, direction.y, direction.z), 1.0,
           1.0 + (tEnd - tBegin));
  if (!ray.clip(support_) || !(ray.t1() > ray.t0())) return;
  thread_local std::vector<RayT::TimeSpan> spans;
  leafSpans(grid_->tree(), ray, spans);
  Accessor acc(grid_->tree());
  const double tShift = tBegin - 1.0;
  int budget = kMaxMarchSteps;
  openvdb::math::DDA<RayT, 0> dda;
  for (const RayT::TimeSpan& span : spans) {
    const double lo = std::max(span.t0, ray.t0()), hi = std::min(span.t1, ray.t1());
    if (!(hi > lo)) continue;
    dda.init(ray, lo, hi);
    double runStart = -1.0, runEnd = -1.0;
    do {
      const double a = dda.time(), b = dda.next();
      if (!(b > a)) continue;
      if (acc.isValueOn(dda.voxel())) {
        if (runStart < 0.0 || a != runEnd) {
          if (runStart >= 0.0) emitRun(acc, ray, runStart, runEnd, dt, tShift, budget, out);
          runStart = a;
        }
        runEnd = b;
      }
    } while (dda.step() && budget > 0);
    if (runStart >= 0.0 && budget > 0) emitRun(acc, ray, runStart, runEnd, dt, tShift, budget, out);
  }
}

}  // namespace

namespace detail {

std::unique_ptr<GridData> readGrid(const std::string& path, const std::string& gridName, const std::string& what,
                                   GridSummary& out) {
  const FileSnapshot snapshot(path, what);
  openvdb::FloatGrid::Ptr grid;
  try {
    grid = readFloatGrid(snapshot, gridName, what);
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw Error(what + ": grid " + quotedName(gridName) + ": out of memory while reading it");
  } catch (const std::exception& e) {
    throw Error(what + ": cannot read the VDB file (" + escapeText(snapshot.withOriginalPath(e.what())) + ")");
  }
  const std::string gridWhat = what + ": grid " + quotedName(gridName);
  out.memoryBytes = grid->memUsage();
  checkMemoryBudget(gridWhat, out.memoryBytes);
  checkGrid(*grid, gridWhat, out.maxValue);
  const openvdb::Mat4d m = grid->transform().baseMap()->getAffineMap()->getMat4();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) out.indexToLocal[i][j] = m(i, j);  // OpenVDB's row vectors = glm's columns
  const openvdb::Vec3d vs = grid->voxelSize();
  out.voxelSize = std::min({vs.x(), vs.y(), vs.z()});
  out.activeVoxels = grid->activeVoxelCount();
  const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
  constexpr int kMaxIndex = 1 << 30;  // keeps every DDA coordinate, + 1, inside an int
  if (out.activeVoxels > 0 && !box.empty() &&
      (box.min().x() < -kMaxIndex || box.min().y() < -kMaxIndex || box.min().z() < -kMaxIndex ||
       box.max().x() > kMaxIndex || box.max().y() > kMaxIndex || box.max().z() > kMaxIndex))
    throw Error(gridWhat + ": active voxels beyond index +-2^30 (the marcher's range)");
  if (out.activeVoxels > 0 && !box.empty()) {  // the active voxels' cells: voxel i fills [i - 1/2, i + 1/2]
    out.indexMin = glm::dvec3(box.min().x(), box.min().y(), box.min().z()) - 0.5;
    out.indexMax = glm::dvec3(box.max().x(), box.max().y(), box.max().z()) + 0.5;
  } else {
    out.activeVoxels = 0;
  }
  // In the marcher's coordinates (index + 1/2), voxel i is the DDA's cell [i, i + 1).
  const openvdb::math::BBox<openvdb::Vec3d> support(
      openvdb::Vec3d(out.indexMin.x, out.indexMin.y, out.indexMin.z) + 0.5,
      openvdb::Vec3d(out.indexMax.x, out.indexMax.y, out.indexMax.z) + 0.5);
  return std::make_unique<OpenVdbGrid>(grid, support);
}

}  // namespace detail

}  // namespace deepref::renderer::volume
