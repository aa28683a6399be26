// `deepref merge`: merges any number of deep files into one (deep/merge.h).
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/merge.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

struct MergeArgs {
  std::vector<std::string> inputs;
  std::string output;
  bool tidy = false, half = false, remapIds = false;
};

int run(const MergeArgs& args) {
  const std::string& output = args.output;
  std::vector<deep::DeepImage> images;
  images.reserve(args.inputs.size());
  for (const std::string& path : args.inputs) {
    images.push_back(deep::exr::readDeep(path));
    std::cerr << "merge: read " << path << " (" << images.back().totalSamples() << " samples)\n";
  }
  std::vector<const deep::DeepImage*> inputs;
  for (const deep::DeepImage& image : images) inputs.push_back(&image);
  deep::MergeOptions options;
  options.tidy = args.tidy;
  options.remapIds = args.remapIds;
  deep::MergeStats stats;
  const deep::DeepImage merged = deep::mergeImages(inputs, options, args.inputs, &stats);
  printRemappedIds("merge", stats.remappedIds, args.inputs);

  deep::exr::WriteOptions writeOptions;
  writeOptions.halfColor = args.half;
  deep::exr::writeDeep(output, merged, writeOptions);
  const deep::Box2i& w = merged.dataWindow();
  std::cout << "merged " << inputs.size() << " file(s): " << stats.inputSamples << " samples -> "
            << stats.outputSamples << " in " << output << ", data window (" << w.minX << "," << w.minY << ")-("
            << w.maxX << "," << w.maxY << ")";
  if (options.tidy)
    std::cout << "; tidy: " << stats.splitSamples << " volumes split, " << stats.mergedPieces
              << " coincident pieces combined, " << stats.overlappingPixels << " pixels still overlapping";
  std::cout << (merged.tidy() ? " (written TIDY)" : "") << "\n";
  return 0;
}

}  // namespace

Runner declareMerge(CLI::App& app) {
  auto args = std::make_shared<MergeArgs>();
  describe(app, "A.exr [B.exr ...] -o OUT.exr [--tidy] [--remap-ids]",
           "Merges deep files: the union of their data and display windows and of their channels\n"
           "(matched by full name; a file lacking one contributes 0), every sample kept with its\n"
           "mask, flags and ids, sorted by depth. Flattening the result composites the inputs.\n"
           "--tidy also splits overlapping volumes into non-overlapping pieces (OpenEXR tidy, done\n"
           "per group of subpixels); hard-surface and additive samples stay whole, and the file is\n"
           "marked TIDY only when no samples of any pixel overlap any more.\n"
           "Where two files both have additive samples (partial-coverage groups) in a pixel, each\n"
           "file's groups are written as plain 'over' chains first, so the groups do not mix.\n"
           "Ids are never relabelled silently: an id (e.g. objectid) that two files' id manifests give\n"
           "different names is an error naming both, and nothing is written. --remap-ids renumbers the\n"
           "later file's id instead (to the id its name has in an earlier file, else the next unused\n"
           "value above it) and lists each renumbering on stderr. deepref renders hash object names\n"
           "(MurmurHash3), so the same object has the same id in every render; see docs/toolset.md.");
  app.add_option("A.exr", args->inputs, "deep input files (one or more)")->required();
  addOutput(app, args->output, "OUT.exr", "deep output file");
  app.add_flag("--tidy", args->tidy, "split overlapping volumes and combine coincident pieces");
  app.add_flag("--remap-ids", args->remapIds,
               "renumber a later file's id that an earlier file gives another name (else an error)");
  app.add_flag("--half", args->half, "store R, G, B as HALF (A, depths and masks stay FLOAT)");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
