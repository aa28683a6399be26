// Render settings: strict parsing (unknown keys, wrong types, ranges), the
// documented example in docs/render-settings.md, applying settings to a scene,
// and camera choice including the automatic framing (numbers by hand).
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"
#include "tests/test_support.h"

namespace {

using namespace deepref::renderer;

std::string dataScene(const std::string& name) {
  return std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/" + name;
}

/// Writes `text` as <scratch>/<dir>/settings.json and returns its path.
std::string writeSettings(const std::string& dir, const std::string& text) {
  const std::string path = deepref::testing::scratchDir(dir) + "/settings.json";
  std::ofstream(path) << text;
  return path;
}

std::string errorOf(const std::string& text) {
  const std::string path = writeSettings("settings_error", text);
  try {
    loadRenderSettings(path);
  } catch (const deepref::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("settings.json"), std::string::npos) << m;
    return m;
  }
  return "";
}

TEST(RenderSettings, DefaultsFromAnEmptyObject) {
  const RenderSettings s = parseRenderSettings("{}", "settings.json");
  EXPECT_EQ(s.width, 320);
  EXPECT_EQ(s.height, 240);
  EXPECT_EQ(s.raysPerCell, 1);
  EXPECT_EQ(s.shutterOpen, 0.0f);
  EXPECT_EQ(s.shutterClose, 0.0f);
  EXPECT_EQ(s.shading, "lambert");
  EXPECT_FALSE(s.cameraOverride.enabled);
  EXPECT_TRUE(s.clustering.enabled);
}

TEST(RenderSettings, RejectsUnknownKeysNamingThem) {
  EXPECT_NE(errorOf(R"({"resolutoin": [10, 10]})").find("unknown key 'resolutoin'"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"name": "fog", "densty": 2}]})").find("unknown key 'volumes[0].densty'"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"clustering": {"maxSample": 3}})").find("unknown key 'clustering.maxSample'"),
            std::string::npos);
}

TEST(RenderSettings, RejectsWrongTypesAndRanges) {
  EXPECT_NE(errorOf(R"({"resolution": "big"})").find("'resolution' must be"), std::string::npos);
  EXPECT_NE(errorOf(R"({"resolution": [10, 2.5]})").find("'resolution[1]' must be an integer"), std::string::npos);
  EXPECT_NE(errorOf(R"({"raysPerCell": 256})").find("'raysPerCell' must be in 1..255 (got 256)"), std::string::npos);
  EXPECT_NE(errorOf(R"({"shutter": {"open": 1, "close": 0.5}})").find("'shutter.close'"), std::string::npos);
  EXPECT_NE(errorOf(R"({"shading": "phong"})").find("'shading'"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"name": "v", "shape": "box", "radius": 1}]})").find("volumes[0]"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"subdivision": {"a": {"level": 2, "shadingRate": 1}}})").find("not both"), std::string::npos);
  EXPECT_NE(errorOf(R"({"matte": "tri"})").find("'matte'"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": true})").find("'camera'"), std::string::npos);
}

TEST(RenderSettings, RejectsBadJsonAndMissingFile) {
  EXPECT_NE(errorOf(R"({"resolution": [1, 2)").find("invalid JSON"), std::string::npos);
  EXPECT_THROW(loadRenderSettings("/nonexistent/settings.json"), deepref::Error);
}

TEST(RenderSettings, ParsesTheDocumentedExample) {
  // The ```json block of docs/render-settings.md must stay a valid, complete example.
  std::ifstream doc(std::string(DEEPREF_SOURCE_DIR) + "/docs/render-settings.md");
  ASSERT_TRUE(doc) << "docs/render-settings.md missing";
  std::stringstream all;
  all << doc.rdbuf();
  const std::string text = all.str();
  const size_t begin = text.find("```json\n");
  ASSERT_NE(begin, std::string::npos);
  const size_t end = text.find("```", begin + 8);
  const std::string json = text.substr(begin + 8, end - begin - 8);
  const RenderSettings s = parseRenderSettings(json, "/work/scenes/example.json");
  EXPECT_EQ(s.scenePath, "/work/scenes/models/robot.gltf");  // relative to the settings file
  EXPECT_EQ(s.width, 640);
  EXPECT_EQ(gltfLoadOptions(s).scene, "0");
  EXPECT_EQ(gltfLoadOptions(s).animation, 0);
  EXPECT_EQ(s.height, 360);
  EXPECT_EQ(s.camera, "shotCam");
  EXPECT_FLOAT_EQ(s.shutterClose, 0.02f);
  EXPECT_EQ(s.raysPerCell, 2);
  EXPECT_EQ(s.maxLayers, 32);
  ASSERT_EQ(s.volumes.size(), 3u);
  EXPECT_EQ(s.volumes[1].shape, Volume::Shape::kSphere);
  EXPECT_EQ(s.volumes[2].shape, Volume::Shape::kVdb);
  EXPECT_EQ(s.volumes[2].vdbPath, "/work/scenes/fx/smoke.vdb");
  EXPECT_FLOAT_EQ(s.volumes[2].density, 2.0f);  // scale
  EXPECT_FLOAT_EQ(s.volumes[2].step, 0.02f);
  EXPECT_FLOAT_EQ(s.volumes[2].transform[3][1], 1.0f);
  EXPECT_FLOAT_EQ(s.volumes[2].transformClose[3][0], 0.1f);
  ASSERT_EQ(s.subdivision.size(), 2u);
  EXPECT_EQ(s.matteObjects, (std::vector<std::string>{"ground"}));
  EXPECT_EQ(s.outputs.deep, "/work/scenes/out/robot.deep.exr");
  EXPECT_FALSE(s.clustering.enabled == false);
  ASSERT_EQ(s.primitiveSizes.size(), 2u);
  EXPECT_EQ(s.primitiveSizes[0].object, "sparks");
  EXPECT_FLOAT_EQ(s.primitiveSizes[0].size, 0.004f);
  EXPECT_EQ(s.primitiveSizes[1].kind, PrimitiveKind::kCurves);
  EXPECT_FLOAT_EQ(s.primitiveSizes[1].taper, 0.2f);
}

TEST(RenderSettings, PointsAndCurvesEntriesReplaceTheFilesSizes) {
  Scene scene;
  for (PrimitiveKind kind : {PrimitiveKind::kPoints, PrimitiveKind::kCurves}) {
    Mesh m;
    m.name = kind == PrimitiveKind::kPoints ? "sparkMesh" : "furMesh";
    m.kind = kind;
    m.positions = {{0, 0, 0}, {1, 0, 0}};
    m.sizes = {0.5f, 0.25f};
    m.size = 0.1f;
    scene.meshes.push_back(m);
    Instance inst;
    inst.name = kind == PrimitiveKind::kPoints ? "sparks" : "fur";
    inst.mesh = int(scene.meshes.size() - 1);
    scene.instances.push_back(inst);
  }
  const RenderSettings s = parseRenderSettings(
      R"({"points": {"sparks": {"radius": 0.004}}, "curves": {"furMesh": {"taper": 0.3}}})", "settings.json");
  applySettingsToScene(scene, s);
  EXPECT_FLOAT_EQ(scene.meshes[0].size, 0.004f);
  EXPECT_TRUE(scene.meshes[0].sizes.empty());  // the settings' radius for every point
  EXPECT_EQ(scene.meshes[1].sizes.size(), 2u);   // no width given: the file's widths stay
  EXPECT_FLOAT_EQ(scene.meshes[1].taper, 0.3f);
  Scene again = scene;
  const RenderSettings wrongKind = parseRenderSettings(R"({"points": {"fur": {"radius": 1}}})", "w.json");
  EXPECT_THROW(applySettingsToScene(again, wrongKind), deepref::Error);
}

TEST(RenderSettings, VdbVolumeRefusesTheHomogeneousKeys) {
  try {
    parseRenderSettings(R"({"volumes": [{"name": "s", "vdb": "a.vdb", "density": 2}]})", "v.json");
    FAIL() << "accepted";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'volumes[0].density'"), std::string::npos) << e.what();
  }
  try {
    parseRenderSettings(R"({"volumes": [{"name": "s", "vdb": "a.vdb", "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,2]}]})",
                        "v.json");
    FAIL() << "accepted";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("volumes[0].transform"), std::string::npos) << e.what();
  }
}

TEST(RenderSettings, AppliesMatteVolumesAndSubdivision) {
  Scene scene = loadGltf(dataScene("triangle.gltf"));
  const RenderSettings s = parseRenderSettings(R"({
    "matte": ["tri", "fog"],
    "volumes": [{"name": "fog", "shape": "sphere", "center": [0, 0, -1], "radius": 0.5, "density": 2}],
    "subdivision": {"Triangle": {"scheme": "loop", "level": 2,
                                 "displacement": {"amplitude": 0.1, "frequency": 3}}}})",
                                               "settings.json");
  applySettingsToScene(scene, s);
  EXPECT_TRUE(scene.instances[0].matte);
  ASSERT_EQ(scene.volumes.size(), 1u);
  EXPECT_EQ(scene.volumes[0].objectId, 2u);  // after the one instance (id 1)
  EXPECT_TRUE(scene.volumes[0].matte);
  EXPECT_FLOAT_EQ(scene.volumes[0].density, 2.0f);
  const SubdivisionSettings& sub = scene.meshes[0].subdivision;
  EXPECT_TRUE(sub.enabled);
  EXPECT_EQ(sub.scheme, SubdivisionSettings::Scheme::kLoop);
  EXPECT_EQ(sub.level, 2);
  EXPECT_FLOAT_EQ(sub.displacementAmplitude, 0.1f);
  EXPECT_EQ(sub.displacementTexture, -1);
}

TEST(RenderSettings, SubdividingOneNodeCopiesASharedMesh) {
  DEEPREF_REQUIRE_TESTDATA("gltf/SimpleMeshes.gltf");
  Scene scene = loadGltf(deepref::testing::testdata("gltf/SimpleMeshes.gltf"));
  ASSERT_EQ(scene.meshes.size(), 1u);  // node0 and node1 share mesh 0
  applySettingsToScene(scene, parseRenderSettings(R"({"subdivision": {"node1": {"level": 1}}})", "s.json"));
  ASSERT_EQ(scene.meshes.size(), 2u);
  EXPECT_EQ(scene.instances[0].mesh, 0);
  EXPECT_EQ(scene.instances[1].mesh, 1);
  EXPECT_FALSE(scene.meshes[0].subdivision.enabled);
  EXPECT_TRUE(scene.meshes[1].subdivision.enabled);
}

TEST(RenderSettings, RejectsUnknownNamesNamingTheSettingsFile) {
  const auto expectThrow = [](const std::string& text, const std::string& fragment) {
    Scene scene = loadGltf(dataScene("triangle.gltf"));
    const std::string path = writeSettings("settings_names", text);
    try {
      applySettingsToScene(scene, loadRenderSettings(path));
      ADD_FAILURE() << "no error for " << text;
    } catch (const deepref::Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("settings.json"), std::string::npos) << m;
      EXPECT_NE(m.find(fragment), std::string::npos) << m;
    }
  };
  expectThrow(R"({"matte": ["nobody"]})", "matte object 'nobody'");
  expectThrow(R"({"subdivision": {"nothing": {"level": 1}}})", "unknown object 'nothing'");
  expectThrow(R"({"subdivision": {"tri": {"displacement": {"texture": "bumps"}}}})", "unknown texture 'bumps'");
}

TEST(RenderSettings, DisplacementFromAColourTextureUsesItsStoredValues) {
  DEEPREF_REQUIRE_TESTDATA("gltf/BoxTextured.gltf");
  Scene scene = loadGltf(deepref::testing::testdata("gltf/BoxTextured.gltf"));
  ASSERT_EQ(scene.textures.size(), 1u);
  applySettingsToScene(scene, parseRenderSettings(
      R"({"subdivision": {"Mesh": {"level": 1, "displacement": {"amplitude": 0.1, "texture": 0}}}})", "s.json"));
  // The base colour texture is sRGB-decoded; displacement gets a re-encoded copy.
  ASSERT_EQ(scene.textures.size(), 2u);
  EXPECT_EQ(scene.meshes[0].subdivision.displacementTexture, 1);
  EXPECT_FALSE(scene.textures[1].srgb);
  // oiiotool: pixel (105, 30) is (108, 173, 223); stored values 108/255 = 0.423529 etc.
  const glm::vec4 px = scene.textures[1].texel(30 * 211 + 105);
  EXPECT_NEAR(px.r, 108.0f / 255.0f, 1e-5f);
  EXPECT_NEAR(px.b, 223.0f / 255.0f, 1e-5f);
  EXPECT_TRUE(scene.textures[0].srgb);  // the colour texture itself is unchanged
}

TEST(ChooseCamera, UsesTheFilesCamerasByOrderIndexAndName) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Cameras.gltf");
  const Scene scene = loadGltf(deepref::testing::testdata("gltf/Cameras.gltf"));
  RenderSettings s;
  const Camera first = chooseCamera(scene, s, 320, 240);
  EXPECT_EQ(first.type, Camera::Type::kPerspective);
  EXPECT_FLOAT_EQ(first.yfov, 0.7f);
  EXPECT_FLOAT_EQ(first.aspectRatio, 320.0f / 240.0f);
  EXPECT_EQ(first.node, 1);
  s.camera = "1";  // an index
  const Camera ortho = chooseCamera(scene, s, 200, 100);
  EXPECT_EQ(ortho.type, Camera::Type::kOrthographic);
  EXPECT_FLOAT_EQ(ortho.xmag, 2.0f);  // ymag 1 * aspect 2
  s.camera = "camera1";  // unnamed camera 1 on an unnamed node
  EXPECT_EQ(chooseCamera(scene, s, 10, 10).type, Camera::Type::kOrthographic);
}

TEST(ChooseCamera, FramesTheBoundsWhenThereIsNoCamera) {
  const Scene scene = loadGltf(dataScene("triangle.gltf"));
  const Camera c = chooseCamera(scene, RenderSettings{}, 320, 240);
  // Bounds (0,0,0)-(1,1,0): centre (0.5,0.5,0), sphere radius sqrt(2)/2 = 0.707107.
  // Aspect 4:3 makes the vertical half angle (20 degrees) the tighter one:
  // distance = 0.707107 / sin(20 deg) = 0.707107 / 0.342020 = 2.067442.
  // Seen from the three-quarter direction d = (cos 30 sin 45, sin 30, cos 30 cos 45)
  // = (0.612372, 0.5, 0.612372): eye = centre + 2.067442 d.
  EXPECT_EQ(c.node, -1);
  EXPECT_EQ(c.name, "auto");
  EXPECT_FLOAT_EQ(c.yfov, glm::radians(40.0f));
  const glm::vec3 eye(c.transform[3]);
  EXPECT_NEAR(eye.x, 0.5f + 1.266045f, 1e-5f);
  EXPECT_NEAR(eye.y, 0.5f + 1.033721f, 1e-5f);
  EXPECT_NEAR(eye.z, 1.266045f, 1e-5f);
  // Looking at the centre: the camera's -Z axis is -d, its +Y axis has no X-Z tilt sideways.
  const glm::vec3 forward = -glm::vec3(c.transform[2]);
  EXPECT_NEAR(forward.x, -0.612372f, 1e-5f);
  EXPECT_NEAR(forward.y, -0.5f, 1e-5f);
  EXPECT_NEAR(forward.z, -0.612372f, 1e-5f);
  EXPECT_NEAR(glm::vec3(c.transform[0]).y, 0.0f, 1e-6f);  // the horizon stays level
  EXPECT_NEAR(c.focusDistance, 2.067442f, 1e-5f);
  // A portrait image makes the horizontal half angle tighter:
  // atan(tan(20 deg) * 0.5) = 10.3141 deg; distance = 0.707107 / sin(10.3141 deg) = 3.949337,
  // eye z = 3.949337 * 0.612372 = 2.418465.
  const Camera p = chooseCamera(scene, RenderSettings{}, 120, 240);
  EXPECT_NEAR(p.transform[3].z, 2.418465f, 1e-5f);
}

TEST(ChooseCamera, AutoForcesTheFramingOverTheFilesCameras) {
  DEEPREF_REQUIRE_TESTDATA("gltf/Cameras.gltf");
  const Scene scene = loadGltf(deepref::testing::testdata("gltf/Cameras.gltf"));
  ASSERT_FALSE(scene.cameras.empty());
  RenderSettings s;
  s.camera = "auto";
  const Camera c = chooseCamera(scene, s, 100, 100);
  EXPECT_EQ(c.name, "auto");
  EXPECT_EQ(c.node, -1);
  EXPECT_EQ(c.type, Camera::Type::kPerspective);
}

TEST(ChooseCamera, BuildsTheOverrideLookAt) {
  const Scene scene = loadGltf(dataScene("triangle.gltf"));
  const RenderSettings s = parseRenderSettings(
      R"({"camera": {"position": [3, 0, 0], "target": [0, 0, 0], "yfovDegrees": 30}, "apertureRadius": 0.05})",
      "s.json");
  const Camera c = chooseCamera(scene, s, 100, 100);
  // From +X looking at the origin: camera -Z is world -X; up stays +Y.
  EXPECT_NEAR(c.transform[3].x, 3.0f, 1e-6f);
  EXPECT_NEAR(-c.transform[2].x, -1.0f, 1e-6f);
  EXPECT_NEAR(c.transform[1].y, 1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(c.yfov, glm::radians(30.0f));
  EXPECT_FLOAT_EQ(c.focusDistance, 3.0f);  // distance to the target
  EXPECT_FLOAT_EQ(c.apertureRadius, 0.05f);
}

TEST(ChooseCamera, BuildsAnOrthographicOverride) {
  const Scene scene = loadGltf(dataScene("triangle.gltf"));
  const Camera c = chooseCamera(
      scene, parseRenderSettings(R"({"camera": {"type": "orthographic", "position": [0, 0, 4], "ymag": 2}})", "s.json"),
      200, 100);
  EXPECT_EQ(c.type, Camera::Type::kOrthographic);
  EXPECT_FLOAT_EQ(c.ymag, 2.0f);
  EXPECT_FLOAT_EQ(c.xmag, 4.0f);  // ymag * aspect 2
  EXPECT_FLOAT_EQ(c.transform[3].z, 4.0f);
}

}  // namespace

namespace {

using namespace deepref::renderer;

/// The settings error for `text`, or "" when it parses.
std::string limitError(const std::string& text) {
  try {
    parseRenderSettings(text, "limits.json");
  } catch (const deepref::Error& e) {
    return e.what();
  }
  return "";
}

TEST(RenderSettings, AcceptsEveryLimitAndRefusesOneBeyond) {
  // docs/render-settings.md: raysPerCell 1..255, maxLayers 1..4096, each side 1..16384.
  EXPECT_EQ(parseRenderSettings(R"({"raysPerCell": 255})", "s.json").raysPerCell, 255);
  EXPECT_EQ(parseRenderSettings(R"({"raysPerCell": 1})", "s.json").raysPerCell, 1);
  EXPECT_NE(limitError(R"({"raysPerCell": 256})").find("'raysPerCell' must be in 1..255 (got 256)"), std::string::npos);
  EXPECT_NE(limitError(R"({"raysPerCell": 0})").find("'raysPerCell' must be in 1..255 (got 0)"), std::string::npos);
  EXPECT_EQ(parseRenderSettings(R"({"maxLayers": 4096})", "s.json").maxLayers, 4096);
  EXPECT_NE(limitError(R"({"maxLayers": 4097})").find("'maxLayers' must be in 1..4096 (got 4097)"), std::string::npos);
  const RenderSettings big = parseRenderSettings(R"({"resolution": [16384, 16384]})", "s.json");
  EXPECT_EQ(big.width, 16384);
  EXPECT_EQ(big.height, 16384);
  EXPECT_NE(limitError(R"({"resolution": [16385, 10]})").find("'resolution[0]' must be in 1..16384 (got 16385)"),
            std::string::npos);
  EXPECT_NE(limitError(R"({"resolution": [10, 16385]})").find("'resolution[1]' must be in 1..16384 (got 16385)"),
            std::string::npos);
}

TEST(RenderSettings, DefaultsAreTheLimitTables) {
  const RenderSettings s = parseRenderSettings("{}", "s.json");
  EXPECT_EQ(s.maxLayers, 64);  // docs/render-settings.md and `deepref render --help`
  EXPECT_EQ(s.raysPerCell, 1);
  EXPECT_EQ(s.width, 320);
  EXPECT_EQ(s.height, 240);
  EXPECT_FLOAT_EQ(s.clustering.depthTolerance, 0.05f);
  EXPECT_FLOAT_EQ(s.clustering.normalAngleDegrees, 30.0f);
  EXPECT_FLOAT_EQ(s.clustering.colorTolerance, 0.05f);
  EXPECT_EQ(s.clustering.maxSamples, 0);
}

// camera_nodes.gltf: camera 0 "wide" (perspective) on node "main", camera 1
// "lens" (orthographic) on node "cam" (tests/data/scenes/README.md).
TEST(ChooseCamera, ByCameraNameNodeNameOrIndex) {
  const Scene scene = loadGltf(dataScene("camera_nodes.gltf"));
  ASSERT_EQ(scene.cameras.size(), 2u);
  EXPECT_EQ(resolveCamera(scene, "wide", "x"), 0u);
  EXPECT_EQ(resolveCamera(scene, "main", "x"), 0u);
  EXPECT_EQ(resolveCamera(scene, "lens", "x"), 1u);
  EXPECT_EQ(resolveCamera(scene, "cam", "x"), 1u);  // the camera on the node of that name
  EXPECT_EQ(resolveCamera(scene, "1", "x"), 1u);
  EXPECT_EQ(resolveCamera(scene, "0", "x"), 0u);
  const std::string path = writeSettings("settings_camera_node", R"({"camera": "cam"})");
  const Camera c = chooseCamera(scene, loadRenderSettings(path), 10, 10);
  EXPECT_EQ(c.type, Camera::Type::kOrthographic);
  EXPECT_EQ(c.name, "lens");
  EXPECT_EQ(c.node, 2);
  const std::string byIndex = writeSettings("settings_camera_index", R"({"camera": 1})");
  EXPECT_EQ(chooseCamera(scene, loadRenderSettings(byIndex), 10, 10).name, "lens");
}

TEST(ChooseCamera, AnUnknownCameraNamesTheSourceAndListsTheCameras) {
  const Scene scene = loadGltf(dataScene("camera_nodes.gltf"));
  for (const char* choice : {R"("hero")", "3", R"("2")"}) {
    const std::string path = writeSettings("settings_camera_unknown", std::string(R"({"camera": )") + choice + "}");
    try {
      chooseCamera(scene, loadRenderSettings(path), 10, 10);
      ADD_FAILURE() << "no error for " << choice;
    } catch (const deepref::Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("settings.json: unknown camera '"), std::string::npos) << m;
      EXPECT_NE(m.find("0 'wide' on node 'main', 1 'lens' on node 'cam'"), std::string::npos) << m;
    }
  }
  const Scene none = loadGltf(dataScene("triangle.gltf"));
  RenderSettings s;
  s.camera = "0";
  s.cameraSource = "option --camera";
  try {
    chooseCamera(none, s, 10, 10);
    ADD_FAILURE() << "no error without cameras";
  } catch (const deepref::Error& e) {
    EXPECT_NE(std::string(e.what()).find("option --camera: unknown camera '0'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("has no cameras"), std::string::npos) << e.what();
  }
}

}  // namespace
