// `deepref diff`: compares two deep files, or their flattened results
// (deep/compare.h), prints an idiff-style summary, writes a difference PNG,
// and exits with a CompareStatus (compare_status.h): 0 same, 1 warn, 2 fail
// as idiff, 3 a structural difference, 4 an unreadable input, 5 a usage error.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "deep/compare.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/cli.h"
#include "tools/deepref/compare_status.h"

namespace deepref::cli {

namespace {

// Heat-ramp picture of the difference image: black = equal, the ramp's white =
// the largest difference; pixels with a structural difference are pure red.
void writeDifferencePng(const std::string& path, const deep::CompareSummary& s) {
  const deep::FlatImage& d = s.difference;
  std::vector<uint8_t> rgb;
  rgb.reserve(static_cast<size_t>(d.width()) * d.height() * 3);
  for (int y = d.dataWindow.minY; y <= d.dataWindow.maxY; ++y)
    for (int x = d.dataWindow.minX; x <= d.dataWindow.maxX; ++x) {
      std::array<uint8_t, 3> c{255, 0, 0};
      if (d.at(x, y, 1) == 0.0f) c = heatColor(s.maxAbs > 0.0 ? static_cast<float>(d.at(x, y, 0) / s.maxAbs) : 0.0f);
      rgb.insert(rgb.end(), c.begin(), c.end());
    }
  writePngRgba8(path, d.width(), d.height(), rgb);
}

void printList(const char* label, const std::vector<std::string>& names) {
  if (names.empty()) return;
  std::cout << "  " << label << ":";
  for (const std::string& n : names) std::cout << " " << n;
  std::cout << "\n";
}

deep::FlattenMode flattenMode(const std::string& name) {
  if (name == "exact") return deep::FlattenMode::kExact;
  if (name == "legacy") return deep::FlattenMode::kLegacy;
  return deep::FlattenMode::kOpenDcx;  // the option's check admits only these three
}

/// --explain: the pixels whose flattened R, G, B, A differ by more than `warn`, counted by the
/// rule of docs/deep-format.md section 7 (deep::openDcxDeparture of A's samples) that applies.
void printExplanation(const deep::DeepImage& a, const deep::FlatImage& fa, const deep::FlatImage& fb, double warn) {
  std::map<std::string, long> counts;
  const char* names[] = {"R", "G", "B", "A"};
  const deep::Box2i& w = fa.dataWindow;
  for (int y = w.minY; y <= w.maxY; ++y)
    for (int x = w.minX; x <= w.maxX; ++x) {
      if (!fb.dataWindow.contains(x, y)) continue;
      double d = 0.0;
      for (const char* n : names)
        d = std::max(d, std::fabs(static_cast<double>(fa.at(x, y, fa.channelIndex(n))) - fb.at(x, y, fb.channelIndex(n))));
      if (!(d > warn)) continue;
      const deep::ConstPixelRef px = a.pixel(x, y);
      ++counts[deep::openDcxDepartureName(deep::openDcxDeparture(px.samples, px.count))];
    }
  std::cout << "  pixels over warn by OpenDCX rule (A's samples, docs/deep-format.md section 7):";
  if (counts.empty()) std::cout << " none";
  for (const auto& [name, n] : counts) std::cout << " " << name << " " << n << ";";
  std::cout << "\n";
}

struct DiffArgs {
  std::string a, b, png, modeA = "exact", modeB = "exact";
  bool flat = false, explain = false;
  deep::CompareThresholds thresholds;  ///< the options bind to its fields
};

int run(const DiffArgs& args) {
  const std::string &pathA = args.a, &pathB = args.b;
  const deep::CompareThresholds& t = args.thresholds;
  const deep::DeepImage a = deep::exr::readDeep(pathA);
  const deep::DeepImage b = deep::exr::readDeep(pathB);
  const bool flat = args.flat;
  deep::CompareSummary s;
  deep::FlatImage fa, fb;
  try {
    if (flat) {
      fa = deep::flattenImage(a, flattenMode(args.modeA));
      fb = deep::flattenImage(b, flattenMode(args.modeB));
      s = deep::compareFlat(fa, fb, t, {"R", "G", "B", "A"});
    } else {
      s = deep::compareDeep(a, b, t);
    }
  } catch (const Error& e) {  // the library calls the files "A" and "B"
    throw Error("diff " + pathA + " " + pathB + ": " + e.what());
  }
  const deep::Verdict v = s.verdict(t);
  std::cout << std::setprecision(6) << (flat ? "flattened " : "deep ") << pathA;
  if (flat && args.modeA != "exact") std::cout << " (" << args.modeA << ")";
  std::cout << " vs " << pathB;
  if (flat && args.modeB != "exact") std::cout << " (" << args.modeB << ")";
  std::cout << ":\n"
            << "  pixels: " << s.pixels << ", differing: " << s.differingPixels << ", over warn (" << t.warn
            << "): " << s.pixelsOverWarn << ", over fail (" << t.fail << "): " << s.pixelsOverFail << "\n"
            << "  max abs diff: " << s.maxAbs;
  if (s.maxAbs > 0.0) std::cout << " at (" << s.worstX << ", " << s.worstY << ") channel " << s.worstChannel;
  std::cout << "\n  mean abs diff: " << s.meanAbs << "\n";
  if (!flat)
    std::cout << "  sample-count mismatches: " << s.countMismatchPixels << " pixels; mask mismatches: "
              << s.maskMismatches << "; flag mismatches: " << s.flagMismatches << "; id mismatches: "
              << s.idMismatches << "\n";
  if (args.explain && !s.structural()) printExplanation(a, fa, fb, t.warn);
  printList("channels only in A", s.onlyInA);
  printList("channels only in B", s.onlyInB);
  if (!args.png.empty()) {
    writeDifferencePng(args.png, s);
    std::cout << "  difference picture: " << args.png << " (black = equal, white = " << s.maxAbs
              << ", red = structural)\n";
  }
  if (s.structural()) {
    std::cout << "FAILURE (structural difference)\n";
    return kCompareStructural;
  }
  std::cout << (v == deep::Verdict::kSame ? "SAME" : (v == deep::Verdict::kWarn ? "WARNING" : "FAILURE")) << "\n";
  return v == deep::Verdict::kSame ? kCompareSame : (v == deep::Verdict::kWarn ? kCompareWarning : kCompareFailure);
}

}  // namespace

Runner declareDiff(CLI::App& app) {
  auto args = std::make_shared<DiffArgs>();
  describe(app, "A.exr B.exr [--flat [--mode-a M] [--mode-b M] [--explain]] [--warn T] [--fail T] [--png OUT.png]",
           "Compares two deep files: sample counts, then every sample's R G B A Z ZBack and common\n"
           "AOVs after sorting each pixel, masks, flags and ids; or, with --flat, the R G B A of their\n"
           "flattened results (exact unless --mode-a / --mode-b say legacy or opendcx: `diff F F --flat\n"
           "--mode-b opendcx --explain` shows where OpenDCX 2.2.2 departs from the exact result and\n"
           "by which of its rules). Prints the largest and mean absolute difference, the worst\n"
           "pixel and how many pixels differ, and writes a difference picture with --png.\n"
           "Exit status: 0 same (every difference within --warn), 1 warning (some exceed --warn but\n"
           "none --fail), 2 failure (one exceeds --fail), as idiff; 3 structural difference (sample\n"
           "counts, masks, flags, ids or channel sets differ), 4 an input cannot be read (or the\n"
           "picture cannot be written), 5 usage error.");
  app.add_option("A.exr", args->a, "first deep file")->required();
  app.add_option("B.exr", args->b, "second deep file")->required();
  CLI::Option* flatFlag = app.add_flag("--flat", args->flat, "compare the flattened results instead of the samples");
  CLI::Option* modeA = app.add_option("--mode-a", args->modeA, "with --flat: how A is flattened (exact, legacy, opendcx)")
                           ->type_name("M")
                           ->default_str("exact")
                           ->check(CLI::IsMember({"exact", "legacy", "opendcx"}));
  CLI::Option* modeB = app.add_option("--mode-b", args->modeB, "with --flat: how B is flattened (exact, legacy, opendcx)")
                           ->type_name("M")
                           ->default_str("exact")
                           ->check(CLI::IsMember({"exact", "legacy", "opendcx"}));
  app.add_option("--warn", args->thresholds.warn, "warning threshold on absolute differences")
      ->type_name("T")
      ->default_str("1e-6")
      ->check(finiteNumber(0.0, 1e30));
  CLI::Option* fail = app.add_option("--fail", args->thresholds.fail, "failure threshold on absolute differences")
                          ->type_name("T")
                          ->default_str("1e-6")
                          ->check(finiteNumber(0.0, 1e30));
  app.add_option("--png", args->png, "write the difference picture (heat ramp; red = structural difference)")
      ->type_name("OUT.png");
  CLI::Option* explain = app.add_flag(
      "--explain", args->explain,
      "with --flat: count the differing pixels by the OpenDCX rule that explains them (docs/deep-format.md section 7)");
  addCheck(app, [flatFlag, explain] {
    if (flatFlag->count() == 0 && explain->count() > 0) throw UsageError("--explain needs --flat");
  });
  addCheck(app, [flatFlag, modeA, modeB] {
    if (flatFlag->count() == 0 && (modeA->count() > 0 || modeB->count() > 0))
      throw UsageError("--mode-a and --mode-b choose a flattener: they need --flat");
  });
  addCheck(app, [args, fail] {
    deep::CompareThresholds& t = args->thresholds;
    if (fail->count() == 0) t.fail = std::max(1e-6, t.warn);  // --fail defaults to --warn when that is larger
    if (t.warn > t.fail) throw UsageError("--warn must not exceed --fail");
  });
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
