// `deepref merge`: merges any number of deep files into one (deep/merge.h).
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/merge.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runMerge(const std::vector<std::string>& args) {
  CommandLine cl("merge", "A.exr [B.exr ...] -o OUT.exr [--tidy]",
                 "Merges deep files: the union of their data and display windows and of their channels\n"
                 "(matched by full name; a file lacking one contributes 0), every sample kept with its\n"
                 "mask, flags and ids, sorted by depth. Flattening the result composites the inputs.\n"
                 "--tidy also splits overlapping volumes into non-overlapping pieces (OpenEXR tidy, done\n"
                 "per group of subpixels); hard-surface and additive samples stay whole, and the file is\n"
                 "marked TIDY only when no samples of any pixel overlap any more.");
  cl.positional("A.exr", "deep input files (one or more)", false, true)
      .option("--output", "OUT.exr", "deep output file", "-o")
      .flag("--tidy", "split overlapping volumes and combine coincident pieces")
      .flag("--half", "store R, G, B as HALF (A, depths and masks stay FLOAT)");
  if (!cl.parse(args)) return 0;
  if (!cl.has("--output")) throw UsageError("'deepref merge' needs -o OUT.exr");
  const std::string output = cl.get("--output");

  std::vector<deep::DeepImage> images;
  images.reserve(cl.positionals().size());
  for (const std::string& path : cl.positionals()) {
    images.push_back(deep::exr::readDeep(path));
    std::cerr << "merge: read " << path << " (" << images.back().totalSamples() << " samples)\n";
  }
  std::vector<const deep::DeepImage*> inputs;
  for (const deep::DeepImage& image : images) inputs.push_back(&image);
  deep::MergeOptions options;
  options.tidy = cl.has("--tidy");
  deep::MergeStats stats;
  const deep::DeepImage merged = deep::mergeImages(inputs, options, cl.positionals(), &stats);

  deep::exr::WriteOptions writeOptions;
  writeOptions.halfColor = cl.has("--half");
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

}  // namespace deepref::cli
