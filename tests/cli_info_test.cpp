// `deepref info`, `inspect` and `check` on real and synthetic files, with
// expectations from the test data's READMEs and from the cases' definitions.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "deep/exr/deep_exr.h"
#include "tests/cli_test_support.h"

namespace deepref::testing {
namespace {

namespace fs = std::filesystem;

TEST(CliInfo, JsonTotalsOfBalls) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/v2/LowResLeftView/Balls.exr");
  const SplitResult r = runDeeprefSplit("info --json " + q(testdata("openexr-images/v2/LowResLeftView/Balls.exr")));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  // testdata/README.md: data window (131,170)-(894,575) in 1024x576; 162,877 samples, at most 2 per pixel;
  // deep scanline, point samples only, A,B,G,R half, Z float; ZIPS; no masks.
  EXPECT_EQ(j["samples"]["total"], 162877);
  EXPECT_EQ(j["samples"]["maxPerPixel"], 2);
  EXPECT_EQ(j["samples"]["pixels"], 764 * 406);
  EXPECT_EQ(j["dataWindow"]["minX"], 131);
  EXPECT_EQ(j["dataWindow"]["maxY"], 575);
  EXPECT_EQ(j["displayWindow"]["width"], 1024);
  EXPECT_EQ(j["displayWindow"]["height"], 576);
  EXPECT_EQ(j["type"], "deepscanline");
  EXPECT_EQ(j["compression"], "zips");
  EXPECT_EQ(j["masks"]["empty"], 162877);
  EXPECT_EQ(j["masks"]["nonEmpty"], 0);
  EXPECT_EQ(j["samples"]["volumes"], 0);
  size_t histogramTotal = 0;
  for (const auto& kv : j["samples"]["histogram"].items()) histogramTotal += kv.value().get<size_t>();
  const nlohmann::json& h = j["samples"]["histogram"];
  // Buckets "0".."4" are exact counts; at most 2 per pixel, so "1" and "2" hold every sample.
  const size_t weighted = h["1"].get<size_t>() + 2 * h["2"].get<size_t>();
  EXPECT_EQ(h["3"], 0);
  EXPECT_EQ(h["17+"], 0);
  EXPECT_EQ(histogramTotal, 764u * 406u);
  EXPECT_EQ(weighted, 162877u);  // at most 2 per pixel, so buckets 0..2 hold every sample
  std::map<std::string, std::string> types;
  for (const auto& c : j["channels"]) types[c["name"]] = c["type"];
  EXPECT_EQ(types["A"], "half");
  EXPECT_EQ(types["R"], "half");
  EXPECT_EQ(types["Z"], "float");
}

TEST(CliInfo, AgreesWithOiiotoolStatsOnATiledFile) {
  // An independent reader: oiiotool --stats prints the total, the max per pixel,
  // the per-count histogram and the depth range of a deep file.
  DEEPREF_REQUIRE_TESTDATA("OpenImageIO/testsuite/oiiotool-deep/src/deepalpha.exr");
  if (!haveProgram("oiiotool")) GTEST_SKIP() << "oiiotool not installed";
  const std::string file = testdata("OpenImageIO/testsuite/oiiotool-deep/src/deepalpha.exr");
  const CommandResult stats = runCommand("oiiotool --stats " + q(file));
  ASSERT_EQ(stats.exitCode, 0) << stats.output;
  std::map<std::string, long> oiio;  // "total", "max", and histogram rows "0".."4"
  for (const std::string& line : lines(stats.output)) {
    long value = 0;
    if (std::sscanf(line.c_str(), " Total deep samples in all pixels: %ld", &value) == 1) oiio["total"] = value;
    if (std::sscanf(line.c_str(), " Max deep samples in any pixel : %ld", &value) == 1) oiio["max"] = value;
    int bucket = -1;
    char colon = 0;
    if (std::sscanf(line.c_str(), " %d %c %ld", &bucket, &colon, &value) == 3 && colon == ':' && bucket >= 0 &&
        bucket <= 4)
      oiio[std::to_string(bucket)] = value;
  }
  ASSERT_EQ(oiio.size(), 7u) << stats.output;
  const SplitResult r = runDeeprefSplit("info --json " + q(file));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["type"], "deeptile");
  EXPECT_EQ(j["tiles"]["width"], 64);
  EXPECT_EQ(j["samples"]["total"].get<long>(), oiio["total"]);
  EXPECT_EQ(j["samples"]["maxPerPixel"].get<long>(), oiio["max"]);
  for (const char* bucket : {"0", "1", "2", "3", "4"})
    EXPECT_EQ(j["samples"]["histogram"][bucket].get<long>(), oiio[bucket]) << "bucket " << bucket;
}

TEST(CliInfo, CountsMasksAndFlagsOfSyntheticCases) {
  const std::string dir = scratchDir("cli_info_cases");
  ASSERT_EQ(runDeeprefSplit("testcase --all " + q(dir)).exitCode, 0);
  // overlapA: 16 pixels x 2 hard samples with the left-half mask (32 of 64 bits).
  const nlohmann::json a = nlohmann::json::parse(runDeeprefSplit("info --json " + q(dir + "/overlapA.deep.exr")).out);
  EXPECT_EQ(a["samples"]["total"], 32);
  EXPECT_EQ(a["samples"]["histogram"]["2"], 16);
  EXPECT_EQ(a["masks"]["nonEmpty"], 32);
  EXPECT_EQ(a["masks"]["full"], 0);
  EXPECT_EQ(a["flags"]["hardSurface"], 32);
  EXPECT_EQ(a["maskChannels"], "deepabuf.sp1/sp2");
  // additive: two samples of flags 32772 per pixel: volumetric, additive, partial.
  const nlohmann::json add = nlohmann::json::parse(runDeeprefSplit("info --json " + q(dir + "/additive.deep.exr")).out);
  EXPECT_EQ(add["flags"]["additive"], 32);
  EXPECT_EQ(add["flags"]["partial"], 32);
  EXPECT_EQ(add["flags"]["volumetric"], 32);
  EXPECT_EQ(add["masks"]["full"], 32);
  // matte: one hard matte and one hard white per pixel, depths 1..2.
  const nlohmann::json m = nlohmann::json::parse(runDeeprefSplit("info --json " + q(dir + "/matte.deep.exr")).out);
  EXPECT_EQ(m["flags"]["matte"], 16);
  EXPECT_EQ(m["depth"]["zMin"], 1.0);
  EXPECT_EQ(m["depth"]["zMax"], 2.0);
  // mixed: a volume [1,3] and a hard range [2,4].
  const nlohmann::json x = nlohmann::json::parse(runDeeprefSplit("info --json " + q(dir + "/mixed.deep.exr")).out);
  EXPECT_EQ(x["depth"]["zBackMax"], 4.0);
  EXPECT_EQ(x["samples"]["volumes"], 32);
  // The text form says the same total.
  const SplitResult text = runDeeprefSplit("info " + q(dir + "/overlapA.deep.exr"));
  ASSERT_EQ(text.exitCode, 0);
  EXPECT_NE(text.out.find("total:           32 in 16 pixels"), std::string::npos) << text.out;
}

TEST(CliInspect, DrawsTheBitLayoutOfThePatternFile) {
  DEEPREF_REQUIRE_TESTDATA("opendcx/pattern.deep.exr");
  const std::string file = q(testdata("opendcx/pattern.deep.exr"));
  // Pixel 0 holds only bit 0, the lower-left subpixel: the last grid line starts with '#'.
  const SplitResult r = runDeeprefSplit("inspect " + file + " 0 0");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::vector<std::string> grid;
  for (const std::string& line : lines(r.out))
    if (line.rfind("      ", 0) == 0 && line.size() == 14) grid.push_back(line.substr(6));
  ASSERT_EQ(grid.size(), 8u) << r.out;
  for (int row = 0; row < 7; ++row) EXPECT_EQ(grid[row], "........") << "row " << row;
  EXPECT_EQ(grid[7], "#.......");
  EXPECT_NE(r.out.find("0x0000000000000001"), std::string::npos);
  EXPECT_NE(r.out.find("hard surface"), std::string::npos);
  EXPECT_NE(r.out.find("A 0.015625"), std::string::npos) << r.out;  // 1/64 covered, opaque white
  // Pixel 3 holds only bit 63, the upper-right subpixel: the first line ends with '#'.
  const SplitResult top = runDeeprefSplit("inspect " + file + " 3 0");
  ASSERT_EQ(top.exitCode, 0);
  EXPECT_NE(top.out.find("      .......#\n"), std::string::npos) << top.out;
  // Pixel 6 has mask 0: no grid, covers every subpixel.
  const SplitResult legacy = runDeeprefSplit("inspect " + file + " 6 0");
  EXPECT_NE(legacy.out.find("(no mask: covers all)"), std::string::npos) << legacy.out;
}

TEST(CliInspect, SpellsOutFlagsAndBothFlattenings) {
  const std::string dir = scratchDir("cli_inspect_flags");
  ASSERT_EQ(runDeeprefSplit("testcase additive -o " + q(dir + "/add.exr")).exitCode, 0);
  const SplitResult r = runDeeprefSplit("inspect " + q(dir + "/add.exr") + " 1 2");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("volumetric, additive weight 0.5"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 samples"), std::string::npos);
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  const SplitResult a = runDeeprefSplit("inspect " + q(dir + "/a.exr") + " 0 0");
  // Contract: exact (0.5, 0, 0, 0.5); legacy over ignores masks: opaque red in front.
  EXPECT_NE(a.out.find("exact:  R 0.5  G 0  B 0  A 0.5  Z 1"), std::string::npos) << a.out;
  EXPECT_NE(a.out.find("legacy: R 1  G 0  B 0  A 1  Z 1"), std::string::npos) << a.out;
}

TEST(CliInspect, OutsideTheDataWindowIsAnError) {
  const std::string dir = scratchDir("cli_inspect_outside");
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  const SplitResult r = runDeeprefSplit("inspect " + q(dir + "/a.exr") + " 4 0");
  EXPECT_EQ(r.exitCode, 1);
  ASSERT_EQ(lines(r.err).size(), 1u) << r.err;
  EXPECT_NE(r.err.find("outside the data window (0,0)-(3,3)"), std::string::npos) << r.err;
  EXPECT_EQ(runDeeprefSplit("inspect " + q(dir + "/a.exr") + " -1 0").exitCode, 1);
  EXPECT_EQ(runDeeprefSplit("inspect " + q(dir + "/a.exr") + " x 0").exitCode, 2);
  EXPECT_EQ(runDeeprefSplit("inspect " + q(dir + "/a.exr") + " 0").exitCode, 2);
}

TEST(CliCheck, PassesOnGoodFiles) {
  const std::string dir = scratchDir("cli_check_good");
  ASSERT_EQ(runDeeprefSplit("testcase --all " + q(dir)).exitCode, 0);
  for (const char* name : {"overlapA", "mixed", "additive", "pattern", "legacyB"}) {
    const SplitResult r = runDeeprefSplit("check " + q(dir + "/" + name + ".deep.exr"));
    EXPECT_EQ(r.exitCode, 0) << name << ": " << r.out << r.err;
  }
  if (fs::exists(testdata("openexr-images/v2/LowResLeftView/Balls.exr"))) {
    const SplitResult balls = runDeeprefSplit("check " + q(testdata("openexr-images/v2/LowResLeftView/Balls.exr")));
    EXPECT_EQ(balls.exitCode, 0) << balls.out;
    EXPECT_EQ(balls.out, "ok: 162877 samples\n");
  }
}

TEST(CliCheck, FailsOnAlphaAboveOne) {
  const std::string dir = scratchDir("cli_check_bad");
  deep::DeepSample good, bad;
  good.z = good.zBack = 1.0f;
  good.a = good.r = 0.5f;
  bad = good;
  bad.z = bad.zBack = 2.0f;
  bad.a = 1.5f;  // the contract wants alpha in [0,1]
  const deep::DeepImage image = deep::DeepImage::fromPixels(deep::Box2i::fromSize(2, 1), {{good}, {good, bad}});
  deep::exr::writeDeep(dir + "/bad.exr", image);
  const SplitResult r = runDeeprefSplit("check " + q(dir + "/bad.exr"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.out.find("pixel (1,0) sample 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1.5"), std::string::npos) << r.out;
  EXPECT_EQ(r.err, "");
}

}  // namespace
}  // namespace deepref::testing
