#include "renderer/film.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/error.h"
#include "deep/sample_model.h"

namespace deepref::renderer {

namespace {

bool isVolumePiece(const deep::Fragment& f) { return !f.flags.hardSurface() && f.z < f.zBack; }

/// compositeRay()'s body, internal so that endRay() inlines it (-fPIC keeps GCC from
/// inlining an exported function, which could be interposed).
RayComposite composite(const deep::Fragment* fragments, size_t count) {
  RayComposite out;
  double transmittance = 1.0;
  size_t i = 0;
  while (i < count) {
    const deep::Fragment& f = fragments[i];
    // Coincident volume pieces (overlapping volumes over the same depth range).
    size_t end = i + 1;
    if (isVolumePiece(f))
      while (end < count && isVolumePiece(fragments[end]) && fragments[end].z == f.z &&
             fragments[end].zBack == f.zBack)
        ++end;
    const bool visible = [&] {
      for (size_t k = i; k < end; ++k)
        if (!fragments[k].flags.matte() && fragments[k].a > 0.0f) return true;
      return false;
    }();
    if (visible && !out.hasZ) {
      out.z = f.z;
      out.hasZ = true;
    }
    if (end == i + 1) {
      const double a = std::clamp(static_cast<double>(f.a), 0.0, 1.0);
      if (!f.flags.matte()) {
        out.r += transmittance * f.r;
        out.g += transmittance * f.g;
        out.b += transmittance * f.b;
        out.a += transmittance * a;
      }
      transmittance *= 1.0 - a;
    } else {
      // Homogeneous volumes over one range: OpenEXR's merge of coincident samples.
      deep::CoincidentVolumes merged;
      for (size_t k = i; k < end; ++k) {
        const deep::Fragment& v = fragments[k];
        merged.add(v.r, v.g, v.b, v.a, v.flags.matte());
      }
      if (merged.opticalDepth() > 0.0) {
        const double share = merged.share();
        out.r += transmittance * merged.weighted(0) * share;
        out.g += transmittance * merged.weighted(1) * share;
        out.b += transmittance * merged.weighted(2) * share;
        out.a += transmittance * merged.weighted(3) * share;
      }
      transmittance *= merged.transmission();
    }
    i = end;
  }
  return out;
}

/// composite() of a ray with one fragment, written out (the same operations on the same
/// values: transmittance 1 in front of it).
RayComposite compositeOne(const deep::Fragment& f) {
  RayComposite out;
  if (!f.flags.matte() && f.a > 0.0f) {
    out.z = f.z;
    out.hasZ = true;
  }
  if (!f.flags.matte()) {
    out.r += 1.0 * f.r;
    out.g += 1.0 * f.g;
    out.b += 1.0 * f.b;
    out.a += 1.0 * std::clamp(static_cast<double>(f.a), 0.0, 1.0);
  }
  return out;
}

}  // namespace

RayComposite compositeRay(const deep::Fragment* fragments, size_t count) { return composite(fragments, count); }

void PixelFilm::begin() {
  fragments_.clear();
  sum_[0] = sum_[1] = sum_[2] = sum_[3] = 0.0;
  hasZ_ = false;
  nearest_ = std::numeric_limits<float>::infinity();
}

void PixelFilm::endRay(size_t firstOfRay) {
  if (firstOfRay > fragments_.size()) throw Error("film: ray starts after the end of the fragment list");
  addRay(firstOfRay, fragments_.size());
}

void PixelFilm::endRays(size_t first, const size_t* ends, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    if (ends[i] < first || ends[i] > fragments_.size()) throw Error("film: a ray ends outside the fragment list");
    addRay(first, ends[i]);
    first = ends[i];
  }
}

void PixelFilm::addComposites(const RayComposite* composites, size_t count) {
  for (size_t i = 0; i < count; ++i) add(composites[i]);
}

// The ray of fragments [first, end) into the pixel's sums.
inline void PixelFilm::addRay(size_t first, size_t end) {
  const size_t count = end - first;
  add(count == 1 ? compositeOne(fragments_[first]) : composite(fragments_.data() + first, count));
}

// One ray's composite into the pixel's sums.
inline void PixelFilm::add(const RayComposite& c) {
  sum_[0] += c.r;
  sum_[1] += c.g;
  sum_[2] += c.b;
  sum_[3] += c.a;
  if (c.hasZ) {
    nearest_ = hasZ_ ? std::min(nearest_, c.z) : c.z;
    hasZ_ = true;
  }
}

void PixelFilm::finish(int rayCount, FilmPixel& out) {
  const double n = rayCount > 0 ? static_cast<double>(rayCount) : 1.0;
  for (int c = 0; c < 4; ++c) out.beauty[c] = static_cast<float>(sum_[c] / n);
  out.beauty[4] = hasZ_ ? nearest_ : std::numeric_limits<float>::infinity();
  out.fragmentCount = fragments_.size();
  out.deep.clear();
  // Clustered into this film's scratch; the band slot keeps only the samples and their
  // ids (not the per-fragment sample index, which would hold a band slot's worth of
  // fragments per slot: 24 MB of the 1920x1080 demo's peak).
  out.bound = deep::clusterPixelBounded(fragments_.data(), fragments_.size(), settings_, out.beauty, clustered_);
  out.deep.samples.assign(clustered_.samples.begin(), clustered_.samples.end());
  out.deep.objectIds.assign(clustered_.objectIds.begin(), clustered_.objectIds.end());
}

deep::ChannelLayout renderChannelLayout() {
  deep::ChannelLayout layout;
  layout.idChannels = {"objectid"};
  return layout;
}

deep::DeepImage makeDeepBand(const std::vector<FilmPixel>& pixels, int x0, int width, int y0, int rows,
                             const deep::Box2i& displayWindow) {
  const size_t expected = static_cast<size_t>(width) * static_cast<size_t>(rows);
  if (pixels.size() < expected)
    throw Error("film: band of " + std::to_string(width) + "x" + std::to_string(rows) + " needs " +
                std::to_string(expected) + " pixels, got " + std::to_string(pixels.size()));
  deep::Box2i window{x0, y0, x0 + width - 1, y0 + rows - 1};
  deep::DeepImage band(window, displayWindow, renderChannelLayout());
  std::vector<uint32_t> counts(expected);
  for (size_t i = 0; i < expected; ++i) {
    const deep::ClusteredPixel& p = pixels[i].deep;
    if (p.objectIds.size() != p.samples.size())
      throw Error("film: pixel " + std::to_string(i) + " of band at row " + std::to_string(y0) + " has " +
                  std::to_string(p.samples.size()) + " samples but " + std::to_string(p.objectIds.size()) +
                  " object ids");
    counts[i] = static_cast<uint32_t>(p.samples.size());
  }
  band.setSampleCounts(counts);
  for (size_t i = 0; i < expected; ++i) {
    deep::PixelRef ref = band.pixel(i);
    const deep::ClusteredPixel& p = pixels[i].deep;
    std::copy(p.samples.begin(), p.samples.end(), ref.samples);
    if (ref.idCount == 1) std::copy(p.objectIds.begin(), p.objectIds.end(), ref.ids);
  }
  return band;
}

}  // namespace deepref::renderer
