// `deepref check`: is this deep file sound? Reads it and runs deep::validate()
// (finite values, alpha in [0,1], sane depths, known flags, the claimed sort
// order). Exit 0 with "ok: N samples", or exit 1 with the problems, one a line.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/validate.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

struct CheckArgs {
  std::string path;
  size_t maxIssues = 20;
  std::string part;
};

int check(const CheckArgs& args) {
  const std::string& path = args.path;
  deep::exr::ReadOptions read;
  read.part = args.part;
  const size_t maxIssues = args.maxIssues;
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

}  // namespace

Runner declareCheck(CLI::App& app) {
  auto args = std::make_shared<CheckArgs>();
  describe(app, "IN.exr [--max N] [--part NAME]",
           "Validates a deep file. Prints \"ok: N samples\" and exits 0 when it is sound; otherwise\n"
           "prints up to --max problems (one per line, with pixel and sample) and exits 1.");
  app.add_option("IN.exr", args->path, "deep OpenEXR file")->required();
  app.add_option("--max", args->maxIssues, "most problems to print")
      ->type_name("N")
      ->default_str("20")
      ->check(wholeNumber(1, 1000000));
  app.add_option("--part", args->part, "part of a multi-part file, by name or index")->type_name("NAME");
  return [args] { return check(*args); };
}

}  // namespace deepref::cli
