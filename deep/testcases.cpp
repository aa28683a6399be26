#include "deep/testcases.h"

#include <functional>
#include <utility>

#include "common/error.h"

namespace deepref::deep {

namespace {

constexpr int kCaseSize = 4;  // every uniform case is 4x4 with identical pixels

const SubpixelMask kFull = SubpixelMask::full();
const SubpixelMask kNone = SubpixelMask::empty();
const SampleFlags kVolume{0};
const SampleFlags kHard{SampleFlags::kHardSurface};
const SampleFlags kHardMatte{SampleFlags::kHardSurface | SampleFlags::kMatte};
const SampleFlags kHalfWeightAdditive = SampleFlags().withCoverageCount(128);  // 32772 = 0x8004

/// (Z, ZBack, alpha, rgb, mask, flags), the order of the contract's table.
DeepSample sample(float z, float zBack, float a, float r, float g, float b, SubpixelMask mask, SampleFlags flags) {
  DeepSample s;
  s.z = z;
  s.zBack = zBack;
  s.a = a;
  s.r = r;
  s.g = g;
  s.b = b;
  s.mask = mask;
  s.flags = flags;
  return s;
}

/// A 4x4 case whose every pixel holds `samples` and flattens to (r, g, b, a) at depth z.
TestCase uniform(std::string name, std::string description, std::vector<DeepSample> samples,
                 std::array<double, 5> expected, bool plain = false) {
  TestCase c;
  c.name = std::move(name);
  c.description = std::move(description);
  const Box2i window = Box2i::fromSize(kCaseSize, kCaseSize);
  c.image = DeepImage::fromPixels(window, std::vector<std::vector<DeepSample>>(window.width() * window.height(), samples));
  c.plainOpenExr = plain;
  c.expected.assign(static_cast<size_t>(kCaseSize) * kCaseSize, expected);
  return c;
}

DeepSample red(SubpixelMask mask) { return sample(1, 1, 1, 1, 0, 0, mask, kHard); }
DeepSample blue(SubpixelMask mask) { return sample(2, 2, 1, 0, 0, 1, mask, kHard); }

TestCase legacyCase(const std::string& name, const std::string& which) {
  // Coverage folded into alpha, as a mask-unaware renderer writes overlap A and B:
  // each sample covers half the pixel, so alpha 0.5 and premultiplied colour 0.5.
  return uniform(name,
                 "overlap " + which + " as a legacy file: red (1,1,0.5,(0.5,0,0)); blue (2,2,0.5,(0,0,0.5)); no masks",
                 {sample(1, 1, 0.5f, 0.5f, 0, 0, kNone, kVolume), sample(2, 2, 0.5f, 0, 0, 0.5f, kNone, kVolume)},
                 {0.5, 0, 0.25, 0.75, 1}, true);
}

TestCase patternCase() {
  // testdata/opendcx/README.md, "pattern.deep.exr": one opaque white hard sample
  // per pixel; the flattened value is the mask's coverage (legacy 0 covers all).
  const uint64_t masks[8] = {0x0000000000000001ull, 0x0000000080000000ull, 0x0000000100000000ull,
                             0x8000000000000000ull, 0xFFFFFFFFFFFFFFFFull, 0x5555555555555555ull,
                             0x0000000000000000ull, 0x8000000000000001ull};
  const double coverage[8] = {1.0 / 64, 1.0 / 64, 1.0 / 64, 1.0 / 64, 1.0, 0.5, 1.0, 2.0 / 64};
  TestCase c;
  c.name = "pattern";
  c.description = "8x1 mask bit layout: white (1,1,1,(1,1,1),mask,1) with bit 0, 31, 32, 63, full, 0x55.., 0, bits 0+63";
  std::vector<std::vector<DeepSample>> pixels;
  for (int x = 0; x < 8; ++x) {
    pixels.push_back({sample(1, 1, 1, 1, 1, 1, SubpixelMask(masks[x]), kHard)});
    c.expected.push_back({coverage[x], coverage[x], coverage[x], coverage[x], 1});
  }
  c.image = DeepImage::fromPixels(Box2i::fromSize(8, 1), pixels);
  return c;
}

using Builder = std::function<TestCase()>;

const std::vector<std::pair<std::string, Builder>>& builders() {
  static const std::vector<std::pair<std::string, Builder>> table = {
      {"overlapA", [] { return uniform("overlapA", "paper overlap A: red (1,1,1,(1,0,0),left,1); blue (2,2,1,(0,0,1),left,1)",
                                       {red(kLeftHalfMask), blue(kLeftHalfMask)}, {0.5, 0, 0, 0.5, 1}); }},
      {"overlapB", [] { return uniform("overlapB", "paper overlap B: red (1,1,1,(1,0,0),left,1); blue (2,2,1,(0,0,1),right,1)",
                                       {red(kLeftHalfMask), blue(kRightHalfMask)}, {0.5, 0, 0.5, 1, 1}); }},
      {"legacyA", [] { return legacyCase("legacyA", "A"); }},
      {"legacyB", [] { return legacyCase("legacyB", "B"); }},
      {"partial", [] { return uniform("partial", "half-covered grey: (1,1,0.5,(0.5,0.5,0.5),left,1)",
                                      {sample(1, 1, 0.5f, 0.5f, 0.5f, 0.5f, kLeftHalfMask, kHard)},
                                      {0.25, 0.25, 0.25, 0.25, 1}); }},
      {"matte", [] { return uniform("matte", "black hard matte (1,1,1,0,full,3) over white (2,2,1,1,full,1)",
                                    {sample(1, 1, 1, 0, 0, 0, kFull, kHardMatte), sample(2, 2, 1, 1, 1, 1, kFull, kHard)},
                                    {0, 0, 0, 0, 2}); }},
      {"matteleft", [] { return uniform("matteleft", "black hard matte on the left half (1,1,1,0,left,3) over white (2,2,1,1,full,1)",
                                        {sample(1, 1, 1, 0, 0, 0, kLeftHalfMask, kHardMatte), sample(2, 2, 1, 1, 1, 1, kFull, kHard)},
                                        {0.5, 0.5, 0.5, 0.5, 2}); }},
      {"volumes", [] { return uniform("volumes", "coincident volumes (1,2,0.5,(0.5,0,0),full,0) and (1,2,0.5,(0,0.5,0),full,0)",
                                      {sample(1, 2, 0.5f, 0.5f, 0, 0, kFull, kVolume), sample(1, 2, 0.5f, 0, 0.5f, 0, kFull, kVolume)},
                                      {0.375, 0.375, 0, 0.75, 1}); }},
      {"logsplit", [] { return uniform("logsplit", "volume (1,3,0.75,(0.75,0,0),full,0) split by a blue point (2,2,1,(0,0,1),full,1)",
                                       {sample(1, 3, 0.75f, 0.75f, 0, 0, kFull, kVolume), sample(2, 2, 1, 0, 0, 1, kFull, kHard)},
                                       {0.5, 0, 0.5, 1, 1}); }},
      {"linsplit", [] { return uniform("linsplit", "hard (1,3,0.8,(0.8,0,0),full,1) split by a blue point (2,2,1,(0,0,1),full,1)",
                                       {sample(1, 3, 0.8f, 0.8f, 0, 0, kFull, kHard), sample(2, 2, 1, 0, 0, 1, kFull, kHard)},
                                       {0.4, 0, 0.6, 1, 1}); }},
      {"hardhard", [] { return uniform("hardhard", "intersecting hard surfaces (1,3,1,(1,0,0),full,1) and (2,4,1,(0,0,1),full,1)",
                                       {sample(1, 3, 1, 1, 0, 0, kFull, kHard), sample(2, 4, 1, 0, 0, 1, kFull, kHard)},
                                       {0.875, 0, 0.125, 1, 1}); }},
      {"mixed", [] { return uniform("mixed", "volume (1,3,0.75,(0.75,0,0),full,0) intersecting hard (2,4,1,(0,0,1),full,1)",
                                    {sample(1, 3, 0.75f, 0.75f, 0, 0, kFull, kVolume), sample(2, 4, 1, 0, 0, 1, kFull, kHard)},
                                    {0.694663, 0, 0.305337, 1, 1}); }},
      {"additive", [] { return uniform("additive", "two coincident half-weight additive points (1,1,0.5,(0.5,0,0),full,32772)",
                                       {sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kHalfWeightAdditive),
                                        sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kHalfWeightAdditive)},
                                       {1, 0, 0, 1, 1}); }},
      {"additiveflags0", [] { return uniform("additiveflags0", "the additive case with flags 0: coincident points merge, not sum",
                                             {sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kVolume),
                                              sample(1, 1, 0.5f, 0.5f, 0, 0, kFull, kVolume)},
                                             {0.75, 0, 0, 0.75, 1}); }},
      {"pattern", [] { return patternCase(); }},
  };
  return table;
}

}  // namespace

std::vector<std::string> testCaseNames() {
  std::vector<std::string> names;
  for (const auto& entry : builders()) names.push_back(entry.first);
  return names;
}

TestCase makeTestCase(const std::string& name) {
  for (const auto& entry : builders())
    if (entry.first == name) return entry.second();
  std::string known;
  for (const auto& entry : builders()) known += (known.empty() ? "" : ", ") + entry.first;
  throw Error("unknown test case '" + name + "' (known: " + known + ")");
}

}  // namespace deepref::deep
