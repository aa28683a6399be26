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
  bool tidy = false, half = false;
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
  deep::MergeStats stats;
  const deep::DeepImage merged = deep::mergeImages(inputs, options, args.inputs, &stats);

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
  describe(app, "A.exr [B.exr ...] -o OUT.exr [--tidy]",
           "Merges deep files: the union of their data and display windows and of their channels\n"
           "(matched by full name; a file lacking one contributes 0), every sample kept with its\n"
           "mask, flags and ids, sorted by depth. Flattening the result composites the inputs.\n"
           "--tidy also splits overlapping volumes into non-overlapping pieces (OpenEXR tidy, done\n"
           "per group of subpixels); hard-surface and additive samples stay whole, and the file is\n"
           "marked TIDY only when no samples of any pixel overlap any more.");
  app.add_option("A.exr", args->inputs, "deep input files (one or more)")->required();
  addOutput(app, args->output, "OUT.exr", "deep output file");
  app.add_flag("--tidy", args->tidy, "split overlapping volumes and combine coincident pieces");
  app.add_flag("--half", args->half, "store R, G, B as HALF (A, depths and masks stay FLOAT)");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
