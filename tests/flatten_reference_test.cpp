// Real deep files without masks (Weta's v2 scene, OpenEXR's test images,
// Arnold's deepalpha): the exact flattener must agree with an independent,
// plainly written OpenEXR tidy (split at every boundary with log
// interpolation, merge coincident pieces, "over" front to back), and the
// legacy flattener with OpenEXR's own CompositeDeepScanLine. The references
// read the files through OpenEXR directly, not through deepref's reader.
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfCompositeDeepScanLine.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineInputPart.h>
#include <OpenEXR/ImfDeepTiledInputPart.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfPartType.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "tests/test_support.h"

namespace {

namespace dd = deepref::deep;

struct RefSample {
  double z, zBack, a, c[3];
};

/// Every pixel's samples as OpenEXR's own deep reader delivers them (FLOAT slices).
struct RefImage {
  int minX = 0, minY = 0, width = 0, height = 0;
  std::vector<std::vector<RefSample>> pixels;
};

template <bool kTiled, class Part>
void readChannels(Part& part, const Imf::Header& header, RefImage& out) {
  const Imath::Box2i dw = header.dataWindow();
  out.minX = dw.min.x;
  out.minY = dw.min.y;
  out.width = dw.max.x - dw.min.x + 1;
  out.height = dw.max.y - dw.min.y + 1;
  const size_t n = static_cast<size_t>(out.width) * out.height;
  const ptrdiff_t origin = static_cast<ptrdiff_t>(dw.min.x) + static_cast<ptrdiff_t>(dw.min.y) * out.width;
  std::vector<unsigned> counts(n);
  Imf::DeepFrameBuffer fb;
  fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data() - origin),
                                       sizeof(unsigned), sizeof(unsigned) * out.width));
  const char* names[] = {"R", "G", "B", "A", "Z", "ZBack"};
  std::vector<std::vector<float>> values(6);
  std::vector<std::vector<float*>> pointers(6, std::vector<float*>(n));
  // Every slice goes in before the counts are read (setting a new frame buffer
  // forgets them); the pointer tables are filled once the counts are known.
  for (int ch = 0; ch < 6; ++ch) {
    if (!header.channels().findChannel(names[ch])) continue;
    fb.insert(names[ch], Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(pointers[ch].data() - origin),
                                        sizeof(float*), sizeof(float*) * out.width, sizeof(float)));
  }
  part.setFrameBuffer(fb);
  if constexpr (kTiled) {
    part.readPixelSampleCounts(0, part.numXTiles(0) - 1, 0, part.numYTiles(0) - 1);
  } else {
    part.readPixelSampleCounts(dw.min.y, dw.max.y);
  }
  size_t total = 0;
  for (unsigned c : counts) total += c;
  for (int ch = 0; ch < 6; ++ch) {
    if (!header.channels().findChannel(names[ch])) continue;
    values[ch].resize(total);
    size_t offset = 0;
    for (size_t p = 0; p < n; ++p) {
      pointers[ch][p] = values[ch].data() + offset;
      offset += counts[p];
    }
  }
  if constexpr (kTiled) {
    part.readTiles(0, part.numXTiles(0) - 1, 0, part.numYTiles(0) - 1);
  } else {
    part.readPixels(dw.min.y, dw.max.y);
  }
  out.pixels.assign(n, {});
  size_t offset = 0;
  for (size_t p = 0; p < n; ++p) {
    for (unsigned s = 0; s < counts[p]; ++s, ++offset) {
      auto get = [&](int ch) { return values[ch].empty() ? 0.0 : static_cast<double>(values[ch][offset]); };
      RefSample r{get(4), values[5].empty() ? get(4) : get(5), get(3), {get(0), get(1), get(2)}};
      out.pixels[p].push_back(r);
    }
  }
}

RefImage readWithOpenExr(const std::string& path) {
  Imf::MultiPartInputFile file(path.c_str());
  const Imf::Header& header = file.header(0);
  RefImage out;
  if (header.type() == Imf::DEEPTILE) {
    Imf::DeepTiledInputPart part(file, 0);
    readChannels<true>(part, header, out);
  } else {
    Imf::DeepScanLineInputPart part(file, 0);
    readChannels<false>(part, header, out);
  }
  return out;
}

/// OpenEXR's merge of two coincident samples (Hillman, "The Theory of OpenEXR Deep Samples").
RefSample mergeTwo(const RefSample& x, const RefSample& y) {
  RefSample m = x;
  m.a = x.a + y.a - x.a * y.a;
  for (int i = 0; i < 3; ++i) {
    if (x.a == 1.0 && y.a == 1.0) {
      m.c[i] = (x.c[i] + y.c[i]) / 2.0;
    } else if (x.a == 1.0) {
      m.c[i] = x.c[i];
    } else if (y.a == 1.0) {
      m.c[i] = y.c[i];
    } else {
      const double ux = -std::log1p(-x.a), uy = -std::log1p(-y.a);
      const double vx = x.a > 0 ? ux / x.a : 1.0, vy = y.a > 0 ? uy / y.a : 1.0;
      const double scale = ux + uy > 0 ? m.a / (ux + uy) : 1.0;
      m.c[i] = (x.c[i] * vx + y.c[i] * vy) * scale;
    }
  }
  return m;
}

/// The independent tidy + flatten of one pixel, in double precision.
std::vector<double> tidyFlatten(const std::vector<RefSample>& samples) {
  std::vector<double> cuts;
  for (const RefSample& s : samples) {
    cuts.push_back(s.z);
    cuts.push_back(s.zBack);
  }
  std::sort(cuts.begin(), cuts.end());
  // 1. Split every volume at every boundary strictly inside it (log interpolation).
  std::map<std::pair<double, double>, std::vector<RefSample>> pieces;
  for (const RefSample& s : samples) {
    if (!(s.z < s.zBack)) {
      pieces[{s.z, s.z}].push_back(s);
      continue;
    }
    std::vector<double> ends = {s.z};
    for (double c : cuts)
      if (c > s.z && c < s.zBack && c != ends.back()) ends.push_back(c);
    ends.push_back(s.zBack);
    for (size_t i = 0; i + 1 < ends.size(); ++i) {
      const double f = (ends[i + 1] - ends[i]) / (s.zBack - s.z);
      RefSample p = s;
      p.z = ends[i];
      p.zBack = ends[i + 1];
      p.a = s.a >= 1.0 ? 1.0 : 1.0 - std::pow(1.0 - s.a, f);
      for (int c = 0; c < 3; ++c) p.c[c] = s.a > 0 ? s.c[c] * p.a / s.a : s.c[c] * f;
      pieces[{p.z, p.zBack}].push_back(p);
    }
  }
  // 2. Merge coincident pieces, 3. "over" front to back (the map is in (z, zBack) order).
  std::vector<double> rgba(4, 0.0);
  double t = 1.0;
  for (const auto& entry : pieces) {
    RefSample m = entry.second.front();
    for (size_t i = 1; i < entry.second.size(); ++i) m = mergeTwo(m, entry.second[i]);
    for (int c = 0; c < 3; ++c) rgba[c] += t * m.c[c];
    rgba[3] += t * m.a;
    t *= 1.0 - m.a;
  }
  return rgba;
}

struct RealFile {
  const char* path;
  int coincidentPixels;  ///< pixels holding two samples at exactly the same Z (-1: not counted)
  bool scanline;
};

const RealFile kRealFiles[] = {
    {"openexr-images/v2/LowResLeftView/Balls.exr", 15, true},
    {"openexr-images/v2/LowResLeftView/Leaves.exr", 38, true},
    {"openexr-images/v2/LowResLeftView/Trunks.exr", 33, true},
    {"openexr/src/test/bin/test_images/11.deep.exr", -1, true},
    {"openexr/src/test/bin/test_images/42.deep.exr", -1, true},
    {"openexr/src/test/bin/test_images/64.deep.exr", -1, true},
    {"openexr/src/test/bin/test_images/objectid.deep.exr", -1, true},
    {"OpenImageIO/testsuite/oiiotool-deep/src/deepalpha.exr", -1, false},
};

/// Names the file in test listings (instead of a byte dump).
void PrintTo(const RealFile& f, std::ostream* os) { *os << f.path; }

class RealDeepFile : public ::testing::TestWithParam<RealFile> {};

TEST_P(RealDeepFile, ExactFlattenEqualsAnIndependentTidy) {
  const RealFile& file = GetParam();
  DEEPREF_REQUIRE_TESTDATA(file.path);
  const std::string path = deepref::testing::testdata(file.path);
  const RefImage ref = readWithOpenExr(path);
  const dd::DeepImage image = dd::exr::readDeep(path);
  const dd::FlatImage exact = dd::flattenImage(image, dd::FlattenMode::kExact);
  const dd::FlatImage legacy = dd::flattenImage(image, dd::FlattenMode::kLegacy);
  ASSERT_EQ(exact.width(), ref.width);
  ASSERT_EQ(exact.height(), ref.height);
  int bad = 0, coincident = 0, legacyWrong = 0, legacyWrongElsewhere = 0;
  double maxLegacyError = 0.0;
  for (int y = 0; y < ref.height; ++y) {
    for (int x = 0; x < ref.width; ++x) {
      const int ax = ref.minX + x, ay = ref.minY + y;
      const std::vector<RefSample>& px = ref.pixels[static_cast<size_t>(y) * ref.width + x];
      const std::vector<double> want = tidyFlatten(px);
      double exactError = 0.0, legacyError = 0.0;
      for (int c = 0; c < 4; ++c) {
        exactError = std::max(exactError, std::fabs(static_cast<double>(exact.at(ax, ay, c)) - want[c]));
        legacyError = std::max(legacyError, std::fabs(static_cast<double>(legacy.at(ax, ay, c)) - want[c]));
      }
      if (exactError > 1e-5 && ++bad <= 5)
        ADD_FAILURE() << file.path << " pixel (" << ax << "," << ay << ") differs from the tidy by " << exactError;
      bool hasCoincident = false;
      for (size_t i = 0; i < px.size(); ++i)
        for (size_t j = i + 1; j < px.size(); ++j) hasCoincident |= px[i].z == px[j].z;
      coincident += hasCoincident;
      if (legacyError > 1e-5) {
        ++legacyWrong;
        legacyWrongElsewhere += !hasCoincident;
      }
      maxLegacyError = std::max(maxLegacyError, legacyError);
    }
  }
  EXPECT_EQ(bad, 0) << file.path;
  if (file.coincidentPixels >= 0) {
    // Teeth: the same 1e-5 comparison fails the legacy "over" on these files, only ever
    // on pixels with coincident samples (the README's count), and by up to about 0.014.
    // (Coincident samples of equal unpremultiplied colour merge and "over" alike, so not
    // every coincident pixel shows a difference.)
    EXPECT_EQ(coincident, file.coincidentPixels) << file.path;
    EXPECT_GT(legacyWrong, file.coincidentPixels / 2) << file.path;
    EXPECT_EQ(legacyWrongElsewhere, 0) << file.path;
    EXPECT_GT(maxLegacyError, 0.005) << file.path;
  }
}

TEST_P(RealDeepFile, LegacyFlattenEqualsOpenExrCompositeDeepScanLine) {
  const RealFile& file = GetParam();
  if (!file.scanline) GTEST_SKIP() << "CompositeDeepScanLine reads scanline files only";
  DEEPREF_REQUIRE_TESTDATA(file.path);
  const std::string path = deepref::testing::testdata(file.path);
  Imf::MultiPartInputFile input(path.c_str());
  Imf::DeepScanLineInputPart part(input, 0);
  Imf::CompositeDeepScanLine composite;
  composite.addSource(&part);
  const Imath::Box2i dw = composite.dataWindow();
  const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
  std::vector<float> rgba(static_cast<size_t>(w) * h * 4, 0.0f);
  Imf::FrameBuffer fb;
  const char* names[] = {"R", "G", "B", "A"};
  const ptrdiff_t origin = (static_cast<ptrdiff_t>(dw.min.x) + static_cast<ptrdiff_t>(dw.min.y) * w) * 4;
  for (int c = 0; c < 4; ++c)
    fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(rgba.data() - origin + c), 4 * sizeof(float),
                                   4 * sizeof(float) * w));
  composite.setFrameBuffer(fb);
  composite.readPixels(dw.min.y, dw.max.y);

  const dd::FlatImage legacy = dd::flattenImage(dd::exr::readDeep(path), dd::FlattenMode::kLegacy);
  int bad = 0;
  for (int y = dw.min.y; y <= dw.max.y; ++y) {
    for (int x = dw.min.x; x <= dw.max.x; ++x) {
      for (int c = 0; c < 4; ++c) {
        const float want = rgba[(static_cast<size_t>(y - dw.min.y) * w + (x - dw.min.x)) * 4 + c];
        // OpenEXR composites in float, we in double: a few float ulps apart.
        const float got = legacy.dataWindow.contains(x, y) ? legacy.at(x, y, c) : 0.0f;
        if (std::fabs(got - want) > 2e-6f && ++bad <= 5)
          ADD_FAILURE() << file.path << " pixel (" << x << "," << y << ") channel " << names[c] << ": " << got
                        << " vs OpenEXR " << want;
      }
    }
  }
  EXPECT_EQ(bad, 0) << file.path;
}

INSTANTIATE_TEST_SUITE_P(Files, RealDeepFile, ::testing::ValuesIn(kRealFiles),
                         [](const ::testing::TestParamInfo<RealFile>& info) {
                           std::string name = info.param.path;
                           name = name.substr(name.rfind('/') + 1);
                           name = name.substr(0, name.find('.'));
                           return name == "11" || name == "42" || name == "64" ? "Image" + name : name;
                         });

}  // namespace
