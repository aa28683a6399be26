// `deepref premult`: folds subpixel-mask coverage into colour and alpha, or
// back (deep/edit.h), the paper's DeepPremult.
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/deepref/cmd_edit_common.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runPremult(const std::vector<std::string>& args) {
  CommandLine cl("premult", "IN.exr --by-coverage|--inverse [--where CHANNEL=ID,...] -o OUT.exr",
                 "--by-coverage: every sample with a partial mask (n of 64 subpixels) gets colour and alpha\n"
                 "times n/64, its mask cleared and the partial-coverage flags (ADDITIVE, count 4n), so a\n"
                 "plain OpenEXR flattener composites it alone correctly; its old mask words are kept in the\n"
                 "AOV channels deepref.premult.sp1/sp2. --inverse divides back and restores the masks\n"
                 "(premult then --inverse is the identity, up to float rounding of colour and alpha).");
  cl.positional("IN.exr", "deep input")
      .flag("--by-coverage", "fold mask coverage into colour and alpha")
      .flag("--inverse", "undo a previous --by-coverage")
      .option("--where", "CHANNEL=ID,...", "--by-coverage only: samples with these ids")
      .option("--output", "OUT.exr", "deep output file", "-o");
  if (!cl.parse(args)) return 0;
  if (cl.has("--by-coverage") == cl.has("--inverse"))
    throw UsageError("'deepref premult' needs exactly one of --by-coverage and --inverse");
  if (cl.has("--inverse") && cl.has("--where")) throw UsageError("'deepref premult --inverse' takes no --where");
  if (!cl.has("--output")) throw UsageError("'deepref premult' needs -o OUT.exr");
  deep::DeepImage image = deep::exr::readDeep(cl.positionals()[0]);
  const deep::PremultStats stats = cl.has("--inverse")
                                       ? deep::unpremultiplyByCoverage(image)
                                       : deep::premultiplyByCoverage(image, selectorFor(cl.get("--where"), image));
  deep::exr::writeDeep(cl.get("--output"), image);
  std::cout << (cl.has("--inverse") ? "unpremultiplied " : "premultiplied by coverage ") << stats.changed << " of "
            << image.totalSamples() << " samples";
  if (stats.skipped)
    std::cout << " (" << stats.skipped
              << (cl.has("--inverse") ? " with a coverage count but no stored mask left as they were"
                                      : " additive samples left as they were")
              << ")";
  std::cout << " -> " << cl.get("--output") << "\n";
  return 0;
}

}  // namespace deepref::cli
