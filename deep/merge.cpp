#include "deep/merge.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <utility>

#include "common/error.h"
#include "deep/pixel_work.h"
#include "deep/sample_model.h"

namespace deepref::deep {

namespace {

void checkDepths(const DeepImage& image, const std::string& name) {
  const Box2i& w = image.dataWindow();
  for (int y = w.minY; y <= w.maxY; ++y)
    for (int x = w.minX; x <= w.maxX; ++x) {
      const ConstPixelRef p = image.pixel(x, y);
      for (size_t s = 0; s < p.count; ++s)
        if (std::isnan(p.samples[s].z) || std::isnan(p.samples[s].zBack))
          throw Error(name + ": pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") sample " +
                      std::to_string(s) + " has a NaN depth (Z or ZBack)");
    }
}

// Index of each of `names` in the sorted union `all`.
std::vector<size_t> channelMap(const std::vector<std::string>& names, const std::vector<std::string>& all) {
  std::vector<size_t> map;
  for (const std::string& n : names)
    map.push_back(static_cast<size_t>(std::lower_bound(all.begin(), all.end(), n) - all.begin()));
  return map;
}


bool splittable(const DeepSample& s) { return !s.isPoint() && s.flags.volumetric() && !s.flags.additive(); }
bool combinable(const DeepSample& s) { return s.isPoint() ? !s.flags.additive() : splittable(s); }

// OpenEXR's rule for two coincident pieces (docs/deep-format.md section 5), in double.
void combineInto(DeepSample& x, const DeepSample& y) {
  const CoincidentWeights w = coincidentWeights(x.a, y.a);
  x.r = static_cast<float>(x.r * w.first + y.r * w.second);
  x.g = static_cast<float>(x.g * w.first + y.g * w.second);
  x.b = static_cast<float>(x.b * w.first + y.b * w.second);
  x.a = static_cast<float>(w.alpha);
}

// The piece of volume `s` over [z0, z1) with log interpolation.
DeepSample pieceOf(const DeepSample& s, float z0, float z1) {
  DeepSample p = s;
  p.z = z0;
  p.zBack = z1;
  const VolumePiece cut = volumePiece(s.a, s.z, s.zBack, z0, z1);
  p.a = static_cast<float>(cut.alpha);
  p.r = static_cast<float>(s.r * cut.colourScale);
  p.g = static_cast<float>(s.g * cut.colourScale);
  p.b = static_cast<float>(s.b * cut.colourScale);
  return p;
}

struct TidyCounts {
  size_t split = 0, merged = 0;
};

// Tidies one class of subpixels (`members` are sample indices, `classBits` its subpixels).
void tidyClass(ConstPixelRef in, const std::vector<uint32_t>& members, uint64_t classBits, PixelWork& out,
               TidyCounts& counts) {
  std::vector<float> bounds;
  for (uint32_t j : members) {
    bounds.push_back(in.samples[j].z);
    if (!in.samples[j].isPoint()) bounds.push_back(in.samples[j].zBack);
  }
  std::sort(bounds.begin(), bounds.end());
  bounds.erase(std::unique(bounds.begin(), bounds.end()), bounds.end());

  PixelWork pieces(in.extraCount, in.idCount);
  for (uint32_t j : members) {
    const DeepSample& s = in.samples[j];
    std::vector<DeepSample> cut;
    if (splittable(s)) {
      float z0 = s.z;
      for (float b : bounds) {
        if (b <= s.z || b >= s.zBack) continue;
        cut.push_back(pieceOf(s, z0, b));
        z0 = b;
      }
      if (!cut.empty()) cut.push_back(pieceOf(s, z0, s.zBack));
    }
    if (cut.empty()) cut.push_back(s);
    if (cut.size() > 1) ++counts.split;
    for (DeepSample& p : cut) {
      if (classBits != ~uint64_t{0}) p.mask = SubpixelMask(classBits);
      pieces.push(p, in.extras + j * in.extraCount, in.ids + j * in.idCount);
    }
  }
  pieces.sort();
  for (size_t i = 0; i < pieces.size();) {
    DeepSample acc = pieces.samples[i];
    size_t k = i + 1;
    while (k < pieces.size() && combinable(acc) && pieces.samples[k].z == acc.z &&
           pieces.samples[k].zBack == acc.zBack && pieces.samples[k].flags == acc.flags &&
           pieces.sameChannels(i, k) && combinable(pieces.samples[k])) {
      combineInto(acc, pieces.samples[k]);
      ++counts.merged;
      ++k;
    }
    out.push(acc, pieces.extrasOf(i), pieces.idsOf(i));
    i = k;
  }
}

void tidyPixel(ConstPixelRef in, PixelWork& out, TidyCounts& counts) {
  bool allCover = true;
  for (size_t j = 0; j < in.count; ++j) allCover = allCover && in.samples[j].mask.coversAll();
  std::map<std::vector<uint32_t>, uint64_t> classes;
  if (allCover) {
    std::vector<uint32_t> all(in.count);
    std::iota(all.begin(), all.end(), 0u);
    classes[all] = ~uint64_t{0};
  } else {
    for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
      std::vector<uint32_t> members;
      for (size_t j = 0; j < in.count; ++j)
        if (in.samples[j].mask.covers(bit)) members.push_back(static_cast<uint32_t>(j));
      if (!members.empty()) classes[members] |= uint64_t{1} << bit;
    }
  }
  for (const auto& [members, bits] : classes) tidyClass(in, members, bits, out, counts);
  out.sort();
}

bool pixelNonOverlapping(ConstPixelRef p) {
  float end = -std::numeric_limits<float>::infinity();
  for (size_t i = 0; i < p.count; ++i) {
    const DeepSample& s = p.samples[i];
    if (i > 0) {
      const DeepSample& prev = p.samples[i - 1];
      if (sampleDepthLess(s, prev)) return false;  // unsorted
      if (s.z < end) return false;
      if (s.isPoint() && prev.isPoint() && s.z == prev.z) return false;  // coincident points
    }
    end = std::max(end, s.isPoint() ? s.z : s.zBack);
  }
  return true;
}

}  // namespace

void sortSamples(DeepImage& image, const std::string& name) {
  checkDepths(image, name);
  tbb::parallel_for(size_t{0}, image.pixelCount(), [&](size_t i) {
    PixelRef p = image.pixel(i);
    if (p.count > 1) sortPixel(p);
  });
}

bool isNonOverlapping(const DeepImage& image) {
  for (size_t i = 0; i < image.pixelCount(); ++i)
    if (!pixelNonOverlapping(image.pixel(i))) return false;
  return true;
}

DeepImage mergeImages(const std::vector<const DeepImage*>& inputs, const MergeOptions& options,
                      const std::vector<std::string>& names, MergeStats* stats) {
  if (inputs.empty()) throw Error("merge: no input images");
  auto nameOf = [&](size_t k) { return k < names.size() ? names[k] : "input " + std::to_string(k + 1); };
  std::set<std::string> extraSet, idSet;
  Box2i data, display;
  bool anySamples = false;
  for (size_t k = 0; k < inputs.size(); ++k) {
    if (!inputs[k]) throw Error("merge: " + nameOf(k) + " is null");
    anySamples = anySamples || inputs[k]->totalSamples() > 0;
  }
  for (size_t k = 0; k < inputs.size(); ++k) {
    const DeepImage& in = *inputs[k];
    checkDepths(in, nameOf(k));
    extraSet.insert(in.layout().extraChannels.begin(), in.layout().extraChannels.end());
    idSet.insert(in.layout().idChannels.begin(), in.layout().idChannels.end());
    display = display.united(in.displayWindow());
    if (!anySamples || in.totalSamples() > 0) data = data.united(in.dataWindow());
  }
  for (const std::string& n : extraSet)
    if (idSet.count(n)) throw Error("merge: channel '" + n + "' is FLOAT in one input and UINT (an id) in another");
  ChannelLayout layout{{extraSet.begin(), extraSet.end()}, {idSet.begin(), idSet.end()}};
  DeepImage out(data, display, layout);
  std::vector<std::vector<size_t>> extraMap, idMap;
  for (const DeepImage* in : inputs) {
    extraMap.push_back(channelMap(in->layout().extraChannels, layout.extraChannels));
    idMap.push_back(channelMap(in->layout().idChannels, layout.idChannels));
  }

  std::vector<uint32_t> counts(out.pixelCount(), 0);
  for (const DeepImage* in : inputs) {
    const Box2i& w = in->dataWindow();
    for (int y = w.minY; y <= w.maxY; ++y)
      for (int x = w.minX; x <= w.maxX; ++x)
        if (in->sampleCount(x, y) > 0) counts[out.pixelIndex(x, y)] += in->sampleCount(x, y);
  }
  out.setSampleCounts(counts);

  const size_t ne = layout.extraChannels.size(), ni = layout.idChannels.size();
  tbb::parallel_for(0, out.height(), [&](int row) {
    const int y = data.minY + row;
    for (int x = data.minX; x <= data.maxX; ++x) {
      PixelRef dst = out.pixel(x, y);
      size_t n = 0;
      for (size_t k = 0; k < inputs.size(); ++k) {
        if (!inputs[k]->dataWindow().contains(x, y)) continue;
        const ConstPixelRef src = inputs[k]->pixel(x, y);
        for (size_t s = 0; s < src.count; ++s, ++n) {
          dst.samples[n] = src.samples[s];
          for (size_t c = 0; c < src.extraCount; ++c)
            dst.extras[n * ne + extraMap[k][c]] = src.extras[s * src.extraCount + c];
          for (size_t c = 0; c < src.idCount; ++c) dst.ids[n * ni + idMap[k][c]] = src.ids[s * src.idCount + c];
        }
      }
      if (dst.count > 1) sortPixel(dst);
    }
  });

  for (size_t k = inputs.size(); k-- > 0;) {
    for (const auto& [key, value] : inputs[k]->attributes()) out.attributes()[key] = value;  // first input wins
    for (const auto& [channel, ids] : inputs[k]->idManifest())
      for (const auto& [id, text] : ids) out.idManifest()[channel][id] = text;
  }
  size_t inputSamples = 0;
  for (const DeepImage* in : inputs) inputSamples += in->totalSamples();
  MergeStats local;
  local.inputSamples = inputSamples;
  if (options.tidy) {
    out = tidyImage(out, &local);
    local.inputSamples = inputSamples;
  } else {
    out.setTidy(isNonOverlapping(out));
    local.outputSamples = out.totalSamples();
  }
  if (stats) *stats = local;
  return out;
}

DeepImage tidyImage(const DeepImage& image, MergeStats* stats) {
  checkDepths(image, "tidy");
  std::vector<PixelWork> work(image.pixelCount(),
                              PixelWork(image.layout().extraChannels.size(), image.layout().idChannels.size()));
  std::vector<TidyCounts> counts(image.pixelCount());
  tbb::parallel_for(size_t{0}, image.pixelCount(),
                    [&](size_t i) { tidyPixel(image.pixel(i), work[i], counts[i]); });
  DeepImage out = assemble(image, work);
  MergeStats local;
  local.inputSamples = image.totalSamples();
  local.outputSamples = out.totalSamples();
  for (size_t i = 0; i < out.pixelCount(); ++i) {
    local.splitSamples += counts[i].split;
    local.mergedPieces += counts[i].merged;
    if (!pixelNonOverlapping(std::as_const(out).pixel(i))) ++local.overlappingPixels;
  }
  out.setTidy(local.overlappingPixels == 0);
  if (stats) *stats = local;
  return out;
}

}  // namespace deepref::deep
