// `deepref surface-type`: hard-surface flag editing (deep/edit.h), the paper's
// DeepSurfaceType node.
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/deepref/cmd_edit_common.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runSurfaceType(const std::vector<std::string>& args) {
  CommandLine cl("surface-type", "IN.exr --hard|--volumetric [--where CHANNEL=ID,...] -o OUT.exr",
                 "Sets how samples interpolate over [Z, ZBack]: --hard sets flag 0x01 (linear, a surface\n"
                 "whose depth inside the range is unknown), --volumetric clears it (log interpolation,\n"
                 "a uniform medium). Points are unaffected in flattening either way.\n"
                 "--where limits the edit to samples whose ID channel holds one of the ids (numbers, or\n"
                 "names from the file's id manifest), e.g. --where objectid=3,7.");
  cl.positional("IN.exr", "deep input")
      .flag("--hard", "mark samples as hard surfaces")
      .flag("--volumetric", "mark samples as volumetric")
      .option("--where", "CHANNEL=ID,...", "only samples with these ids")
      .option("--output", "OUT.exr", "deep output file", "-o");
  if (!cl.parse(args)) return 0;
  if (cl.has("--hard") == cl.has("--volumetric"))
    throw UsageError("'deepref surface-type' needs exactly one of --hard and --volumetric");
  if (!cl.has("--output")) throw UsageError("'deepref surface-type' needs -o OUT.exr");
  deep::DeepImage image = deep::exr::readDeep(cl.positionals()[0]);
  const size_t n = deep::setSurfaceType(image, cl.has("--hard"), selectorFor(cl.get("--where"), image));
  deep::exr::writeDeep(cl.get("--output"), image);
  std::cout << (cl.has("--hard") ? "hard surface: " : "volumetric: ") << n << " of " << image.totalSamples()
            << " samples -> " << cl.get("--output") << "\n";
  return 0;
}

}  // namespace deepref::cli
