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
#include "tools/common/sample_text.h"

namespace deepref::cli::explore {

namespace {

using nlohmann::json;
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

/// Numbers as inspect prints them, separated by single spaces: "0.5 0 0 0.5".
std::string numbers(std::initializer_list<float> values) {
  std::string text;
  for (float v : values) text += (text.empty() ? "" : " ") + inspectNumber(v);
  return text;
}

std::string flatText(const deep::FlatPixel& p) { return numbers({p.r, p.g, p.b, p.a, p.z}); }

/// The characters that number subpixel groups in a pixel's "sp" string (at most 64 groups).
constexpr const char* kGroupDigits = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz+/";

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

/// "rrggbbaa": straight sRGB and alpha of a flattened value, as the PNG of `flatten` holds it.
std::string hexRgba(const deep::FlatPixel& p) {
  const auto c = displayRgba(p.r, p.g, p.b, p.a);
  char text[10];
  std::snprintf(text, sizeof text, "%02x%02x%02x%02x", c[0], c[1], c[2], c[3]);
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
    js["pt"] = s.isPoint() ? 1 : 0;
    js["rgba"] = numbers({s.r, s.g, s.b, s.a});
    js["sw"] = cssColor(s);
    js["f"] = s.flags.bits();  // the words are in the document's flagText table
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
    if (!ids.empty()) js["ids"] = ids;  // absent: none
    json aovs = json::array();
    for (size_t k = 0; k < p.extraCount && k < layout.extraChannels.size(); ++k)
      aovs.push_back({layout.extraChannels[k], inspectNumber(p.extras[i * p.extraCount + k])});
    if (!aovs.empty()) js["aovs"] = aovs;
    js["m"] = hexWord(s.mask.bits(), 16);  // sp2 is its high 8 digits, sp1 its low 8
    js["cov"] = s.mask.isEmpty() ? std::string("(no mask: covers all)")
                                 : std::to_string(s.mask.count()) + "/64 subpixels";
    const auto ce = contribution(p.samples, p.count, i, deep::flattenPixel, scratch);
    const auto cl = contribution(p.samples, p.count, i, deep::flattenPixelLegacy, scratch);
    js["ce"] = numbers({ce[0], ce[1], ce[2], ce[3]});
    const std::string legacyShare = numbers({cl[0], cl[1], cl[2], cl[3]});
    if (legacyShare != js["ce"]) js["cl"] = legacyShare;  // absent: the same as the exact share
    samples.push_back(std::move(js));
  }
  // Subpixels: as deepref flatten --subpixels does (deep::flattenSubpixel).
  // Subpixels covered by the same samples form one group, flattened once.
  std::map<std::vector<size_t>, int> groupOf;
  json groups = json::array();
  std::vector<int> sp;
  std::vector<deep::DeepSample> covering;
  for (int bit = 0; bit < kBits; ++bit) {
    std::vector<size_t> which;
    for (size_t i = 0; i < p.count; ++i)
      if (p.samples[i].mask.covers(bit)) which.push_back(i);
    auto found = groupOf.find(which);
    if (found == groupOf.end()) {
      const deep::FlatPixel f = deep::flattenSubpixel(p.samples, p.count, bit, covering);
      found = groupOf.emplace(which, static_cast<int>(groups.size())).first;
      const std::string value = flatText(f);
      // "=": the same text as the pixel's exact value (one group covering everything)
      groups.push_back({which, value == flatText(result.exact) ? std::string("=") : value, hexRgba(f)});
    }
    sp.push_back(found->second);
  }
  // Subpixel -> group, one character each ("" when the whole pixel is one group).
  std::string spText;
  if (groups.size() > 1)
    for (int bit = 0; bit < kBits; ++bit) spText += kGroupDigits[sp[bit]];
  if (p.count == 0) {
    result.data = {{"n", 0}};  // the document's emptyPixel holds its values
    return result;
  }
  result.data = {{"n", p.count}, {"e", flatText(result.exact)}, {"l", flatText(result.legacy)},
                 {"s", samples},   {"g", groups},                 {"sp", spText}};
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
  std::map<std::string, std::string> flagText;  // flags value -> inspect's words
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
    std::vector<uint8_t> exact(pixels * 4, 0), legacy(pixels * 4, 0), heat(pixels * 4, 0);
    json pixelData = json::array();
    for (size_t i = 0; i < pixels; ++i) {
      const PixelResult& r = res[i];
      pixelData.push_back(r.data);
      if (r.data.is_null()) continue;
      put(exact, i, displayRgba(r.exact.r, r.exact.g, r.exact.b, r.exact.a));
      put(legacy, i, displayRgba(r.legacy.r, r.legacy.g, r.legacy.b, r.legacy.a));
      put(heat, i, opaque(heatColor(maxCount ? static_cast<float>(r.count) / maxCount : 0.0f)));
      if (r.count == 0) continue;
      for (const json& s : r.data.at("s")) {
        const uint32_t bits = s["f"].get<uint32_t>();
        flagText.emplace(std::to_string(bits), flagsText(deep::SampleFlags(bits)));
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
                      {{"exact", base64(exact)}, {"legacy", base64(legacy)}, {"heat", base64(heat)}}},
                     {"pixels", std::move(pixelData)}});
  }
  doc["files"] = std::move(files);
  {
    const deep::FlatPixel none = deep::flattenPixel(nullptr, 0), noneLegacy = deep::flattenPixelLegacy(nullptr, 0);
    doc["emptyPixel"] = {{"n", 0},
                         {"e", flatText(none)},
                         {"l", flatText(noneLegacy)},
                         {"s", json::array()},
                         {"g", json::array({json::array({json::array(), flatText(none), hexRgba(none)})})},
                         {"sp", ""}};
  }
  doc["flagText"] = flagText;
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
