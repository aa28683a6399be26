// End-to-end tests of the toolset commands (merge, holdout, surface-type,
// matte, premult, diff, stats, mask, defocus, regress) through the `deepref`
// executable. Inputs are the contract's cases (`deepref testcase`) or tiny
// files written here; expected values are hand-derived in the comments.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "test_support.h"

namespace deepref {
namespace {

using deepref::testing::runDeepref;
using deepref::testing::scratchDir;

deep::DeepSample point(float z, float a, float r, float g, float b, deep::SubpixelMask mask, uint32_t flags) {
  deep::DeepSample s;
  s.z = s.zBack = z;
  s.a = a, s.r = r, s.g = g, s.b = b, s.mask = mask, s.flags = deep::SampleFlags(flags);
  return s;
}

// A 2x2 file whose every pixel holds `samples`.
std::string writeFile(const std::string& path, const std::vector<deep::DeepSample>& samples) {
  deep::exr::writeDeep(path, deep::DeepImage::fromPixels(deep::Box2i::fromSize(2, 2), {samples, samples, samples, samples}));
  return path;
}

std::string testcase(const std::string& dir, const std::string& name) {
  const std::string path = dir + "/" + name + ".exr";
  EXPECT_EQ(runDeepref("testcase " + name + " -o " + path).exitCode, 0);
  return path;
}

void expectEveryPixel(const std::string& path, double r, double g, double b, double a) {
  const deep::FlatImage f = deep::flattenImage(deep::exr::readDeep(path));
  for (int y = f.dataWindow.minY; y <= f.dataWindow.maxY; ++y)
    for (int x = f.dataWindow.minX; x <= f.dataWindow.maxX; ++x) {
      EXPECT_NEAR(f.at(x, y, 0), r, 1e-6) << path << " (" << x << "," << y << ")";
      EXPECT_NEAR(f.at(x, y, 1), g, 1e-6) << path;
      EXPECT_NEAR(f.at(x, y, 2), b, 1e-6) << path;
      EXPECT_NEAR(f.at(x, y, 3), a, 1e-6) << path;
    }
}

// The words after `name` on the line of the regress table that starts with it.
std::vector<std::string> tableRow(const std::string& output, const std::string& name) {
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream words(line);
    std::string first;
    if (!(words >> first) || first != name) continue;
    std::vector<std::string> rest;
    for (std::string w; words >> w;) rest.push_back(w);
    return rest;
  }
  return {};
}

TEST(CliMerge, MergingWithAnEmptyFileIsTheIdentityAndOrderDoesNotMatter) {
  DEEPREF_REQUIRE_TESTDATA("OpenImageIO/testsuite/oiiotool-deep/src/deep-nosamples.exr");
  const std::string dir = scratchDir("cli_merge");
  const std::string a = testcase(dir, "overlapA"), v = testcase(dir, "volumes");
  const std::string empty = deepref::testing::testdata("OpenImageIO/testsuite/oiiotool-deep/src/deep-nosamples.exr");
  ASSERT_EQ(runDeepref("merge " + a + " '" + empty + "' -o " + dir + "/ae.exr").exitCode, 0);
  EXPECT_EQ(runDeepref("diff " + a + " " + dir + "/ae.exr").exitCode, 0);
  ASSERT_EQ(runDeepref("merge " + a + " " + v + " -o " + dir + "/av.exr").exitCode, 0);
  ASSERT_EQ(runDeepref("merge " + v + " " + a + " -o " + dir + "/va.exr").exitCode, 0);
  EXPECT_EQ(runDeepref("diff " + dir + "/av.exr " + dir + "/va.exr").exitCode, 0);
  // --tidy combines the coincident volume pieces but flattens to the same pixels.
  const auto tidy = runDeepref("merge " + a + " " + v + " --tidy -o " + dir + "/avt.exr");
  ASSERT_EQ(tidy.exitCode, 0) << tidy.output;
  EXPECT_NE(tidy.output.find("coincident pieces combined"), std::string::npos) << tidy.output;
  EXPECT_EQ(runDeepref("diff --flat " + dir + "/av.exr " + dir + "/avt.exr --warn 1e-6 --fail 1e-6").exitCode, 0);
  EXPECT_EQ(runDeepref("merge " + a).exitCode, 2);  // no -o: usage error
}

TEST(CliHoldout, AMatteHoldsOutExactlyWhatItCoversInBothModes) {
  // Opaque white at 2 held out by an opaque sample at 1 over the left half: 0.5 everywhere.
  const std::string dir = scratchDir("cli_holdout");
  const std::string white = writeFile(dir + "/white.exr", {point(2, 1, 1, 1, 1, deep::SubpixelMask::full(), 1)});
  const std::string left = writeFile(dir + "/left.exr", {point(1, 1, 0, 0, 0, deep::kLeftHalfMask, 1)});
  ASSERT_EQ(runDeepref("holdout " + white + " --by " + left + " -o " + dir + "/m.exr").exitCode, 0);
  expectEveryPixel(dir + "/m.exr", 0.5, 0.5, 0.5, 0.5);
  const auto cut = runDeepref("holdout " + white + " --by " + left + " --destructive -o " + dir + "/d.exr");
  ASSERT_EQ(cut.exitCode, 0) << cut.output;
  expectEveryPixel(dir + "/d.exr", 0.5, 0.5, 0.5, 0.5);
  EXPECT_EQ(deep::exr::readDeep(dir + "/d.exr").totalSamples(), 4u);  // one right-half sample per pixel
  EXPECT_EQ(runDeepref("holdout " + white + " -o " + dir + "/x.exr").exitCode, 2);  // --by missing
}

TEST(CliEdit, MatteAndSurfaceTypeFollowTheIdSelection) {
  const std::string dir = scratchDir("cli_edit");
  deep::DeepImage image = deep::DeepImage::fromPixels(
      deep::Box2i::fromSize(1, 1),
      {{point(1, 1, 0, 0, 0, deep::SubpixelMask::full(), 1), point(2, 1, 1, 1, 1, deep::SubpixelMask::full(), 1)}},
      deep::ChannelLayout{{}, {"objectid"}});
  image.allIds() = {7, 8};
  deep::exr::writeDeep(dir + "/in.exr", image);
  // Black (id 7) in front of white (id 8): black and opaque; once id 7 is matte: (0,0,0,0).
  ASSERT_EQ(runDeepref("matte " + dir + "/in.exr --set --where objectid=7 -o " + dir + "/m.exr").exitCode, 0);
  const deep::DeepImage m = deep::exr::readDeep(dir + "/m.exr");
  EXPECT_EQ(m.allSamples()[0].flags.bits(), 3u);
  EXPECT_EQ(m.allSamples()[1].flags.bits(), 1u);
  expectEveryPixel(dir + "/m.exr", 0, 0, 0, 0);
  ASSERT_EQ(runDeepref("surface-type " + dir + "/m.exr --volumetric --where objectid=8 -o " + dir + "/s.exr").exitCode, 0);
  EXPECT_EQ(deep::exr::readDeep(dir + "/s.exr").allSamples()[1].flags.bits(), 0u);
  const auto bad = runDeepref("matte " + dir + "/in.exr --set --where materialid=1 -o " + dir + "/x.exr");
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_NE(bad.output.find("no ID channel 'materialid'"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr"));
  EXPECT_EQ(runDeepref("surface-type " + dir + "/in.exr --hard --volumetric -o " + dir + "/x.exr").exitCode, 2);
}

TEST(CliPremult, PremultThenInverseIsTheIdentityThroughFiles) {
  // pattern holds one-bit masks whose words include 0x80000000 (-0 as a float) and
  // partial holds left-half masks; both must come back bit for bit through the AOVs.
  const std::string dir = scratchDir("cli_premult");
  for (const char* name : {"pattern", "partial", "overlapB"}) {
    const std::string in = testcase(dir, name);
    ASSERT_EQ(runDeepref("premult " + in + " --by-coverage -o " + dir + "/p.exr").exitCode, 0);
    ASSERT_EQ(runDeepref("premult " + dir + "/p.exr --inverse -o " + dir + "/back.exr").exitCode, 0);
    const auto d = runDeepref("diff " + in + " " + dir + "/back.exr");
    EXPECT_EQ(d.exitCode, 0) << name << "\n" << d.output;
  }
  // partial folded alone still flattens to the contract's (0.25, 0.25, 0.25, 0.25).
  ASSERT_EQ(runDeepref("premult " + dir + "/partial.exr --by-coverage -o " + dir + "/pp.exr").exitCode, 0);
  expectEveryPixel(dir + "/pp.exr", 0.25, 0.25, 0.25, 0.25);
}

TEST(CliDiff, ExitsZeroOneOrTwoLikeIdiffThreeForStructureAndWritesAPicture) {
  // overlapA flattens to (0.5,0,0,0.5), overlapB to (0.5,0,0.5,1): largest difference 0.5.
  const std::string dir = scratchDir("cli_diff");
  const std::string a = testcase(dir, "overlapA"), b = testcase(dir, "overlapB");
  EXPECT_EQ(runDeepref("diff " + a + " " + a).exitCode, 0);
  const auto fail = runDeepref("diff --flat " + a + " " + b + " --png " + dir + "/d.png");
  EXPECT_EQ(fail.exitCode, 2);
  EXPECT_NE(fail.output.find("max abs diff: 0.5 at (0, 0) channel B"), std::string::npos) << fail.output;
  EXPECT_NE(fail.output.find("differing: 16"), std::string::npos) << fail.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/d.png"));
  EXPECT_EQ(runDeepref("diff --flat " + a + " " + b + " --warn 0.1 --fail 0.6").exitCode, 1);
  EXPECT_EQ(runDeepref("diff --flat " + a + " " + b + " --warn 0.6 --fail 0.7").exitCode, 0);
  // Deep comparison: the blue sample's mask differs (left vs right): structural, exit 3.
  const auto deep = runDeepref("diff " + a + " " + b + " --warn 1 --fail 1");
  EXPECT_EQ(deep.exitCode, 3);
  EXPECT_NE(deep.output.find("mask mismatches: 16"), std::string::npos) << deep.output;
}

TEST(CliPictures, StatsHeatmapAndMaskPictureAreWritten) {
  const std::string dir = scratchDir("cli_pictures");
  const std::string a = testcase(dir, "overlapA");
  const auto stats = runDeepref("stats " + a + " --heatmap " + dir + "/heat.png");
  ASSERT_EQ(stats.exitCode, 0) << stats.output;
  EXPECT_NE(stats.output.find("16 pixels, 32 samples; per pixel min 2, max 2"), std::string::npos) << stats.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/heat.png"));
  const auto mask = runDeepref("mask " + a + " 1 2 --png " + dir + "/mask.png");
  ASSERT_EQ(mask.exitCode, 0) << mask.output;
  EXPECT_NE(mask.output.find("flattened: rgba (0.5, 0, 0, 0.5)"), std::string::npos) << mask.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/mask.png"));
  EXPECT_EQ(runDeepref("mask " + a + " 9 9 --png " + dir + "/no.png").exitCode, 1);  // outside the data window
}

TEST(CliDefocus, InFocusIsTheIdentityAndPngOutputWorks) {
  const std::string dir = scratchDir("cli_defocus");
  // partial: every sample at z = 1. Out of focus at 0.5 m: CoC = 50^2 * 500 / (1.4 * 1000 * 450)
  // = 1.98 mm, on a 1 mm sensor 4 pixels wide 7.9 px, clamped to 2.
  const std::string p = testcase(dir, "partial");
  ASSERT_EQ(runDeepref("defocus " + p + " --fstop 2.8 --focus 1 -o " + dir + "/f.exr").exitCode, 0);
  EXPECT_EQ(runDeepref("diff " + p + " " + dir + "/f.exr").exitCode, 0);
  const auto blur = runDeepref("defocus " + p + " --fstop 1.4 --focus 0.5 --sensor-width 1 --max-coc 2 -o " + dir + "/b.png");
  ASSERT_EQ(blur.exitCode, 0) << blur.output;
  EXPECT_NE(blur.output.find("largest CoC 2 px"), std::string::npos) << blur.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/b.png"));
  EXPECT_EQ(runDeepref("defocus " + p + " --fstop 2 -o " + dir + "/x.exr").exitCode, 2);  // --focus missing
}

TEST(CliRegress, OiiotoolFlattenDiffersFromOursWhereMasksAndCoincidenceMatter) {
  if (!deepref::testing::haveProgram("oiiotool")) GTEST_SKIP() << "oiiotool is not installed";
  const std::string dir = scratchDir("cli_regress");
  // Two coincident points, red then blue, alpha 0.5, flags 0. Ours (OpenEXR's merge): alpha
  // 0.75, u = ln 2 each, weights 0.5 * 2 ln 2 * 0.75 / (2 ln 2): R = B = 0.375. A plain
  // in-order "over": R = 0.5, B = 0.5 * 0.5 = 0.25. Difference 0.125.
  writeFile(dir + "/coincident.exr",
            {point(1, 0.5f, 0.5f, 0, 0, {}, 0), point(1, 0.5f, 0, 0, 0.5f, {}, 0)});
  std::ofstream(dir + "/suite.json") << R"({"cases": [{"testcase": "overlapA"}, {"testcase": "overlapB"},
    {"testcase": "legacyA"}, {"file": "coincident.exr", "name": "coincident"}]})";
  const auto r = runDeepref("regress --compositor 'oiiotool {in} --flatten -o {out}' " + dir + " --report " + dir + "/rep");
  EXPECT_EQ(r.exitCode, 2) << r.output;  // some cases differ by more than the threshold: failure
  // overlapA: ours (0.5,0,0,0.5); a mask-unaware "over" sees opaque red in front: (1,0,0,1).
  EXPECT_EQ(tableRow(r.output, "overlapA"), (std::vector<std::string>{"0.500000", "0.250000", "(0,0)", "R", "DIFFERS"}));
  // overlapB: ours (0.5,0,0.5,1) against (1,0,0,1): 0.5 in R and B (R found first), mean (0.5+0.5)/4.
  EXPECT_EQ(tableRow(r.output, "overlapB"), (std::vector<std::string>{"0.500000", "0.250000", "(0,0)", "R", "DIFFERS"}));
  // legacyA has no masks: both flatten alike.
  EXPECT_EQ(tableRow(r.output, "legacyA"), (std::vector<std::string>{"0.000000", "0.000000", "-", "agrees"}));
  // coincident: 0.125 in R (and B); mean over R, G, B, A = (0.125 + 0.125) / 4.
  EXPECT_EQ(tableRow(r.output, "coincident"), (std::vector<std::string>{"0.125000", "0.062500", "(0,0)", "R", "DIFFERS"}));
  EXPECT_NE(r.output.find("1 of 4 cases agree"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/rep/report.md"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/rep/contact_sheet.png"));
}

}  // namespace
}  // namespace deepref
