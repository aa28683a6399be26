// `deepref diff`: compares two deep files, or their flattened results
// (deep/compare.h), prints an idiff-style summary, writes a difference PNG,
// and exits 0 (same), 1 (warn) or 2 (fail).
#include <algorithm>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include "deep/compare.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tools/common/png.h"
#include "tools/deepref/command_line.h"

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

}  // namespace

int runDiff(const std::vector<std::string>& args) {
  CommandLine cl("diff", "A.exr B.exr [--flat] [--warn T] [--fail T] [--png OUT.png]",
                 "Compares two deep files: sample counts, then every sample's R G B A Z ZBack and common\n"
                 "AOVs after sorting each pixel, masks, flags and ids; or, with --flat, the R G B A of their\n"
                 "exact flattened results. Prints the largest and mean absolute difference, the worst\n"
                 "pixel and how many pixels differ, and writes a difference picture with --png.\n"
                 "Exit status (as idiff): 0 when every difference is within --warn, 1 when some exceed\n"
                 "--warn but none --fail, 2 when one exceeds --fail or counts, masks, flags, ids or\n"
                 "channel sets differ. (2 is also the status of a usage error.)");
  cl.positional("A.exr", "first deep file")
      .positional("B.exr", "second deep file")
      .flag("--flat", "compare the flattened results instead of the samples")
      .option("--warn", "T", "warning threshold on absolute differences", "", "1e-6")
      .option("--fail", "T", "failure threshold on absolute differences", "", "1e-6")
      .option("--png", "OUT.png", "write the difference picture (heat ramp; red = structural difference)");
  if (!cl.parse(args)) return 0;
  deep::CompareThresholds t;
  t.warn = cl.getDouble("--warn", 1e-6, 0.0, 1e30);
  t.fail = cl.getDouble("--fail", std::max(1e-6, t.warn), 0.0, 1e30);
  if (t.warn > t.fail) throw UsageError("--warn must not exceed --fail");
  const std::string pathA = cl.positionals()[0], pathB = cl.positionals()[1];
  const deep::DeepImage a = deep::exr::readDeep(pathA);
  const deep::DeepImage b = deep::exr::readDeep(pathB);
  const bool flat = cl.has("--flat");
  deep::CompareSummary s;
  try {
    s = flat ? deep::compareFlat(deep::flattenImage(a), deep::flattenImage(b), t, {"R", "G", "B", "A"})
             : deep::compareDeep(a, b, t);
  } catch (const Error& e) {  // the library calls the files "A" and "B"
    throw Error("diff " + pathA + " " + pathB + ": " + e.what());
  }
  const deep::Verdict v = s.verdict(t);
  std::cout << std::setprecision(6) << (flat ? "flattened " : "deep ") << pathA << " vs " << pathB << ":\n"
            << "  pixels: " << s.pixels << ", differing: " << s.differingPixels << ", over warn (" << t.warn
            << "): " << s.pixelsOverWarn << ", over fail (" << t.fail << "): " << s.pixelsOverFail << "\n"
            << "  max abs diff: " << s.maxAbs;
  if (s.maxAbs > 0.0) std::cout << " at (" << s.worstX << ", " << s.worstY << ") channel " << s.worstChannel;
  std::cout << "\n  mean abs diff: " << s.meanAbs << "\n";
  if (!flat)
    std::cout << "  sample-count mismatches: " << s.countMismatchPixels << " pixels; mask mismatches: "
              << s.maskMismatches << "; flag mismatches: " << s.flagMismatches << "; id mismatches: "
              << s.idMismatches << "\n";
  printList("channels only in A", s.onlyInA);
  printList("channels only in B", s.onlyInB);
  if (cl.has("--png")) {
    writeDifferencePng(cl.get("--png"), s);
    std::cout << "  difference picture: " << cl.get("--png") << " (black = equal, white = " << s.maxAbs
              << ", red = structural)\n";
  }
  std::cout << (v == deep::Verdict::kSame ? "SAME" : (v == deep::Verdict::kWarn ? "WARNING" : "FAILURE")) << "\n";
  return static_cast<int>(v);
}

}  // namespace deepref::cli
