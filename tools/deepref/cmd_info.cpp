// `deepref info`: what is in a deep file, at a glance or as JSON: the header
// (parts, type, windows, compression, line order, tiles, deepImageState,
// attributes, the ID manifest), the channels with their types, and sample
// statistics (counts, samples-per-pixel histogram, depth range, masks, flags).
// Text from the file (attribute values, manifest names) is printed escaped
// (escapeText), so a crafted file cannot drive the terminal.
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/deepref/cli.h"
#include "tools/deepref/image_stats.h"

namespace deepref::cli {

namespace {

using nlohmann::ordered_json;

const char* typeName(deep::exr::PixelType t) {
  switch (t) {
    case deep::exr::PixelType::kUint: return "uint";
    case deep::exr::PixelType::kHalf: return "half";
    case deep::exr::PixelType::kFloat: return "float";
  }
  return "?";
}

std::string boxText(const deep::Box2i& b) {
  std::ostringstream out;
  out << "(" << b.minX << "," << b.minY << ")-(" << b.maxX << "," << b.maxY << ") " << b.width() << "x" << b.height();
  return out.str();
}

ordered_json boxJson(const deep::Box2i& b) {
  return {{"minX", b.minX}, {"minY", b.minY}, {"maxX", b.maxX}, {"maxY", b.maxY}, {"width", b.width()},
          {"height", b.height()}};
}

/// {channel: {"hashScheme": ..., "names": {"id": name, ...}}}, ids as decimal strings.
ordered_json manifestJson(const deep::DeepImage::IdManifest& manifest) {
  ordered_json j = ordered_json::object();
  for (const auto& [channel, table] : manifest) {
    ordered_json names = ordered_json::object();
    for (const auto& [id, name] : table) names[std::to_string(id)] = name;
    j[channel] = {{"hashScheme", manifest.hashScheme(channel)}, {"names", names}};
  }
  return j;
}

void printManifest(std::ostream& out, const deep::DeepImage::IdManifest& manifest) {
  if (manifest.empty()) {
    out << "  id manifest:     (none)\n";
    return;
  }
  out << "  id manifest:\n";
  for (const auto& [channel, table] : manifest) {
    out << "    " << escapeText(channel) << " (" << manifest.hashScheme(channel) << ", " << table.size()
        << (table.size() == 1 ? " name" : " names") << ")\n";
    for (const auto& [id, name] : table) out << "      " << std::setw(10) << id << "  " << escapeText(name) << "\n";
  }
}

ordered_json toJson(const deep::exr::DeepFileInfo& info, const deep::DeepImage& image, const ImageStats& s) {
  ordered_json j;
  j["file"] = info.path;
  j["parts"] = {{"count", info.partCount}, {"index", info.partIndex}, {"names", info.partNames}};
  j["type"] = info.partType;
  j["dataWindow"] = boxJson(info.dataWindow);
  j["displayWindow"] = boxJson(info.displayWindow);
  j["compression"] = info.compression;
  j["lineOrder"] = info.lineOrder;
  j["tiles"] = info.tileWidth > 0 ? ordered_json{{"width", info.tileWidth}, {"height", info.tileHeight}} : ordered_json();
  j["deepImageState"] = info.deepImageState.empty() ? ordered_json() : ordered_json(info.deepImageState);
  j["maskChannels"] = info.maskChannels;
  j["flagsChannel"] = info.flagsChannel;
  ordered_json channels = ordered_json::array();
  for (const deep::exr::ChannelInfo& c : info.channels) channels.push_back({{"name", c.name}, {"type", typeName(c.type)}});
  j["channels"] = channels;
  j["attributes"] = info.attributes;
  j["idManifest"] = manifestJson(image.idManifest());

  ordered_json histogram;
  for (size_t i = 0; i < ImageStats::kBuckets; ++i) histogram[ImageStats::kBucketLabels[i]] = s.histogram[i];
  j["samples"] = {{"total", s.totalSamples}, {"pixels", s.pixels},       {"minPerPixel", s.minPerPixel},
                  {"meanPerPixel", s.meanPerPixel}, {"maxPerPixel", s.maxPerPixel}, {"histogram", histogram},
                  {"points", s.pointSamples},  {"volumes", s.volumeSamples}};
  j["depth"] = {{"zMin", s.haveZ ? ordered_json(s.zMin) : ordered_json()},
                {"zMax", s.haveZ ? ordered_json(s.zMax) : ordered_json()},
                {"zBackMin", s.haveZBack ? ordered_json(s.zBackMin) : ordered_json()},
                {"zBackMax", s.haveZBack ? ordered_json(s.zBackMax) : ordered_json()},
                {"nonFinite", s.nonFiniteDepths}};
  j["masks"] = {{"empty", s.maskEmpty}, {"nonEmpty", s.maskNonEmpty}, {"full", s.maskFull}};
  j["flags"] = {{"hardSurface", s.hardSurface}, {"volumetric", s.volumetric}, {"matte", s.matte},
                {"additive", s.additive},       {"partial", s.partial},       {"unknownBits", s.unknownFlags}};
  return j;
}

void printText(std::ostream& out, const deep::exr::DeepFileInfo& info, const deep::DeepImage& image,
               const ImageStats& s) {
  out << info.path << "\n";
  out << "  part:            " << info.partIndex << " of " << info.partCount;
  if (info.partIndex >= 0 && static_cast<size_t>(info.partIndex) < info.partNames.size() &&
      !info.partNames[info.partIndex].empty())
    out << " (\"" << escapeText(info.partNames[info.partIndex]) << "\")";
  out << "\n  type:            " << escapeText(info.partType);
  if (info.tileWidth > 0) out << ", tiles " << info.tileWidth << "x" << info.tileHeight;
  out << "\n  data window:     " << boxText(info.dataWindow) << "\n";
  out << "  display window:  " << boxText(info.displayWindow) << "\n";
  out << "  compression:     " << info.compression << "\n";
  out << "  line order:      " << info.lineOrder << "\n";
  out << "  deepImageState:  " << (info.deepImageState.empty() ? "(absent)" : escapeText(info.deepImageState)) << "\n";
  out << "  masks:           " << (info.maskChannels.empty() ? "(none: legacy file)" : info.maskChannels) << "\n";
  out << "  flags:           " << (info.flagsChannel.empty() ? "(none)" : info.flagsChannel) << "\n";
  out << "  channels (" << info.channels.size() << "):";
  for (const deep::exr::ChannelInfo& c : info.channels) out << " " << escapeText(c.name) << ":" << typeName(c.type);
  out << "\n  attributes:\n";
  for (const auto& kv : info.attributes) out << "    " << escapeText(kv.first) << " = " << escapeText(kv.second) << "\n";
  printManifest(out, image.idManifest());

  out << "samples\n";
  out << "  total:           " << s.totalSamples << " in " << s.pixels << " pixels (" << s.pointSamples
      << " points, " << s.volumeSamples << " volumes)\n";
  out << "  per pixel:       min " << s.minPerPixel << ", mean " << std::fixed << std::setprecision(3)
      << s.meanPerPixel << std::defaultfloat << std::setprecision(7) << ", max " << s.maxPerPixel << "\n";
  out << "  histogram:      ";
  for (size_t i = 0; i < ImageStats::kBuckets; ++i) out << " " << ImageStats::kBucketLabels[i] << ":" << s.histogram[i];
  out << "\n  Z range:         ";
  if (s.haveZ) out << s.zMin << " .. " << s.zMax;
  else out << "(no finite Z)";
  out << "\n  ZBack range:     ";
  if (s.haveZBack) out << s.zBackMin << " .. " << s.zBackMax;
  else out << "(no finite ZBack)";
  if (s.nonFiniteDepths) out << "  (" << s.nonFiniteDepths << " samples with a non-finite depth)";
  out << "\n  masks:           " << s.maskNonEmpty << " with bits set (" << s.maskFull << " full), " << s.maskEmpty
      << " empty (cover all)\n";
  out << "  flags:           " << s.hardSurface << " hard surface, " << s.volumetric << " volumetric, " << s.matte
      << " matte, " << s.additive << " additive, " << s.partial << " partial coverage";
  if (s.unknownFlags) out << ", " << s.unknownFlags << " with unknown bits";
  out << "\n";
}

struct InfoArgs {
  std::string input, part;
  bool json = false;
};

int run(const InfoArgs& args) {
  deep::exr::ReadOptions read;
  read.part = args.part;
  deep::exr::DeepFileInfo info;
  const deep::DeepImage image = deep::exr::readDeep(args.input, read, &info);
  const ImageStats stats = computeStats(image);
  if (args.json) std::cout << toJson(info, image, stats).dump(2, ' ', false, ordered_json::error_handler_t::replace) << "\n";
  else printText(std::cout, info, image, stats);
  return 0;
}

}  // namespace

Runner declareInfo(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  describe(app, "IN.exr [--json] [--part NAME]", "Prints a deep file's header, channels, ID manifest and sample statistics.");
  app.add_option("IN.exr", args->input, "deep OpenEXR file (scanline or tiled)")->required();
  app.add_flag("--json", args->json, "print the same as one JSON object");
  app.add_option("--part", args->part, "part of a multi-part file, by name or index")->type_name("NAME");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
