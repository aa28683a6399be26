// The render job (renderer/render_job.h): overrides over the settings file over
// the limits table's defaults, every limit accepted and one beyond refused on
// both paths (expected values from docs/render-settings.md), and the one camera
// rule (camera name, node name, index) through an override and the file.
// Nothing is rendered: a job at 16384x16384 is only prepared.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "renderer/render_job.h"
#include "tests/test_support.h"

namespace {

using namespace deepref::renderer;

std::string dataScene(const std::string& name) {
  return std::string(DEEPREF_SOURCE_DIR) + "/tests/data/scenes/" + name;
}

/// A settings file naming camera_nodes.gltf (two cameras, see tests/data/scenes/README.md) plus `extra` keys.
std::string settingsFile(const std::string& dir, const std::string& extra) {
  const std::string path = deepref::testing::scratchDir(dir) + "/job.json";
  std::ofstream(path) << "{\"scene\": \"" << dataScene("camera_nodes.gltf") << "\"" << (extra.empty() ? "" : ", ")
                      << extra << "}\n";
  return path;
}

RenderJob gltfJob(const RenderOverrides& o) { return prepareRenderJob(dataScene("camera_nodes.gltf"), o); }

TEST(RenderJob, DefaultsComeFromTheLimitsTable) {
  const RenderJob job = gltfJob({});
  EXPECT_EQ(job.options.width, 320);
  EXPECT_EQ(job.options.height, 240);
  EXPECT_EQ(job.options.raysPerCell, 1);
  EXPECT_EQ(job.options.maxLayers, 64);
  EXPECT_EQ(job.options.threads, 0);
  EXPECT_TRUE(job.options.cluster.enabled);
  EXPECT_FLOAT_EQ(job.options.cluster.depthTolerance, 0.05f);
  EXPECT_EQ(job.camera.name, "wide");  // the first camera
  EXPECT_EQ(job.deepPath, "camera_nodes.deep.exr");
  EXPECT_EQ(job.beautyPath, "camera_nodes.beauty.exr");
  EXPECT_EQ(job.previewPath, "camera_nodes.png");
  EXPECT_EQ(job.reportPath, "camera_nodes.report.json");
  EXPECT_EQ(job.legacyPath, "");
  EXPECT_EQ(RenderOptions{}.maxLayers, 64);  // the library's own default agrees
}

TEST(RenderJob, OverridesAcceptEveryLimit) {
  RenderOverrides o;
  o.raysPerCell = 255;
  o.maxLayers = 4096;
  o.resolution = Resolution{16384, 16384};
  o.threads = 1024;
  o.maxSamples = 1 << 20;
  o.normalAngle = 180.0;
  const RenderJob job = gltfJob(o);
  EXPECT_EQ(job.options.raysPerCell, 255);
  EXPECT_EQ(clusterSettings(job.options.cluster, job.options.raysPerCell).raysPerCell, 255);
  EXPECT_EQ(job.options.maxLayers, 4096);
  EXPECT_EQ(job.options.width, 16384);
  EXPECT_EQ(job.options.height, 16384);
  EXPECT_FLOAT_EQ(job.camera.aspectRatio, 1.0f);
  EXPECT_EQ(job.options.threads, 1024);
  EXPECT_EQ(job.options.cluster.maxSamples, 1 << 20);
  EXPECT_EQ(job.options.cluster.normalAngleDegrees, 180.0f);
}

TEST(RenderJob, OverridesRefuseOneBeyondEveryLimit) {
  const auto refused = [](void (*set)(RenderOverrides&), const std::string& message) {
    RenderOverrides o;
    set(o);
    try {
      gltfJob(o);
      ADD_FAILURE() << "accepted: " << message;
    } catch (const BadOverride& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  };
  refused([](RenderOverrides& o) { o.raysPerCell = 256; }, "--spp-per-cell wants a whole number from 1 to 255, not '256'");
  refused([](RenderOverrides& o) { o.raysPerCell = 0; }, "--spp-per-cell wants a whole number from 1 to 255, not '0'");
  refused([](RenderOverrides& o) { o.maxLayers = 4097; }, "--max-layers wants a whole number from 1 to 4096");
  refused([](RenderOverrides& o) { o.maxLayers = 0; }, "--max-layers");
  refused([](RenderOverrides& o) { o.resolution = Resolution{16385, 1}; }, "--resolution wants WxH with each in 1..16384");
  refused([](RenderOverrides& o) { o.resolution = Resolution{1, 16385}; }, "--resolution");
  refused([](RenderOverrides& o) { o.resolution = Resolution{0, 10}; }, "--resolution");
  refused([](RenderOverrides& o) { o.threads = 1025; }, "--threads");
  refused([](RenderOverrides& o) { o.normalAngle = 180.5; }, "--normal-angle wants a number from 0 to 180");
  refused([](RenderOverrides& o) { o.depthTolerance = -0.1; }, "--depth-tolerance");
  refused([](RenderOverrides& o) { o.shutter = ShutterInterval{1.0f, 0.5f}; }, "--shutter");
  refused([](RenderOverrides& o) { o.shading = "phong"; }, "--shading");
  refused([](RenderOverrides& o) { o.shadeAt = "corners"; }, "--shade-at");
}

TEST(RenderJob, ParsesResolutionAndShutterText) {
  const Resolution r = parseResolution("16384x16384");
  EXPECT_EQ(r.width, 16384);
  EXPECT_EQ(r.height, 16384);
  EXPECT_EQ(parseResolution("1X1").width, 1);
  EXPECT_THROW(parseResolution("16385x16384"), BadOverride);
  EXPECT_THROW(parseResolution("0x10"), BadOverride);
  EXPECT_THROW(parseResolution("320x240x"), BadOverride);
  EXPECT_THROW(parseResolution("320"), BadOverride);
  const ShutterInterval s = parseShutter("0,0.5");
  EXPECT_EQ(s.open, 0.0f);
  EXPECT_EQ(s.close, 0.5f);
  EXPECT_THROW(parseShutter("0.5,0"), BadOverride);
  EXPECT_THROW(parseShutter("0,inf"), BadOverride);
  EXPECT_THROW(parseShutter("0;1"), BadOverride);
}

TEST(RenderJob, TheSettingsFileAcceptsEveryLimitAndRefusesOneBeyond) {
  const RenderJob job = prepareRenderJob(
      settingsFile("job_limits_ok", R"("raysPerCell": 255, "maxLayers": 4096, "resolution": [16384, 16384])"), {});
  EXPECT_EQ(job.options.raysPerCell, 255);
  EXPECT_EQ(job.options.maxLayers, 4096);
  EXPECT_EQ(job.options.width, 16384);
  EXPECT_EQ(job.options.height, 16384);
  const auto refused = [](const std::string& extra, const std::string& message) {
    try {
      prepareRenderJob(settingsFile("job_limits_bad", extra), {});
      ADD_FAILURE() << "accepted: " << extra;
    } catch (const BadOverride& e) {
      ADD_FAILURE() << "a settings file error is not an override error: " << e.what();
    } catch (const deepref::Error& e) {
      EXPECT_NE(std::string(e.what()).find("job.json: " + message), std::string::npos) << e.what();
    }
  };
  refused(R"("raysPerCell": 256)", "'raysPerCell' must be in 1..255 (got 256)");
  refused(R"("raysPerCell": 0)", "'raysPerCell' must be in 1..255 (got 0)");
  refused(R"("maxLayers": 4097)", "'maxLayers' must be in 1..4096 (got 4097)");
  refused(R"("resolution": [16385, 16384])", "'resolution[0]' must be in 1..16384 (got 16385)");
}

TEST(RenderJob, OverridesBeatTheSettingsFile) {
  const std::string path = settingsFile("job_precedence", R"("raysPerCell": 3, "maxLayers": 7, "seed": 9,
      "clustering": {"enabled": true, "depthTolerance": 0.2}, "outputs": {"deep": "d.exr", "beauty": "b.exr"})");
  const RenderJob fromFile = prepareRenderJob(path, {});
  EXPECT_EQ(fromFile.options.raysPerCell, 3);
  EXPECT_EQ(fromFile.options.maxLayers, 7);
  EXPECT_EQ(fromFile.options.seed, 9u);
  EXPECT_FLOAT_EQ(fromFile.options.cluster.depthTolerance, 0.2f);
  const std::string dir = path.substr(0, path.rfind('/'));
  EXPECT_EQ(fromFile.deepPath, dir + "/d.exr");
  EXPECT_EQ(fromFile.beautyPath, dir + "/b.exr");
  EXPECT_EQ(fromFile.reportPath, dir + "/d.report.json");  // not in the file: beside its deep output
  RenderOverrides o;
  o.raysPerCell = 2;
  o.seed = 4;
  o.noCluster = true;
  o.depthTolerance = 0.5;
  o.deepPath = "out/x.deep.exr";
  const RenderJob job = prepareRenderJob(path, o);
  EXPECT_EQ(job.options.raysPerCell, 2);
  EXPECT_EQ(job.options.maxLayers, 7);  // not overridden: the file's
  EXPECT_EQ(job.options.seed, 4u);
  EXPECT_FALSE(job.options.cluster.enabled);
  EXPECT_FLOAT_EQ(job.options.cluster.depthTolerance, 0.5f);
  EXPECT_EQ(job.deepPath, "out/x.deep.exr");
  EXPECT_EQ(job.beautyPath, "out/x.beauty.exr");  // -o given: the others go beside it, not the file's
  EXPECT_EQ(job.reportPath, "out/x.report.json");
}

TEST(RenderJob, ACameraOnANodeIsChosenByTheNodesName) {
  // camera_nodes.gltf: camera 0 "wide" on node "main", camera 1 "lens" on node "cam".
  RenderOverrides byNode;
  byNode.camera = "cam";
  EXPECT_EQ(gltfJob(byNode).camera.name, "lens");
  EXPECT_EQ(gltfJob(byNode).camera.type, Camera::Type::kOrthographic);
  EXPECT_EQ(prepareRenderJob(settingsFile("job_camera_file", R"("camera": "cam")"), {}).camera.name, "lens");
  RenderOverrides byIndex;
  byIndex.camera = "1";
  EXPECT_EQ(gltfJob(byIndex).camera.name, "lens");
  RenderOverrides byName;
  byName.camera = "wide";
  EXPECT_EQ(prepareRenderJob(settingsFile("job_camera_over", R"("camera": "cam")"), byName).camera.name, "wide");
  // --camera also replaces a camera defined in the settings file.
  const std::string custom = settingsFile("job_camera_custom", R"("camera": {"position": [0, 0, 4]})");
  EXPECT_EQ(prepareRenderJob(custom, {}).camera.name, "settings");
  EXPECT_EQ(prepareRenderJob(custom, byNode).camera.name, "lens");
}

TEST(RenderJob, AnUnknownCameraListsTheCameras) {
  RenderOverrides o;
  o.camera = "nosuch";
  try {
    gltfJob(o);
    ADD_FAILURE() << "no error";
  } catch (const BadOverride& e) {
    ADD_FAILURE() << "an unknown camera is a scene error: " << e.what();
  } catch (const deepref::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("option --camera: unknown camera 'nosuch'"), std::string::npos) << m;
    EXPECT_NE(m.find("0 'wide' on node 'main', 1 'lens' on node 'cam'"), std::string::npos) << m;
  }
}

}  // namespace
