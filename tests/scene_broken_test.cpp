// Broken and special glTF files (tests/data/scenes, see its README.md): every
// one must give a deepref::Error naming the file and the element, or load with
// exactly the warnings the format asks for. Also a .glb written by tinygltf's
// own writer from Box.gltf must load like the original.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "common/error.h"
#include "renderer/scene/gltf_loader.h"
#include "tests/test_support.h"

namespace {

using deepref::renderer::Scene;
using deepref::renderer::loadGltf;

std::string sceneFile(const std::string& name) {
  return std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/" + name;
}

/// The message of the deepref::Error that loading `name` throws ("" if none).
std::string loadError(const std::string& name) {
  try {
    loadGltf(sceneFile(name));
  } catch (const deepref::Error& e) {
    return e.what();
  }
  return "";
}

void expectError(const std::string& name, const std::string& fragment) {
  const std::string message = loadError(name);
  ASSERT_FALSE(message.empty()) << name << " loaded without an error";
  EXPECT_NE(message.find(name), std::string::npos) << "message does not name the file: " << message;
  EXPECT_NE(message.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << message;
}

TEST(GltfLoaderErrors, ValidTriangleLoads) {
  const Scene s = loadGltf(sceneFile("triangle.gltf"));
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].positions.size(), 3u);
  EXPECT_EQ(s.instances[0].name, "tri");
  EXPECT_TRUE(s.warnings.empty());
}

TEST(GltfLoaderErrors, RejectsBadJson) { expectError("bad_json.gltf", "bad_json.gltf"); }

TEST(GltfLoaderErrors, RejectsMissingFile) { expectError("no_such_file.gltf", "no_such_file.gltf: no such file"); }

TEST(GltfLoaderErrors, RejectsMissingBufferFile) { expectError("missing_buffer.gltf", "missing_triangle.bin"); }

TEST(GltfLoaderErrors, RejectsBufferShorterThanDeclared) { expectError("buffer_too_short.gltf", "short_triangle.bin"); }

TEST(GltfLoaderErrors, RejectsBufferViewBeyondBuffer) {
  // bufferView 1 spans bytes [8, 56) of a 44-byte buffer.
  expectError("bufferview_beyond_buffer.gltf", "bufferView 1");
}

TEST(GltfLoaderErrors, RejectsAccessorBeyondBufferView) {
  // accessor 1 claims 4 VEC3 floats (48 bytes) in a 36-byte view.
  expectError("accessor_beyond_view.gltf", "accessor 1: needs bytes [0, 48)");
}

TEST(GltfLoaderErrors, RejectsMissingAccessor) { expectError("accessor_missing.gltf", "accessor 9 does not exist"); }

TEST(GltfLoaderErrors, RejectsIndexOutOfRange) {
  expectError("index_out_of_range.gltf", "accessor 0: index 7 out of range (3 vertices)");
}

TEST(GltfLoaderErrors, RejectsNanVertex) {
  expectError("nan_vertex.gltf", "accessor 1: element 1 of POSITION is not finite (nan)");
}

TEST(GltfLoaderErrors, RejectsUnsupportedRequiredExtension) {
  expectError("extension_required.gltf", "extension 'KHR_draco_mesh_compression_x' is required");
}

TEST(GltfLoaderErrors, DracoCompressedDuckIsRefusedNamingTheExtensionOnOneLine) {
  // Duck-Draco's accessors have no bufferView (Draco holds the data): the required
  // extension must be named before anything tries to read them.
  DEEPREF_REQUIRE_TESTDATA("gltf/Duck-Draco/Duck.gltf");
  const std::string path = deepref::testing::testdata("gltf/Duck-Draco/Duck.gltf");
  try {
    loadGltf(path);
    FAIL() << "Duck-Draco loaded";
  } catch (const deepref::Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what, path + ": extension 'KHR_draco_mesh_compression' is required but not supported by deepref");
    EXPECT_EQ(what.find('\n'), std::string::npos);
  }
}

TEST(GltfLoader, ReadsQuantizedPositionsAndNormals) {
  const Scene s = loadGltf(sceneFile("quantized.gltf"));
  EXPECT_TRUE(s.warnings.empty());
  ASSERT_EQ(s.meshes.size(), 1u);
  const deepref::renderer::Mesh& m = s.meshes[0];
  ASSERT_EQ(m.positions.size(), 3u);
  EXPECT_EQ(m.positions[1], glm::vec3(2.0f, 0.0f, 0.0f));
  EXPECT_EQ(m.positions[2], glm::vec3(0.0f, 3.0f, 0.0f));
  ASSERT_EQ(m.normals.size(), 3u);
  EXPECT_EQ(m.normals[0], glm::vec3(0.0f, 0.0f, 1.0f));  // 127 / 127
}

TEST(GltfLoaderErrors, RejectsNodeCycle) { expectError("node_cycle.gltf", "cycle"); }

TEST(GltfLoaderErrors, RejectsInconsistentElements) {
  expectError("attribute_count_mismatch.gltf", "NORMAL has 2 elements but POSITION has 3");
  expectError("triangles_not_multiple_of_3.gltf", "TRIANGLES with 2 indices");
  expectError("material_missing.gltf", "material 4 does not exist");
  expectError("camera_bad_yfov.gltf", "camera 0: yfov");
  expectError("texture_missing.gltf", "texture 3 does not exist");
  expectError("position_wrong_type.gltf", "accessor 1: type VEC2 is not allowed for POSITION");
  expectError("animation_count_mismatch.gltf", "2 output values for 1 keys");
}

TEST(GltfLoaderWarnings, WarnsOnceForAnUnknownUsedExtension) {
  const Scene s = loadGltf(sceneFile("extension_used.gltf"));
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("EXT_unknown_thing"), std::string::npos);
  EXPECT_EQ(s.meshes.size(), 1u);
}

TEST(GltfLoaderErrors, RejectsLinesWithAnOddVertexCount) {
  // One TRIANGLES primitive, then LINES over the 3 vertices (not indexed: 3 indices, not pairs).
  expectError("points_and_lines.gltf", "mesh 'Triangle' primitive 1: LINES with 3 vertices (an even number");
}

TEST(GltfLoaderWarnings, SkinWithoutJointsIsWarnedAndItsMorphTargetApplied) {
  // Node 'tri' has skin 0 but its mesh has no JOINTS_0/WEIGHTS_0: not skinned, one warning.
  // Its one morph target moves POSITION by the positions themselves, at weight 0.5.
  const Scene s = loadGltf(sceneFile("skin_and_morph.gltf"));
  ASSERT_EQ(s.meshes.size(), 1u);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("skin 0 on node 'tri' but its mesh has no JOINTS_0/WEIGHTS_0; not skinned"),
            std::string::npos);
  EXPECT_EQ(s.instances.at(0).skin, -1);
  std::vector<glm::vec3> p, n;
  s.deformedVertices(s.instances[0], 0.0f, p, n);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[1], glm::vec3(1.5f, 0.0f, 0.0f));
  EXPECT_EQ(p[2], glm::vec3(0.0f, 1.5f, 0.0f));
}

TEST(GltfLoader, LoadsGlbWrittenByTinygltf) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Box.gltf");
  tinygltf::Model model;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  ASSERT_TRUE(io.LoadASCIIFromFile(&model, &err, &warn, deepref::testing::testdata("gltf/Box.gltf"))) << err;
  const std::string dir = deepref::testing::scratchDir("gltf_glb");
  const std::string glb = dir + "/Box.glb";
  ASSERT_TRUE(io.WriteGltfSceneToFile(&model, glb, true, true, false, true));
  // A binary glTF starts with the magic "glTF" and version 2.
  std::FILE* f = std::fopen(glb.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  unsigned char header[8] = {};
  ASSERT_EQ(std::fread(header, 1, 8, f), 8u);
  std::fclose(f);
  EXPECT_EQ(std::string(reinterpret_cast<char*>(header), 4), "glTF");
  EXPECT_EQ(header[4], 2);

  const Scene s = loadGltf(glb);
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].positions.size(), 24u);
  EXPECT_EQ(s.meshes[0].indices.size(), 36u);
  EXPECT_FLOAT_EQ(s.materials[0].baseColorFactor.r, 0.8f);

  // A truncated .glb is refused with the file named.
  std::filesystem::resize_file(glb, 100);
  try {
    loadGltf(glb);
    FAIL() << "truncated glb loaded";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("Box.glb"), std::string::npos) << e.what();
  }
}

}  // namespace
