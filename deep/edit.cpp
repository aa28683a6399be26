#include "deep/edit.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <utility>
#include <vector>

#include "common/error.h"
#include "deep/pixel_work.h"
#include "deep/sample_model.h"

namespace deepref::deep {

namespace {

// Index of the selector's ID channel in the image's layout, or -1 for "every sample".
long selectorChannel(const SampleSelector& where, const DeepImage& image) {
  if (where.channel.empty()) return -1;
  const std::vector<std::string>& ids = image.layout().idChannels;
  const auto it = std::find(ids.begin(), ids.end(), where.channel);
  if (it == ids.end()) {
    std::string known;
    for (const std::string& n : ids) known += (known.empty() ? "" : ", ") + n;
    throw Error("--where " + where.channel + "=...: the image has no ID channel '" + where.channel + "' (it has: " +
                (known.empty() ? "none" : known) + ")");
  }
  return it - ids.begin();
}

template <typename Edit>
size_t forSelected(DeepImage& image, const SampleSelector& where, Edit edit) {
  const long channel = selectorChannel(where, image);
  const size_t ni = image.layout().idChannels.size();
  size_t selected = 0;
  std::vector<DeepSample>& samples = image.allSamples();
  for (size_t i = 0; i < samples.size(); ++i) {
    if (channel >= 0) {
      const uint32_t id = image.allIds()[i * ni + static_cast<size_t>(channel)];
      if (std::find(where.values.begin(), where.values.end(), id) == where.values.end()) continue;
    }
    edit(i, samples[i]);
    ++selected;
  }
  return selected;
}

// Returns a copy of `image` with a different channel layout, AOV values moved by name (new ones 0).
DeepImage relayout(const DeepImage& image, const ChannelLayout& layout) {
  DeepImage out(image.dataWindow(), image.displayWindow(), layout);
  out.setSampleCounts(image.sampleCounts());
  out.allSamples() = image.allSamples();
  out.allIds() = image.allIds();
  const std::vector<std::string>& from = image.layout().extraChannels;
  const size_t nf = from.size(), nt = layout.extraChannels.size();
  for (size_t c = 0; c < nt; ++c) {
    const auto it = std::find(from.begin(), from.end(), layout.extraChannels[c]);
    if (it == from.end()) continue;
    const size_t src = static_cast<size_t>(it - from.begin());
    for (size_t i = 0; i < image.totalSamples(); ++i) out.allExtras()[i * nt + c] = image.allExtras()[i * nf + src];
  }
  out.attributes() = image.attributes();
  out.idManifest() = image.idManifest();
  out.setTidy(image.tidy());
  return out;
}

long extraIndex(const DeepImage& image, const char* name) {
  const std::vector<std::string>& e = image.layout().extraChannels;
  const auto it = std::find(e.begin(), e.end(), name);
  return it == e.end() ? -1 : it - e.begin();
}

}  // namespace

SampleSelector SampleSelector::parse(const std::string& text, const DeepImage& image) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw Error("--where '" + text + "': expected CHANNEL=ID[,ID...], e.g. objectid=3,7");
  SampleSelector s;
  s.channel = text.substr(0, eq);
  selectorChannel(s, image);
  const auto manifest = image.idManifest().find(s.channel);
  size_t start = eq + 1;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string value = text.substr(start, comma - start);
    char* end = nullptr;
    errno = 0;
    const unsigned long v = std::strtoul(value.c_str(), &end, 10);
    if (!value.empty() && *end == '\0' && errno == 0 && v <= 0xFFFFFFFFul && value[0] != '-') {
      s.values.push_back(static_cast<uint32_t>(v));
    } else {
      bool found = false;
      if (manifest != image.idManifest().end())
        for (const auto& [id, name] : manifest->second)
          if (name == value) s.values.push_back(id), found = true;
      if (!found)
        throw Error("--where '" + text + "': '" + value + "' is neither a number nor a name in the id manifest of " +
                    s.channel);
    }
    start = comma + 1;
  }
  return s;
}

size_t setSurfaceType(DeepImage& image, bool hard, const SampleSelector& where) {
  return forSelected(image, where, [&](size_t, DeepSample& s) { s.flags = s.flags.withHardSurface(hard); });
}

namespace {

/// Adds the kMatteColour AOVs to the layout when missing.
void ensureMatteColour(DeepImage& image) {
  ChannelLayout layout = image.layout();
  bool missing = false;
  for (const char* name : kMatteColour)
    if (extraIndex(image, name) < 0) layout.extraChannels.push_back(name), missing = true;
  if (missing) image = relayout(image, layout);
}

/// Moves sample i's colour into the AOVs (added before) and writes it black.
void storeMatteColour(DeepImage& image, size_t i, DeepSample& s) {
  const size_t ne = image.layout().extraChannels.size();
  float* aov = image.allExtras().data() + i * ne;
  const float rgb[3] = {s.r, s.g, s.b};
  if (rgb[0] == 0.0f && rgb[1] == 0.0f && rgb[2] == 0.0f) return;  // black already (or stored before)
  for (int c = 0; c < 3; ++c) aov[extraIndex(image, kMatteColour[c])] = rgb[c];
  s.r = s.g = s.b = 0.0f;
}

/// Drops the kMatteColour AOVs when no sample holds a non-zero value in them.
void dropUnusedMatteColour(DeepImage& image) {
  long idx[3];
  for (int c = 0; c < 3; ++c) idx[c] = extraIndex(image, kMatteColour[c]);
  if (idx[0] < 0 && idx[1] < 0 && idx[2] < 0) return;
  const size_t ne = image.layout().extraChannels.size();
  for (size_t i = 0; i < image.totalSamples(); ++i)
    for (long c : idx)
      if (c >= 0 && image.allExtras()[i * ne + static_cast<size_t>(c)] != 0.0f) return;
  ChannelLayout layout = image.layout();
  std::vector<std::string>& e = layout.extraChannels;
  for (const char* name : kMatteColour) e.erase(std::remove(e.begin(), e.end(), name), e.end());
  image = relayout(image, layout);
}

}  // namespace

size_t setMatte(DeepImage& image, bool matte, const SampleSelector& where) {
  selectorChannel(where, image);  // reject a bad selector before changing anything
  if (matte) {
    ensureMatteColour(image);
    return forSelected(image, where, [&](size_t i, DeepSample& s) {
      s.flags = s.flags.withMatte(true);
      storeMatteColour(image, i, s);
    });
  }
  long idx[3];
  for (int c = 0; c < 3; ++c) idx[c] = extraIndex(image, kMatteColour[c]);
  const size_t ne = image.layout().extraChannels.size();
  const size_t n = forSelected(image, where, [&](size_t i, DeepSample& s) {
    if (s.flags.matte() && idx[0] >= 0 && idx[1] >= 0 && idx[2] >= 0) {
      float* aov = image.allExtras().data() + i * ne;
      float* rgb[3] = {&s.r, &s.g, &s.b};
      const bool stored = aov[idx[0]] != 0.0f || aov[idx[1]] != 0.0f || aov[idx[2]] != 0.0f;
      for (int c = 0; c < 3 && stored; ++c) *rgb[c] = aov[idx[c]], aov[idx[c]] = 0.0f;
    }
    s.flags = s.flags.withMatte(false);
  });
  dropUnusedMatteColour(image);
  return n;
}

void blackenMattes(DeepImage& image) {
  bool any = false;
  for (const DeepSample& s : image.allSamples())
    any = any || (s.flags.matte() && (s.r != 0.0f || s.g != 0.0f || s.b != 0.0f));
  if (!any) return;
  ensureMatteColour(image);
  std::vector<DeepSample>& samples = image.allSamples();
  for (size_t i = 0; i < samples.size(); ++i)
    if (samples[i].flags.matte()) storeMatteColour(image, i, samples[i]);
}

namespace {

// A folded sample's mask: the stored words (its subpixels before folding), or its own mask.
uint64_t subpixelsOf(const DeepImage& image, size_t i, long c1, long c2) {
  const DeepSample& s = image.allSamples()[i];
  if (!s.mask.isEmpty() || c1 < 0 || c2 < 0) return s.mask.isEmpty() ? ~uint64_t{0} : s.mask.bits();
  const size_t ne = image.layout().extraChannels.size();
  const SubpixelMask stored = SubpixelMask::fromFloats(image.allExtras()[i * ne + static_cast<size_t>(c1)],
                                                       image.allExtras()[i * ne + static_cast<size_t>(c2)]);
  return stored.isEmpty() ? ~uint64_t{0} : stored.bits();
}

// The zero sample that closes an additive group of weight `filled` behind `last`: a point at
// its back depth, ADDITIVE with the counts left to 256, no colour, no alpha, stored mask 0.
DeepSample groupFiller(const DeepSample& last, double filled) {
  DeepSample f;
  f.z = f.zBack = last.isPoint() ? last.z : last.zBack;
  f.mask = SubpixelMask::empty();
  f.flags = SampleFlags().withCoverageCount(static_cast<int>(std::lround(256.0 * (1.0 - filled))));
  return f;
}

// Pixel p after folding: where a folded sample joins an open additive group (docs/deep-format.md
// section 5) whose members hold some of its subpixels (it lay behind them, not beside them),
// a filler closes the group first. `folded[k]`: sample k of the pixel was folded. Returns the
// number of fillers pushed with the samples into `out`.
size_t closeOverlappingGroups(const DeepImage& image, size_t first, size_t count, const std::vector<uint8_t>& folded,
                              long c1, long c2, PixelWork& out) {
  std::vector<size_t> order(count);
  std::iota(order.begin(), order.end(), size_t{0});
  const DeepSample* samples = image.allSamples().data() + first;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t x, size_t y) { return sampleDepthLess(samples[x], samples[y]); });
  const size_t ne = image.layout().extraChannels.size(), ni = image.layout().idChannels.size();
  double filled = 1.0;
  uint64_t held = 0;
  bool holdsFolded = false;
  const DeepSample* last = nullptr;
  size_t fillers = 0;
  for (size_t k : order) {
    const DeepSample& s = samples[k];
    if (s.flags.additive()) {
      const uint64_t bits = subpixelsOf(image, first + k, c1, c2);
      if (filled >= kAdditiveGroupFull) filled = 0.0, held = 0, holdsFolded = false;
      if ((held & bits) && (folded[k] || holdsFolded) && last && last->z < s.z) {
        out.push(groupFiller(*last, filled));
        ++fillers;
        filled = 0.0, held = 0, holdsFolded = false;
      }
      filled += std::max<double>(s.flags.coverageWeight(), std::clamp(s.a, 0.0f, 1.0f));
      held |= bits;
      holdsFolded = holdsFolded || folded[k];
      last = &s;
    }
    const size_t i = first + k;
    out.push(s, image.allExtras().data() + i * ne, image.allIds().data() + i * ni);
  }
  return fillers;
}

// A filler of closeOverlappingGroups(), as read back.
bool isFiller(const DeepSample& s, SubpixelMask stored) {
  return s.flags.additive() && s.flags.coverageCount() > 0 && s.mask.isEmpty() && stored.isEmpty() && s.a == 0.0f &&
         s.r == 0.0f && s.g == 0.0f && s.b == 0.0f;
}

// The image without the samples marked in `drop`.
DeepImage withoutSamples(const DeepImage& image, const std::vector<uint8_t>& drop) {
  const size_t ne = image.layout().extraChannels.size(), ni = image.layout().idChannels.size();
  std::vector<PixelWork> work(image.pixelCount(), PixelWork(ne, ni));
  for (size_t p = 0; p < image.pixelCount(); ++p)
    for (size_t i = image.firstSample(p), e = i + image.pixel(p).count; i < e; ++i)
      if (!drop[i]) work[p].push(image.allSamples()[i], image.allExtras().data() + i * ne, image.allIds().data() + i * ni);
  DeepImage out = assemble(image, work);
  out.setTidy(image.tidy());
  return out;
}

// Adds the fillers of closeOverlappingGroups() to every pixel with a folded sample.
void closeGroupsAfterFolding(DeepImage& image, const std::vector<uint8_t>& folded, PremultStats& stats) {
  const long c1 = extraIndex(image, kPremultMaskSp1), c2 = extraIndex(image, kPremultMaskSp2);
  std::vector<PixelWork> work(image.pixelCount(),
                              PixelWork(image.layout().extraChannels.size(), image.layout().idChannels.size()));
  size_t fillers = 0;
  for (size_t p = 0; p < image.pixelCount(); ++p) {
    const size_t first = image.firstSample(p), count = image.pixel(p).count;
    const std::vector<uint8_t> mine(folded.begin() + static_cast<std::ptrdiff_t>(first),
                                    folded.begin() + static_cast<std::ptrdiff_t>(first + count));
    if (std::find(mine.begin(), mine.end(), 1) == mine.end()) {
      work[p].pushPixel(std::as_const(image).pixel(p));
      continue;
    }
    const size_t added = closeOverlappingGroups(image, first, count, mine, c1, c2, work[p]);
    if (added == 0) {  // no filler: the pixel stays as it is, in its order
      work[p] = PixelWork(image.layout().extraChannels.size(), image.layout().idChannels.size());
      work[p].pushPixel(std::as_const(image).pixel(p));
    }
    fillers += added;
  }
  stats.fillers = fillers;
  if (fillers > 0) image = assemble(image, work);
}

}  // namespace

PremultStats premultiplyByCoverage(DeepImage& image, const SampleSelector& where) {
  selectorChannel(where, image);  // reject a bad selector before changing anything
  if (extraIndex(image, kPremultMaskSp1) < 0 || extraIndex(image, kPremultMaskSp2) < 0) {
    ChannelLayout layout = image.layout();
    for (const char* name : {kPremultMaskSp1, kPremultMaskSp2})
      if (extraIndex(image, name) < 0) layout.extraChannels.push_back(name);
    image = relayout(image, layout);
  }
  const size_t ne = image.layout().extraChannels.size();
  const size_t c1 = static_cast<size_t>(extraIndex(image, kPremultMaskSp1));
  const size_t c2 = static_cast<size_t>(extraIndex(image, kPremultMaskSp2));
  PremultStats stats;
  std::vector<uint8_t> folded(image.totalSamples(), 0);
  forSelected(image, where, [&](size_t i, DeepSample& s) {
    const int n = s.mask.count();
    if (s.mask.coversAll()) return;
    if (s.flags.additive()) {
      ++stats.skipped;
      return;
    }
    const double w = n / 64.0;
    s.r = static_cast<float>(s.r * w);
    s.g = static_cast<float>(s.g * w);
    s.b = static_cast<float>(s.b * w);
    s.a = static_cast<float>(s.a * w);
    image.allExtras()[i * ne + c1] = s.mask.sp1();
    image.allExtras()[i * ne + c2] = s.mask.sp2();
    s.mask = SubpixelMask::empty();
    s.flags = s.flags.withCoverageCount(4 * n);
    folded[i] = 1;
    ++stats.changed;
  });
  closeGroupsAfterFolding(image, folded, stats);
  image.setTidy(false);
  return stats;
}

PremultStats unpremultiplyByCoverage(DeepImage& image) {
  PremultStats stats;
  const bool current = extraIndex(image, kPremultMaskSp1) >= 0 || extraIndex(image, kPremultMaskSp2) >= 0;
  const std::string n1 = current ? kPremultMaskSp1 : kPremultMaskSp1Old;
  const std::string n2 = current ? kPremultMaskSp2 : kPremultMaskSp2Old;
  const long c1 = extraIndex(image, n1.c_str()), c2 = extraIndex(image, n2.c_str());
  const size_t ne = image.layout().extraChannels.size();
  std::vector<uint8_t> drop(image.totalSamples(), 0);
  for (size_t i = 0; i < image.totalSamples(); ++i) {
    DeepSample& s = image.allSamples()[i];
    const int count = s.flags.coverageCount();
    if (count == 0) continue;
    const SubpixelMask stored =
        c1 < 0 || c2 < 0 ? SubpixelMask()
                         : SubpixelMask::fromFloats(image.allExtras()[i * ne + static_cast<size_t>(c1)],
                                                    image.allExtras()[i * ne + static_cast<size_t>(c2)]);
    const int n = stored.count();
    if (c1 >= 0 && c2 >= 0 && isFiller(s, stored)) {
      drop[i] = 1;
      ++stats.fillers;
      continue;
    }
    if (!s.mask.isEmpty() || n == 0 || n == 64 || 4 * n != count) {
      ++stats.skipped;
      continue;
    }
    const double w = n / 64.0;
    s.r = static_cast<float>(s.r / w);
    s.g = static_cast<float>(s.g / w);
    s.b = static_cast<float>(s.b / w);
    s.a = static_cast<float>(std::min(1.0, s.a / w));
    s.mask = stored;
    s.flags = s.flags.withCoverageCount(0);
    ++stats.changed;
  }
  if (stats.fillers > 0) image = withoutSamples(image, drop);
  if (c1 >= 0 || c2 >= 0) {
    ChannelLayout layout = image.layout();
    layout.extraChannels.erase(std::remove_if(layout.extraChannels.begin(), layout.extraChannels.end(),
                                              [&](const std::string& n) { return n == n1 || n == n2; }),
                               layout.extraChannels.end());
    image = relayout(image, layout);
  }
  return stats;
}

}  // namespace deepref::deep
