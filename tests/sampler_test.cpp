// Tests of renderer/sampler: every ray lands in its own subpixel cell (in the
// mask's bit order, sy from the bottom), times and lens positions are
// stratified (one per stratum), and everything is a pure function of its inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <random>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "common/hash.h"
#include "deep/mask.h"
#include "renderer/camera.h"
#include "renderer/sampler.h"

namespace {

using deepref::deep::SubpixelMask;
using deepref::renderer::PixelSampler;
using deepref::renderer::SubpixelSample;

TEST(PixelSampler, EveryRayLiesInsideItsCell) {
  const PixelSampler sampler(3, 7, 4, 11);
  for (int cell = 0; cell < 64; ++cell)
    for (int r = 0; r < 4; ++r) {
      const SubpixelSample s = sampler.sample(cell, r);
      ASSERT_EQ(s.cell, cell);
      EXPECT_EQ(SubpixelMask::fromRasterPosition(s.fx, s.fy).bits(), uint64_t{1} << cell)
          << "cell " << cell << " ray " << r << " at (" << s.fx << ", " << s.fy << ")";
    }
}

TEST(PixelSampler, CellZeroIsTheLowerLeftInRasterSpace) {
  // Bit 0 = (sx 0, sy 0) = lower-left: raster x in [0, 1/8), raster y (down) in [7/8, 1).
  const SubpixelSample s = PixelSampler(0, 0, 1, 0).sample(0, 0);
  EXPECT_LT(s.fx, 0.125f);
  EXPECT_GE(s.fy, 0.875f);
  const SubpixelSample top = PixelSampler(0, 0, 1, 0).sample(63, 0);  // upper-right
  EXPECT_GE(top.fx, 0.875f);
  EXPECT_LT(top.fy, 0.125f);
}

TEST(PixelSampler, TimesAreStratifiedOverAllRaysOfThePixel) {
  for (int n : {1, 3}) {
    const PixelSampler sampler(5, 2, n, 99);
    std::vector<int> perStratum(static_cast<size_t>(64 * n), 0);
    for (int cell = 0; cell < 64; ++cell)
      for (int r = 0; r < n; ++r) {
        const float t = sampler.sample(cell, r).time;
        ASSERT_GE(t, 0.0f);
        ASSERT_LT(t, 1.0f);
        perStratum[static_cast<size_t>(std::floor(t * 64 * n))]++;
      }
    for (int count : perStratum) EXPECT_EQ(count, 1);
  }
}

TEST(PixelSampler, LensSamplesAreStratifiedOnAnEightByEightGrid) {
  const PixelSampler sampler(1, 1, 1, 5);
  std::vector<int> perStratum(64, 0);
  for (int cell = 0; cell < 64; ++cell) {
    const SubpixelSample s = sampler.sample(cell, 0);
    perStratum[static_cast<size_t>(std::floor(s.lensV * 8) * 8 + std::floor(s.lensU * 8))]++;
  }
  for (int count : perStratum) EXPECT_EQ(count, 1);
}

TEST(PixelSampler, TimeIsNotTiedToTheCell) {
  // The per-pixel permutation decorrelates time from position: with the
  // identity (cell k -> stratum k) the time would rise with the cell index.
  const PixelSampler a(0, 0, 1, 0), b(1, 0, 1, 0);
  int same = 0, ordered = 0;
  for (int cell = 0; cell < 64; ++cell) {
    same += std::floor(a.sample(cell, 0).time * 64) == std::floor(b.sample(cell, 0).time * 64);
    ordered += static_cast<int>(std::floor(a.sample(cell, 0).time * 64)) == cell;
  }
  EXPECT_LT(same, 16);
  EXPECT_LT(ordered, 16);
}

TEST(PixelSampler, IsAPureFunctionOfPixelIndexAndSeed) {
  const PixelSampler a(12, 34, 2, 7), b(12, 34, 2, 7), c(12, 34, 2, 8);
  int differ = 0;
  for (int cell = 0; cell < 64; ++cell)
    for (int r = 0; r < 2; ++r) {
      const SubpixelSample x = a.sample(cell, r), y = b.sample(cell, r), z = c.sample(cell, r);
      EXPECT_EQ(x.fx, y.fx);
      EXPECT_EQ(x.fy, y.fy);
      EXPECT_EQ(x.time, y.time);
      EXPECT_EQ(x.lensU, y.lensU);
      EXPECT_EQ(x.lensV, y.lensV);
      differ += x.fx != z.fx;
    }
  EXPECT_GT(differ, 100);  // another seed moves (almost) every ray
}

uint32_t bitsOf(float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

// The render loop's batch paths (samplePixel without lens samples, generatePixel's static
// pinhole loop with its terms hoisted and power-of-two divisions as products) give the bits
// of the one-at-a-time sample() and generate().
TEST(PixelSampler, WithoutLensSamplesEveryOtherNumberIsTheSame) {
  for (int n : {1, 2, 3, 4, 5}) {
    PixelSampler full(0, 0, n, 9), pinhole(0, 0, n, 9);
    pinhole.setLensSamples(false);
    std::vector<SubpixelSample> a(static_cast<size_t>(64 * n)), b(a.size());
    for (int pixel = 0; pixel < 6; ++pixel) {
      full.moveTo(pixel * 37, 5 - pixel);
      pinhole.moveTo(pixel * 37, 5 - pixel);
      full.samplePixel(a.data());
      pinhole.samplePixel(b.data());
      for (size_t i = 0; i < a.size(); ++i) {
        const SubpixelSample one = full.sample(a[i].cell, a[i].ray);
        ASSERT_EQ(bitsOf(a[i].time), bitsOf(one.time)) << "n " << n << " ray " << i;
        ASSERT_EQ(bitsOf(a[i].lensV), bitsOf(one.lensV)) << "n " << n << " ray " << i;
        ASSERT_EQ(bitsOf(b[i].fx), bitsOf(a[i].fx));
        ASSERT_EQ(bitsOf(b[i].fy), bitsOf(a[i].fy));
        ASSERT_EQ(bitsOf(b[i].time), bitsOf(a[i].time)) << "n " << n << " ray " << i;
        ASSERT_EQ(b[i].lensU, 0.5f);
      }
    }
  }
}

// The sampler as sampler.h describes it, written out here with the one-at-a-time order of
// operations (each Fisher-Yates choice hashed just before its swap; every division a
// division): the independent reference of the batch paths and their AVX2 builds.
class ReferenceSampler {
 public:
  ReferenceSampler(int x, int y, int raysPerCell, uint32_t seed, bool lens)
      : x_(x), y_(y), rays_(raysPerCell), seed_(seed), lens_(lens), time_(permutation(6)), lensStrata_(permutation(7)) {}

  SubpixelSample sample(int cell, int ray) const {
    const uint32_t h = deepref::renderer::sampleHash(uint32_t(x_), uint32_t(y_), uint32_t(cell), uint32_t(ray), 0, seed_);
    auto jitter = [h](uint32_t dimension) {
      return float(deepref::mix32(h ^ (dimension * 0x632be5abU)) >> 8) * (1.0f / 16777216.0f);
    };
    auto below = [](float v, float edge) { return std::min(v, std::nextafter(edge, 0.0f)); };
    SubpixelSample s;
    s.cell = cell;
    s.ray = ray;
    const int sx = cell % 8, row = 7 - cell / 8;
    s.fx = below((float(sx) + jitter(1)) * 0.125f, float(sx + 1) * 0.125f);
    s.fy = below((float(row) + jitter(2)) * 0.125f, float(row + 1) * 0.125f);
    const size_t index = size_t(cell) * size_t(rays_) + size_t(ray);
    s.time = below((float(time_[index]) + jitter(3)) / float(64 * rays_), 1.0f);
    if (lens_) {
      const int stratum = lensStrata_[index];
      s.lensU = below((float(stratum % 8) + jitter(4)) * 0.125f, 1.0f);
      s.lensV = below((float(stratum / 8) + jitter(5)) / float(8 * rays_), 1.0f);
    }
    return s;
  }

 private:
  std::vector<int> permutation(uint32_t dimension) const {
    const int n = 64 * rays_;
    std::vector<int> p(size_t(n), 0);
    for (int i = 0; i < n; ++i) p[size_t(i)] = i;
    const uint32_t pixel = deepref::renderer::sampleHash(uint32_t(x_), uint32_t(y_), 0xFFFFu, 0, dimension, seed_);
    for (int i = n - 1; i > 0; --i) {
      const uint32_t h = deepref::mix32(pixel ^ (uint32_t(i) * 0x9e3779b9U));
      std::swap(p[size_t(i)], p[size_t((uint64_t(h) * uint64_t(i + 1)) >> 32)]);
    }
    return p;
  }
  int x_, y_, rays_;
  uint32_t seed_;
  bool lens_;
  std::vector<int> time_, lensStrata_;
};

void expectSameSample(const SubpixelSample& got, const SubpixelSample& want, const std::string& where, size_t ray) {
  ASSERT_EQ(got.cell, want.cell) << where << " ray " << ray;
  ASSERT_EQ(got.ray, want.ray) << where << " ray " << ray;
  const float g[5] = {got.fx, got.fy, got.time, got.lensU, got.lensV};
  const float w[5] = {want.fx, want.fy, want.time, want.lensU, want.lensV};
  for (int k = 0; k < 5; ++k) ASSERT_EQ(bitsOf(g[k]), bitsOf(w[k])) << where << " ray " << ray << " field " << k;
}

// samplePixel() and sample(), on the CPU's build of the hashing loops (AVX2 where it has it)
// and on the plain one, against the reference: pixels at and near the int limits, negative
// and random ones, seeds 0, ~0 and random, 1 to 255 rays per cell, lens samples on and off,
// one sampler moved from pixel to pixel as the render loop does.
TEST(PixelSampler, BothBuildsOfTheLoopsGiveTheReferenceBits) {
  if (!deepref::renderer::avx2Loops()) std::printf("note: this CPU has no AVX2: only the plain build runs\n");
  std::mt19937 random(12);
  std::vector<std::pair<int, int>> pixels = {{0, 0},       {-1, -1},      {INT_MAX, INT_MIN}, {INT_MIN, INT_MAX},
                                             {INT_MAX, 0}, {-7, INT_MAX}, {INT_MIN + 1, 3}};
  for (int i = 0; i < 6; ++i) pixels.push_back({int(random()), int(random())});
  for (int raysPerCell : {1, 2, 3, 4, 7, 255})
    for (uint32_t seed : {0u, ~0u, uint32_t(random())})
      for (bool lens : {true, false})
        for (bool avx2 : {true, false}) {
          deepref::renderer::allowAvx2LoopsForTesting(avx2);
          PixelSampler sampler(0, 0, raysPerCell, seed);
          sampler.setLensSamples(lens);
          std::vector<SubpixelSample> out(size_t(sampler.rayCount()));
          for (size_t p = 0; p < (raysPerCell == 255 ? size_t(3) : pixels.size()); ++p) {
            const auto [x, y] = pixels[p];
            sampler.moveTo(x, y);
            sampler.samplePixel(out.data());
            const ReferenceSampler reference(x, y, raysPerCell, seed, lens);
            const std::string where = "pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") rays/cell " +
                                      std::to_string(raysPerCell) + " seed " + std::to_string(seed) +
                                      (lens ? " lens" : " pinhole") + (avx2 ? " cpu build" : " plain build");
            for (size_t i = 0; i < out.size(); ++i) {
              const int cell = int(i) / raysPerCell, ray = int(i) % raysPerCell;
              expectSameSample(out[i], reference.sample(cell, ray), where, i);
              expectSameSample(sampler.sample(cell, ray), out[i], where + " (sample())", i);
              if (HasFatalFailure()) return deepref::renderer::allowAvx2LoopsForTesting(true);
            }
          }
        }
  deepref::renderer::allowAvx2LoopsForTesting(true);
}

TEST(CameraModel, GeneratePixelGivesTheRaysOfGenerate) {
  using deepref::renderer::Camera;
  using deepref::renderer::CameraModel;
  using deepref::renderer::CameraRay;
  struct Case {
    int width, height;
    float znear, zfar, aperture;
  };
  const Case cases[] = {{256, 256, 0.0f, 0.0f, 0.0f}, {320, 180, 0.01f, 100.0f, 0.0f}, {64, 48, 0.5f, 0.0f, 0.0f},
                        {1024, 7, 0.0f, 3.0f, 0.0f},  {33, 64, 0.1f, 0.0f, 0.05f}};
  for (const Case& c : cases) {
    deepref::renderer::Scene scene;
    Camera camera;
    camera.yfov = 0.6f;
    camera.znear = c.znear;
    camera.zfar = c.zfar;
    camera.apertureRadius = c.aperture;
    camera.focusDistance = 3.0f;
    camera.transform = glm::mat4(glm::vec4(0.8f, 0.0f, -0.6f, 0.0f), glm::vec4(0.0f, 1.0f, 0.0f, 0.0f),
                                 glm::vec4(0.6f, 0.0f, 0.8f, 0.0f), glm::vec4(1.5f, -0.25f, 3.0f, 1.0f));
    const CameraModel model(scene, camera, c.width, c.height, {0.0f, 0.0f});
    EXPECT_EQ(model.usesLens(), c.aperture > 0.0f);
    // One ray per cell (one block of the pinhole loop), three (three blocks), and a count
    // that ends inside a block.
    for (const auto& [raysPerCell, count] : {std::pair{1, size_t(64)}, {3, size_t(192)}, {3, size_t(100)}})
    for (const auto& [px, py] : {std::pair{0, 0}, {c.width - 1, c.height - 1}, {c.width / 2, c.height / 3}}) {
      PixelSampler sampler(px, py, raysPerCell, 3);
      std::vector<SubpixelSample> samples(sampler.rayCount());
      std::vector<CameraRay> rays(count);
      sampler.samplePixel(samples.data());
      model.generatePixel(px, py, samples.data(), count, rays.data());
      for (size_t i = 0; i < count; ++i) {
        const SubpixelSample& s = samples[i];
        const CameraRay one = model.generate(float(px) + s.fx, float(py) + s.fy, s.lensU, s.lensV, s.time);
        const float got[9] = {rays[i].origin.x, rays[i].origin.y, rays[i].origin.z, rays[i].direction.x,
                              rays[i].direction.y, rays[i].direction.z, rays[i].depthPerT, rays[i].tnear,
                              rays[i].tfar};
        const float want[9] = {one.origin.x, one.origin.y, one.origin.z, one.direction.x, one.direction.y,
                               one.direction.z, one.depthPerT, one.tnear, one.tfar};
        for (int k = 0; k < 9; ++k)
          ASSERT_EQ(bitsOf(got[k]), bitsOf(want[k]))
              << c.width << "x" << c.height << " ray " << i << " of " << count << " field " << k;
      }
    }
  }
}

// A ray the tracer would refuse, in the second block of a pixel's rays: generatePixel()
// throws as generate() does for it, naming its raster position.
TEST(CameraModel, GeneratePixelRefusesTheRayGenerateRefuses) {
  using deepref::renderer::Camera;
  using deepref::renderer::CameraModel;
  using deepref::renderer::CameraRay;
  deepref::renderer::Scene scene;
  Camera camera;
  camera.name = "wide";
  camera.yfov = 0.6f;
  const CameraModel model(scene, camera, 64, 64, {0.0f, 0.0f});
  PixelSampler sampler(5, 7, 2, 0);
  std::vector<SubpixelSample> samples(sampler.rayCount());
  sampler.samplePixel(samples.data());
  samples[70].fx = 1e30f;  // direction x about 1e30 * tan: beyond 1.8e18
  std::vector<CameraRay> rays(samples.size());
  EXPECT_THROW(model.generate(5.0f + samples[70].fx, 7.0f + samples[70].fy, 0.5f, 0.5f, samples[70].time),
               deepref::Error);
  try {
    model.generatePixel(5, 7, samples.data(), samples.size(), rays.data());
    FAIL() << "no error";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'wide': a ray at raster (1000000"), std::string::npos) << e.what();
  }
  samples[70].fx = 0.25f;  // every ray traceable again: no error
  EXPECT_NO_THROW(model.generatePixel(5, 7, samples.data(), samples.size(), rays.data()));
}

TEST(SquareToDisk, MapsTheSquareOntoTheUnitDisk) {
  float x, y;
  deepref::renderer::squareToDisk(0.5f, 0.5f, x, y);
  EXPECT_EQ(x, 0.0f);
  EXPECT_EQ(y, 0.0f);
  deepref::renderer::squareToDisk(1.0f, 0.5f, x, y);  // right edge middle -> (1, 0)
  EXPECT_NEAR(x, 1.0f, 1e-6f);
  EXPECT_NEAR(y, 0.0f, 1e-6f);
  for (int i = 0; i < 100; ++i) {
    deepref::renderer::squareToDisk(deepref::renderer::sampleHashFloat(i, 0, 0, 0, 1, 0),
                                    deepref::renderer::sampleHashFloat(i, 0, 0, 0, 2, 0), x, y);
    EXPECT_LE(x * x + y * y, 1.0f + 1e-6f);
  }
}

}  // namespace
