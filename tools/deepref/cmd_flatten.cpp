// `deepref flatten`: a deep file to one flat picture, either a flat RGBA + Z
// EXR (for comparison and compositing) or an sRGB PNG preview (for eyes),
// chosen by the output's extension. --legacy uses the plain in-order "over"
// of mask-unaware readers, to show what the subpixel masks fix.
#include <algorithm>
#include <array>
#include <cctype>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

enum class FlatOutput { kExr, kPng };

FlatOutput outputKind(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash) ? "" : path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".exr") return FlatOutput::kExr;
  if (ext == ".png") return FlatOutput::kPng;
  throw UsageError("output '" + path + "' must end in .exr (flat RGBA + Z) or .png (sRGB preview)");
}

/// "R,G,B" linear floats in [0, 1e6].
std::array<float, 3> parseColour(const std::string& text) {
  std::array<float, 3> rgb{};
  std::istringstream in(text);
  char comma1 = 0, comma2 = 0;
  double r, g, b;
  if (!(in >> r >> comma1 >> g >> comma2 >> b) || comma1 != ',' || comma2 != ',' || !(in >> std::ws).eof() ||
      !(r >= 0 && g >= 0 && b >= 0 && r <= 1e6 && g <= 1e6 && b <= 1e6))
    throw UsageError("option --background wants three non-negative numbers R,G,B (e.g. 0.18,0.18,0.18), not '" +
                     text + "'");
  rgb = {static_cast<float>(r), static_cast<float>(g), static_cast<float>(b)};
  return rgb;
}

struct FlattenArgs {
  std::string input, output, part, background;
  bool legacy = false, subpixels = false, opendcx = false;
  int zoom = 1;
  CLI::Option* backgroundGiven = nullptr;
  CLI::Option* zoomGiven = nullptr;
};

int run(const FlattenArgs& args) {
  const std::string& in = args.input;
  const std::string& out = args.output;
  const FlatOutput kind = outputKind(out);
  PngOptions png;
  if (args.backgroundGiven->count() > 0) {
    if (kind != FlatOutput::kPng) throw UsageError("option --background applies to .png output only");
    png.alpha = PngAlpha::kOverBackground;
    png.background = parseColour(args.background);
  }
  if (args.zoomGiven->count() > 0 && kind != FlatOutput::kPng)
    throw UsageError("option --zoom applies to .png output only");
  png.zoom = args.zoom;
  const deep::FlattenMode mode = args.legacy    ? deep::FlattenMode::kLegacy
                                 : args.opendcx ? deep::FlattenMode::kOpenDcx
                                                : deep::FlattenMode::kExact;
  const bool subpixels = args.subpixels;

  deep::exr::ReadOptions read;
  read.part = args.part;
  { AtomicOutputFile probe(out); }  // a missing or read-only folder fails before the work
  const deep::DeepImage image = deep::exr::readDeep(in, read);
  const deep::FlatImage flat = subpixels ? deep::flattenSubpixels(image) : deep::flattenImage(image, mode);
  // ZIP (deflate in blocks of 16 scanlines, zlib level 1): less encoding time than ZIPS and a
  // smaller file (docs/flattening.md section 10).
  if (kind == FlatOutput::kExr) deep::exr::writeFlat(out, flat, deep::exr::Compression::kZip);
  else writePngSrgb(out, flat, png);
  std::cout << "wrote " << out << ": " << flat.width() << "x" << flat.height() << " from " << image.totalSamples()
            << " samples, " << (mode == deep::FlattenMode::kLegacy ? "legacy" : mode == deep::FlattenMode::kOpenDcx ? "OpenDCX 2.2.2" : "exact")
            << (subpixels ? " per-subpixel" : "") << " flattening\n";
  return 0;
}

}  // namespace

Runner declareFlatten(CLI::App& app) {
  auto args = std::make_shared<FlattenArgs>();
  describe(app, "IN.exr -o OUT.(exr|png) [--legacy | --opendcx] [--part NAME] [--subpixels] [--background R,G,B] [--zoom N]",
           "Flattens every pixel of a deep file (the exact masked flattener of docs/deep-format.md\n"
           "section 5, or with --legacy the plain in-order \"over\" that ignores masks and flags, or with\n"
           "--opendcx what OpenDCX 2.2.2 shows: docs/flattening.md section 9).\n"
           "OUT.exr: flat FLOAT R, G, B, A, Z (and ZBack with --opendcx) with the deep file's windows,\n"
           "ZIP compression (blocks of 16 scanlines, zlib level 1). OUT.png: 8-bit sRGB of the display\n"
           "window, RGBA with straight alpha, or RGB over --background.");
  app.add_option("IN.exr", args->input, "deep OpenEXR file (scanline or tiled)")->required();
  addOutput(app, args->output, "OUT", "output file: .exr or .png");
  CLI::Option* legacy =
      app.add_flag("--legacy", args->legacy, "plain in-order \"over\" (what OpenEXR's CompositeDeepScanLine does)");
  CLI::Option* opendcx = app.add_flag(
      "--opendcx", args->opendcx,
      "what OpenDCX 2.2.2 shows (its overlap approximation, matte colour, ADDITIVE rule; writes ZBack too)");
  app.add_option("--part", args->part, "part of a multi-part file, by name or index")->type_name("NAME");
  args->backgroundGiven =
      app.add_option("--background", args->background, "PNG only: composite over this linear colour and drop alpha")
          ->type_name("R,G,B");
  CLI::Option* subpixels = app.add_flag(
      "--subpixels", args->subpixels, "flatten every subpixel alone: an image 8x wider and taller (section 5's 64 passes)");
  args->zoomGiven = app.add_option("--zoom", args->zoom, "PNG only: magnify each pixel to an NxN block (nearest neighbour)")
                        ->type_name("N")
                        ->default_str("1")
                        ->check(wholeNumber(1, kMaxPngZoom));
  addCheck(app, [legacy, subpixels, opendcx] {
    if (legacy->count() > 0 && opendcx->count() > 0) throw UsageError("--legacy and --opendcx: use one or the other");
    if (opendcx->count() > 0 && subpixels->count() > 0)
      throw UsageError("--subpixels uses the exact flattener; it does not combine with --opendcx");
    if (legacy->count() > 0 && subpixels->count() > 0)
      throw UsageError("--subpixels shows the masks; --legacy ignores them: use one or the other");
  });
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
