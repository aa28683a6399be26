#include "tools/deepref/render_setup.h"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "deep/error.h"
#include "renderer/scene/gltf_loader.h"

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
  if (endsWith(input, ".json")) throw Error(input + ": render-settings files are read by renderer/scene/settings.h");
  job.scenePath = input;
  job.scene = renderer::loadGltf(input);

  renderer::RenderOptions& o = job.options;
  if (cl.has("--resolution")) parseResolution(cl.get("--resolution"), o.width, o.height);
  o.raysPerCell = static_cast<int>(cl.getInt("--spp-per-cell", o.raysPerCell, 1, 255));
  if (cl.has("--shading")) {
    try {
      o.shading = renderer::parseShadingMode(cl.get("--shading"));
    } catch (const Error& e) {
      throw UsageError(std::string("option --shading: ") + e.what());
    }
  }
  o.threads = static_cast<int>(cl.getInt("--threads", o.threads, 0, 1024));
  o.seed = static_cast<uint32_t>(cl.getInt("--seed", o.seed, 0, 4294967295L));
  if (cl.has("--shutter")) parseShutter(cl.get("--shutter"), o.shutter.x, o.shutter.y);
  o.maxLayers = static_cast<int>(cl.getInt("--max-layers", o.maxLayers, 1, 4096));
  o.cluster.maxSamples = static_cast<int>(cl.getInt("--max-samples", o.cluster.maxSamples, 0, 1 << 20));
  if (cl.has("--no-cluster")) o.cluster.enabled = false;

  if (cl.has("--camera")) {
    job.camera = findCamera(job.scene, cl.get("--camera"));
  } else if (!job.scene.cameras.empty()) {
    job.camera = job.scene.cameras.front();
  } else {
    throw Error(input + ": the scene has no camera");
  }

  const std::string stem = std::filesystem::path(input).stem().string();
  job.deepPath = cl.get("--output", stem + ".deep.exr");
  const std::string base = withoutSuffix(withoutSuffix(job.deepPath, ".exr"), ".deep");
  job.beautyPath = cl.get("--beauty", base + ".beauty.exr");
  job.previewPath = cl.get("--preview", base + ".png");
  job.reportPath = cl.get("--report", base + ".report.json");
  return job;
}

}  // namespace deepref::cli
