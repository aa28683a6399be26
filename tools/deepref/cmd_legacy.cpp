// `deepref legacy`: writes the plain OpenEXR 2.0 form of a masked deep file
// (deep/legacy.h): coverage folded into alpha, no mask or flag channels.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/legacy.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

struct LegacyArgs {
  std::string input, output, part;
  bool half = false;
};

int run(const LegacyArgs& args) {
  const std::string& input = args.input;
  const std::string& output = args.output;

  { AtomicOutputFile probe(output); }  // an unwritable output fails before any reading
  deep::exr::ReadOptions readOptions;
  readOptions.part = args.part;
  const deep::DeepImage image = deep::exr::readDeep(input, readOptions);
  deep::LegacyStats stats;
  const deep::DeepImage legacy = deep::toLegacy(image, &stats);

  deep::exr::WriteOptions writeOptions;
  writeOptions.writeMaskAndFlags = false;
  writeOptions.halfColor = args.half;
  deep::exr::writeDeep(output, legacy, writeOptions);
  std::cout << "legacy: " << stats.inputSamples << " samples -> " << stats.outputSamples << " in " << output
            << " (" << stats.additiveSummed << " coincident additive samples summed, " << stats.mattesBlackened
            << " mattes written as black holdouts)\n";
  return 0;
}

}  // namespace

Runner declareLegacy(CLI::App& app) {
  auto args = std::make_shared<LegacyArgs>();
  describe(app, "IN.exr -o OUT.exr [--half] [--part NAME]",
           "Writes the legacy (plain OpenEXR 2.0) form of a deep file for compositors without\n"
           "subpixel-mask support: each sample's colour and alpha are multiplied by its mask's\n"
           "coverage, coincident additive samples are summed first, matte samples become black\n"
           "holdouts, and the mask and flag channels are not written. Ids and AOVs are kept.\n"
           "Additive groups (partial coverage, side by side) become a plain 'over' chain: a member's\n"
           "colour and alpha divided by what its group lets through in front of it.");
  app.add_option("IN.exr", args->input, "deep input file")->required();
  addOutput(app, args->output, "OUT.exr", "deep output file");
  app.add_option("--part", args->part, "part of a multi-part input (name or index)")->type_name("NAME");
  app.add_flag("--half", args->half, "store R, G, B as HALF (A and depths stay FLOAT)");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
