// Scene::worldTransform, isAnimated, animationRange and sampleChannel on small
// hand-built node hierarchies; every expected number is worked out by hand in
// the comment beside it.
#include <cmath>

#include <gtest/gtest.h>

#include "renderer/scene/scene.h"

namespace {

using deepref::renderer::AnimationChannel;
using deepref::renderer::Interpolation;
using deepref::renderer::Node;
using deepref::renderer::Scene;

glm::vec3 apply(const glm::mat4& m, const glm::vec3& p) { return glm::vec3(m * glm::vec4(p, 1.0f)); }

TEST(SceneAnimation, ComposesParentThenChildTrs) {
  Scene s;
  s.nodes.resize(2);
  // Parent: translate (10,0,0), rotate 90 degrees about +Z (q = (0,0,sin45,cos45)), scale 2.
  s.nodes[0].translation = glm::vec3(10, 0, 0);
  s.nodes[0].rotation = glm::quat(std::sqrt(0.5f), 0, 0, std::sqrt(0.5f));
  s.nodes[0].scale = glm::vec3(2.0f);
  // Child: translate (1,0,0).
  s.nodes[1].parent = 0;
  s.nodes[1].translation = glm::vec3(1, 0, 0);
  // Child origin: local (1,0,0) -> scale 2 -> (2,0,0) -> rotate -> (0,2,0) -> +(10,0,0).
  const glm::vec3 o = apply(s.worldTransform(1, 0.0f), glm::vec3(0));
  EXPECT_NEAR(o.x, 10.0f, 1e-5f);
  EXPECT_NEAR(o.y, 2.0f, 1e-5f);
  EXPECT_NEAR(o.z, 0.0f, 1e-5f);
  // Point (0,1,0) in the child: (1,1,0) in the parent -> (2,2,0) -> (-2,2,0) -> (8,2,0).
  const glm::vec3 p = apply(s.worldTransform(1, 0.0f), glm::vec3(0, 1, 0));
  EXPECT_NEAR(p.x, 8.0f, 1e-5f);
  EXPECT_NEAR(p.y, 2.0f, 1e-5f);
  EXPECT_FALSE(s.isAnimated(1));
  EXPECT_EQ(s.animationRange(), glm::vec2(0.0f));
}

TEST(SceneAnimation, UsesStaticMatrixNodes) {
  Scene s;
  s.nodes.resize(2);
  s.nodes[0].hasMatrix = true;
  s.nodes[0].matrix = glm::mat4(1.0f);
  s.nodes[0].matrix[3] = glm::vec4(0, 0, -5, 1);  // column 3: translation (0,0,-5)
  s.nodes[1].parent = 0;
  s.nodes[1].scale = glm::vec3(3.0f);
  // (1,1,1) scaled by 3 then moved by (0,0,-5): (3,3,-2).
  const glm::vec3 p = apply(s.worldTransform(1, 7.0f), glm::vec3(1));
  EXPECT_FLOAT_EQ(p.x, 3.0f);
  EXPECT_FLOAT_EQ(p.z, -2.0f);
}

TEST(SceneAnimation, AnimatedParentMovesStaticChild) {
  Scene s;
  s.nodes.resize(3);
  AnimationChannel c;
  c.path = AnimationChannel::Path::kTranslation;
  c.times = {1.0f, 3.0f};
  c.values = {glm::vec4(0, 0, 0, 0), glm::vec4(4, 0, 0, 0)};
  s.nodes[0].animation.push_back(c);
  s.nodes[1].parent = 0;
  s.nodes[1].translation = glm::vec3(0, 1, 0);
  // Linear: at t = 2, halfway, x = 2; the child adds (0,1,0).
  const glm::vec3 o = apply(s.worldTransform(1, 2.0f), glm::vec3(0));
  EXPECT_FLOAT_EQ(o.x, 2.0f);
  EXPECT_FLOAT_EQ(o.y, 1.0f);
  // Clamped outside [1, 3].
  EXPECT_FLOAT_EQ(apply(s.worldTransform(1, 0.0f), glm::vec3(0)).x, 0.0f);
  EXPECT_FLOAT_EQ(apply(s.worldTransform(1, 9.0f), glm::vec3(0)).x, 4.0f);
  EXPECT_TRUE(s.isAnimated(1));
  EXPECT_FALSE(s.isAnimated(2));
  EXPECT_EQ(s.animationRange(), glm::vec2(1.0f, 3.0f));
}

TEST(SceneAnimation, StepHoldsTheEarlierKey) {
  AnimationChannel c;
  c.path = AnimationChannel::Path::kScale;
  c.interpolation = Interpolation::kStep;
  c.times = {0.0f, 1.0f, 2.0f};
  c.values = {glm::vec4(1), glm::vec4(5), glm::vec4(9)};
  EXPECT_EQ(deepref::renderer::sampleChannel(c, 0.99f).x, 1.0f);
  EXPECT_EQ(deepref::renderer::sampleChannel(c, 1.0f).x, 5.0f);
  EXPECT_EQ(deepref::renderer::sampleChannel(c, 1.5f).x, 5.0f);
  EXPECT_EQ(deepref::renderer::sampleChannel(c, 2.5f).x, 9.0f);
}

TEST(SceneAnimation, SlerpTakesTheShorterArc) {
  AnimationChannel c;
  c.path = AnimationChannel::Path::kRotation;
  c.times = {0.0f, 1.0f};
  // Identity, then a 90 degree turn about +Z stored with a negated sign
  // (-(0,0,s,s), s = sqrt(1/2): the same rotation). Halfway must be +45 degrees,
  // not the long way round (-135 degrees).
  const float h = std::sqrt(0.5f);
  c.values = {glm::vec4(0, 0, 0, 1), glm::vec4(0, 0, -h, -h)};
  const glm::vec4 q = deepref::renderer::sampleChannel(c, 0.5f);
  // 45 degrees about Z: (0, 0, sin 22.5, cos 22.5) up to sign.
  const float sign = q.w < 0 ? -1.0f : 1.0f;
  EXPECT_NEAR(sign * q.z, std::sin(float(M_PI) / 8), 1e-6f);
  EXPECT_NEAR(sign * q.w, std::cos(float(M_PI) / 8), 1e-6f);
}

TEST(SceneAnimation, BoundsCoverTransformedInstances) {
  Scene s;
  s.nodes.resize(1);
  s.nodes[0].translation = glm::vec3(0, 0, -10);
  s.meshes.resize(1);
  s.meshes[0].positions = {glm::vec3(-1, -2, 0), glm::vec3(1, 2, 3)};
  s.instances.push_back({"a", 0, 0, 1, false});
  glm::vec3 lo, hi;
  ASSERT_TRUE(s.worldBounds(0.0f, lo, hi));
  EXPECT_EQ(lo, glm::vec3(-1, -2, -10));
  EXPECT_EQ(hi, glm::vec3(1, 2, -7));
  Scene empty;
  EXPECT_FALSE(empty.worldBounds(0.0f, lo, hi));
}

}  // namespace
