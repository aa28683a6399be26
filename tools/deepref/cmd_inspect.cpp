// `deepref inspect`: everything about one pixel, for the moment a composite
// looks wrong: every sample with depths, colour, ids and AOVs, its mask as
// hex words and as an 8x8 picture, its flags in words, and what the pixel
// flattens to exactly and with the legacy in-order "over".
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tools/deepref/cli.h"
#include "tools/common/sample_text.h"

namespace deepref::cli {

namespace {

void printMask(std::ostream& out, deep::SubpixelMask mask) {
  out << "    mask   " << hexWord(mask.bits(), 16) << " (sp1 " << hexWord(mask.lowWord(), 8) << ", sp2 "
      << hexWord(mask.highWord(), 8) << "), ";
  if (mask.isEmpty()) {
    out << "(no mask: covers all)\n";
    return;
  }
  out << mask.count() << "/64 subpixels\n";
  for (int sy = deep::SubpixelMask::kSize - 1; sy >= 0; --sy) {  // row 7 (top of the pixel) first
    std::string row;
    for (int sx = 0; sx < deep::SubpixelMask::kSize; ++sx) row += mask.test(sx, sy) ? '#' : '.';
    out << "      " << row << "\n";
  }
}

void printFlat(std::ostream& out, const char* label, const deep::FlatPixel& p) {
  out << "  " << label << " R " << p.r << "  G " << p.g << "  B " << p.b << "  A " << p.a << "  Z " << p.z << "\n";
}

struct InspectArgs {
  std::string input, part;
  int x = 0, y = 0;
};

int run(const InspectArgs& args) {
  const std::string& path = args.input;
  const int x = args.x, y = args.y;
  deep::exr::ReadOptions read;
  read.part = args.part;
  const deep::DeepImage image = deep::exr::readDeep(path, read);
  const deep::Box2i& w = image.dataWindow();
  if (!w.contains(x, y)) {
    throw Error(path + ": pixel (" + std::to_string(x) + "," + std::to_string(y) + ") is outside the data window (" +
                std::to_string(w.minX) + "," + std::to_string(w.minY) + ")-(" + std::to_string(w.maxX) + "," +
                std::to_string(w.maxY) + ")");
  }
  const deep::ConstPixelRef p = image.pixel(x, y);
  const deep::ChannelLayout& layout = image.layout();
  std::ostream& out = std::cout;
  out << std::setprecision(kInspectPrecision);
  out << path << " pixel (" << x << "," << y << "): " << p.count << (p.count == 1 ? " sample" : " samples") << "\n";
  for (size_t i = 0; i < p.count; ++i) {
    const deep::DeepSample& s = p.samples[i];
    out << "  sample " << i << "\n";
    out << "    Z " << s.z << "  ZBack " << s.zBack << (s.isPoint() ? "  (point)" : "  (range)") << "\n";
    out << "    RGBA " << s.r << " " << s.g << " " << s.b << " " << s.a << "\n";
    for (size_t k = 0; k < p.idCount && k < layout.idChannels.size(); ++k) {
      const uint32_t id = p.ids[i * p.idCount + k];
      out << "    " << layout.idChannels[k] << " " << id;
      const auto manifest = image.idManifest().find(layout.idChannels[k]);
      if (manifest != image.idManifest().end()) {
        const auto name = manifest->second.find(id);
        if (name != manifest->second.end()) out << " (" << name->second << ")";
      }
      out << "\n";
    }
    for (size_t k = 0; k < p.extraCount && k < layout.extraChannels.size(); ++k)
      out << "    " << layout.extraChannels[k] << " " << p.extras[i * p.extraCount + k] << "\n";
    out << "    flags  " << flagsText(s.flags) << "\n";
    printMask(out, s.mask);
  }
  out << "flattened\n";
  printFlat(out, "exact: ", deep::flattenPixel(p.samples, p.count));
  printFlat(out, "legacy:", deep::flattenPixelLegacy(p.samples, p.count));
  return 0;
}

}  // namespace

Runner declareInspect(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  describe(app, "IN.exr X Y [--part NAME]",
           "Prints every sample of pixel (X, Y) (absolute coordinates, as in the data window) with its\n"
           "mask drawn as an 8x8 grid (top row first; '#' set, '.' clear), its flags in words, and the\n"
           "pixel's exact and legacy flattened values.");
  app.add_option("IN.exr", args->input, "deep OpenEXR file")->required();
  app.add_option("X", args->x, "column, absolute")->required()->check(wholeNumber(-1000000000L, 1000000000L));
  app.add_option("Y", args->y, "row, absolute (y down, as OpenEXR's data window)")
      ->required()
      ->check(wholeNumber(-1000000000L, 1000000000L));
  app.add_option("--part", args->part, "part of a multi-part file, by name or index")->type_name("NAME");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
