#include "deep/legacy.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <numeric>

#include "deep/sample_model.h"

namespace deepref::deep {
namespace {

/// True when sample b can be summed into sample a: both additive, same depth
/// range, mask and ids (the masked flattener sums exactly those).
bool summable(const ConstPixelRef& p, size_t a, size_t b) {
  const DeepSample& x = p.samples[a];
  const DeepSample& y = p.samples[b];
  if (!x.flags.additive() || !y.flags.additive()) return false;
  if (x.z != y.z || x.zBack != y.zBack || x.mask != y.mask) return false;
  if (x.flags.matte() != y.flags.matte() || x.flags.hardSurface() != y.flags.hardSurface()) return false;
  return p.idCount == 0 ||
         std::memcmp(p.ids + a * p.idCount, p.ids + b * p.idCount, p.idCount * sizeof(uint32_t)) == 0;
}

}  // namespace

DeepSample AdditiveChain::apply(const DeepSample& s, double summed) {
  if (!s.flags.additive()) return s;
  const double alpha = std::clamp(static_cast<double>(s.a), 0.0, 1.0);
  const double weight = std::max(std::min(1.0, summed), alpha);
  if (filled_ >= kAdditiveGroupFull || filled_ + weight > 1.0 + 1e-9) filled_ = 0.0, alpha_ = 0.0;
  DeepSample out = s;
  const double through = 1.0 - alpha_;
  if (through > 1e-12) {
    out.r = static_cast<float>(s.r / through);
    out.g = static_cast<float>(s.g / through);
    out.b = static_cast<float>(s.b / through);
    out.a = static_cast<float>(std::min(1.0, alpha / through));
  }
  out.flags = s.flags.withCoverageCount(0);  // clears ADDITIVE with the count
  filled_ += weight;
  alpha_ = std::min(1.0, alpha_ + alpha);
  return out;
}

void additiveGroupsAsChains(ConstPixelRef p, PixelWork& out) {
  std::vector<uint32_t> order(p.count);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t x, uint32_t y) { return sampleDepthLess(p.samples[x], p.samples[y]); });
  std::map<std::vector<uint32_t>, uint64_t> classes;  // additive samples covering (depth order) -> subpixels
  for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
    std::vector<uint32_t> key;
    for (uint32_t j : order)
      if (p.samples[j].flags.additive() && p.samples[j].mask.covers(bit)) key.push_back(j);
    if (!key.empty()) classes[key] |= uint64_t{1} << bit;
  }
  for (size_t j = 0; j < p.count; ++j)
    if (!p.samples[j].flags.additive()) out.push(p.samples[j], p.extras + j * p.extraCount, p.ids + j * p.idCount);
  for (const auto& [members, bits] : classes) {
    AdditiveChain chain;
    for (uint32_t j : members) {
      DeepSample s = chain.apply(p.samples[j]);
      if (bits != ~uint64_t{0} || !p.samples[j].mask.coversAll()) s.mask = SubpixelMask(bits);
      out.push(s, p.extras + j * p.extraCount, p.ids + j * p.idCount);
    }
  }
  out.sort();
}

DeepSample foldCoverage(const DeepSample& sample) {
  DeepSample out = sample;
  const float coverage = sample.mask.coverage();
  const float alpha = std::clamp(sample.a, 0.0f, 1.0f);
  out.a = alpha * coverage;
  if (sample.flags.matte()) {
    out.r = out.g = out.b = 0.0f;
  } else {
    out.r = sample.r * coverage;
    out.g = sample.g * coverage;
    out.b = sample.b * coverage;
  }
  out.mask = SubpixelMask();
  out.flags = SampleFlags();
  return out;
}

DeepImage toLegacy(const DeepImage& image, LegacyStats* stats) {
  LegacyStats local;
  const size_t pixels = image.pixelCount();
  const size_t ne = image.layout().extraChannels.size(), ni = image.layout().idChannels.size();

  // Per pixel: the order (by z, zBack, stable) and which samples survive summing.
  std::vector<std::vector<size_t>> kept(pixels);
  std::vector<std::vector<DeepSample>> values(pixels);
  std::vector<uint32_t> counts(pixels);
  for (size_t i = 0; i < pixels; ++i) {
    const ConstPixelRef p = image.pixel(i);
    std::vector<size_t> order(p.count);
    for (size_t s = 0; s < p.count; ++s) order[s] = s;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t x, size_t y) { return sampleDepthLess(p.samples[x], p.samples[y]); });
    AdditiveChain chain;
    for (size_t k = 0; k < order.size(); ++k) {
      const size_t s = order[k];
      DeepSample sum = p.samples[s];
      double weight = sum.flags.coverageWeight();
      // Later samples of the same (z, zBack) that sum into this one.
      size_t j = k + 1;
      while (j < order.size() && p.samples[order[j]].z == sum.z && p.samples[order[j]].zBack == sum.zBack) {
        if (summable(p, s, order[j])) {
          const DeepSample& t = p.samples[order[j]];
          sum.r += t.r, sum.g += t.g, sum.b += t.b, sum.a = std::min(1.0f, sum.a + t.a);
          weight += t.flags.coverageWeight();
          ++local.additiveSummed;
          order.erase(order.begin() + static_cast<std::ptrdiff_t>(j));
        } else {
          ++j;
        }
      }
      if (sum.flags.matte()) ++local.mattesBlackened;
      kept[i].push_back(s);
      values[i].push_back(foldCoverage(chain.apply(sum, weight)));
    }
    counts[i] = static_cast<uint32_t>(kept[i].size());
    local.inputSamples += p.count;
  }

  DeepImage out(image.dataWindow(), image.displayWindow(), image.layout());
  out.setSampleCounts(counts);
  for (size_t i = 0; i < pixels; ++i) {
    const ConstPixelRef src = image.pixel(i);
    PixelRef dst = out.pixel(i);
    for (size_t k = 0; k < kept[i].size(); ++k) {
      const size_t s = kept[i][k];
      dst.samples[k] = values[i][k];
      std::copy_n(src.extras + s * ne, ne, dst.extras + k * ne);
      std::copy_n(src.ids + s * ni, ni, dst.ids + k * ni);
    }
    local.outputSamples += kept[i].size();
  }
  out.attributes() = image.attributes();
  out.idManifest() = image.idManifest();
  out.setTidy(image.tidy());
  if (stats) *stats = local;
  return out;
}

}  // namespace deepref::deep
