// validate(): one test per kind of issue, each checking that the message
// names the pixel, the sample and the offending values.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/validate.h"
#include "tests/test_support.h"

namespace {

using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::kLeftHalfMask;
using deepref::deep::kRightHalfMask;
using deepref::deep::SampleFlags;
using deepref::deep::validate;
using deepref::deep::ValidationReport;

DeepSample point(float z, float a) {
  DeepSample s;
  s.z = s.zBack = z;
  s.a = a;
  s.r = s.g = s.b = a;
  return s;
}

DeepSample volume(float z, float zBack, float a) {
  DeepSample s = point(z, a);
  s.zBack = zBack;
  return s;
}

/// A 2x1 image (data window x 3..4, y 7) whose pixel (4,7) holds `samples`
/// after one good sample in pixel (3,7).
DeepImage image(const std::vector<DeepSample>& samples, bool tidy = false) {
  DeepImage img = DeepImage::fromPixels(Box2i{3, 7, 4, 7}, {{point(1.0f, 0.5f)}, samples});
  img.setTidy(tidy);
  return img;
}

/// The single issue of the report, which must be at pixel (4,7).
std::string onlyIssue(const ValidationReport& r) {
  EXPECT_EQ(r.issueCount, 1u);
  if (r.issues.size() != 1) return "";
  EXPECT_EQ(r.issues[0].x, 4);
  EXPECT_EQ(r.issues[0].y, 7);
  return r.issues[0].message;
}

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

TEST(Validate, AcceptsASoundImage) {
  const ValidationReport r = validate(image({point(1, 0.25f), volume(2, 3, 1)}, true));
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r.issues.empty());
}

TEST(Validate, ReportsAlphaOutsideTheUnitInterval) {
  const std::string m = onlyIssue(validate(image({point(2, 0.5f), point(3, 1.5f)})));
  EXPECT_EQ(m, "pixel (4,7) sample 1: alpha 1.5 outside [0,1]");
  EXPECT_EQ(onlyIssue(validate(image({point(2, -0.25f)}))), "pixel (4,7) sample 0: alpha -0.25 outside [0,1]");
}

TEST(Validate, ReportsNonFiniteColour) {
  DeepSample s = point(2, 0.5f);
  s.g = kInf;
  EXPECT_EQ(onlyIssue(validate(image({s}))), "pixel (4,7) sample 0: G inf is not finite");
}

TEST(Validate, ReportsNaNAlpha) {
  DeepSample s = volume(2, 3, 0.5f);
  s.a = kNaN;
  EXPECT_EQ(onlyIssue(validate(image({s}))), "pixel (4,7) sample 0: A nan is not finite");
}

TEST(Validate, ReportsNaNDepth) {
  EXPECT_EQ(onlyIssue(validate(image({volume(kNaN, 3, 0.5f)}))), "pixel (4,7) sample 0: Z nan is not finite");
}

TEST(Validate, RejectsInfiniteZBack) {
  EXPECT_EQ(onlyIssue(validate(image({volume(2, kInf, 0.5f)}))), "pixel (4,7) sample 0: ZBack inf is not finite");
}

TEST(Validate, ReportsZBackInFrontOfZ) {
  EXPECT_EQ(onlyIssue(validate(image({volume(2, 1.5f, 0.5f)}))),
            "pixel (4,7) sample 0: zBack 1.5 < z 2 (a point has zBack == z)");
}

TEST(Validate, ReportsUnknownFlagBits) {
  DeepSample s = point(2, 0.5f);
  s.flags = SampleFlags(0x10001);
  EXPECT_EQ(onlyIssue(validate(image({s}))), "pixel (4,7) sample 0: flags 0x10001 have unknown bits 0x10000");
}

TEST(Validate, ReportsCoverageCountWithoutTheAdditiveBit) {
  DeepSample s = point(2, 0.5f);
  s.flags = SampleFlags(0x8001);  // count 128, hard surface, additive bit missing
  EXPECT_EQ(onlyIssue(validate(image({s}))),
            "pixel (4,7) sample 0: flags 0x8001: coverage count 128 without the additive bit 0x4");
  s.flags = SampleFlags(0x8005);
  EXPECT_TRUE(validate(image({s})).ok());
}

TEST(Validate, ReportsUnsortedSamplesOnlyWhenTidyIsClaimed) {
  const std::vector<DeepSample> v = {point(3, 0.5f), point(2, 0.5f)};
  EXPECT_TRUE(validate(image(v, false)).ok());
  EXPECT_EQ(onlyIssue(validate(image(v, true))),
            "pixel (4,7) sample 1: not sorted: (z, zBack) (2, 2) after (3, 3) in a tidy image");
}

TEST(Validate, ReportsOverlapInATidyImage) {
  const std::vector<DeepSample> v = {volume(1, 3, 0.5f), point(2, 0.5f)};
  EXPECT_TRUE(validate(image(v, false)).ok());
  EXPECT_EQ(onlyIssue(validate(image(v, true))),
            "pixel (4,7) sample 1: overlaps an earlier sample: z 2 < its zBack 3 in a shared subpixel of a tidy image");
}

TEST(Validate, SamplesOnDisjointSubpixelsDoNotOverlap) {
  DeepSample left = volume(1, 3, 0.5f), right = volume(2, 4, 0.5f);
  left.mask = kLeftHalfMask;
  right.mask = kRightHalfMask;
  EXPECT_TRUE(validate(image({left, right}, true)).ok());
  right.mask = deepref::deep::SubpixelMask();  // 0 covers every subpixel, the left half too
  EXPECT_EQ(validate(image({left, right}, true)).issueCount, 1u);
}

TEST(Validate, KeepsAtMostMaxIssuesTextsButCountsAll) {
  const ValidationReport r = validate(image({point(1, 2), point(2, 3), point(3, 4)}), 2);
  EXPECT_EQ(r.issueCount, 3u);
  ASSERT_EQ(r.issues.size(), 2u);
  EXPECT_EQ(r.issues[1].sample, 1);
  EXPECT_FALSE(r.ok());
}

TEST(Validate, AcceptsOpenExrsOwnTidyTestImageAndCatchesASwap) {
  DEEPREF_REQUIRE_TESTDATA("openexr/src/test/bin/test_images/42.deep.exr");
  DeepImage img = deepref::deep::exr::readDeep(deepref::testing::testdata("openexr/src/test/bin/test_images/42.deep.exr"));
  ASSERT_TRUE(img.tidy());  // its header says deepImageState TIDY
  EXPECT_TRUE(validate(img).ok());
  // Swap the first two samples of the first pixel holding two at different depths.
  for (size_t p = 0; p < img.pixelCount(); ++p) {
    deepref::deep::PixelRef px = img.pixel(p);
    if (px.count < 2 || px.samples[0].z == px.samples[1].z) continue;
    std::swap(px.samples[0], px.samples[1]);
    const ValidationReport r = validate(img);
    ASSERT_EQ(r.issueCount, 1u);
    EXPECT_NE(r.issues[0].message.find("not sorted"), std::string::npos) << r.issues[0].message;
    return;
  }
  FAIL() << "no pixel with two samples";
}

}  // namespace
