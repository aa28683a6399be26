// `deepref defocus`: depth-correct deep camera defocus (deep/defocus.h), the
// paper's DeepCamDefocus; writes the defocused deep file or its flattened PNG.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/defocus.h"
#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

struct DefocusArgs {
  std::string input, output;
  deep::LensSettings lens;  ///< the options bind to its fields; LensSettings' defaults are the options'
};

int run(const DefocusArgs& args) {
  const std::string& output = args.output;
  const bool png = endsWith(output, ".png");
  if (!png && !endsWith(output, ".exr")) throw UsageError("-o " + output + ": the output must end in .exr or .png");
  const deep::DeepImage image = deep::exr::readDeep(args.input);
  std::cerr << "defocus: " << args.input << " (" << image.totalSamples() << " samples)\n";
  deep::DefocusStats stats;
  deep::DeepImage out;
  try {
    out = deep::defocusImage(image, args.lens, &stats, [](double done) {
      std::cerr << "\rdefocus: " << static_cast<int>(done * 100.0 + 0.5) << "% of rows" << std::flush;
    });
  } catch (const Error& e) {
    throw Error(args.input + ": " + e.what());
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

}  // namespace

Runner declareDefocus(CLI::App& app) {
  auto args = std::make_shared<DefocusArgs>();
  deep::LensSettings& lens = args->lens;
  describe(app, "IN.exr --fstop N --focus DIST -o OUT.(exr|png) [lens options]",
           "Blurs every sample by the thin-lens circle of confusion of its own depth,\n"
           "  CoC = f^2 |z - S| / (N z (S - f))  (mm on the sensor; the sensor spans the display width),\n"
           "splatting it into the subpixels of the neighbouring pixels that its disc covers, with\n"
           "colour and alpha shared so that energy is conserved, in whole 1/256 counts that add up to\n"
           "256 (an additive sample spreads its own count); splats are ADDITIVE so coincident\n"
           "ones sum, and one pixel's splats within --surface-tolerance of each other in depth are\n"
           "made coincident. The result is deep (.exr) or flattened exactly to an sRGB PNG (.png).\n"
           "It approximates a real lens: a deep image has no hidden surfaces to reveal, and splats\n"
           "at different depths inside one subpixel combine with 'over' (see docs/toolset.md).");
  app.add_option("IN.exr", args->input, "deep input (depths in scene units, positive in front of the camera)")
      ->required();
  app.add_option("--fstop", lens.fStop, "f-number")->type_name("N")->required()->check(finiteNumber(0.1, 1000));
  app.add_option("--focus", lens.focusDistance, "focus distance in scene units")
      ->type_name("DIST")
      ->required()
      ->check(finiteNumber(1e-9, 1e12));
  app.add_option("--focal-length", lens.focalLengthMm, "focal length")
      ->type_name("MM")
      ->default_str("50")
      ->check(finiteNumber(0.1, 10000));
  app.add_option("--sensor-width", lens.sensorWidthMm, "sensor width, spanning the display window")
      ->type_name("MM")
      ->default_str("36")
      ->check(finiteNumber(0.1, 10000));
  app.add_option("--unit-mm", lens.unitMm, "millimetres per scene unit")
      ->type_name("MM")
      ->default_str("1000 (metres)")
      ->check(finiteNumber(1e-9, 1e12));
  app.add_option("--max-coc", lens.maxCocPixels, "largest CoC diameter in pixels (cost grows with its square)")
      ->type_name("PX")
      ->default_str("32")
      ->check(finiteNumber(0, 256));
  app.add_option("--surface-tolerance", lens.surfaceTolerance,
                 "relative depth within which one pixel's splats are made coincident")
      ->type_name("F")
      ->default_str("0.01")
      ->check(finiteNumber(0, 1));
  app.add_option("--share-levels", lens.shareLevels, "at most N samples per input sample and output pixel (0 = exact shares)")
      ->type_name("N")
      ->default_str("0")
      ->check(wholeNumber(0, 64));
  addOutput(app, args->output, "OUT", "deep .exr or flattened .png");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
