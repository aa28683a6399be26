// `deepref legacy`: writes the plain OpenEXR 2.0 form of a masked deep file
// (deep/legacy.h): coverage folded into alpha, no mask or flag channels.
#include <iostream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/legacy.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runLegacy(const std::vector<std::string>& args) {
  CommandLine cl("legacy", "IN.exr -o OUT.exr [--half] [--part NAME]",
                 "Writes the legacy (plain OpenEXR 2.0) form of a deep file for compositors without\n"
                 "subpixel-mask support: each sample's colour and alpha are multiplied by its mask's\n"
                 "coverage, coincident additive samples are summed first, matte samples become black\n"
                 "holdouts, and the mask and flag channels are not written. Ids and AOVs are kept.");
  cl.positional("IN.exr", "deep input file")
      .option("--output", "OUT.exr", "deep output file", "-o")
      .option("--part", "NAME", "part of a multi-part input (name or index)")
      .flag("--half", "store R, G, B as HALF (A and depths stay FLOAT)");
  if (!cl.parse(args)) return 0;
  if (!cl.has("--output")) throw UsageError("'deepref legacy' needs -o OUT.exr");
  const std::string input = cl.positionals().at(0);
  const std::string output = cl.get("--output");

  { AtomicOutputFile probe(output); }  // an unwritable output fails before any reading
  deep::exr::ReadOptions readOptions;
  readOptions.part = cl.get("--part");
  const deep::DeepImage image = deep::exr::readDeep(input, readOptions);
  deep::LegacyStats stats;
  const deep::DeepImage legacy = deep::toLegacy(image, &stats);

  deep::exr::WriteOptions writeOptions;
  writeOptions.writeMaskAndFlags = false;
  writeOptions.halfColor = cl.has("--half");
  deep::exr::writeDeep(output, legacy, writeOptions);
  std::cout << "legacy: " << stats.inputSamples << " samples -> " << stats.outputSamples << " in " << output
            << " (" << stats.additiveSummed << " coincident additive samples summed, " << stats.mattesBlackened
            << " mattes written as black holdouts)\n";
  return 0;
}

}  // namespace deepref::cli
