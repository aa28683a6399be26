// `deepref flatten`: a deep file to one flat picture, either a flat RGBA + Z
// EXR (for comparison and compositing) or an sRGB PNG preview (for eyes),
// chosen by the output's extension. --legacy uses the plain in-order "over"
// of mask-unaware readers, to show what the subpixel masks fix.
#include <algorithm>
#include <array>
#include <cctype>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/command_line.h"
#include "tools/deepref/subpixel_view.h"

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

}  // namespace

int runFlatten(const std::vector<std::string>& args) {
  CommandLine cl("flatten", "IN.exr -o OUT.(exr|png) [--legacy] [--part NAME] [--subpixels] [--background R,G,B] [--zoom N]",
                 "Flattens every pixel of a deep file (the exact masked flattener of docs/deep-format.md\n"
                 "section 5, or with --legacy the plain in-order \"over\" that ignores masks and flags).\n"
                 "OUT.exr: flat FLOAT R, G, B, A, Z with the deep file's windows. OUT.png: 8-bit sRGB of the\n"
                 "display window, RGBA with straight alpha, or RGB over --background.");
  cl.positional("IN.exr", "deep OpenEXR file (scanline or tiled)")
      .option("--output", "OUT", "output file: .exr or .png", "-o")
      .flag("--legacy", "plain in-order \"over\" (what OpenEXR's CompositeDeepScanLine does)")
      .option("--part", "NAME", "part of a multi-part file, by name or index")
      .option("--background", "R,G,B", "PNG only: composite over this linear colour and drop alpha")
      .flag("--subpixels", "flatten every subpixel alone: an image 8x wider and taller (section 5's 64 passes)")
      .option("--zoom", "N", "PNG only: magnify each pixel to an NxN block (nearest neighbour)", "", "1");
  if (!cl.parse(args)) return 0;
  if (!cl.has("--output")) throw UsageError("'deepref flatten' needs -o OUT.exr or -o OUT.png");
  const std::string in = cl.positionals()[0];
  const std::string out = cl.get("--output");
  const FlatOutput kind = outputKind(out);
  PngOptions png;
  if (cl.has("--background")) {
    if (kind != FlatOutput::kPng) throw UsageError("option --background applies to .png output only");
    png.alpha = PngAlpha::kOverBackground;
    png.background = parseColour(cl.get("--background"));
  }
  if (cl.has("--zoom") && kind != FlatOutput::kPng) throw UsageError("option --zoom applies to .png output only");
  png.zoom = static_cast<int>(cl.getInt("--zoom", 1, 1, kMaxPngZoom));
  const deep::FlattenMode mode = cl.has("--legacy") ? deep::FlattenMode::kLegacy : deep::FlattenMode::kExact;
  const bool subpixels = cl.has("--subpixels");
  if (subpixels && mode == deep::FlattenMode::kLegacy)
    throw UsageError("--subpixels shows the masks; --legacy ignores them: use one or the other");

  deep::exr::ReadOptions read;
  read.part = cl.get("--part");
  { AtomicOutputFile probe(out); }  // a missing or read-only folder fails before the work
  const deep::DeepImage image = deep::exr::readDeep(in, read);
  const deep::FlatImage flat = subpixels ? flattenSubpixels(image) : deep::flattenImage(image, mode);
  if (kind == FlatOutput::kExr) deep::exr::writeFlat(out, flat);
  else writePngSrgb(out, flat, png);
  std::cout << "wrote " << out << ": " << flat.width() << "x" << flat.height() << " from " << image.totalSamples()
            << " samples, " << (mode == deep::FlattenMode::kLegacy ? "legacy" : "exact")
            << (subpixels ? " per-subpixel" : "") << " flattening\n";
  return 0;
}

}  // namespace deepref::cli
