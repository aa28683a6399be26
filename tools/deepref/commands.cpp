// The table of `deepref` subcommands. Each command lives in cmd_<name>.cpp and
// declares its entry point here; add one line per command (cli.h says how).
#include <vector>

#include "tools/deepref/cli.h"

namespace deepref::cli {

// Commands declared on CLI11 (cmd_*.cpp).
Runner declareVersion(CLI::App& app);
Runner declareCheck(CLI::App& app);
Runner declareExplore(CLI::App& app);
Runner declareRender(CLI::App& app);
Runner declareProve(CLI::App& app);

// Commands still parsing their own words with command_line.h.
int runFlatten(const std::vector<std::string>& args);
int runInfo(const std::vector<std::string>& args);
int runInspect(const std::vector<std::string>& args);
int runTestcase(const std::vector<std::string>& args);
int runMerge(const std::vector<std::string>& args);
int runHoldout(const std::vector<std::string>& args);
int runSurfaceType(const std::vector<std::string>& args);
int runMatte(const std::vector<std::string>& args);
int runPremult(const std::vector<std::string>& args);
int runDiff(const std::vector<std::string>& args);
int runStats(const std::vector<std::string>& args);
int runMask(const std::vector<std::string>& args);
int runDefocus(const std::vector<std::string>& args);
int runRegress(const std::vector<std::string>& args);
int runLegacy(const std::vector<std::string>& args);

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"version", "print the deepref version", declareVersion},
      {"render", "ray trace a glTF scene (or settings JSON) to a deep EXR with subpixel masks + beauty, preview, report", declareRender},
      {"flatten", "deep file to a flat RGBA+Z EXR or an sRGB PNG (exact, or --legacy)", nullptr, 2, runFlatten},
      {"info", "header, channels and sample statistics of a deep file (--json)", nullptr, 2, runInfo},
      {"inspect", "every sample of one pixel, masks drawn as 8x8 grids, flattened values", nullptr, 2, runInspect},
      {"explore", "web page for looking inside deep files: pixels, samples, masks, depths, flattening", declareExplore},
      {"check", "validate a deep file: exit 0 \"ok\" or 1 with the problems", declareCheck},
      {"testcase", "write the contract's synthetic cases (--list, --all DIR with expected.json)", nullptr, 2, runTestcase},
      {"merge", "merge deep files (union of windows and channels, sorted, optional --tidy)", nullptr, 2, runMerge},
      {"holdout", "hold a deep file out by another (matte samples, or --destructive cut)", nullptr, 2, runHoldout},
      {"surface-type", "mark samples hard-surface or volumetric (optionally by id)", nullptr, 2, runSurfaceType},
      {"matte", "set or clear the matte flag of samples (optionally by id)", nullptr, 2, runMatte},
      {"premult", "fold mask coverage into colour and alpha (--by-coverage) or back (--inverse)", nullptr, 2, runPremult},
      {"diff", "compare two deep files or their flattened results (exit 0 same, 1 warn, 2 fail)", nullptr, 2, runDiff},
      {"stats", "samples-per-pixel statistics and a heatmap PNG with a legend", nullptr, 2, runStats},
      {"mask", "picture of one pixel's samples as 8x8 mask tiles, flattened per subpixel", nullptr, 2, runMask},
      {"defocus", "depth-correct deep camera defocus: per-sample circle of confusion, to .exr or .png", nullptr, 2, runDefocus},
      {"regress", "run an external flattener on a suite and report its differences from ours", nullptr, 2, runRegress},
      {"legacy", "plain OpenEXR 2.0 form: coverage folded into alpha, masks and flags dropped", nullptr, 2, runLegacy},
      {"prove", "render the proof scenes; report.md with integrity, compositing and collapsing tables", declareProve},
  };
  return table;
}

}  // namespace deepref::cli
