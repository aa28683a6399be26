// `deepref defocus`: depth-correct deep camera defocus (deep/defocus.h), the
// paper's DeepCamDefocus; writes the defocused deep file or its flattened PNG.
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/defocus.h"
#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int runDefocus(const std::vector<std::string>& args) {
  CommandLine cl("defocus", "IN.exr --fstop N --focus DIST -o OUT.(exr|png) [lens options]",
                 "Blurs every sample by the thin-lens circle of confusion of its own depth,\n"
                 "  CoC = f^2 |z - S| / (N z (S - f))  (mm on the sensor; the sensor spans the display width),\n"
                 "splatting it into the subpixels of the neighbouring pixels that its disc covers, with\n"
                 "colour and alpha shared so that energy is conserved; splats are ADDITIVE so coincident\n"
                 "ones sum, and one pixel's splats within --surface-tolerance of each other in depth are\n"
                 "made coincident. The result is deep (.exr) or flattened exactly to an sRGB PNG (.png).\n"
                 "It approximates a real lens: a deep image has no hidden surfaces to reveal, and splats\n"
                 "at different depths inside one subpixel combine with 'over' (see docs/toolset.md).");
  cl.positional("IN.exr", "deep input (depths in scene units, positive in front of the camera)")
      .option("--fstop", "N", "f-number")
      .option("--focus", "DIST", "focus distance in scene units")
      .option("--focal-length", "MM", "focal length", "", "50")
      .option("--sensor-width", "MM", "sensor width, spanning the display window", "", "36")
      .option("--unit-mm", "MM", "millimetres per scene unit", "", "1000 (metres)")
      .option("--max-coc", "PX", "largest CoC diameter in pixels (cost grows with its square)", "", "32")
      .option("--surface-tolerance", "F", "relative depth within which one pixel's splats are made coincident", "",
              "0.01")
      .option("--share-levels", "N", "at most N samples per input sample and output pixel (0 = exact shares)", "",
              "0")
      .option("--output", "OUT", "deep .exr or flattened .png", "-o");
  if (!cl.parse(args)) return 0;
  if (!cl.has("--fstop") || !cl.has("--focus")) throw UsageError("'deepref defocus' needs --fstop N and --focus DIST");
  if (!cl.has("--output")) throw UsageError("'deepref defocus' needs -o OUT.exr or -o OUT.png");
  const std::string output = cl.get("--output");
  const bool png = endsWith(output, ".png");
  if (!png && !endsWith(output, ".exr")) throw UsageError("-o " + output + ": the output must end in .exr or .png");
  deep::LensSettings lens;
  lens.fStop = cl.getDouble("--fstop", 2.8, 0.1, 1000);
  lens.focusDistance = cl.getDouble("--focus", 1.0, 1e-9, 1e12);
  lens.focalLengthMm = cl.getDouble("--focal-length", 50, 0.1, 10000);
  lens.sensorWidthMm = cl.getDouble("--sensor-width", 36, 0.1, 10000);
  lens.unitMm = cl.getDouble("--unit-mm", 1000, 1e-9, 1e12);
  lens.maxCocPixels = cl.getDouble("--max-coc", 32, 0, 256);
  lens.surfaceTolerance = cl.getDouble("--surface-tolerance", 0.01, 0, 1);
  lens.shareLevels = static_cast<int>(cl.getInt("--share-levels", 0, 0, 64));

  const deep::DeepImage image = deep::exr::readDeep(cl.positionals()[0]);
  std::cerr << "defocus: " << cl.positionals()[0] << " (" << image.totalSamples() << " samples)\n";
  deep::DefocusStats stats;
  deep::DeepImage out;
  try {
    out = deep::defocusImage(image, lens, &stats, [](double done) {
      std::cerr << "\rdefocus: " << static_cast<int>(done * 100.0 + 0.5) << "% of rows" << std::flush;
    });
  } catch (const Error& e) {
    throw Error(cl.positionals()[0] + ": " + e.what());
  }
  std::cerr << "\n";
  if (png) {
    writePngSrgb(output, deep::flattenImage(out));
  } else {
    deep::exr::writeDeep(output, out);
  }
  std::cout << "defocus: " << stats.inputSamples << " samples -> " << stats.outputSamples
            << ", largest CoC " << stats.largestCocPixels << " px -> " << output << "\n";
  return 0;
}

}  // namespace deepref::cli
