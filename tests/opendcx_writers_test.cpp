// Every kind of file deepref writes, flattened by OpenDCX 2.2.2 itself (dcxflat, an independent
// oracle): within 1e-5 of `deepref flatten --opendcx` on every pixel, and within 1e-5 of the
// exact `deepref flatten` except in pixels where deep::openDcxDeparture names one of the rules
// by which OpenDCX departs from the contract (docs/deep-format.md section 7). The pixels are
// counted by reason and printed; the reasons a writer can avoid (matte colour, coincident
// non-additive samples, the additive rule: the writers' weights) must not occur, and
// `dcxflat chans` must show no channel of any file
// aliased onto another (OpenDCX matches names by their last part). Skipped, with a message,
// without dcxflat.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tests/test_support.h"

namespace {

namespace dd = deepref::deep;
using deepref::testing::runCommand;
using deepref::testing::runDeepref;
using deepref::testing::scratchDir;

std::string dcxflat() { return std::string(DEEPREF_SOURCE_DIR) + "/../shared/tools/opendcx/dcxflat"; }
std::string scene(const std::string& name) { return std::string(DEEPREF_SOURCE_DIR) + "/scenes/" + name + ".json"; }

struct Tally {
  std::map<std::string, long> byReason;  // pixels where exact and OpenDCX differ, by reason
  long pixels = 0;
};

/// Checks one written file and adds its differing pixels to `tally`.
void checkFile(const std::string& path, const std::string& label, Tally& tally) {
  SCOPED_TRACE(label);
  const std::string dcx = path + ".dcx.exr", mine = path + ".mine.exr";
  ASSERT_EQ(runCommand("'" + dcxflat() + "' flat '" + path + "' '" + dcx + "'").exitCode, 0);
  ASSERT_EQ(runDeepref("flatten '" + path + "' --opendcx -o '" + mine + "'").exitCode, 0);
  const auto chans = runCommand("'" + dcxflat() + "' chans '" + path + "'");
  EXPECT_EQ(chans.exitCode, 0);
  EXPECT_EQ(chans.output.find("COLLISION"), std::string::npos) << label << ": OpenDCX aliases a channel:\n"
                                                               << chans.output;
  const dd::DeepImage deep = dd::exr::readDeep(path);
  const dd::FlatImage theirs = dd::exr::readFlat(dcx), predicted = dd::exr::readFlat(mine);
  const dd::FlatImage exact = dd::flattenImage(deep);
  ASSERT_EQ(theirs.dataWindow, deep.dataWindow());
  const char* names[] = {"R", "G", "B", "A"};
  const dd::Box2i& w = deep.dataWindow();
  long worstPredicted = 0;
  for (int y = w.minY; y <= w.maxY; ++y)
    for (int x = w.minX; x <= w.maxX; ++x) {
      double dPredicted = 0.0, dExact = 0.0;
      for (const char* n : names) {
        const double t = theirs.at(x, y, theirs.channelIndex(n));
        dPredicted = std::max(dPredicted, std::fabs(t - predicted.at(x, y, predicted.channelIndex(n))));
        dExact = std::max(dExact, std::fabs(t - exact.at(x, y, exact.channelIndex(n))));
      }
      if (dPredicted > 1e-5) ++worstPredicted;
      ++tally.pixels;
      if (dExact <= 1e-5) continue;
      const dd::ConstPixelRef px = deep.pixel(x, y);
      const dd::OpenDcxDeparture why = dd::openDcxDeparture(px.samples, px.count);
      ++tally.byReason[dd::openDcxDepartureName(why)];
      EXPECT_NE(why, dd::OpenDcxDeparture::kNone)
          << label << " pixel (" << x << ", " << y << ") differs by " << dExact << " with no OpenDCX rule to explain it";
    }
  EXPECT_EQ(worstPredicted, 0) << label << ": pixels where flatten --opendcx misses dcxflat by more than 1e-5";
}

TEST(OpenDcxWriters, EveryWrittenFileFlattensInOpenDcxAsPredicted) {
  if (runCommand("test -x '" + dcxflat() + "'").exitCode != 0)
    GTEST_SKIP() << "no OpenDCX oracle (dcxflat) at " << dcxflat();
  const std::string dir = scratchDir("opendcx_writers");
  std::vector<std::pair<std::string, std::string>> files;  // label, path
  // Every shipped scene: each settings file in scenes/.
  std::vector<std::string> shipped;
  for (const auto& e : std::filesystem::directory_iterator(std::string(DEEPREF_SOURCE_DIR) + "/scenes"))
    if (e.path().extension() == ".json") shipped.push_back(e.path().stem().string());
  std::sort(shipped.begin(), shipped.end());
  ASSERT_GE(shipped.size(), 10u);
  for (const std::string& s : shipped)
    for (int spp : {1, 4}) {
      const std::string out = dir + "/" + s + "." + std::to_string(spp) + ".exr";
      ASSERT_EQ(runDeepref("render '" + scene(s) + "' -o '" + out + "' --resolution 24x18 --spp-per-cell " +
                           std::to_string(spp) + " --threads 2 --quiet")
                    .exitCode, 0) << s;
      files.push_back({std::string("render ") + s + " spp " + std::to_string(spp), out});
    }
  const std::string a = dir + "/overlap_a.1.exr", b = dir + "/overlap_b.1.exr", v = dir + "/volume_object.1.exr";
  // The holdout: a different scene (overlap_b shares overlap_a's red plane, so holding one out
  // by the other makes coincident image and matte samples, which the contract merges and
  // OpenDCX composites in stored order: a property of those inputs, not of the writer).
  const std::string h = dir + "/transparent_sphere.1.exr";
  struct Op { const char* label; std::string command, out; };
  const std::vector<Op> ops = {
      {"merge", "merge '" + a + "' '" + b + "' -o '" + dir + "/merge.exr'", dir + "/merge.exr"},
      {"merge --tidy", "merge '" + a + "' '" + b + "' --tidy -o '" + dir + "/tidy.exr'", dir + "/tidy.exr"},
      {"holdout", "holdout '" + a + "' --by '" + h + "' -o '" + dir + "/holdout.exr'", dir + "/holdout.exr"},
      {"holdout --destructive", "holdout '" + a + "' --by '" + h + "' --destructive -o '" + dir + "/cut.exr'",
       dir + "/cut.exr"},
      {"matte --set", "matte '" + b + "' --set -o '" + dir + "/matte.exr'", dir + "/matte.exr"},
      {"surface-type", "surface-type '" + v + "' --hard -o '" + dir + "/hard.exr'", dir + "/hard.exr"},
      {"premult --by-coverage", "premult '" + a + "' --by-coverage -o '" + dir + "/folded.exr'", dir + "/folded.exr"},
      {"premult --inverse", "premult '" + dir + "/folded.exr' --inverse -o '" + dir + "/unfolded.exr'",
       dir + "/unfolded.exr"},
      {"defocus", "defocus '" + dir + "/depth_of_field.1.exr' --fstop 1 --focus 2 --max-coc 3 -o '" + dir + "/defocus.exr'",
       dir + "/defocus.exr"},
      {"legacy", "legacy '" + a + "' -o '" + dir + "/legacy.exr'", dir + "/legacy.exr"},
  };
  // Partial-coverage groups at two depths as inputs (OpenDCX's own additive_depths and
  // additive_masks, docs/deep-format.md section 5): the tools that composite must keep
  // writing files that OpenDCX flattens as predicted.
  const std::string data = std::string(DEEPREF_SOURCE_DIR) + "/../shared/testdata/opendcx/";
  const std::string depths = data + "additive_depths.deep.exr", masks = data + "additive_masks.deep.exr";
  const bool haveGroups = runCommand("test -f '" + depths + "' -a -f '" + masks + "'").exitCode == 0;
  std::vector<Op> groupOps;
  if (haveGroups) {
    groupOps = {
        {"merge of two files with groups", "merge '" + depths + "' '" + masks + "' -o '" + dir + "/g_merge.exr'",
         dir + "/g_merge.exr"},
        {"merge --tidy of two files with groups",
         "merge '" + depths + "' '" + masks + "' --tidy -o '" + dir + "/g_tidy.exr'", dir + "/g_tidy.exr"},
        {"holdout by a group", "holdout '" + h + "' --by '" + depths + "' -o '" + dir + "/g_hold.exr'",
         dir + "/g_hold.exr"},
        {"holdout --destructive by a group",
         "holdout '" + h + "' --by '" + depths + "' --destructive -o '" + dir + "/g_cut.exr'", dir + "/g_cut.exr"},
        {"legacy of groups", "legacy '" + masks + "' -o '" + dir + "/g_legacy.exr'", dir + "/g_legacy.exr"},
        {"premult of groups", "premult '" + masks + "' --by-coverage -o '" + dir + "/g_premult.exr'",
         dir + "/g_premult.exr"},
        {"defocus of groups", "defocus '" + depths + "' --fstop 1 --focus 1.5 --max-coc 2 --sensor-width 1 -o '" + dir + "/g_defocus.exr'",
         dir + "/g_defocus.exr"},
    };
  } else {
    std::cout << "[opendcx] no " << depths << ": the group inputs are skipped\n";
  }
  for (const std::vector<Op>* list : {&ops, static_cast<const std::vector<Op>*>(&groupOps)})
    for (const Op& op : *list) {
      ASSERT_EQ(runDeepref(op.command).exitCode, 0) << op.label;
      files.push_back({op.label, op.out});
    }
  Tally total;
  for (const auto& [label, path] : files) {
    Tally one;
    checkFile(path, label, one);
    std::cout << "[opendcx] " << label << ": " << one.pixels << " pixels";
    for (const auto& [reason, n] : one.byReason) std::cout << ", " << reason << " " << n;
    std::cout << "\n";
    total.pixels += one.pixels;
    for (const auto& [reason, n] : one.byReason) total.byReason[reason] += n;
  }
  std::cout << "[opendcx] all " << files.size() << " files: " << total.pixels << " pixels";
  for (const auto& [reason, n] : total.byReason) std::cout << ", " << reason << " " << n;
  std::cout << "\n";
  EXPECT_EQ(total.byReason.count(dd::openDcxDepartureName(dd::OpenDcxDeparture::kMatteColour)), 0u);
  EXPECT_EQ(total.byReason.count(dd::openDcxDepartureName(dd::OpenDcxDeparture::kCoincidentOrder)), 0u);
  // The writers' weights: renders at 4 rays per cell write plain share samples (ADDITIVE only
  // where shares of different objects coincide, with counts adding up to 256), defocus counts
  // add up to 256, so no pixel departs by OpenDCX's additive rule (432 did when shares were
  // ADDITIVE at weight 1). Only the overlap approximation remains (413 pixels of 13148 over 35
  // files when measured).
  EXPECT_EQ(total.byReason.count(dd::openDcxDepartureName(dd::OpenDcxDeparture::kAdditive)), 0u);
}

}  // namespace
