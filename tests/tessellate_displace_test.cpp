// Displacement along the normal: the noise's analytic properties, exact offsets
// for a constant texture, noise offsets along the undisplaced normal, the bound.
#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "renderer/tessellate/displace.h"
#include "tests/tessellate_meshes.h"

namespace {

using namespace deepref::renderer;
using deepref::testing::cubeMesh;

TEST(GradientNoise, IsZeroOnTheLatticeBoundedAndNotFlat) {
  for (int x = -3; x <= 3; ++x)
    for (int y = -3; y <= 3; ++y)
      for (int z = -3; z <= 3; ++z) EXPECT_EQ(gradientNoise(glm::vec3(x, y, z)), 0.0f);
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const glm::vec3 p(0.37f * i, 0.11f * i + 0.5f, -0.23f * i + 0.25f);
    const float v = gradientNoise(p);
    EXPECT_LE(std::fabs(v), 1.0f);
    // Continuity: a 1e-4 step changes the value by little (gradient magnitude < ~4).
    EXPECT_LT(std::fabs(gradientNoise(p + glm::vec3(1e-4f)) - v), 2e-3f);
    sum += v;
    sum2 += double(v) * v;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_LT(std::fabs(mean), 0.05);
  EXPECT_GT(sd, 0.1);
}

DicedMesh diceCube(const Mesh& m) {
  DicingParams params;
  params.mode = DicingParams::Mode::kUniform;
  DicingBudget budget;
  static std::vector<Texture> textures;
  Texture t;
  t.name = "quarter";
  t.width = t.height = 2;
  t.texels.assign(4, glm::vec4(0.25f, 0, 0, 1));
  textures = {t};
  params.textures = &textures;
  return dice(m, params, budget);
}

Mesh cubeWithUVs() {
  Mesh m = cubeMesh();
  for (const glm::vec3& p : m.positions) m.uv0.emplace_back(0.5f + 0.25f * p.x, 0.5f + 0.25f * p.y);
  m.subdivision.level = 3;
  return m;
}

// A texture whose red is 0.25 everywhere and amplitude 0.4: every point moves by
// exactly 0.1 along its limit normal; the offset surface keeps the normals.
TEST(Displace, ConstantTextureOffsetsAlongTheNormal) {
  const Mesh plain = cubeWithUVs();
  Mesh displaced = plain;
  displaced.subdivision.displacementAmplitude = 0.4f;
  displaced.subdivision.displacementTexture = 0;
  const DicedMesh a = diceCube(plain), b = diceCube(displaced);
  ASSERT_EQ(a.positions.size(), b.positions.size());
  for (size_t i = 0; i < a.positions.size(); ++i) {
    const glm::vec3 expected = a.positions[i] + 0.1f * a.normals[i];
    EXPECT_LT(glm::length(b.positions[i] - expected), 1e-5f) << "vertex " << i;
    EXPECT_GT(glm::dot(a.normals[i], b.normals[i]), 0.99f) << "vertex " << i;
  }
  EXPECT_FLOAT_EQ(b.displacementBound, 0.1f);
  EXPECT_FLOAT_EQ(a.displacementBound, 0.0f);
}

TEST(Displace, NoiseMovesByAmplitudeTimesNoiseAndStaysWithinTheBound) {
  const Mesh plain = cubeWithUVs();
  Mesh displaced = plain;
  displaced.subdivision.displacementAmplitude = 0.2f;
  displaced.subdivision.displacementFrequency = 3.0f;
  const DicedMesh a = diceCube(plain), b = diceCube(displaced);
  ASSERT_EQ(a.positions.size(), b.positions.size());
  float largest = 0;
  for (size_t i = 0; i < a.positions.size(); ++i) {
    const glm::vec3 delta = b.positions[i] - a.positions[i];
    const float h = 0.2f * gradientNoise(3.0f * a.positions[i]);
    EXPECT_LT(glm::length(delta - h * a.normals[i]), 1e-5f) << "vertex " << i;
    largest = std::max(largest, glm::length(delta));
    EXPECT_NEAR(glm::length(b.normals[i]), 1.0f, 1e-5f);
  }
  EXPECT_LE(largest, b.displacementBound);
  EXPECT_GT(largest, 0.02f) << "the noise should move something";
}

TEST(Displace, TextureWithoutUVsIsAnError) {
  Mesh m = cubeMesh();
  m.subdivision.level = 1;
  m.subdivision.displacementAmplitude = 0.1f;
  m.subdivision.displacementTexture = 0;
  EXPECT_THROW(diceCube(m), deepref::Error);
  m.subdivision.displacementTexture = 3;
  EXPECT_THROW(diceCube(m), deepref::Error);
}

TEST(SampleRed, BilinearWithWrap) {
  Texture t;
  t.width = 2;
  t.height = 1;
  t.texels = {glm::vec4(0.0f), glm::vec4(1.0f)};
  // Texel centres at u = 0.25 and 0.75; halfway between them is 0.5; with repeat,
  // u = 0 is halfway between the last and the first texel.
  EXPECT_FLOAT_EQ(sampleRed(t, {0.25f, 0.5f}), 0.0f);
  EXPECT_FLOAT_EQ(sampleRed(t, {0.75f, 0.5f}), 1.0f);
  EXPECT_FLOAT_EQ(sampleRed(t, {0.5f, 0.5f}), 0.5f);
  EXPECT_FLOAT_EQ(sampleRed(t, {0.0f, 0.5f}), 0.5f);
  t.wrapS = Texture::Wrap::kClamp;
  EXPECT_FLOAT_EQ(sampleRed(t, {0.0f, 0.5f}), 0.0f);
}

}  // namespace
