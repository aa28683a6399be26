// The table of `deepref` subcommands. Each command lives in cmd_<name>.cpp and
// declares its entry point here; add one line per command (cli.h says how).
#include <vector>

#include "tools/deepref/cli.h"
#include "tools/deepref/compare_status.h"

namespace deepref::cli {

// Commands declared on CLI11 (cmd_*.cpp).
Runner declareVersion(CLI::App& app);
Runner declareFlatten(CLI::App& app);
Runner declareInfo(CLI::App& app);
Runner declareInspect(CLI::App& app);
Runner declareCheck(CLI::App& app);
Runner declareTestcase(CLI::App& app);
Runner declareMerge(CLI::App& app);
Runner declareHoldout(CLI::App& app);
Runner declareSurfaceType(CLI::App& app);
Runner declareMatte(CLI::App& app);
Runner declarePremult(CLI::App& app);
Runner declareDiff(CLI::App& app);
Runner declareStats(CLI::App& app);
Runner declareMask(CLI::App& app);
Runner declareDefocus(CLI::App& app);
Runner declareRegress(CLI::App& app);
Runner declareLegacy(CLI::App& app);
Runner declareExplore(CLI::App& app);
Runner declareRender(CLI::App& app);
Runner declareProve(CLI::App& app);
Runner declareStitch(CLI::App& app);
Runner declareMakeVdb(CLI::App& app);

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"version", "print the deepref version", declareVersion},
      {"render", "ray trace a glTF scene (or settings JSON) to a deep EXR with subpixel masks + beauty, preview, report", declareRender},
      {"stitch", "assemble parts rendered with --tile/--crop into the whole render's file, byte for byte", declareStitch},
      {"flatten", "deep file to a flat RGBA+Z EXR or an sRGB PNG (exact, or --legacy)", declareFlatten},
      {"info", "header, channels and sample statistics of a deep file (--json)", declareInfo},
      {"inspect", "every sample of one pixel, masks drawn as 8x8 grids, flattened values", declareInspect},
      {"explore", "web page for looking inside deep files: pixels, samples, masks, depths, flattening", declareExplore},
      {"check", "validate a deep file: exit 0 \"ok\" or 1 with the problems", declareCheck},
      {"testcase", "write the contract's synthetic cases (--list, --all DIR with expected.json)", declareTestcase},
      {"merge", "merge deep files (union of windows and channels, sorted, optional --tidy)", declareMerge},
      {"holdout", "hold a deep file out by another (matte samples, or --destructive cut)", declareHoldout},
      {"surface-type", "mark samples hard-surface or volumetric (optionally by id)", declareSurfaceType},
      {"matte", "set or clear the matte flag of samples (optionally by id)", declareMatte},
      {"premult", "fold mask coverage into colour and alpha (--by-coverage) or back (--inverse)", declarePremult},
      {"diff", "compare two deep files or their flattened results (exit 0 same, 1 warn, 2 fail, 3 structure, 4 unreadable)",
       declareDiff, kCompareUsage, kCompareUnreadable},
      {"stats", "samples-per-pixel statistics and a heatmap PNG with a legend", declareStats},
      {"mask", "picture of one pixel's samples as 8x8 mask tiles, flattened per subpixel", declareMask},
      {"defocus", "depth-correct deep camera defocus: per-sample circle of confusion, to .exr or .png", declareDefocus},
      {"regress", "run an external flattener on a suite and report its differences from ours",
       declareRegress, kCompareUsage, kCompareUnreadable},
      {"legacy", "plain OpenEXR 2.0 form: coverage folded into alpha, masks and flags dropped", declareLegacy},
      {"makevdb", "write a test OpenVDB grid (box, sphere, cloud, sheet) for volumes in the settings", declareMakeVdb},
      {"prove", "render the proof scenes; report.md with integrity, compositing and collapsing tables", declareProve},
  };
  return table;
}

}  // namespace deepref::cli
