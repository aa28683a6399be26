#include "tools/deepref/render_setup.h"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "common/error.h"
#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"

namespace deepref::cli {

namespace {

std::string withoutSuffix(const std::string& path, const std::string& suffix) {
  if (path.size() > suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0)
    return path.substr(0, path.size() - suffix.size());
  return path;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i]) return false;
  return true;
}

}  // namespace

void parseResolution(const std::string& text, int& width, int& height) {
  std::istringstream in(text);
  long w = 0, h = 0;
  char x = 0;
  if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || !(in >> std::ws).eof() || w < 1 || h < 1 || w > 65536 ||
      h > 65536)
    throw UsageError("option --resolution wants WxH with each in 1..65536 (e.g. 320x240), not '" + text + "'");
  width = static_cast<int>(w);
  height = static_cast<int>(h);
}

void parseShutter(const std::string& text, float& open, float& close) {
  std::istringstream in(text);
  double a = 0, b = 0;
  char comma = 0;
  if (!(in >> a >> comma >> b) || comma != ',' || !(in >> std::ws).eof() || !std::isfinite(a) || !std::isfinite(b) ||
      b < a)
    throw UsageError("option --shutter wants OPEN,CLOSE with OPEN <= CLOSE (seconds), not '" + text + "'");
  open = static_cast<float>(a);
  close = static_cast<float>(b);
}

renderer::Camera findCamera(const renderer::Scene& scene, const std::string& nameOrIndex) {
  for (const renderer::Camera& c : scene.cameras)
    if (c.name == nameOrIndex) return c;
  bool digits = !nameOrIndex.empty() && nameOrIndex.size() < 9;
  for (char ch : nameOrIndex) digits = digits && std::isdigit(static_cast<unsigned char>(ch));
  if (digits) {
    const size_t index = std::stoul(nameOrIndex);
    if (index < scene.cameras.size()) return scene.cameras[index];
  }
  std::string names;
  for (size_t i = 0; i < scene.cameras.size(); ++i)
    names += (i ? ", '" : "'") + scene.cameras[i].name + "'";
  throw Error(scene.sourcePath + ": unknown camera '" + nameOrIndex + "' (" +
              (scene.cameras.empty() ? std::string("the scene has no cameras") : "cameras: " + names) + ")");
}

RenderJob prepareRenderJob(const CommandLine& cl) {
  RenderJob job;
  const std::string input = cl.positionals().at(0);
  if (!std::filesystem::exists(input)) throw Error(input + ": no such file");
  renderer::RenderSettings settings;
  const bool fromSettings = endsWith(input, ".json");
  if (fromSettings) {
    settings = renderer::loadRenderSettings(input);
    if (settings.scenePath.empty()) throw Error(input + ": the settings name no 'scene' to render");
  } else {
    settings.scenePath = input;
  }

  // Flags override the settings file.
  if (cl.has("--resolution")) parseResolution(cl.get("--resolution"), settings.width, settings.height);
  settings.raysPerCell = static_cast<int>(cl.getInt("--spp-per-cell", settings.raysPerCell, 1, 255));
  if (cl.has("--shading")) settings.shading = cl.get("--shading");
  try {
    job.options.shading = renderer::parseShadingMode(settings.shading);
  } catch (const Error& e) {
    throw UsageError(std::string("option --shading: ") + e.what());
  }
  if (cl.has("--shade-at")) settings.shadeAt = cl.get("--shade-at");
  try {
    job.options.shadeAt = renderer::parseShadeAt(settings.shadeAt);
  } catch (const Error& e) {
    throw UsageError(std::string("option --shade-at: ") + e.what());
  }
  settings.seed = static_cast<uint32_t>(cl.getInt("--seed", settings.seed, 0, 4294967295L));
  if (cl.has("--shutter")) parseShutter(cl.get("--shutter"), settings.shutterOpen, settings.shutterClose);
  settings.maxLayers = static_cast<int>(cl.getInt("--max-layers", settings.maxLayers, 1, 4096));
  settings.clustering.maxSamples =
      static_cast<int>(cl.getInt("--max-samples", settings.clustering.maxSamples, 0, 1 << 20));
  if (cl.has("--no-cluster")) settings.clustering.enabled = false;
  // The same ranges as the settings file's clustering block (renderer/scene/settings.cpp).
  settings.clustering.depthTolerance =
      static_cast<float>(cl.getDouble("--depth-tolerance", settings.clustering.depthTolerance, 0.0, 1e9));
  settings.clustering.normalAngleDegrees =
      static_cast<float>(cl.getDouble("--normal-angle", settings.clustering.normalAngleDegrees, 0.0, 180.0));
  settings.clustering.colorTolerance =
      static_cast<float>(cl.getDouble("--color-tolerance", settings.clustering.colorTolerance, 0.0, 1e9));
  if (cl.has("--camera")) {
    settings.cameraOverride.enabled = false;
    settings.cameraName = cl.get("--camera");
    settings.cameraIndex = -1;
  }

  job.scenePath = settings.scenePath;
  job.scene = renderer::loadGltf(settings.scenePath, renderer::gltfLoadOptions(settings));
  if (!settings.cameraName.empty() && !job.scene.cameras.empty()) {
    // A decimal --camera that names no camera is an index.
    bool named = false;
    for (const renderer::Camera& c : job.scene.cameras) named = named || c.name == settings.cameraName;
    bool digits = settings.cameraName.size() < 9;
    for (char ch : settings.cameraName) digits = digits && std::isdigit(static_cast<unsigned char>(ch));
    if (!named && digits) {
      settings.cameraIndex = std::stoi(settings.cameraName);
      settings.cameraName.clear();
    }
  }
  if (!settings.cameraName.empty()) findCamera(job.scene, settings.cameraName);  // the error lists the names
  renderer::applySettingsToScene(job.scene, settings);
  job.camera = renderer::chooseCamera(job.scene, settings, settings.width, settings.height);

  renderer::RenderOptions& o = job.options;
  o.width = settings.width;
  o.height = settings.height;
  o.raysPerCell = settings.raysPerCell;
  o.seed = settings.seed;
  o.shutter = glm::vec2(settings.shutterOpen, settings.shutterClose);
  o.maxLayers = settings.maxLayers;
  o.cluster = settings.clustering;
  o.cluster.raysPerCell = settings.raysPerCell;
  o.threads = static_cast<int>(cl.getInt("--threads", o.threads, 0, 1024));
  job.background = {settings.background.r, settings.background.g, settings.background.b};

  // Outputs: flags, then the settings file, then names beside the deep output.
  const std::string stem = std::filesystem::path(input).stem().string();
  auto pick = [&](const char* flag, const std::string& fromFile, const std::string& fallback) {
    if (cl.has(flag)) return cl.get(flag);
    return fromFile.empty() ? fallback : fromFile;
  };
  job.deepPath = pick("--output", settings.outputs.deep, stem + ".deep.exr");
  const std::string base = withoutSuffix(withoutSuffix(job.deepPath, ".exr"), ".deep");
  const bool deepFromFlag = cl.has("--output");
  job.beautyPath = pick("--beauty", deepFromFlag ? "" : settings.outputs.beauty, base + ".beauty.exr");
  job.previewPath = pick("--preview", deepFromFlag ? "" : settings.outputs.preview, base + ".png");
  job.reportPath = pick("--report", deepFromFlag ? "" : settings.outputs.report, base + ".report.json");
  if (cl.has("--legacy")) job.legacyPath = cl.get("--legacy");
  return job;
}

}  // namespace deepref::cli
