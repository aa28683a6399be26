// glTF `extras.subdivision` on meshes and nodes (tests/data/scenes/subdivision_extras.gltf,
// described in the README beside it): the loaded SubdivisionSettings, the render
// settings overriding them, and errors for malformed variants written here. Also the
// settings key `shadeAt` that chooses vertex shading for such meshes.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"
#include "tests/test_support.h"

namespace {

using namespace deepref::renderer;

const std::string kFile = std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/subdivision_extras.gltf";

std::string fileText() {
  std::ifstream in(kFile);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The mesh of the instance named `node`.
const Mesh& meshOf(const Scene& s, const std::string& node) {
  for (const Instance& i : s.instances)
    if (i.name == node) return s.meshes[size_t(i.mesh)];
  throw std::runtime_error("no instance " + node);
}

/// Loads fileText() with `from` replaced by `to`; returns the error message ("" if it loaded).
std::string errorWith(const std::string& from, const std::string& to) {
  std::string text = fileText();
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at == std::string::npos) return "";
  text.replace(at, from.size(), to);
  const std::string path = deepref::testing::scratchDir("scene_extras") + "/bad_extras.gltf";
  std::ofstream(path) << text;
  try {
    loadGltf(path);
  } catch (const deepref::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad_extras.gltf"), std::string::npos) << m;
    return m;
  }
  return "";
}

TEST(GltfSubdivisionExtras, MeshExtrasEnableSubdivision) {
  const Scene s = loadGltf(kFile);
  EXPECT_TRUE(s.warnings.empty()) << s.warnings.front();
  const SubdivisionSettings& q = meshOf(s, "plain").subdivision;
  EXPECT_TRUE(q.enabled);
  EXPECT_EQ(q.scheme, SubdivisionSettings::Scheme::kCatmark);
  EXPECT_EQ(q.level, 2);
  EXPECT_FLOAT_EQ(q.shadingRate, 1.0f);  // not given: the default
  EXPECT_FALSE(meshOf(s, "flat").subdivision.enabled);  // mesh without extras
}

TEST(GltfSubdivisionExtras, NodeExtrasOverrideAndCopyASharedMesh) {
  const Scene s = loadGltf(kFile);
  // Mesh 0 is used by `plain` and `loopy`: loopy's own extras apply to a copy only.
  const SubdivisionSettings& l = meshOf(s, "loopy").subdivision;
  EXPECT_TRUE(l.enabled);
  EXPECT_EQ(l.scheme, SubdivisionSettings::Scheme::kLoop);
  EXPECT_EQ(l.level, -1);
  EXPECT_FLOAT_EQ(l.shadingRate, 0.5f);
  EXPECT_EQ(meshOf(s, "plain").subdivision.scheme, SubdivisionSettings::Scheme::kCatmark);
  EXPECT_EQ(s.meshes.size(), 3u);  // Quad, NoExtras, loopy's copy of Quad
  EXPECT_EQ(meshOf(s, "loopy").positions, meshOf(s, "plain").positions);
}

TEST(GltfSubdivisionExtras, SettingsFileOverridesExtras) {
  Scene s = loadGltf(kFile);
  const RenderSettings r = parseRenderSettings(
      R"({"subdivision": {"plain": {"scheme": "loop", "level": 1}, "flat": {"shadingRate": 4}}})", "settings.json");
  applySettingsToScene(s, r);
  EXPECT_EQ(meshOf(s, "plain").subdivision.scheme, SubdivisionSettings::Scheme::kLoop);
  EXPECT_EQ(meshOf(s, "plain").subdivision.level, 1);
  EXPECT_TRUE(meshOf(s, "flat").subdivision.enabled);
  EXPECT_FLOAT_EQ(meshOf(s, "flat").subdivision.shadingRate, 4.0f);
  EXPECT_EQ(meshOf(s, "loopy").subdivision.scheme, SubdivisionSettings::Scheme::kLoop);
  EXPECT_FLOAT_EQ(meshOf(s, "loopy").subdivision.shadingRate, 0.5f);  // not named: keeps its extras
}

TEST(GltfSubdivisionExtras, MalformedExtrasNameFileAndMesh) {
  const std::string catmark = R"("scheme": "catmark")";
  std::string m = errorWith(catmark, R"("scheme": "bilinear")");
  EXPECT_NE(m.find("mesh 'Quad'"), std::string::npos) << m;
  EXPECT_NE(m.find("bilinear"), std::string::npos) << m;
  m = errorWith(catmark, R"("scheme": 3)");
  EXPECT_NE(m.find("mesh 'Quad': extras.subdivision.scheme"), std::string::npos) << m;
  m = errorWith(R"("level": 2)", R"("level": "two")");
  EXPECT_NE(m.find("extras.subdivision.level"), std::string::npos) << m;
  m = errorWith(R"("level": 2)", R"("level": 2.5)");
  EXPECT_NE(m.find("extras.subdivision.level"), std::string::npos) << m;
  m = errorWith(R"("level": 2)", R"("level": 11)");
  EXPECT_NE(m.find("extras.subdivision.level"), std::string::npos) << m;
  m = errorWith(R"("level": 2)", R"("level": 2, "shadingRate": 1)");
  EXPECT_NE(m.find("not both"), std::string::npos) << m;
  m = errorWith(R"("level": 2)", R"("levels": 2)");
  EXPECT_NE(m.find("unknown key 'levels'"), std::string::npos) << m;
  m = errorWith(R"("shadingRate": 0.5)", R"("shadingRate": -1)");
  EXPECT_NE(m.find("node 1 'loopy': extras.subdivision.shadingRate"), std::string::npos) << m;
  m = errorWith(R"({"scheme": "loop", "shadingRate": 0.5})", R"("loop")");
  EXPECT_NE(m.find("'loopy': extras.subdivision must be an object"), std::string::npos) << m;
  m = errorWith(R"("scheme": "loop", )", "");
  EXPECT_NE(m.find("needs a \"scheme\""), std::string::npos) << m;
}

TEST(RenderSettingsShadeAt, ReadsHitsOrVerticesAndRejectsOthers) {
  EXPECT_EQ(parseRenderSettings("{}", "settings.json").shadeAt, "hits");
  EXPECT_EQ(parseRenderSettings(R"({"shadeAt": "vertices"})", "settings.json").shadeAt, "vertices");
  for (const char* bad : {R"({"shadeAt": "corners"})", R"({"shadeAt": 1})"}) {
    try {
      parseRenderSettings(bad, "settings.json");
      ADD_FAILURE() << bad << " was accepted";
    } catch (const deepref::Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("settings.json"), std::string::npos) << m;
      EXPECT_NE(m.find("shadeAt"), std::string::npos) << m;
    }
  }
}

}  // namespace
