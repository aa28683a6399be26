// `deepref stitch`: the parts of one image rendered apart (render --tile or
// --crop) into the file the whole render writes, byte for byte (deep/exr/stitch.h).
#include <sys/resource.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "deep/exr/stitch.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

struct StitchArgs {
  std::vector<std::string> parts;
  std::string output;
};

/// Every part is held open to the end (stitch.h): the soft open-file limit raised, as far as
/// the hard limit allows, to what the parts need (commonly 1024 soft against 524288 hard).
void raiseOpenFileLimit(size_t parts) {
  struct rlimit limit {};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return;
  const rlim_t need = static_cast<rlim_t>(parts + deep::exr::kStitchSpareFiles);
  if (need <= limit.rlim_cur) return;
  limit.rlim_cur = limit.rlim_max == RLIM_INFINITY ? need : std::min(need, limit.rlim_max);
  setrlimit(RLIMIT_NOFILE, &limit);  // if refused, stitchParts names the limit
}

int run(const StitchArgs& args) {
  raiseOpenFileLimit(args.parts.size());
  const deep::exr::StitchSummary s = deep::exr::stitchParts(args.parts, args.output);
  std::cout << "stitched " << s.parts << " " << (s.deep ? "deep" : "flat") << " part(s) into " << args.output << " ("
            << s.displayWindow.width() << "x" << s.displayWindow.height();
  if (s.deep) std::cout << ", " << s.samples << " samples";
  std::cout << ")\n";
  return 0;
}

}  // namespace

Runner declareStitch(CLI::App& app) {
  auto args = std::make_shared<StitchArgs>();
  describe(app, "PART.exr [PART.exr ...] -o OUT.exr",
           "Assembles the parts of one image, rendered apart with `deepref render --tile I/N` or\n"
           "--crop X0,Y0,X1,Y1, into one file byte-identical to the whole render: deep parts into a\n"
           "deep file, beauty parts into a beauty file. The parts must tile the image exactly (no\n"
           "overlap, no gap) and agree on everything but their data windows: the same display window,\n"
           "channels, compression and header, the render fingerprint (scene and settings) among it.\n"
           "Any other part is refused with one line naming it, and no output is written. The output\n"
           "is streamed in bands of rows: memory grows with the image width, not its size. Every part\n"
           "is held open until the end: the soft open-file limit is raised to what they need, up to\n"
           "the hard limit (ulimit -Hn), and more parts than that are refused before any is read.");
  app.add_option("PART.exr", args->parts, "the parts, in any order (all deep or all flat)")->required();
  addOutput(app, args->output, "OUT.exr", "stitched output file");
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
