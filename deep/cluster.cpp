// Sample collapsing: best-fit clustering of a pixel's fragments, the sample
// cap, and turning each cluster into masked samples (docs/clustering.md).
#include "deep/cluster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "deep/cluster_detail.h"

namespace deepref::deep {
namespace detail {
void unclusteredPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                      ClusteredPixel& out);
}  // namespace detail

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr uint32_t kKindBits = SampleFlags::kHardSurface | SampleFlags::kMatte;

struct Cluster {
  uint32_t objectId = 0;
  uint32_t kind = 0;  ///< flag bits hard | matte of every member
  double zMin = kInfinity, zMax = -kInfinity;
  double normal[3] = {0, 0, 0};  ///< sum of member normals
  double rgba[4] = {0, 0, 0, 0};  ///< sum of member colours
  std::vector<uint64_t> usedCells;  ///< per ray index: the cells whose ray this cluster holds
  std::vector<size_t> members;

  double meanColor(int c) const { return rgba[c] / static_cast<double>(members.size()); }
  bool isSurface() const { return kind & SampleFlags::kHardSurface; }
};

double positive(double tolerance) { return tolerance > 1e-12 ? tolerance : 1e-12; }

/// Angle in degrees between two vectors, 0 when either is (nearly) zero.
double angleDegrees(const double* a, const double* b) {
  const double la = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const double lb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  if (la < 1e-12 || lb < 1e-12) return 0.0;
  const double c = std::clamp((a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb), -1.0, 1.0);
  return std::acos(c) * (180.0 / M_PI);
}

/// Combined normalised distance of fragment f to cluster c, or +infinity when
/// any tolerance, the object, the kind or the one-ray rule forbids the join.
double fitDistance(const Fragment& f, const Cluster& c, const ClusterSettings& s) {
  if (f.objectId != c.objectId || (f.flags.bits() & kKindBits) != c.kind) return kInfinity;
  if ((c.usedCells[f.ray] >> f.cell) & 1u) return kInfinity;
  const double lo = std::min<double>(c.zMin, f.z), hi = std::max<double>(c.zMax, f.zBack);
  double depthTerm;
  if (c.isSurface()) {
    const double tol = positive(s.depthTolerance * std::max(std::fabs(lo), 1e-6));
    if (hi - lo > tol) return kInfinity;
    depthTerm = std::max({0.0, c.zMin - f.zBack, f.z - c.zMax}) / tol;
  } else {
    // Volume pieces join by depth overlap: at least half of the shorter range.
    const double overlap = std::min<double>(c.zMax, f.zBack) - std::max<double>(c.zMin, f.z);
    const double shorter = std::min<double>(c.zMax - c.zMin, f.zBack - f.z);
    if (shorter <= 0.0) {
      if (overlap < 0.0) return kInfinity;
      depthTerm = 0.0;
    } else {
      if (overlap < 0.5 * shorter) return kInfinity;
      depthTerm = 1.0 - std::min(1.0, overlap / shorter);
    }
  }
  const double fn[3] = {f.nx, f.ny, f.nz};
  const double angle = angleDegrees(fn, c.normal);
  if (angle > s.normalAngleDegrees) return kInfinity;
  const double fc[4] = {f.r, f.g, f.b, f.a};
  double colorDiff = 0.0;
  for (int k = 0; k < 4; ++k) colorDiff = std::max(colorDiff, std::fabs(fc[k] - c.meanColor(k)));
  if (colorDiff > s.colorTolerance) return kInfinity;
  return depthTerm + angle / positive(s.normalAngleDegrees) + colorDiff / positive(s.colorTolerance);
}

/// Cost of merging two clusters under the sample cap: the same normalised
/// terms without limits, plus penalties that make merges of different objects,
/// kinds and one ray's fragments the last resort.
double mergeCost(const Cluster& a, const Cluster& b, const ClusterSettings& s) {
  const double lo = std::min(a.zMin, b.zMin), hi = std::max(a.zMax, b.zMax);
  const double tol = positive(s.depthTolerance * std::max(std::fabs(lo), 1e-6));
  double cost = (hi - lo) / tol;
  cost += angleDegrees(a.normal, b.normal) / positive(s.normalAngleDegrees);
  double colorDiff = 0.0;
  for (int k = 0; k < 4; ++k) colorDiff = std::max(colorDiff, std::fabs(a.meanColor(k) - b.meanColor(k)));
  cost += colorDiff / positive(s.colorTolerance);
  if (a.objectId != b.objectId) cost += 1e3;
  if (a.kind != b.kind) cost += 1e4;
  for (size_t r = 0; r < a.usedCells.size(); ++r) {
    if (a.usedCells[r] & b.usedCells[r]) {
      cost += 1e5;
      break;
    }
  }
  return cost;
}

void addMember(Cluster& c, const Fragment& f, size_t index) {
  c.zMin = std::min<double>(c.zMin, f.z);
  c.zMax = std::max<double>(c.zMax, f.zBack);
  c.normal[0] += f.nx, c.normal[1] += f.ny, c.normal[2] += f.nz;
  c.rgba[0] += f.r, c.rgba[1] += f.g, c.rgba[2] += f.b, c.rgba[3] += f.a;
  c.usedCells[f.ray] |= uint64_t{1} << f.cell;
  c.members.push_back(index);
}

void absorb(Cluster& into, Cluster& from) {
  if (from.members.size() > into.members.size()) {
    into.objectId = from.objectId;
    into.kind = from.kind;
  }
  into.zMin = std::min(into.zMin, from.zMin);
  into.zMax = std::max(into.zMax, from.zMax);
  for (int k = 0; k < 3; ++k) into.normal[k] += from.normal[k];
  for (int k = 0; k < 4; ++k) into.rgba[k] += from.rgba[k];
  for (size_t r = 0; r < into.usedCells.size(); ++r) into.usedCells[r] |= from.usedCells[r];
  into.members.insert(into.members.end(), from.members.begin(), from.members.end());
}

/// One group of a cluster's cells that share a coverage count (0 = full).
struct CellGroup {
  SubpixelMask mask;
  double value[4] = {0, 0, 0, 0};  ///< sum over cells of the cell's share-weighted colour
  double weight = 0.0;             ///< sum over cells of the cell's share
  int cells = 0;
  float zMin = std::numeric_limits<float>::infinity(), zMax = -std::numeric_limits<float>::infinity();
};

/// The samples of one cluster, keyed by coverage count. Per cell, each member
/// f of ray r stands for H_r(f-)/n of the cell's rays; relative to what reaches
/// the cluster's front in that cell (the rays' mean holdout there), the members
/// sum to the cell's weight s (docs/clustering.md). With one ray per cell s = 1.
/// Cells of equal count are then averaged into one sample.
std::map<int, CellGroup> cellGroups(const Cluster& c, const Fragment* fragments, const detail::CellRays& rays) {
  struct Cell {
    double value[4] = {0, 0, 0, 0};
    double weight = 0.0;  ///< sum of H_r(f-)/n over the cell's members
    float zMin = std::numeric_limits<float>::infinity(), zMax = -std::numeric_limits<float>::infinity();
  };
  const bool oneRay = rays.raysPerCell() == 1;
  std::map<int, Cell> cells;
  for (size_t m : c.members) {
    const Fragment& f = fragments[m];
    Cell& cell = cells[f.cell];
    const double w = oneRay ? 1.0 : rays.ownHoldout(m) / rays.raysPerCell();
    cell.value[0] += f.r * w, cell.value[1] += f.g * w, cell.value[2] += f.b * w;
    cell.value[3] += std::clamp(f.a, 0.0f, 1.0f) * w;
    cell.weight += w;
    cell.zMin = std::min(cell.zMin, f.z), cell.zMax = std::max(cell.zMax, f.zBack);
  }
  std::map<int, CellGroup> groups;
  for (auto& [index, cell] : cells) {
    if (!oneRay) {
      const double front = rays.meanHoldout(index, cell.zMin);
      const double scale = front > 0.0 ? 1.0 / front : 0.0;
      for (double& v : cell.value) v *= scale;
      cell.weight = std::min(1.0, cell.weight * scale);
    }
    CellGroup& g = groups[detail::coverageCountForShare(cell.weight)];
    g.mask |= SubpixelMask(uint64_t{1} << index);
    for (int k = 0; k < 4; ++k) g.value[k] += cell.value[k];
    g.weight += cell.weight;
    g.cells += 1;
    g.zMin = std::min(g.zMin, cell.zMin), g.zMax = std::max(g.zMax, cell.zMax);
  }
  return groups;
}

/// Appends the sample of group g and records it for the members whose cell it covers.
void emitGroup(const Cluster& c, const CellGroup& g, int count, bool severalRays, const Fragment* fragments,
               ClusteredPixel& out) {
  for (size_t m : c.members) {
    if (g.mask.test(fragments[m].cell)) out.fragmentSample[m] = static_cast<int32_t>(out.samples.size());
  }
  DeepSample s;
  s.z = g.zMin;
  s.zBack = g.zMax;
  s.mask = g.mask;
  s.r = static_cast<float>(g.value[0] / g.cells);
  s.g = static_cast<float>(g.value[1] / g.cells);
  s.b = static_cast<float>(g.value[2] / g.cells);
  s.a = std::min(1.0f, static_cast<float>(g.value[3] / g.cells));
  s.flags = SampleFlags(c.kind).withCoverageCount(count);
  if (severalRays) s.flags = s.flags.withAdditive(true);
  out.samples.push_back(s);
  out.objectIds.push_back(c.objectId);
}

}  // namespace

void clusterPixel(const Fragment* fragments, size_t count, const ClusterSettings& settings,
                  ClusteredPixel& out) {
  out.clear();
  detail::checkFragments(fragments, count, settings.raysPerCell);
  if (!settings.enabled) {
    detail::unclusteredPixel(fragments, count, settings, out);
    return;
  }
  const detail::CellRays rays(fragments, count, settings.raysPerCell);
  std::vector<size_t> order;
  for (size_t i = 0; i < count; ++i) {
    if (rays.ownHoldout(i) > 0.0) order.push_back(i);  // hidden behind opaque hits of its own ray
  }
  std::sort(order.begin(), order.end(),
            [&](size_t x, size_t y) { return detail::fragmentLess(fragments[x], fragments[y]); });

  std::vector<Cluster> clusters;
  for (size_t i : order) {
    const Fragment& f = fragments[i];
    size_t best = clusters.size();
    double bestDistance = kInfinity;
    for (size_t k = 0; k < clusters.size(); ++k) {
      const double d = fitDistance(f, clusters[k], settings);
      if (d < bestDistance) bestDistance = d, best = k;
    }
    if (best == clusters.size()) {
      Cluster c;
      c.objectId = f.objectId;
      c.kind = f.flags.bits() & kKindBits;
      c.usedCells.assign(static_cast<size_t>(settings.raysPerCell), 0);
      clusters.push_back(std::move(c));
    }
    addMember(clusters[best], f, i);
  }

  // Coverage groups (= output samples) of each cluster; the cap counts those.
  std::vector<std::map<int, CellGroup>> groups;
  size_t total = 0;
  for (const Cluster& c : clusters) {
    groups.push_back(cellGroups(c, fragments, rays));
    total += groups.back().size();
  }
  const size_t cap = settings.maxSamples > 0 ? static_cast<size_t>(settings.maxSamples) : 0;
  std::vector<bool> alive(clusters.size(), true);
  size_t aliveCount = clusters.size();
  if (cap > 0 && total > cap && aliveCount > 1) {
    // Greedy merging of the cheapest pair, with each row's cheapest partner cached.
    const size_t k = clusters.size();
    std::vector<double> cost(k * k, kInfinity);
    for (size_t a = 0; a < k; ++a)
      for (size_t b = a + 1; b < k; ++b)
        cost[a * k + b] = cost[b * k + a] = mergeCost(clusters[a], clusters[b], settings);
    std::vector<size_t> rowBest(k, k);
    auto refreshRow = [&](size_t i) {
      rowBest[i] = k;
      for (size_t j = 0; j < k; ++j) {
        if (j != i && alive[j] && (rowBest[i] == k || cost[i * k + j] < cost[i * k + rowBest[i]])) rowBest[i] = j;
      }
    };
    for (size_t i = 0; i < k; ++i) refreshRow(i);
    while (total > cap && aliveCount > 1) {
      size_t a = k;
      for (size_t i = 0; i < k; ++i) {
        if (alive[i] && rowBest[i] < k && (a == k || cost[i * k + rowBest[i]] < cost[a * k + rowBest[a]])) a = i;
      }
      size_t b = rowBest[a];
      if (b < a) std::swap(a, b);  // the earlier cluster absorbs the later one
      absorb(clusters[a], clusters[b]);
      alive[b] = false;
      --aliveCount;
      total -= groups[a].size() + groups[b].size();
      groups[a] = cellGroups(clusters[a], fragments, rays);
      groups[b].clear();
      total += groups[a].size();
      for (size_t j = 0; j < k; ++j) {
        if (j != a && alive[j]) cost[a * k + j] = cost[j * k + a] = mergeCost(clusters[a], clusters[j], settings);
      }
      for (size_t i = 0; i < k; ++i) {
        if (!alive[i]) continue;
        if (i == a || rowBest[i] == a || rowBest[i] == b) {
          refreshRow(i);
        } else if (cost[i * k + a] < cost[i * k + rowBest[i]]) {
          rowBest[i] = a;
        }
      }
    }
  }

  const bool severalRays = settings.raysPerCell > 1;
  out.fragmentSample.assign(count, -1);
  for (size_t k = 0; k < clusters.size(); ++k) {
    if (!alive[k]) continue;
    if (cap > 0 && total > cap) {
      // One cluster left and still more coverage groups than the cap: one sample of mean weight.
      CellGroup all;
      for (const auto& [c, g] : groups[k]) {
        all.mask |= g.mask;
        for (int j = 0; j < 4; ++j) all.value[j] += g.value[j];
        all.weight += g.weight, all.cells += g.cells;
        all.zMin = std::min(all.zMin, g.zMin), all.zMax = std::max(all.zMax, g.zMax);
      }
      emitGroup(clusters[k], all, detail::coverageCountForShare(all.weight / all.cells), severalRays, fragments, out);
      continue;
    }
    for (const auto& [c, g] : groups[k]) emitGroup(clusters[k], g, c, severalRays, fragments, out);
  }

  // Sort by (z, zBack); ties keep the deterministic construction order.
  std::vector<size_t> idx(out.samples.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(),
                   [&](size_t x, size_t y) { return sampleDepthLess(out.samples[x], out.samples[y]); });
  ClusteredPixel sorted;
  std::vector<int32_t> newIndex(idx.size());
  for (size_t i : idx) {
    newIndex[i] = static_cast<int32_t>(sorted.samples.size());
    sorted.samples.push_back(out.samples[i]);
    sorted.objectIds.push_back(out.objectIds[i]);
  }
  sorted.fragmentSample = out.fragmentSample;
  for (int32_t& s : sorted.fragmentSample) {
    if (s >= 0) s = newIndex[static_cast<size_t>(s)];
  }
  out = std::move(sorted);
}

}  // namespace deepref::deep
