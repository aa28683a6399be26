// `deepref holdout`: holds a deep file out by another (deep/holdout.h).
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/holdout.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

struct HoldoutArgs {
  std::string input, by, output;
  bool destructive = false, remapIds = false;
};

int run(const HoldoutArgs& args) {
  const std::string &inPath = args.input, &byPath = args.by, &output = args.output;
  const deep::DeepImage image = deep::exr::readDeep(inPath);
  const deep::DeepImage holdout = deep::exr::readDeep(byPath);
  std::cerr << "holdout: " << inPath << " (" << image.totalSamples() << " samples) by " << byPath << " ("
            << holdout.totalSamples() << " samples)\n";
  const bool destructive = args.destructive;
  deep::HoldoutStats stats;
  deep::DeepImage out;
  try {
    out = deep::holdoutImage(image, holdout,
                             destructive ? deep::HoldoutMode::kDestructive : deep::HoldoutMode::kMatte, &stats,
                             args.remapIds);
  } catch (const Error& e) {  // name the files: the library only knows "image" and "holdout"
    throw Error("holdout " + inPath + " --by " + byPath + ": " + e.what());
  }
  printRemappedIds("holdout", stats.remappedIds, {inPath, byPath});
  deep::exr::writeDeep(output, out);
  std::cout << (destructive ? "destructive holdout: " : "matte holdout: ") << stats.inputSamples
            << " samples in, " << stats.outputSamples << " out";
  if (destructive)
    std::cout << " (" << stats.removedSamples << " held out completely, " << stats.splitSamples
              << " volumes split)";
  std::cout << " -> " << output << "\n";
  return 0;
}

}  // namespace

Runner declareHoldout(CLI::App& app) {
  auto args = std::make_shared<HoldoutArgs>();
  describe(app, "IN.exr --by MATTE.exr -o OUT.exr [--destructive] [--remap-ids]",
           "Holds IN out by the samples of MATTE. By default (non-destructive, the paper's way) the\n"
           "holdout's samples are marked matte (flag 0x02, colour and alpha kept) and merged into IN,\n"
           "so the cut happens exactly, per subpixel, when the result is flattened.\n"
           "--destructive bakes the cut instead: each sample of IN is multiplied by the holdout's\n"
           "transmission in front of it (volumes split at the holdout's depths; partial holdouts\n"
           "attenuate), and the output holds no holdout samples. See docs/toolset.md for its limit.\n"
           "The holdout's additive groups (partial coverage) hold out as one layer each: the matte\n"
           "holdout writes them as plain mattes in an 'over' chain, so they stay apart from IN's.\n"
           "The matte holdout merges ids as `deepref merge` does: an id the two files name differently\n"
           "is an error unless --remap-ids, which renumbers MATTE's and says so on stderr.");
  app.add_option("IN.exr", args->input, "deep input to hold out")->required();
  app.add_option("--by", args->by, "deep file whose samples hold IN out")->type_name("MATTE.exr")->required();
  addOutput(app, args->output, "OUT.exr", "deep output file");
  app.add_flag("--destructive", args->destructive, "attenuate IN's samples instead of merging matte samples");
  app.add_flag("--remap-ids", args->remapIds, "renumber MATTE's ids that IN names differently (else an error)");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
