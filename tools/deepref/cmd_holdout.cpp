// `deepref holdout`: holds a deep file out by another (deep/holdout.h).
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/holdout.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runHoldout(const std::vector<std::string>& args) {
  CommandLine cl("holdout", "IN.exr --by MATTE.exr -o OUT.exr [--destructive]",
                 "Holds IN out by the samples of MATTE. By default (non-destructive, the paper's way) the\n"
                 "holdout's samples are marked matte (flag 0x02, colour and alpha kept) and merged into IN,\n"
                 "so the cut happens exactly, per subpixel, when the result is flattened.\n"
                 "--destructive bakes the cut instead: each sample of IN is multiplied by the holdout's\n"
                 "transmission in front of it (volumes split at the holdout's depths; partial holdouts\n"
                 "attenuate), and the output holds no holdout samples. See docs/toolset.md for its limit.");
  cl.positional("IN.exr", "deep input to hold out")
      .option("--by", "MATTE.exr", "deep file whose samples hold IN out")
      .option("--output", "OUT.exr", "deep output file", "-o")
      .flag("--destructive", "attenuate IN's samples instead of merging matte samples");
  if (!cl.parse(args)) return 0;
  if (!cl.has("--by")) throw UsageError("'deepref holdout' needs --by MATTE.exr");
  if (!cl.has("--output")) throw UsageError("'deepref holdout' needs -o OUT.exr");
  const std::string inPath = cl.positionals()[0], byPath = cl.get("--by"), output = cl.get("--output");
  const deep::DeepImage image = deep::exr::readDeep(inPath);
  const deep::DeepImage holdout = deep::exr::readDeep(byPath);
  std::cerr << "holdout: " << inPath << " (" << image.totalSamples() << " samples) by " << byPath << " ("
            << holdout.totalSamples() << " samples)\n";
  const bool destructive = cl.has("--destructive");
  deep::HoldoutStats stats;
  deep::DeepImage out;
  try {
    out = deep::holdoutImage(image, holdout,
                             destructive ? deep::HoldoutMode::kDestructive : deep::HoldoutMode::kMatte, &stats);
  } catch (const Error& e) {  // name the files: the library only knows "image" and "holdout"
    throw Error("holdout " + inPath + " --by " + byPath + ": " + e.what());
  }
  deep::exr::writeDeep(output, out);
  std::cout << (destructive ? "destructive holdout: " : "matte holdout: ") << stats.inputSamples
            << " samples in, " << stats.outputSamples << " out";
  if (destructive)
    std::cout << " (" << stats.removedSamples << " held out completely, " << stats.splitSamples
              << " volumes split)";
  std::cout << " -> " << output << "\n";
  return 0;
}

}  // namespace deepref::cli
