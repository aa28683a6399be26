// Skins and morph targets against the glTF files' own data: the expected vertices are
// computed here from the accessors read with tinygltf (node TRS, keyframe outputs at key
// times, inverse bind matrices, joints, weights, morph deltas), by the formulas of glTF 2.0
// sections 3.7.2.2 and 3.7.3, independently of renderer/scene/deform.cpp.
#include <gtest/gtest.h>

#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <utility>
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

/// Skinned vertices of the file's one skinned instance (mesh 0, skin 0) at keys k0 and k1
/// match the specification, and the two poses differ (the joints move).
void checkSkinAt(const std::string& path, const std::string& file, size_t k0, size_t k1) {
  const tinygltf::Model m = readModel(path);
  const Scene s = renderer::loadGltf(path);
  size_t skinned = 0, index = 0;
  for (size_t i = 0; i < s.instances.size(); ++i)
    if (s.instances[i].skin >= 0) ++skinned, index = i;
  ASSERT_EQ(skinned, 1u);
  for (const std::string& w : s.warnings) EXPECT_EQ(w.find("skin"), std::string::npos) << w;
  float moved = 0.0f;
  std::vector<glm::vec3> first;
  for (size_t key : {k0, k1}) {
    std::vector<glm::vec3> p, n;
    s.deformedVertices(s.instances[index], keyTime(m, key), p, n);
    expectNear(p, expectedSkinned(m, key), 1e-5f, file.c_str());
    if (first.empty()) first = p;
    else
      for (size_t v = 0; v < p.size(); ++v) moved = std::max(moved, glm::length(p[v] - first[v]));
  }
  EXPECT_GT(moved, 0.1f) << file << ": the joints should move the vertices between the two keys";
}

void checkSkin(const std::string& file, size_t k0, size_t k1) {
  checkSkinAt(deepref::testing::testdata("gltf/" + file), file, k0, k1);
}

TEST(Skin, RiggedSimpleMatchesItsJointMatricesAtTwoKeys) {
  DEEPREF_REQUIRE_TESTDATA("gltf/RiggedSimple.gltf");
  checkSkin("RiggedSimple.gltf", 0, 1);
}

TEST(Skin, SimpleSkinMatchesItsJointMatricesAtTwoKeys) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleSkin.gltf");
  checkSkin("SimpleSkin.gltf", 0, 3);
}

TEST(Skin, ShippedCharacterMatchesItsJointMatricesAtTwoKeys) {
  // scenes/character.gltf (scenes/make_character.py): four joints, four influences per
  // vertex, walking and swaying; keys 3 and 12 (0.3 s and 1.2 s).
  checkSkinAt(std::string(DEEPREF_SOURCE_DIR) + "/scenes/character.gltf", "character.gltf", 3, 12);
  const Scene s = renderer::loadGltf(std::string(DEEPREF_SOURCE_DIR) + "/scenes/character.gltf");
  ASSERT_FALSE(s.meshes.empty());
  EXPECT_EQ(s.meshes[0].influences, 4);
  EXPECT_EQ(s.skins.at(0).joints.size(), 4u);
  size_t fourWay = 0;  // vertices whose four weights are all non-zero
  for (size_t v = 0; v < s.meshes[0].positions.size(); ++v) {
    int nonZero = 0;
    for (int i = 0; i < 4; ++i) nonZero += s.meshes[0].skinWeights[v * 4 + size_t(i)] > 0.0f;
    fourWay += nonZero == 4;
  }
  EXPECT_GT(fourWay, s.meshes[0].positions.size() / 2);
}

/// Appends `bytes` to buffer 0 as a new buffer view and accessor; returns the accessor index.
int addData(tinygltf::Model& m, const void* bytes, size_t size, int componentType, int type, size_t count) {
  std::vector<unsigned char>& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + size);
  m.bufferViews.push_back(view);
  tinygltf::Accessor a;
  a.bufferView = int(m.bufferViews.size() - 1);
  a.componentType = componentType;
  a.type = type;
  a.count = count;
  m.accessors.push_back(a);
  return int(m.accessors.size() - 1);
}

/// A character-like arm: hip (walking forward) -> shoulder -> elbow -> wrist, a strip of
/// 2 x 9 vertices up the arm, every vertex weighted over all four joints (falling off with
/// distance), the shoulder, elbow and wrist waving with LINEAR rotations over 3 keys.
std::string writeWavingArm(const std::string& dir) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.buffers.resize(1);
  const float jointY[4] = {0.0f, 1.0f, 2.0f, 3.0f};
  m.nodes.resize(6);
  for (int j = 0; j < 4; ++j) {
    m.nodes[size_t(j)].name = "joint" + std::to_string(j);
    m.nodes[size_t(j)].translation = {0.0, j == 0 ? 0.0 : 1.0, 0.0};
    if (j < 3) m.nodes[size_t(j)].children = {j + 1};
  }
  m.nodes[4].name = "arm";
  m.nodes[4].mesh = 0;
  m.nodes[4].skin = 0;
  m.nodes[5].name = "root";
  m.nodes[5].children = {0, 4};
  m.scenes.resize(1);
  m.scenes[0].nodes = {5};
  std::vector<float> pos;
  std::vector<uint8_t> joints;
  std::vector<float> weights;
  std::vector<uint16_t> indices;
  for (int r = 0; r < 9; ++r) {
    const float y = 3.0f * float(r) / 8.0f;
    for (int c = 0; c < 2; ++c) {
      pos.insert(pos.end(), {c ? 0.1f : -0.1f, y, 0.0f});
      float w[4], sum = 0;
      for (int j = 0; j < 4; ++j) sum += w[j] = 1.0f / (0.2f + std::fabs(y - jointY[j]));
      for (int j = 0; j < 4; ++j) {
        joints.push_back(uint8_t(j));
        weights.push_back(w[j] / sum);
      }
    }
    if (r < 8)
      for (int k : {0, 1, 3, 0, 3, 2}) indices.push_back(uint16_t(r * 2 + k));
  }
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = addData(m, pos.data(), pos.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 18);
  prim.attributes["JOINTS_0"] = addData(m, joints.data(), joints.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, 18);
  prim.attributes["WEIGHTS_0"] = addData(m, weights.data(), weights.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 18);
  prim.indices = addData(m, indices.data(), indices.size() * 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR, indices.size());
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  m.meshes.resize(1);
  m.meshes[0].primitives.push_back(prim);
  // Bind pose: joint j at (0, j, 0); the inverse bind matrix undoes that translation.
  std::vector<float> ibm;
  for (int j = 0; j < 4; ++j) {
    const glm::mat4 inv = glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, -jointY[j], 0.0f));
    ibm.insert(ibm.end(), glm::value_ptr(inv), glm::value_ptr(inv) + 16);
  }
  tinygltf::Skin skin;
  skin.joints = {0, 1, 2, 3};
  skin.inverseBindMatrices = addData(m, ibm.data(), ibm.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 4);
  m.skins.push_back(skin);
  const float times[3] = {0.0f, 0.5f, 1.0f};
  tinygltf::Animation anim;
  const int input = addData(m, times, sizeof times, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 3);
  m.accessors[size_t(input)].minValues = {0.0};
  m.accessors[size_t(input)].maxValues = {1.0};
  const float walk[9] = {0, 0, 0, 0.3f, 0.05f, 0, 0.6f, 0, 0};  // the hip steps forward and bobs
  std::vector<std::pair<int, std::string>> targets = {{0, "translation"}};
  std::vector<std::vector<float>> outputs = {std::vector<float>(walk, walk + 9)};
  for (int j = 1; j < 4; ++j) {  // wave: about Z, +0.4 rad then -0.3 rad times the joint's number
    std::vector<float> q;
    for (float angle : {0.0f, 0.4f * float(j), -0.3f * float(j)})
      q.insert(q.end(), {0.0f, 0.0f, std::sin(angle / 2), std::cos(angle / 2)});
    targets.push_back({j, "rotation"});
    outputs.push_back(q);
  }
  for (size_t c = 0; c < targets.size(); ++c) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = addData(m, outputs[c].data(), outputs[c].size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT,
                             c == 0 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC4, 3);
    sampler.interpolation = "LINEAR";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = int(c);
    channel.target_node = targets[c].first;
    channel.target_path = targets[c].second;
    anim.channels.push_back(channel);
  }
  m.animations.push_back(anim);
  m.buffers[0].uri = "arm.bin";
  const std::string path = dir + "/arm.gltf";
  tinygltf::TinyGLTF writer;
  EXPECT_TRUE(writer.WriteGltfSceneToFile(&m, path, false, false, true, false));
  return path;
}

TEST(Skin, WavingArmWithFourInfluencesMatchesItsJointMatricesAtTwoKeys) {
  const std::string dir = deepref::testing::scratchDir("skin_waving_arm");
  const std::string path = writeWavingArm(dir);
  const tinygltf::Model m = readModel(path);
  ASSERT_EQ(m.skins.size(), 1u);
  const Scene s = renderer::loadGltf(path);
  ASSERT_EQ(s.instances.size(), 1u);
  ASSERT_EQ(s.meshes[0].influences, 4);
  float moved = 0.0f;
  std::vector<glm::vec3> first;
  for (size_t key : {size_t(1), size_t(2)}) {
    std::vector<glm::vec3> p, n;
    s.deformedVertices(s.instances[0], keyTime(m, key), p, n);
    expectNear(p, expectedSkinned(m, key), 1e-5f, "waving arm");
    if (first.empty()) first = p;
    else
      for (size_t v = 0; v < p.size(); ++v) moved = std::max(moved, glm::length(p[v] - first[v]));
  }
  EXPECT_GT(moved, 0.5f) << "the wave should move the hand";
  // At key 0 (no rotation, hip at the origin) the arm is in its bind pose.
  std::vector<glm::vec3> p, n;
  s.deformedVertices(s.instances[0], 0.0f, p, n);
  expectNear(p, s.meshes[0].positions, 1e-5f, "bind pose");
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
