// `deepref testcase`: writes the contract's synthetic cases
// (docs/deep-format.md section 6) as small deep files, one by name or all of
// them with an expected.json of the contract's flattened RGBA per pixel: the
// inputs of the regression harness and of anyone checking another reader.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/testcases.h"
#include "tools/deepref/cli.h"

namespace deepref::cli {

namespace {

using nlohmann::ordered_json;

constexpr const char* kExpectedFile = "expected.json";

void writeCase(const deep::TestCase& c, const std::string& path) {
  deep::exr::WriteOptions options;
  options.writeMaskAndFlags = !c.plainOpenExr;
  options.attributes["deepref/version"] = DEEPREF_VERSION;
  options.attributes["deepref/testcase"] = c.name;
  deep::exr::writeDeep(path, c.image, options);
}

std::string fileName(const std::string& name) { return name + ".deep.exr"; }

ordered_json expectedJson(const deep::TestCase& c) {
  ordered_json pixels = ordered_json::array();
  for (const auto& e : c.expected) pixels.push_back({e[0], e[1], e[2], e[3], e[4]});
  return {{"name", c.name},
          {"file", fileName(c.name)},
          {"description", c.description},
          {"width", c.image.width()},
          {"height", c.image.height()},
          {"plainOpenExr", c.plainOpenExr},
          {"expected", pixels}};
}

void writeAll(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw Error(dir + ": cannot create the folder" + (ec ? ": " + ec.message() : ""));
  ordered_json all;
  all["source"] = "docs/deep-format.md section 6 (pattern: testdata/opendcx/README.md), typed in, not computed";
  all["layout"] = "expected: one [R, G, B, A, Z] per pixel, row-major over the data window (origin 0,0)";
  all["tolerance"] = 1e-6;
  all["cases"] = ordered_json::array();
  for (const std::string& name : deep::testCaseNames()) {
    const deep::TestCase c = deep::makeTestCase(name);
    writeCase(c, (fs::path(dir) / fileName(name)).string());
    all["cases"].push_back(expectedJson(c));
  }
  const std::string jsonPath = (fs::path(dir) / kExpectedFile).string();
  AtomicOutputFile out(jsonPath);
  {
    std::ofstream file(out.tempPath());
    file << all.dump(2) << "\n";
    file.close();
    if (!file) throw Error(jsonPath + ": cannot write");
  }
  out.commit();
  std::cout << "wrote " << deep::testCaseNames().size() << " cases and " << kExpectedFile << " to " << dir << "\n";
}

struct TestcaseArgs {
  std::string name, output, all;
  bool list = false;
  CLI::Option* allGiven = nullptr;
};

int run(const TestcaseArgs& args) {
  if (args.list) {
    for (const std::string& name : deep::testCaseNames()) {
      std::string padded = name;
      padded.resize(16, ' ');
      std::cout << padded << deep::makeTestCase(name).description << "\n";
    }
    return 0;
  }
  if (args.allGiven->count() > 0) {
    writeAll(args.all);
    return 0;
  }
  bool known = false;
  for (const std::string& n : deep::testCaseNames()) known = known || n == args.name;
  if (!known) throw UsageError("unknown test case '" + args.name + "' (deepref testcase --list shows them)");
  writeCase(deep::makeTestCase(args.name), args.output);
  std::cout << "wrote " << args.output << "\n";
  return 0;
}

}  // namespace

Runner declareTestcase(CLI::App& app) {
  auto args = std::make_shared<TestcaseArgs>();
  describe(app, "NAME -o OUT.exr | --list | --all DIR",
           "Writes a synthetic case of docs/deep-format.md section 6 as a small deep file\n"
           "(4x4, every pixel alike; pattern is 8x1). --all writes every case as DIR/NAME.deep.exr\n"
           "plus DIR/expected.json with the contract's flattened R, G, B, A, Z per pixel.");
  CLI::Option* name = app.add_option("NAME", args->name, "case name (see --list)");
  CLI::Option* output = app.add_option("-o,--output", args->output, "where to write the case")->type_name("OUT.exr");
  CLI::Option* list = app.add_flag("--list", args->list, "list the cases with their samples");
  CLI::Option* all = app.add_option("--all", args->all, "write every case and expected.json into DIR (created if missing)")
                         ->type_name("DIR");
  args->allGiven = all;
  exactlyOneOf(app, {name, list, all});
  name->needs(output);
  all->excludes(output);
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
