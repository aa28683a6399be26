// `deepref check`: is this deep file sound? Reads it and runs deep::validate()
// (finite values, alpha in [0,1], sane depths, known flags, the claimed sort
// order). Exit 0 with "ok: N samples", or exit 1 with the problems, one a line.
#include <iostream>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/validate.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runCheck(const std::vector<std::string>& args) {
  CommandLine cl("check", "IN.exr [--max N] [--part NAME]",
                 "Validates a deep file. Prints \"ok: N samples\" and exits 0 when it is sound; otherwise\n"
                 "prints up to --max problems (one per line, with pixel and sample) and exits 1.");
  cl.positional("IN.exr", "deep OpenEXR file")
      .option("--max", "N", "most problems to print", "", "20")
      .option("--part", "NAME", "part of a multi-part file, by name or index");
  if (!cl.parse(args)) return 0;
  const size_t maxIssues = static_cast<size_t>(cl.getInt("--max", 20, 1, 1000000));
  const std::string path = cl.positionals()[0];
  deep::exr::ReadOptions read;
  read.part = cl.get("--part");
  const deep::DeepImage image = deep::exr::readDeep(path, read);
  const deep::ValidationReport report = deep::validate(image, maxIssues);
  if (report.ok()) {
    std::cout << "ok: " << image.totalSamples() << " samples\n";
    return 0;
  }
  for (const deep::ValidationIssue& issue : report.issues) {
    std::cout << path << ": pixel (" << issue.x << "," << issue.y << ")";
    if (issue.sample >= 0) std::cout << " sample " << issue.sample;
    std::cout << ": " << issue.message << "\n";
  }
  std::cout << "failed: " << report.issueCount << (report.issueCount == 1 ? " problem" : " problems") << " in "
            << image.totalSamples() << " samples";
  if (report.issueCount > report.issues.size()) std::cout << " (first " << report.issues.size() << " shown)";
  std::cout << "\n";
  return 1;
}

}  // namespace deepref::cli
