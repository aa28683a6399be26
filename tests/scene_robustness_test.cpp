// Robustness of the glTF loader: deterministic mutations of a valid file (its
// JSON numbers and its embedded buffer bytes) must each either load or throw
// deepref::Error naming the file: never another exception, never a crash. And
// a .gltf with external .bin and .png files (written by tinygltf's own writer)
// loads like the embedded original.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "common/error.h"
#include "renderer/scene/gltf_loader.h"
#include "tests/test_support.h"

namespace {

using deepref::renderer::Scene;
using deepref::renderer::loadGltf;

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Small deterministic generator (64-bit LCG, Knuth's constants).
struct Lcg {
  uint64_t state;
  uint32_t next() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return uint32_t(state >> 33);
  }
};

enum class Outcome { kLoaded, kError, kOther };

Outcome tryLoad(const std::string& path, std::string& message) {
  try {
    loadGltf(path);
    return Outcome::kLoaded;
  } catch (const deepref::Error& e) {
    message = e.what();
    return Outcome::kError;
  } catch (const std::exception& e) {
    message = e.what();
    return Outcome::kOther;
  }
}

TEST(GltfLoaderRobustness, MutatedNumbersAndBytesGiveCleanErrors) {
  const std::string source = std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/features.gltf";
  const std::string original = readText(source);
  ASSERT_FALSE(original.empty());
  const std::string dir = deepref::testing::scratchDir("gltf_mutations");
  const std::string path = dir + "/mutant.gltf";
  const size_t uriStart = original.find("base64,") + 7;
  const size_t uriEnd = original.find('"', uriStart);
  ASSERT_LT(uriStart, uriEnd);
  static const char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  static const char* const kNumbers[] = {"0", "1", "-1", "3", "7", "255", "65536", "4294967295",
                                         "99999999999", "1e40", "-0.5", "5126", "5121", "34962"};

  Lcg rng{12345};
  int loaded = 0, errors = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string text = original;
    if (trial % 2 == 0) {
      // Replace one number of the JSON (outside the base64 data) with another.
      size_t at = 0;
      do {
        at = rng.next() % text.size();
      } while ((at >= uriStart && at < uriEnd) || !std::isdigit(static_cast<unsigned char>(text[at])));
      size_t begin = at, end = at;
      while (begin > 0 && (std::isdigit(static_cast<unsigned char>(text[begin - 1])) || text[begin - 1] == '.'))
        --begin;
      while (end < text.size() && (std::isdigit(static_cast<unsigned char>(text[end])) || text[end] == '.')) ++end;
      text.replace(begin, end - begin, kNumbers[rng.next() % (sizeof kNumbers / sizeof kNumbers[0])]);
    } else {
      // Change 1..4 base64 characters of the embedded buffer (keeps its length).
      const int changes = 1 + int(rng.next() % 4);
      for (int c = 0; c < changes; ++c) text[uriStart + rng.next() % (uriEnd - uriStart - 4)] = kBase64[rng.next() % 64];
    }
    std::ofstream(path, std::ios::binary) << text;
    std::string message;
    const Outcome outcome = tryLoad(path, message);
    ASSERT_NE(outcome, Outcome::kOther) << "trial " << trial << ": non-deepref exception: " << message;
    if (outcome == Outcome::kError) {
      ++errors;
      EXPECT_NE(message.find("mutant.gltf"), std::string::npos) << message;
    } else {
      ++loaded;
    }
  }
  // Both outcomes must occur, or the mutations are not reaching the loader's checks.
  EXPECT_GT(errors, 20);
  EXPECT_GT(loaded, 20);
}

TEST(GltfLoader, LoadsExternalBufferAndImageFiles) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxTextured.gltf");
  tinygltf::Model model;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  ASSERT_TRUE(io.LoadASCIIFromFile(&model, &err, &warn, deepref::testing::testdata("gltf/BoxTextured.gltf")))
      << err;
  const std::string dir = deepref::testing::scratchDir("gltf_external");
  // Not embedded: the writer puts the buffer in a .bin file; the image's original
  // PNG bytes (decoded from its data URI by tinygltf) go to a file beside it.
  std::vector<unsigned char> png;
  std::string mime;
  const std::string dataUri = nlohmann::json::parse(readText(deepref::testing::testdata("gltf/BoxTextured.gltf")))
                                  ["images"][0]["uri"].get<std::string>();
  ASSERT_TRUE(tinygltf::DecodeDataURI(&png, mime, dataUri, 0, false));
  ASSERT_EQ(mime, "image/png");
  model.buffers[0].uri = "BoxTextured0.bin";
  // tinygltf 2.7's writer emits an empty node ({}, node 1 here) as null; name it.
  model.nodes[1].name = "empty";
  model.images[0].uri = "CesiumLogoFlat.png";
  ASSERT_TRUE(io.WriteGltfSceneToFile(&model, dir + "/BoxTextured.gltf", false, false, true, false));
  std::ofstream(dir + "/CesiumLogoFlat.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  ASSERT_TRUE(std::filesystem::exists(dir + "/BoxTextured0.bin"));
  ASSERT_TRUE(std::filesystem::exists(dir + "/CesiumLogoFlat.png"));
  EXPECT_EQ(readText(dir + "/BoxTextured.gltf").find("base64"), std::string::npos);

  const Scene s = loadGltf(dir + "/BoxTextured.gltf");
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 36u);
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.textures[0].width, 211);
  // Same pixel as in DecodesTextureToLinear: oiiotool's (108, 173, 223) at (105, 30).
  EXPECT_NEAR(s.textures[0].texel(30 * 211 + 105).g, 0.41789f, 2e-4f);

  // Without the image file the load fails and names it.
  std::filesystem::remove(dir + "/CesiumLogoFlat.png");
  std::string message;
  EXPECT_EQ(tryLoad(dir + "/BoxTextured.gltf", message), Outcome::kError);
  EXPECT_NE(message.find("CesiumLogoFlat.png"), std::string::npos) << message;
}

TEST(GltfLoader, LoadsTexturedGlb) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxTextured.gltf");
  tinygltf::Model model;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  ASSERT_TRUE(io.LoadASCIIFromFile(&model, &err, &warn, deepref::testing::testdata("gltf/BoxTextured.gltf")))
      << err;
  model.nodes[1].name = "empty";  // see LoadsExternalBufferAndImageFiles
  const std::string glb = deepref::testing::scratchDir("gltf_textured_glb") + "/BoxTextured.glb";
  // Embedded images: tinygltf re-encodes the decoded pixels as PNG (lossless).
  ASSERT_TRUE(io.WriteGltfSceneToFile(&model, glb, true, true, false, true));
  const Scene s = loadGltf(glb);
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.textures[0].width, 211);
  // oiiotool's (108, 173, 223) at (105, 30) again, sRGB-decoded (see DecodesTextureToLinear).
  EXPECT_NEAR(s.textures[0].texel(30 * 211 + 105).b, 0.73791f, 2e-4f);
  EXPECT_EQ(s.meshes[0].uv0.size(), 24u);
}

}  // namespace
