// Skins and morph targets against the glTF files' own data: the expected vertices are
// computed here from the accessors read with tinygltf (node TRS, keyframe outputs at key
// times, inverse bind matrices, joints, weights, morph deltas), by the formulas of glTF 2.0
// sections 3.7.2.2 and 3.7.3, independently of renderer/scene/deform.cpp.
#include <gtest/gtest.h>

#include <tiny_gltf.h>

#include <cstring>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "renderer/scene/gltf_loader.h"
#include "tests/test_support.h"

namespace {

using namespace deepref;
using renderer::Scene;

tinygltf::Model readModel(const std::string& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF reader;
  std::string err, warn;
  EXPECT_TRUE(reader.LoadASCIIFromFile(&model, &err, &warn, path)) << err;
  return model;
}

/// Accessor `index` as floats (float, or unsigned byte/short as integers or normalised).
std::vector<float> floats(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  const tinygltf::BufferView& v = m.bufferViews[size_t(a.bufferView)];
  const unsigned char* base = m.buffers[size_t(v.buffer)].data.data() + v.byteOffset + a.byteOffset;
  const int comps = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  const int size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
  const size_t stride = v.byteStride ? v.byteStride : size_t(comps * size);
  std::vector<float> out;
  for (size_t i = 0; i < a.count; ++i)
    for (int c = 0; c < comps; ++c) {
      const unsigned char* p = base + i * stride + size_t(c * size);
      float x = 0;
      if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) std::memcpy(&x, p, 4);
      else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) x = a.normalized ? *p / 255.0f : *p;
      else {
        uint16_t u;
        std::memcpy(&u, p, 2);
        x = a.normalized ? u / 65535.0f : u;
      }
      out.push_back(x);
    }
  return out;
}

/// Local transforms of every node at keyframe `key` of the file's first animation (T * R * S).
std::vector<glm::mat4> localsAtKey(const tinygltf::Model& m, size_t key) {
  std::vector<glm::vec3> t(m.nodes.size(), glm::vec3(0)), s(m.nodes.size(), glm::vec3(1));
  std::vector<glm::quat> r(m.nodes.size(), glm::quat(1, 0, 0, 0));
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const tinygltf::Node& n = m.nodes[i];
    if (n.translation.size() == 3) t[i] = glm::vec3(n.translation[0], n.translation[1], n.translation[2]);
    if (n.scale.size() == 3) s[i] = glm::vec3(n.scale[0], n.scale[1], n.scale[2]);
    if (n.rotation.size() == 4) r[i] = glm::quat(float(n.rotation[3]), float(n.rotation[0]), float(n.rotation[1]), float(n.rotation[2]));
  }
  for (const tinygltf::AnimationChannel& c : m.animations.at(0).channels) {
    const std::vector<float> out = floats(m, m.animations[0].samplers[size_t(c.sampler)].output);
    const size_t i = size_t(c.target_node);
    if (c.target_path == "translation") t[i] = glm::make_vec3(&out[key * 3]);
    if (c.target_path == "scale") s[i] = glm::make_vec3(&out[key * 3]);
    if (c.target_path == "rotation") r[i] = glm::normalize(glm::quat(out[key * 4 + 3], out[key * 4], out[key * 4 + 1], out[key * 4 + 2]));
  }
  std::vector<glm::mat4> local(m.nodes.size());
  for (size_t i = 0; i < m.nodes.size(); ++i)
    local[i] = m.nodes[i].matrix.size() == 16
                   ? glm::mat4(glm::make_mat4(std::vector<float>(m.nodes[i].matrix.begin(), m.nodes[i].matrix.end()).data()))
                   : glm::translate(glm::mat4(1), t[i]) * glm::mat4_cast(r[i]) * glm::scale(glm::mat4(1), s[i]);
  return local;
}

glm::mat4 world(const tinygltf::Model& m, const std::vector<glm::mat4>& local, int node) {
  for (size_t p = 0; p < m.nodes.size(); ++p)
    for (int c : m.nodes[p].children)
      if (c == node) return world(m, local, int(p)) * local[size_t(node)];
  return local[size_t(node)];
}

/// The skinned vertices of mesh 0 (primitive 0) at keyframe `key`, by the specification.
std::vector<glm::vec3> expectedSkinned(const tinygltf::Model& m, size_t key) {
  const tinygltf::Skin& skin = m.skins.at(0);
  const std::vector<glm::mat4> local = localsAtKey(m, key);
  const std::vector<float> ibm = floats(m, skin.inverseBindMatrices);
  const tinygltf::Primitive& p = m.meshes[0].primitives[0];
  const std::vector<float> pos = floats(m, p.attributes.at("POSITION"));
  const std::vector<float> joints = floats(m, p.attributes.at("JOINTS_0"));
  const std::vector<float> weights = floats(m, p.attributes.at("WEIGHTS_0"));
  std::vector<glm::vec3> out;
  for (size_t v = 0; v < pos.size() / 3; ++v) {
    glm::mat4 skinMatrix(0.0f);
    for (size_t i = 0; i < 4; ++i) {
      const size_t j = size_t(joints[v * 4 + i]);
      skinMatrix += weights[v * 4 + i] * (world(m, local, skin.joints[j]) * glm::make_mat4(&ibm[j * 16]));
    }
    out.push_back(glm::vec3(skinMatrix * glm::vec4(glm::make_vec3(&pos[v * 3]), 1.0f)));
  }
  return out;
}

float keyTime(const tinygltf::Model& m, size_t key) {
  return floats(m, m.animations.at(0).samplers.at(0).input).at(key);
}

void expectNear(const std::vector<glm::vec3>& got, const std::vector<glm::vec3>& want, float tol, const char* what) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t v = 0; v < got.size(); ++v)
    for (int c = 0; c < 3; ++c)
      ASSERT_NEAR(got[v][c], want[v][c], tol) << what << " vertex " << v << " axis " << c;
}

/// Skinned vertices of the file's one skinned instance at keys k0 and k1 match the
/// specification, and the two poses differ (the joints move).
void checkSkin(const std::string& file, size_t k0, size_t k1) {
  const std::string path = deepref::testing::testdata("gltf/" + file);
  const tinygltf::Model m = readModel(path);
  const Scene s = renderer::loadGltf(path);
  ASSERT_EQ(s.instances.size(), 1u);
  ASSERT_GE(s.instances[0].skin, 0);
  for (const std::string& w : s.warnings) EXPECT_EQ(w.find("skin"), std::string::npos) << w;
  float moved = 0.0f;
  std::vector<glm::vec3> first;
  for (size_t key : {k0, k1}) {
    std::vector<glm::vec3> p, n;
    s.deformedVertices(s.instances[0], keyTime(m, key), p, n);
    expectNear(p, expectedSkinned(m, key), 1e-5f, file.c_str());
    if (first.empty()) first = p;
    else
      for (size_t v = 0; v < p.size(); ++v) moved = std::max(moved, glm::length(p[v] - first[v]));
  }
  EXPECT_GT(moved, 0.1f) << file << ": the joints should move the vertices between the two keys";
}

TEST(Skin, RiggedSimpleMatchesItsJointMatricesAtTwoKeys) {
  DEEPREF_REQUIRE_TESTDATA("gltf/RiggedSimple.gltf");
  checkSkin("RiggedSimple.gltf", 0, 1);
}

TEST(Skin, SimpleSkinMatchesItsJointMatricesAtTwoKeys) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleSkin.gltf");
  checkSkin("SimpleSkin.gltf", 0, 3);
}

/// base + sum_i weights[i] * target_i, POSITION only.
std::vector<glm::vec3> expectedMorph(const tinygltf::Model& m, const std::vector<float>& weights) {
  const tinygltf::Primitive& p = m.meshes[0].primitives[0];
  const std::vector<float> base = floats(m, p.attributes.at("POSITION"));
  std::vector<glm::vec3> out;
  for (size_t v = 0; v < base.size() / 3; ++v) out.push_back(glm::make_vec3(&base[v * 3]));
  for (size_t t = 0; t < p.targets.size(); ++t) {
    const std::vector<float> d = floats(m, p.targets[t].at("POSITION"));
    for (size_t v = 0; v < out.size(); ++v) out[v] += weights[t] * glm::make_vec3(&d[v * 3]);
  }
  return out;
}

TEST(Morph, SimpleMorphAtItsDefaultWeightsIsHalfOfEachTarget) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleMorph.gltf");
  const std::string path = deepref::testing::testdata("gltf/SimpleMorph.gltf");
  const tinygltf::Model m = readModel(path);
  Scene s = renderer::loadGltf(path);
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.meshes[0].morphWeights, (std::vector<float>{0.5f, 0.5f}));
  s.nodes[0].weightAnimation = {};  // the still: the mesh's default weights
  std::vector<glm::vec3> p, n;
  s.deformedVertices(s.instances[0], 0.0f, p, n);
  expectNear(p, expectedMorph(m, {0.5f, 0.5f}), 1e-6f, "SimpleMorph");
  EXPECT_GT(glm::length(p[1] - s.meshes[0].positions[1]) + glm::length(p[2] - s.meshes[0].positions[2]), 0.1f);
}

/// The file's weight keyframe `key` (LINEAR, two targets).
std::vector<float> weightsAtKey(const tinygltf::Model& m, size_t key) {
  const std::vector<float> out = floats(m, m.animations[0].samplers[0].output);
  return {out[key * 2], out[key * 2 + 1]};
}

TEST(Morph, AnimatedMorphCubeFollowsItsWeightKeysAndInterpolatesBetween) {
  DEEPREF_REQUIRE_TESTDATA("gltf/AnimatedMorphCube.gltf");
  const std::string path = deepref::testing::testdata("gltf/AnimatedMorphCube.gltf");
  const tinygltf::Model m = readModel(path);
  const Scene s = renderer::loadGltf(path);
  ASSERT_EQ(s.instances.size(), 1u);
  for (size_t key : {size_t(30), size_t(60)}) {
    std::vector<glm::vec3> p, n;
    s.deformedVertices(s.instances[0], keyTime(m, key), p, n);
    expectNear(p, expectedMorph(m, weightsAtKey(m, key)), 1e-5f, "AnimatedMorphCube");
  }
  // Half-way between keys 30 and 31, LINEAR gives the mean of their weights.
  const float t = 0.5f * (keyTime(m, 30) + keyTime(m, 31));
  const std::vector<float> a = weightsAtKey(m, 30), b = weightsAtKey(m, 31);
  std::vector<glm::vec3> p, n;
  s.deformedVertices(s.instances[0], t, p, n);
  expectNear(p, expectedMorph(m, {0.5f * (a[0] + b[0]), 0.5f * (a[1] + b[1])}), 1e-5f, "AnimatedMorphCube mid");
  const std::vector<float> w = s.morphWeights(s.instances[0], t);
  EXPECT_NEAR(w[0], 0.5f * (a[0] + b[0]), 1e-6f);
}

}  // namespace
