// `deepref regress`: runs an external flattener on every case of a suite and
// reports, per case, how far its result is from our exact flattening: a table
// on stdout, a Markdown report and a PNG contact sheet. Exits with the most
// severe CompareStatus (compare_status.h) of its cases.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "deep/compare.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "deep/testcases.h"
#include "tools/deepref/cli.h"
#include "tools/deepref/compare_status.h"
#include "tools/deepref/regress_report.h"

namespace deepref::cli {

namespace {

namespace fs = std::filesystem;

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string substitute(std::string command, const std::string& in, const std::string& out) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"{in}", in}, {"{out}", out}}) {
    for (size_t at = command.find(key); at != std::string::npos; at = command.find(key, at + value.size()))
      command.replace(at, key.size(), shellQuote(value));
  }
  return command;
}

struct SuiteCase {
  std::string name, description, testcase, file, render;
  std::vector<std::string> renderArgs;  // extra `deepref render` arguments
  bool optional = false;
};

std::vector<SuiteCase> readSuite(const std::string& dir) {
  const std::string path = (fs::path(dir) / "suite.json").string();
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the suite definition");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("cases") || !j["cases"].is_array())
    throw Error(path + ": expected an object with a \"cases\" array");
  std::vector<SuiteCase> cases;
  for (size_t i = 0; i < j["cases"].size(); ++i) {
    const nlohmann::json& c = j["cases"][i];
    const std::string where = path + ": cases[" + std::to_string(i) + "]";
    if (!c.is_object()) throw Error(where + ": expected an object");
    SuiteCase s;
    if (c.contains("testcase") && c["testcase"].is_string()) {
      s.testcase = c["testcase"];
      s.name = s.testcase;
    } else if (c.contains("file") && c["file"].is_string()) {
      s.file = (fs::path(dir) / c["file"].get<std::string>()).lexically_normal().string();
      s.name = fs::path(s.file).stem().stem().string();
    } else if (c.contains("render") && c["render"].is_string()) {
      s.render = (fs::path(dir) / c["render"].get<std::string>()).lexically_normal().string();
      s.name = fs::path(s.render).stem().string();
      if (c.contains("args")) {
        if (!c["args"].is_array()) throw Error(where + ": \"args\" must be an array of strings");
        for (const nlohmann::json& a : c["args"]) {
          if (!a.is_string()) throw Error(where + ": \"args\" must be an array of strings");
          s.renderArgs.push_back(a.get<std::string>());
        }
      }
    } else {
      throw Error(where + ": needs \"testcase\": NAME, \"file\": PATH or \"render\": SCENE");
    }
    if (c.contains("name")) {
      if (!c["name"].is_string()) throw Error(where + ": \"name\" must be a string");
      s.name = c["name"];
    }
    if (c.contains("optional")) s.optional = c["optional"].is_boolean() && c["optional"].get<bool>();
    cases.push_back(s);
  }
  return cases;
}

std::string windowText(const deep::Box2i& b) {
  return std::to_string(b.width()) + "x" + std::to_string(b.height()) + " at (" + std::to_string(b.minX) + "," +
         std::to_string(b.minY) + ")";
}

struct RegressArgs {
  std::string suite, compositor, report = "regress-report";
  double threshold = 1e-5;
};

int run(const RegressArgs& args) {
  const std::string &compositor = args.compositor, &suiteDir = args.suite, &reportDir = args.report;
  const double threshold = args.threshold;
  const std::vector<SuiteCase> suite = readSuite(suiteDir);
  const fs::path work = fs::path(reportDir) / "cases";
  std::error_code ec;
  fs::create_directories(work, ec);
  if (ec) throw Error(work.string() + ": cannot create the report folder: " + ec.message());

  std::vector<RegressCase> results;
  for (size_t i = 0; i < suite.size(); ++i) {
    const SuiteCase& s = suite[i];
    RegressCase r;
    r.name = s.name;
    deep::DeepImage image;
    if (!s.testcase.empty()) {
      deep::TestCase tc = deep::makeTestCase(s.testcase);
      r.description = tc.description;
      r.input = (work / (s.name + ".deep.exr")).string();
      deep::exr::WriteOptions options;
      options.writeMaskAndFlags = !tc.plainOpenExr;
      deep::exr::writeDeep(r.input, tc.image, options);
      image = std::move(tc.image);
    } else if (!s.render.empty()) {
      if (!fs::exists(s.render)) throw Error(suiteDir + "/suite.json: case " + s.name + ": " + s.render + " not found");
      r.input = (work / (s.name + ".deep.exr")).string();
      r.description = "rendered from " + fs::path(s.render).filename().string();
      const std::string stem = (work / s.name).string();
      std::string command = shellQuote(fs::read_symlink("/proc/self/exe").string()) + " render " +
                            shellQuote(s.render) + " -o " + shellQuote(r.input) + " --beauty " +
                            shellQuote(stem + ".beauty.exr") + " --preview " + shellQuote(stem + ".png") +
                            " --report " + shellQuote(stem + ".report.json");
      for (const std::string& a : s.renderArgs) command += " " + shellQuote(a);
      std::cerr << "regress: rendering " << s.render << "\n";
      if (std::system((command + " >/dev/null 2>&1").c_str()) != 0)
        throw Error(suiteDir + "/suite.json: case " + s.name + ": rendering failed: " + command);
      image = deep::exr::readDeep(r.input);
    } else {
      if (!fs::exists(s.file)) {
        if (s.optional) {
          std::cerr << "regress: skipping " << s.name << ": " << s.file << " not found (optional)\n";
          continue;
        }
        throw Error(suiteDir + "/suite.json: case " + s.name + ": " + s.file + " not found");
      }
      r.input = s.file;
      r.description = "deep file " + fs::path(s.file).filename().string();
      image = deep::exr::readDeep(s.file);
    }
    std::cerr << "regress: [" << i + 1 << "/" << suite.size() << "] " << s.name << "\n";
    r.ours = deep::flattenImage(image);
    const std::string out = (work / (s.name + ".theirs.exr")).string();
    fs::remove(out, ec);
    const std::string command = substitute(compositor, r.input, out);
    const int status = std::system((command + " >/dev/null 2>&1").c_str());
    if (status != 0) {
      r.error = "command exited with status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : status) +
                ": " + command;
      r.status = kCompareUnreadable;
    } else if (!fs::exists(out)) {
      r.error = "the command wrote no " + out + ": " + command;
      r.status = kCompareStructural;
    } else {
      try {
        r.theirs = deep::exr::readFlat(out);
      } catch (const Error& e) {
        r.error = e.what();
        r.status = kCompareUnreadable;
      }
    }
    if (r.error.empty() && !(r.theirs.dataWindow == r.ours.dataWindow)) {
      r.error = "their output is " + windowText(r.theirs.dataWindow) + ", ours " + windowText(r.ours.dataWindow);
      r.status = kCompareStructural;
    }
    if (r.error.empty()) {
      r.summary = deep::compareFlat(r.ours, r.theirs, {threshold, threshold}, {"R", "G", "B", "A"});
      r.agrees = r.summary.maxAbs <= threshold && r.summary.onlyInA.empty();
      r.status = r.agrees ? kCompareSame : kCompareFailure;
      if (!r.summary.onlyInA.empty()) {
        r.error = "their output lacks channel " + r.summary.onlyInA.front();
        r.status = kCompareStructural;
      }
      for (int c = 0; c < 4; ++c) {
        const int a = r.ours.channelIndex(std::string(1, "RGBA"[c])), b = r.theirs.channelIndex(std::string(1, "RGBA"[c]));
        const int x = r.summary.worstX, y = r.summary.worstY;
        r.oursAtWorst[c] = a >= 0 && r.ours.dataWindow.contains(x, y) ? r.ours.at(x, y, static_cast<size_t>(a)) : 0.0f;
        r.theirsAtWorst[c] =
            b >= 0 && r.theirs.dataWindow.contains(x, y) ? r.theirs.at(x, y, static_cast<size_t>(b)) : 0.0f;
      }
    }
    results.push_back(std::move(r));
  }
  const std::string sheet = "contact_sheet.png";
  writeContactSheet((fs::path(reportDir) / sheet).string(), results);
  writeRegressMarkdown((fs::path(reportDir) / "report.md").string(), compositor, suiteDir, results, threshold, sheet);
  std::cout << regressTable(results, threshold) << "report: " << (fs::path(reportDir) / "report.md").string()
            << ", contact sheet: " << (fs::path(reportDir) / sheet).string() << "\n";
  int worst = kCompareSame;
  for (const RegressCase& r : results) worst = std::max(worst, r.status);
  return worst;
}

}  // namespace

Runner declareRegress(CLI::App& app) {
  auto args = std::make_shared<RegressArgs>();
  describe(app, "--compositor 'CMD {in} {out}' SUITE_DIR [--report DIR] [--threshold T]",
           "For each case of SUITE_DIR/suite.json (contract cases made on the fly like `deepref\n"
           "testcase`, scenes rendered with `deepref render`, and deep files), runs the external\n"
           "command with {in}\n"
           "replaced by the deep file and {out} by a flat EXR to write, reads that output, and\n"
           "compares its R, G, B, A with deepref's exact flattening. Prints a table (case, max and\n"
           "mean absolute difference, worst pixel, verdict) and writes DIR/report.md and\n"
           "DIR/contact_sheet.png (ours | theirs | difference per case).\n"
           "Exit status, the most severe of any case: 0 every case agrees within --threshold,\n"
           "2 failure (a case differs by more), 3 structural difference (a case's output is missing,\n"
           "has another data window or lacks a channel), 4 an input cannot be read (the suite, a\n"
           "case, a compositor output) or the compositor exits non-zero, 5 usage error. (1, idiff's\n"
           "warning, is not used: regress has one threshold.)\n"
           "Example: deepref regress --compositor 'oiiotool {in} --flatten -o {out}' suites/contract");
  app.add_option("SUITE_DIR", args->suite, "folder holding suite.json")->required();
  app.add_option("--compositor", args->compositor, "shell command with {in} and {out}")
      ->type_name("CMD")
      ->required()
      ->check(CLI::Validator(
          [](std::string& command) -> std::string {
            return command.find("{in}") == std::string::npos || command.find("{out}") == std::string::npos
                       ? "must contain both {in} and {out}"
                       : "";
          },
          "", "placeholders")
                 .application_index(0));
  app.add_option("--report", args->report, "where the report, contact sheet and intermediate files go")
      ->type_name("DIR")
      ->default_str("regress-report");
  app.add_option("--threshold", args->threshold, "largest absolute difference that still agrees")
      ->type_name("T")
      ->default_str("1e-5")
      ->check(finiteNumber(0.0, 1e30));
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
