// `deepref testcase` and `deepref flatten` as a user runs them: every
// synthetic case written to disk, flattened by the command, read back with
// readFlat, must give the contract's value (docs/deep-format.md section 6) at
// 1e-6: this checks writer, reader, flattener and flat writer together.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "deep/exr/deep_exr.h"
#include "deep/testcases.h"
#include "tests/cli_test_support.h"

namespace deepref::testing {
namespace {

namespace fs = std::filesystem;

/// Checks every pixel of a flat file against RGBA(+Z) rows.
void expectFlat(const std::string& path, const std::vector<std::array<double, 5>>& expected, bool checkZ,
                const std::string& what) {
  const deep::FlatImage flat = deep::exr::readFlat(path);
  const int channel[5] = {flat.channelIndex("R"), flat.channelIndex("G"), flat.channelIndex("B"),
                          flat.channelIndex("A"), flat.channelIndex("Z")};
  for (int c = 0; c < 5; ++c) ASSERT_GE(channel[c], 0) << what << ": channel " << c << " missing";
  ASSERT_EQ(static_cast<size_t>(flat.width()) * flat.height(), expected.size()) << what;
  size_t i = 0;
  for (int y = flat.dataWindow.minY; y <= flat.dataWindow.maxY; ++y)
    for (int x = flat.dataWindow.minX; x <= flat.dataWindow.maxX; ++x, ++i)
      for (int c = 0; c < (checkZ ? 5 : 4); ++c)
        EXPECT_NEAR(flat.at(x, y, channel[c]), expected[i][c], 1e-6)
            << what << " pixel (" << x << "," << y << ") channel " << "RGBAZ"[c];
}

TEST(CliTestcase, EveryCaseFlattensToTheContractValue) {
  const std::string dir = scratchDir("cli_cases");
  const SplitResult all = runDeeprefSplit("testcase --all " + q(dir));
  ASSERT_EQ(all.exitCode, 0) << all.err;
  const nlohmann::json expected = nlohmann::json::parse(readText(dir + "/expected.json"));
  ASSERT_EQ(expected["cases"].size(), deep::testCaseNames().size());
  for (const nlohmann::json& c : expected["cases"]) {
    const std::string name = c["name"];
    const std::string deepPath = dir + "/" + c["file"].get<std::string>();
    ASSERT_TRUE(fs::exists(deepPath)) << deepPath;
    const std::string flatPath = dir + "/" + name + ".flat.exr";
    const SplitResult r = runDeeprefSplit("flatten " + q(deepPath) + " -o " + q(flatPath));
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.err;
    std::vector<std::array<double, 5>> rows;
    for (const nlohmann::json& p : c["expected"]) rows.push_back({p[0], p[1], p[2], p[3], p[4]});
    // The JSON must carry the same typed-in values as the library's cases.
    EXPECT_EQ(rows, deep::makeTestCase(name).expected) << name;
    expectFlat(flatPath, rows, true, name);
    // docs/toolset.md: flat EXR output is ZIP (blocks of 16 scanlines), as oiiotool writes.
    EXPECT_EQ(deep::exr::FlatRowReader(flatPath).compression(), "zip") << name;
  }
}

TEST(CliTestcase, SingleCaseAndList) {
  const std::string dir = scratchDir("cli_case_one");
  const SplitResult r = runDeeprefSplit("testcase overlapB -o " + q(dir + "/b.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(deep::exr::readDeep(dir + "/b.exr").totalSamples(), 32u);  // 4x4 pixels, 2 samples each
  const SplitResult list = runDeeprefSplit("testcase --list");
  ASSERT_EQ(list.exitCode, 0);
  EXPECT_EQ(lines(list.out).size(), deep::testCaseNames().size());
  EXPECT_EQ(runDeeprefSplit("testcase overlapC -o " + q(dir + "/c.exr")).exitCode, 2);
  EXPECT_EQ(runDeeprefSplit("testcase overlapA").exitCode, 2);  // no -o
  EXPECT_EQ(runDeeprefSplit("testcase").exitCode, 2);
  EXPECT_FALSE(fs::exists(dir + "/c.exr"));
}

TEST(CliTestcase, LegacyCasesAreWrittenWithoutMaskChannels) {
  const std::string dir = scratchDir("cli_case_legacy");
  ASSERT_EQ(runDeeprefSplit("testcase legacyA -o " + q(dir + "/l.exr")).exitCode, 0);
  deep::exr::DeepFileInfo info = deep::exr::readDeepInfo(dir + "/l.exr");
  EXPECT_EQ(info.maskChannels, "");
  EXPECT_EQ(info.flagsChannel, "");
}

TEST(CliFlatten, LegacyOverOnOverlapAIgnoresTheMasks) {
  // Masks ignored, red (alpha 1, Z 1) lies in front of blue: plain "over" gives opaque red.
  const std::string dir = scratchDir("cli_legacy");
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  ASSERT_EQ(runDeeprefSplit("flatten " + q(dir + "/a.exr") + " --legacy -o " + q(dir + "/a.flat.exr")).exitCode, 0);
  expectFlat(dir + "/a.flat.exr", std::vector<std::array<double, 5>>(16, {1, 0, 0, 1, 1}), true, "overlapA legacy");
  // The legacy file (coverage folded into alpha) gives the contract's legacy row both ways.
  ASSERT_EQ(runDeeprefSplit("testcase legacyA -o " + q(dir + "/l.exr")).exitCode, 0);
  ASSERT_EQ(runDeeprefSplit("flatten " + q(dir + "/l.exr") + " --legacy -o " + q(dir + "/l.flat.exr")).exitCode, 0);
  expectFlat(dir + "/l.flat.exr", std::vector<std::array<double, 5>>(16, {0.5, 0, 0.25, 0.75, 1}), true, "legacyA");
}

TEST(CliFlatten, PngPreviewHasTheImageSizeAndStraightAlpha) {
  const std::string dir = scratchDir("cli_png");
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  const SplitResult r = runDeeprefSplit("flatten " + q(dir + "/a.exr") + " -o " + q(dir + "/a.png"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const DecodedPng png = readPng(dir + "/a.png");
  ASSERT_EQ(png.width, 4);
  ASSERT_EQ(png.height, 4);
  ASSERT_EQ(png.channels, 4);
  // Exact overlapA = premultiplied (0.5, 0, 0, 0.5): straight red 1 -> 255, alpha 0.5 -> 128.
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(png.pixels[i * 4 + 0], 255);
    EXPECT_EQ(png.pixels[i * 4 + 1], 0);
    EXPECT_EQ(png.pixels[i * 4 + 2], 0);
    EXPECT_EQ(png.pixels[i * 4 + 3], 128);
  }
  // Over a white background: R = 0.5 + 0.5 = 1 -> 255; G = B = 0.5 -> sRGB 188.
  ASSERT_EQ(runDeeprefSplit("flatten " + q(dir + "/a.exr") + " --background 1,1,1 -o " + q(dir + "/w.png")).exitCode, 0);
  const DecodedPng white = readPng(dir + "/w.png");
  ASSERT_EQ(white.channels, 3);
  EXPECT_EQ(std::vector<uint8_t>(white.pixels.begin(), white.pixels.begin() + 3), (std::vector<uint8_t>{255, 188, 188}));
}

TEST(CliFlatten, PngCoversTheDisplayWindowOfBalls) {
  DEEPREF_REQUIRE_TESTDATA("openexr-images/v2/LowResLeftView/Balls.exr");
  const std::string dir = scratchDir("cli_png_balls");
  const SplitResult r =
      runDeeprefSplit("flatten " + q(testdata("openexr-images/v2/LowResLeftView/Balls.exr")) + " -o " + q(dir + "/b.png"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const DecodedPng png = readPng(dir + "/b.png");
  EXPECT_EQ(png.width, 1024);  // display window 1024x576 (testdata/README.md)
  EXPECT_EQ(png.height, 576);
  EXPECT_EQ(png.pixels[3], 0);  // pixel (0,0) lies outside the data window: transparent
}

TEST(CliFlatten, MatchesOpenDcxWhereOpenDcxIsExact) {
  // testdata/opendcx/README.md: OpenDCX's own flattened files agree with the
  // contract exactly for these cases (not hardhard, mixed).
  for (const char* name : {"overlapA", "overlapB", "partial", "matte", "matteleft", "volumes", "logsplit",
                           "linsplit", "additive", "additiveflags0", "legacy", "pattern"}) {
    const std::string deepPath = testdata(std::string("opendcx/") + name + ".deep.exr");
    if (!fs::exists(deepPath)) GTEST_SKIP() << "shared test data not found: " << deepPath;
    const std::string dir = scratchDir(std::string("cli_dcx_") + name);
    ASSERT_EQ(runDeeprefSplit("flatten " + q(deepPath) + " -o " + q(dir + "/f.exr")).exitCode, 0) << name;
    const deep::FlatImage ours = deep::exr::readFlat(dir + "/f.exr");
    const deep::FlatImage dcx = deep::exr::readFlat(testdata(std::string("opendcx/") + name + ".flat.exr"));
    ASSERT_EQ(ours.dataWindow, dcx.dataWindow) << name;
    for (const char* channel : {"R", "G", "B", "A"})
      for (int y = ours.dataWindow.minY; y <= ours.dataWindow.maxY; ++y)
        for (int x = ours.dataWindow.minX; x <= ours.dataWindow.maxX; ++x)
          EXPECT_NEAR(ours.at(x, y, ours.channelIndex(channel)), dcx.at(x, y, dcx.channelIndex(channel)), 1e-6)
              << name << " " << channel << " (" << x << "," << y << ")";
  }
}

TEST(CliFlatten, SubpixelViewShowsEachMaskCell) {
  const std::string dir = scratchDir("cli_subpixels");
  ASSERT_EQ(runDeeprefSplit("testcase overlapB -o " + q(dir + "/b.exr")).exitCode, 0);
  ASSERT_EQ(runDeeprefSplit("flatten " + q(dir + "/b.exr") + " --subpixels -o " + q(dir + "/b.sub.exr")).exitCode, 0);
  const deep::FlatImage b = deep::exr::readFlat(dir + "/b.sub.exr");
  ASSERT_EQ(b.width(), 32);
  ASSERT_EQ(b.height(), 32);
  // overlap B: the left four cell columns of every pixel see opaque red, the right four opaque blue.
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const bool left = x % 8 < 4;
      EXPECT_EQ(b.at(x, y, b.channelIndex("R")), left ? 1.0f : 0.0f) << x << "," << y;
      EXPECT_EQ(b.at(x, y, b.channelIndex("B")), left ? 0.0f : 1.0f) << x << "," << y;
      EXPECT_EQ(b.at(x, y, b.channelIndex("A")), 1.0f) << x << "," << y;
    }
  // pattern pixel 0 holds bit 0 only: the lower-left cell (0, 7) of the 8x8 block is white, the rest empty.
  ASSERT_EQ(runDeeprefSplit("testcase pattern -o " + q(dir + "/p.exr")).exitCode, 0);
  ASSERT_EQ(runDeeprefSplit("flatten " + q(dir + "/p.exr") + " --subpixels -o " + q(dir + "/p.sub.exr")).exitCode, 0);
  const deep::FlatImage p = deep::exr::readFlat(dir + "/p.sub.exr");
  ASSERT_EQ(p.width(), 64);
  ASSERT_EQ(p.height(), 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x)
      EXPECT_EQ(p.at(x, y, p.channelIndex("A")), x == 0 && y == 7 ? 1.0f : 0.0f) << x << "," << y;
  EXPECT_EQ(runDeeprefSplit("flatten " + q(dir + "/b.exr") + " --subpixels --legacy -o " + q(dir + "/x.exr")).exitCode, 2);
}

TEST(CliFlatten, UsageMistakesExitTwo) {
  const std::string dir = scratchDir("cli_flatten_usage");
  ASSERT_EQ(runDeeprefSplit("testcase overlapA -o " + q(dir + "/a.exr")).exitCode, 0);
  EXPECT_EQ(runDeeprefSplit("flatten " + q(dir + "/a.exr") + " -o " + q(dir + "/a.tif")).exitCode, 2);
  EXPECT_EQ(runDeeprefSplit("flatten " + q(dir + "/a.exr")).exitCode, 2);
  EXPECT_EQ(runDeeprefSplit("flatten").exitCode, 2);
  EXPECT_EQ(runDeeprefSplit("flatten " + q(dir + "/a.exr") + " -o " + q(dir + "/b.exr") + " --background 1,1,1").exitCode, 2);
  EXPECT_EQ(runDeeprefSplit("flatten " + q(dir + "/a.exr") + " -o " + q(dir + "/b.png") + " --background red").exitCode, 2);
  const SplitResult help = runDeeprefSplit("flatten --help");
  EXPECT_EQ(help.exitCode, 0);
  EXPECT_NE(help.out.find("usage: deepref flatten"), std::string::npos);
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.path().filename() == "a.exr" ? 0 : 1;
  EXPECT_EQ(files, 0u) << "a usage error must write nothing";
}

}  // namespace
}  // namespace deepref::testing
