#include "deep/merge.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <utility>

#include "common/error.h"
#include "deep/legacy.h"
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

// For each input, for each id channel, the renumbering of its ids (empty when none).
using IdRemapTables = std::vector<std::map<std::string, std::map<uint32_t, uint32_t>>>;

// Every value of id channel `channel` that any input uses, in its manifest or its pixels; sorted, unique.
std::vector<uint32_t> usedIds(const std::vector<const DeepImage*>& inputs, const std::string& channel) {
  std::vector<uint32_t> used;
  for (const DeepImage* in : inputs) {
    const std::vector<std::string>& ids = in->layout().idChannels;
    const auto at = std::find(ids.begin(), ids.end(), channel);
    if (at != ids.end()) {
      const size_t n = ids.size();
      const std::vector<uint32_t>& all = in->allIds();
      for (size_t i = static_cast<size_t>(at - ids.begin()); i < all.size(); i += n) used.push_back(all[i]);
    }
    const auto m = in->idManifest().find(channel);
    if (m != in->idManifest().end())
      for (const auto& entry : m->second) used.push_back(entry.first);
  }
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  return used;
}

// The united manifest of one id channel, built input by input.
struct ChannelIds {
  std::map<uint32_t, std::pair<std::string, size_t>> owner;  // id -> (name, first input naming it)
  std::map<std::string, uint32_t> idOfName;                 // smallest id of each name
  std::vector<uint32_t> used;                                // usedIds(), computed at the first renumbering
  bool usedKnown = false;

  void add(uint32_t id, const std::string& name, size_t input) {
    owner.emplace(id, std::make_pair(name, input));
    const auto [it, inserted] = idOfName.emplace(name, id);
    if (!inserted && id < it->second) it->second = id;
  }
  uint32_t nextFree(uint32_t from) const {
    for (uint32_t v = from + 1;; ++v)
      if (v != 0 && !owner.count(v) && !std::binary_search(used.begin(), used.end(), v)) return v;
  }
};

// Unites `channel`'s manifests into `out`, throwing on a clash or renumbering it (mergeImages()).
void mergeChannelManifest(const std::string& channel, const std::vector<const DeepImage*>& inputs,
                          const std::function<std::string(size_t)>& nameOf, bool remap, DeepImage& out,
                          IdRemapTables& tables, std::vector<IdRemap>& remapped) {
  ChannelIds ids;
  std::set<std::string> schemes;
  const size_t before = remapped.size();
  for (size_t k = 0; k < inputs.size(); ++k) {
    const DeepImage::IdManifest& manifest = inputs[k]->idManifest();
    const std::vector<std::string>& layoutIds = inputs[k]->layout().idChannels;
    const auto table = manifest.find(channel);
    if (table != manifest.end() || std::count(layoutIds.begin(), layoutIds.end(), channel))
      schemes.insert(manifest.hashScheme(channel));
    if (table == manifest.end()) continue;
    for (const auto& [id, name] : table->second) {
      const auto known = ids.owner.find(id);
      if (known == ids.owner.end()) {
        ids.add(id, name, k);
        continue;
      }
      if (known->second.first == name) continue;
      const std::string earlier = known->second.first, earlierInput = nameOf(known->second.second);
      if (!remap)
        throw Error("merge: " + channel + " " + std::to_string(id) + " is '" + earlier + "' in " + earlierInput +
                    " but '" + name + "' in " + nameOf(k) + " (with --remap-ids the later one's id is renumbered)");
      if (!ids.usedKnown) {
        ids.used = usedIds(inputs, channel);
        ids.usedKnown = true;
      }
      const auto named = ids.idOfName.find(name);
      const uint32_t to = named != ids.idOfName.end() ? named->second : ids.nextFree(id);
      ids.add(to, name, k);
      tables[k][channel][id] = to;
      remapped.push_back(IdRemap{k, channel, id, to, name, earlier});
    }
  }
  std::map<uint32_t, std::string>& merged = out.idManifest()[channel];
  for (const auto& [id, owner] : ids.owner) merged[id] = owner.first;
  if (merged.empty()) out.idManifest().erase(channel);
  if (schemes.size() == 1 && remapped.size() == before && *schemes.begin() != DeepImage::kHashNone &&
      !merged.empty())
    out.idManifest().hashSchemes[channel] = *schemes.begin();
}

// Copies input k's samples of one pixel into dst starting at sample n; returns the next n.
size_t copyPixel(ConstPixelRef src, PixelRef dst, size_t n, const std::vector<size_t>& extraMap,
                 const std::vector<size_t>& idMap, const std::vector<const std::map<uint32_t, uint32_t>*>& idRemap) {
  const size_t ne = dst.extraCount, ni = dst.idCount;
  for (size_t s = 0; s < src.count; ++s, ++n) {
    dst.samples[n] = src.samples[s];
    for (size_t c = 0; c < src.extraCount; ++c) dst.extras[n * ne + extraMap[c]] = src.extras[s * src.extraCount + c];
    for (size_t c = 0; c < src.idCount; ++c) {
      uint32_t id = src.ids[s * src.idCount + c];
      if (idRemap[c]) {
        const auto to = idRemap[c]->find(id);
        if (to != idRemap[c]->end()) id = to->second;
      }
      dst.ids[n * ni + idMap[c]] = id;
    }
  }
  return n;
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

namespace {

// The merged image's windows and channel layout, without samples (mergeImages()).
DeepImage mergedShape(const std::vector<const DeepImage*>& inputs, const std::function<std::string(size_t)>& nameOf) {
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
  return DeepImage(data, display, ChannelLayout{{extraSet.begin(), extraSet.end()}, {idSet.begin(), idSet.end()}});
}

using IdRemapPointers = std::vector<std::vector<const std::map<uint32_t, uint32_t>*>>;

// Unites the inputs' manifests into `out`; per input and per its own id channel, its renumbering or null.
IdRemapPointers mergeManifests(const std::vector<const DeepImage*>& inputs,
                               const std::function<std::string(size_t)>& nameOf, bool remap, DeepImage& out,
                               IdRemapTables& tables, std::vector<IdRemap>& remapped) {
  tables.assign(inputs.size(), {});
  std::set<std::string> channels;
  for (const DeepImage* in : inputs)
    for (const auto& entry : in->idManifest()) channels.insert(entry.first);
  for (const std::string& channel : channels)
    mergeChannelManifest(channel, inputs, nameOf, remap, out, tables, remapped);
  IdRemapPointers pointers(inputs.size());
  for (size_t k = 0; k < inputs.size(); ++k)
    for (const std::string& channel : inputs[k]->layout().idChannels) {
      const auto t = tables[k].find(channel);
      pointers[k].push_back(t == tables[k].end() ? nullptr : &t->second);
    }
  return pointers;
}

// Per pixel of `in`'s data window: it holds an additive sample.
std::vector<uint8_t> additivePixels(const DeepImage& in) {
  std::vector<uint8_t> has(in.pixelCount(), 0);
  for (size_t i = 0; i < in.pixelCount(); ++i) {
    const ConstPixelRef p = in.pixel(i);
    for (size_t j = 0; j < p.count && !has[i]; ++j) has[i] = p.samples[j].flags.additive();
  }
  return has;
}

// The additive groups (docs/deep-format.md section 5) form over every additive sample of a
// subpixel, so where two inputs both have additive samples in a pixel their groups would
// mix. There each input's groups become plain "over" chains (deep::additiveGroupsAsChains),
// which keep each file's meaning. Returns the inputs to merge (converted copies in `store`).
std::vector<const DeepImage*> separateAdditiveGroups(const std::vector<const DeepImage*>& inputs,
                                                     std::vector<DeepImage>& store) {
  std::vector<std::vector<uint8_t>> has;
  size_t withAdditive = 0;
  for (const DeepImage* in : inputs) {
    has.push_back(additivePixels(*in));
    withAdditive += std::count(has.back().begin(), has.back().end(), 1) > 0;
  }
  std::vector<const DeepImage*> use = inputs;
  if (withAdditive < 2) return use;
  store.resize(inputs.size());
  for (size_t k = 0; k < inputs.size(); ++k) {
    const DeepImage& in = *inputs[k];
    auto meets = [&](size_t i) {
      if (!has[k][i]) return false;
      const int x = in.dataWindow().minX + static_cast<int>(i % static_cast<size_t>(in.width()));
      const int y = in.dataWindow().minY + static_cast<int>(i / static_cast<size_t>(in.width()));
      for (size_t j = 0; j < inputs.size(); ++j)
        if (j != k && inputs[j]->dataWindow().contains(x, y) && has[j][inputs[j]->pixelIndex(x, y)]) return true;
      return false;
    };
    std::vector<PixelWork> work(in.pixelCount(), PixelWork(in.layout().extraChannels.size(), in.layout().idChannels.size()));
    bool changed = false;
    for (size_t i = 0; i < in.pixelCount(); ++i) {
      if (meets(i)) {
        additiveGroupsAsChains(in.pixel(i), work[i]);
        changed = true;
      } else {
        work[i].pushPixel(in.pixel(i));
      }
    }
    if (!changed) continue;
    store[k] = assemble(in, work);
    use[k] = &store[k];
  }
  return use;
}

}  // namespace

DeepImage mergeImages(const std::vector<const DeepImage*>& given, const MergeOptions& options,
                      const std::vector<std::string>& names, MergeStats* stats) {
  if (given.empty()) throw Error("merge: no input images");
  auto nameOf = [&](size_t k) { return k < names.size() ? names[k] : "input " + std::to_string(k + 1); };
  DeepImage out = mergedShape(given, nameOf);
  std::vector<DeepImage> chained;
  const std::vector<const DeepImage*> inputs = separateAdditiveGroups(given, chained);
  const ChannelLayout& layout = out.layout();
  const Box2i data = out.dataWindow();
  MergeStats local;
  IdRemapTables tables;
  const IdRemapPointers idRemap = mergeManifests(inputs, nameOf, options.remapIds, out, tables, local.remappedIds);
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

  tbb::parallel_for(0, out.height(), [&](int row) {
    const int y = data.minY + row;
    for (int x = data.minX; x <= data.maxX; ++x) {
      PixelRef dst = out.pixel(x, y);
      size_t n = 0;
      for (size_t k = 0; k < inputs.size(); ++k)
        if (inputs[k]->dataWindow().contains(x, y))
          n = copyPixel(inputs[k]->pixel(x, y), dst, n, extraMap[k], idMap[k], idRemap[k]);
      if (dst.count > 1) sortPixel(dst);
    }
  });

  for (size_t k = inputs.size(); k-- > 0;)
    for (const auto& [key, value] : inputs[k]->attributes()) out.attributes()[key] = value;  // first input wins
  size_t inputSamples = 0;
  for (const DeepImage* in : given) inputSamples += in->totalSamples();
  local.inputSamples = inputSamples;
  if (options.tidy) {
    std::vector<IdRemap> remapped = std::move(local.remappedIds);
    out = tidyImage(out, &local);
    local.inputSamples = inputSamples;
    local.remappedIds = std::move(remapped);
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
