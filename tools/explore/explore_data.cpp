#include "tools/explore/explore_data.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>

#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/sample_text.h"

namespace deepref::cli::explore {

namespace {

using nlohmann::json;
constexpr int kN = deep::SubpixelMask::kSize;
constexpr int kBits = deep::SubpixelMask::kBits;

std::string base64(const std::vector<uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (uint32_t{bytes[i]} << 16) | (i + 1 < bytes.size() ? uint32_t{bytes[i + 1]} << 8 : 0u) |
                       (i + 2 < bytes.size() ? uint32_t{bytes[i + 2]} : 0u);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

json numbers(std::initializer_list<float> values) {
  json a = json::array();
  for (float v : values) a.push_back(inspectNumber(v));
  return a;
}

json flatText(const deep::FlatPixel& p) { return numbers({p.r, p.g, p.b, p.a, p.z}); }

/// A JSON number, or null when not finite (JSON has no inf or NaN).
json finiteOrNull(float v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Straight sRGB of a premultiplied value, as `flatten` writes a PNG (PngAlpha::kKeep).
std::array<uint8_t, 4> displayRgba(float r, float g, float b, float a) {
  const float alpha = std::isfinite(a) ? std::clamp(a, 0.0f, 1.0f) : 0.0f;
  if (!(alpha > 0.0f)) return {0, 0, 0, 0};
  return {linearToSrgb8(r / alpha), linearToSrgb8(g / alpha), linearToSrgb8(b / alpha),
          static_cast<uint8_t>(std::lround(alpha * 255.0f))};
}

std::string cssColor(const deep::DeepSample& s) {
  const float a = s.a > 0.0f ? std::min(s.a, 1.0f) : 0.0f;
  const auto c = a > 0.0f ? displayRgba(s.r, s.g, s.b, a) : std::array<uint8_t, 4>{0, 0, 0, 0};
  char text[8];
  std::snprintf(text, sizeof text, "#%02x%02x%02x", c[0], c[1], c[2]);
  return text;
}

/// Sample j's share of the pixel's flattened R, G, B, A: the flattener is
/// linear in the samples' colours (every weight depends only on alphas, depths,
/// masks and flags), so flattening a copy in which only sample j keeps its
/// colour gives j's colour share, and a copy in which j's R is its alpha gives
/// j's alpha share. Coincident-sample merging and additive sums are linear too,
/// so the shares add up to the flattened value (to rounding).
template <typename Flatten>
std::array<float, 4> contribution(const deep::DeepSample* samples, size_t count, size_t j, Flatten flatten,
                                  std::vector<deep::DeepSample>& scratch) {
  scratch.assign(samples, samples + count);
  for (size_t k = 0; k < count; ++k)
    if (k != j) scratch[k].r = scratch[k].g = scratch[k].b = 0.0f;
  const deep::FlatPixel colour = flatten(scratch.data(), count);
  scratch[j].r = std::isnan(samples[j].a) ? 0.0f : std::clamp(samples[j].a, 0.0f, 1.0f);
  scratch[j].g = scratch[j].b = 0.0f;
  const deep::FlatPixel alpha = flatten(scratch.data(), count);
  return {colour.r, colour.g, colour.b, alpha.r};
}

struct PixelResult {
  json data;                               ///< null outside the data window
  deep::FlatPixel exact, legacy;
  std::array<deep::FlatPixel, kBits> subpixels;
  uint32_t count = 0;
};

PixelResult computePixel(const Input& in, int x, int y) {
  PixelResult result;
  const deep::DeepImage& image = in.image;
  if (!image.dataWindow().contains(x, y)) return result;
  const deep::ConstPixelRef p = image.pixel(x, y);
  const deep::ChannelLayout& layout = image.layout();
  result.count = static_cast<uint32_t>(p.count);
  result.exact = deep::flattenPixel(p.samples, p.count);
  result.legacy = deep::flattenPixelLegacy(p.samples, p.count);
  std::vector<deep::DeepSample> scratch;
  json samples = json::array();
  for (size_t i = 0; i < p.count; ++i) {
    const deep::DeepSample& s = p.samples[i];
    json js;
    js["z"] = inspectNumber(s.z);
    js["zb"] = inspectNumber(s.zBack);
    js["zn"] = finiteOrNull(s.z);
    js["zbn"] = finiteOrNull(s.zBack);
    js["point"] = s.isPoint();
    js["hard"] = s.flags.hardSurface();
    js["matte"] = s.flags.matte();
    js["rgba"] = numbers({s.r, s.g, s.b, s.a});
    js["an"] = std::isfinite(s.a) ? std::clamp(s.a, 0.0f, 1.0f) : 0.0f;
    js["swatch"] = cssColor(s);
    js["flags"] = flagsText(s.flags);
    json ids = json::array();
    for (size_t k = 0; k < p.idCount && k < layout.idChannels.size(); ++k) {
      const uint32_t id = p.ids[i * p.idCount + k];
      json entry = {layout.idChannels[k], std::to_string(id), nullptr};
      const auto manifest = image.idManifest().find(layout.idChannels[k]);
      if (manifest != image.idManifest().end()) {
        const auto name = manifest->second.find(id);
        if (name != manifest->second.end()) entry[2] = name->second;
      }
      ids.push_back(entry);
    }
    js["ids"] = ids;
    json aovs = json::array();
    for (size_t k = 0; k < p.extraCount && k < layout.extraChannels.size(); ++k)
      aovs.push_back({layout.extraChannels[k], inspectNumber(p.extras[i * p.extraCount + k])});
    js["aovs"] = aovs;
    js["mask"] = hexWord(s.mask.bits(), 16);
    js["sp1"] = hexWord(s.mask.lowWord(), 8);
    js["sp2"] = hexWord(s.mask.highWord(), 8);
    js["bits"] = {s.mask.lowWord(), s.mask.highWord()};
    js["cov"] = s.mask.isEmpty() ? std::string("(no mask: covers all)")
                                 : std::to_string(s.mask.count()) + "/64 subpixels";
    const auto ce = contribution(p.samples, p.count, i, deep::flattenPixel, scratch);
    const auto cl = contribution(p.samples, p.count, i, deep::flattenPixelLegacy, scratch);
    js["ce"] = numbers({ce[0], ce[1], ce[2], ce[3]});
    js["cl"] = numbers({cl[0], cl[1], cl[2], cl[3]});
    samples.push_back(std::move(js));
  }
  // Subpixels: as deepref flatten --subpixels does, each one flattens the
  // samples covering it, their masks cleared. Subpixels covered by the same
  // samples form one group, flattened once.
  std::map<std::vector<size_t>, int> groupOf;
  json groups = json::array();
  json sp = json::array();
  std::vector<deep::DeepSample> covering;
  for (int bit = 0; bit < kBits; ++bit) {
    std::vector<size_t> which;
    for (size_t i = 0; i < p.count; ++i)
      if (p.samples[i].mask.covers(bit)) which.push_back(i);
    auto found = groupOf.find(which);
    if (found == groupOf.end()) {
      covering.clear();
      for (size_t i : which) {
        covering.push_back(p.samples[i]);
        covering.back().mask = deep::SubpixelMask::empty();
      }
      const deep::FlatPixel f = deep::flattenPixel(covering.data(), covering.size());
      found = groupOf.emplace(which, static_cast<int>(groups.size())).first;
      groups.push_back({{"c", which}, {"v", flatText(f)}});
      result.subpixels[bit] = f;
    } else {
      for (int b = 0; b < bit; ++b)
        if (sp[b] == found->second) {
          result.subpixels[bit] = result.subpixels[b];
          break;
        }
    }
    sp.push_back(found->second);
  }
  result.data = {{"n", p.count}, {"exact", flatText(result.exact)}, {"legacy", flatText(result.legacy)},
                 {"s", samples},   {"g", groups},                    {"sp", sp}};
  return result;
}

void put(std::vector<uint8_t>& rgba, size_t index, std::array<uint8_t, 4> c) {
  std::copy(c.begin(), c.end(), rgba.begin() + index * 4);
}

std::array<uint8_t, 4> opaque(std::array<uint8_t, 3> c) { return {c[0], c[1], c[2], 255}; }

}  // namespace

size_t samplesInRegion(const deep::DeepImage& image, const deep::Box2i& region) {
  const deep::Box2i& w = image.dataWindow();
  size_t total = 0;
  for (int y = std::max(w.minY, region.minY); y <= std::min(w.maxY, region.maxY); ++y)
    for (int x = std::max(w.minX, region.minX); x <= std::min(w.maxX, region.maxX); ++x)
      total += image.sampleCount(x, y);
  return total;
}

std::string buildDataJson(const std::vector<Input>& inputs, const deep::Box2i& region) {
  const int width = region.width(), height = region.height();
  const size_t pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  json doc;
  doc["tool"] = "deepref " DEEPREF_VERSION;
  doc["region"] = {{"x0", region.minX}, {"y0", region.minY}, {"x1", region.maxX}, {"y1", region.maxY},
                   {"width", width},    {"height", height}};
  std::vector<uint8_t> ramp;
  for (int i = 0; i < 256; ++i) {
    const std::array<uint8_t, 3> c = heatColor(static_cast<float>(i) / 255.0f);
    ramp.insert(ramp.end(), c.begin(), c.end());
  }
  doc["ramp"] = base64(ramp);  // the heat ramp, for the legends
  std::vector<std::vector<PixelResult>> results(inputs.size());
  json files = json::array();
  for (size_t f = 0; f < inputs.size(); ++f) {
    const Input& in = inputs[f];
    std::vector<PixelResult>& res = results[f];
    res.resize(pixels);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels), [&](const tbb::blocked_range<size_t>& range) {
      for (size_t i = range.begin(); i != range.end(); ++i)
        res[i] = computePixel(in, region.minX + static_cast<int>(i % width), region.minY + static_cast<int>(i / width));
    });
    uint32_t maxCount = 0;
    size_t total = 0;
    for (const PixelResult& r : res) {
      maxCount = std::max(maxCount, r.count);
      total += r.count;
    }
    std::vector<uint8_t> exact(pixels * 4, 0), legacy(pixels * 4, 0), heat(pixels * 4, 0),
        sub(pixels * kBits * 4, 0);
    const size_t subWidth = static_cast<size_t>(width) * kN;
    json pixelData = json::array();
    for (size_t i = 0; i < pixels; ++i) {
      const PixelResult& r = res[i];
      pixelData.push_back(r.data);
      if (r.data.is_null()) continue;
      put(exact, i, displayRgba(r.exact.r, r.exact.g, r.exact.b, r.exact.a));
      put(legacy, i, displayRgba(r.legacy.r, r.legacy.g, r.legacy.b, r.legacy.a));
      put(heat, i, opaque(heatColor(maxCount ? static_cast<float>(r.count) / maxCount : 0.0f)));
      const size_t px = i % width, py = i / width;
      for (int bit = 0; bit < kBits; ++bit) {
        const int sx = bit % kN, sy = bit / kN;
        const size_t cx = px * kN + sx, cy = py * kN + (kN - 1 - sy);
        const deep::FlatPixel& s = r.subpixels[bit];
        put(sub, cy * subWidth + cx, displayRgba(s.r, s.g, s.b, s.a));
      }
    }
    json attributes = json::array();
    for (const auto& [key, value] : in.image.attributes()) attributes.push_back({key, value});
    json channels = json::array();
    for (const deep::exr::ChannelInfo& c : in.info.channels)
      channels.push_back(
          {c.name, c.type == deep::exr::PixelType::kUint ? "UINT" : c.type == deep::exr::PixelType::kHalf ? "HALF"
                                                                                                           : "FLOAT"});
    const deep::Box2i& dw = in.image.dataWindow();
    const deep::Box2i& disp = in.image.displayWindow();
    files.push_back({{"path", in.path},
                     {"dataWindow", {dw.minX, dw.minY, dw.maxX, dw.maxY}},
                     {"displayWindow", {disp.minX, disp.minY, disp.maxX, disp.maxY}},
                     {"channels", channels},
                     {"attributes", attributes},
                     {"samples", total},
                     {"maxPerPixel", maxCount},
                     {"images",
                      {{"exact", base64(exact)}, {"legacy", base64(legacy)}, {"heat", base64(heat)},
                       {"subpixel", base64(sub)}}},
                     {"pixels", std::move(pixelData)}});
  }
  doc["files"] = std::move(files);
  // Differences of the exact flattened pixels, a - b and b - a, for every
  // pair of files a < b; a pixel outside a file's data window flattens to 0. Drawn as
  // max |difference| over R, G, B, A on the heat ramp, white = the largest.
  json diffs = json::array();
  for (size_t a = 0; a < inputs.size(); ++a) {
    for (size_t b = a + 1; b < inputs.size(); ++b) {
      std::vector<std::array<float, 4>> d(pixels);
      float largest = 0.0f;
      for (size_t i = 0; i < pixels; ++i) {
        const deep::FlatPixel& pa = results[a][i].exact;
        const deep::FlatPixel& pb = results[b][i].exact;
        d[i] = {pa.r - pb.r, pa.g - pb.g, pa.b - pb.b, pa.a - pb.a};
        for (float v : d[i])
          if (std::isfinite(v)) largest = std::max(largest, std::fabs(v));
      }
      std::vector<uint8_t> image(pixels * 4, 0);
      json ab = json::array(), ba = json::array();
      for (size_t i = 0; i < pixels; ++i) {
        float m = 0.0f;
        for (float v : d[i])
          if (std::isfinite(v)) m = std::max(m, std::fabs(v));
        put(image, i, opaque(heatColor(largest > 0.0f ? m / largest : 0.0f)));
        ab.push_back(numbers({d[i][0], d[i][1], d[i][2], d[i][3]}));
        ba.push_back(numbers({-d[i][0], -d[i][1], -d[i][2], -d[i][3]}));
      }
      diffs.push_back({{"a", a}, {"b", b}, {"largest", inspectNumber(largest)}, {"image", base64(image)},
                       {"ab", std::move(ab)}, {"ba", std::move(ba)}});
    }
  }
  doc["diffs"] = std::move(diffs);
  std::string text = doc.dump(-1, ' ', true, json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

}  // namespace deepref::cli::explore
