// `deepref matte`: matte flag editing (deep/edit.h), the paper's DeepMatte node.
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/deepref/cmd_edit_common.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runMatte(const std::vector<std::string>& args) {
  CommandLine cl("matte", "IN.exr --set|--clear [--where CHANNEL=ID,...] -o OUT.exr",
                 "Sets (--set) or clears (--clear) the matte flag 0x02: a matte sample holds out what is\n"
                 "behind it by its alpha but contributes neither colour nor alpha itself. Colour and\n"
                 "alpha are kept, so --clear restores the sample. --where as for surface-type.");
  cl.positional("IN.exr", "deep input")
      .flag("--set", "make samples matte")
      .flag("--clear", "make samples ordinary")
      .option("--where", "CHANNEL=ID,...", "only samples with these ids")
      .option("--output", "OUT.exr", "deep output file", "-o");
  if (!cl.parse(args)) return 0;
  if (cl.has("--set") == cl.has("--clear")) throw UsageError("'deepref matte' needs exactly one of --set and --clear");
  if (!cl.has("--output")) throw UsageError("'deepref matte' needs -o OUT.exr");
  deep::DeepImage image = deep::exr::readDeep(cl.positionals()[0]);
  const size_t n = deep::setMatte(image, cl.has("--set"), selectorFor(cl.get("--where"), image));
  deep::exr::writeDeep(cl.get("--output"), image);
  std::cout << (cl.has("--set") ? "matte set: " : "matte cleared: ") << n << " of " << image.totalSamples()
            << " samples -> " << cl.get("--output") << "\n";
  return 0;
}

}  // namespace deepref::cli
