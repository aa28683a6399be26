#include "renderer/render_job.h"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"

namespace deepref::renderer {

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

/// The override, checked against its limit, else `fallback`.
template <typename T>
T whole(const std::optional<T>& value, const IntLimit& limit, const char* flag, T fallback) {
  if (!value) return fallback;
  if (!limit.contains(static_cast<long long>(*value)))
    throw BadOverride(std::string("option ") + flag + " wants a whole number from " + std::to_string(limit.min) +
                      " to " + std::to_string(limit.max) + ", not '" + std::to_string(*value) + "'");
  return *value;
}

float real(const std::optional<double>& value, const RealLimit& limit, const char* flag, float fallback) {
  if (!value) return fallback;
  if (!std::isfinite(*value) || !limit.contains(*value)) {
    std::ostringstream message;
    message << "option " << flag << " wants a number from " << limit.min << " to " << limit.max << ", not '" << *value
            << "'";
    throw BadOverride(message.str());
  }
  return static_cast<float>(*value);
}

/// The settings file, or defaults naming the glTF file.
RenderSettings readInput(const std::string& input) {
  if (!std::filesystem::exists(input)) throw Error(input + ": no such file");
  RenderSettings settings;
  if (endsWith(input, ".json")) {
    settings = loadRenderSettings(input);
    if (settings.scenePath.empty()) throw Error(input + ": the settings name no 'scene' to render");
  } else {
    settings.scenePath = input;
  }
  return settings;
}

bool validResolution(long long width, long long height) {
  return limits::kWidth.contains(width) && limits::kHeight.contains(height);
}

[[noreturn]] void badResolution(const std::string& text) {
  throw BadOverride("option --resolution wants WxH with each in " + std::to_string(limits::kWidth.min) + ".." +
                    std::to_string(limits::kWidth.max) + " (e.g. 320x240), not '" + text + "'");
}

bool validShutter(double open, double close) {
  const RealLimit& t = limits::kShutterTime;
  return std::isfinite(open) && std::isfinite(close) && open <= close && t.contains(open) && t.contains(close);
}

[[noreturn]] void badShutter(const std::string& text) {
  throw BadOverride("option --shutter wants OPEN,CLOSE with OPEN <= CLOSE (seconds), not '" + text + "'");
}

void applyOverrides(const RenderOverrides& o, RenderSettings& s) {
  if (o.resolution) {
    if (!validResolution(o.resolution->width, o.resolution->height))
      badResolution(std::to_string(o.resolution->width) + "x" + std::to_string(o.resolution->height));
    s.width = o.resolution->width;
    s.height = o.resolution->height;
  }
  s.raysPerCell = whole(o.raysPerCell, limits::kRaysPerCell, "--spp-per-cell", s.raysPerCell);
  if (o.shading) s.shading = *o.shading;
  if (o.shadeAt) s.shadeAt = *o.shadeAt;
  s.seed = whole(o.seed, limits::kSeed, "--seed", s.seed);
  if (o.shutter) {
    if (!validShutter(o.shutter->open, o.shutter->close)) {
      std::ostringstream text;
      text << o.shutter->open << "," << o.shutter->close;
      badShutter(text.str());
    }
    s.shutterOpen = o.shutter->open;
    s.shutterClose = o.shutter->close;
  }
  s.maxLayers = whole(o.maxLayers, limits::kMaxLayers, "--max-layers", s.maxLayers);
  ClusterOptions& c = s.clustering;
  c.maxSamples = whole(o.maxSamples, limits::kMaxSamples, "--max-samples", c.maxSamples);
  if (o.noCluster) c.enabled = false;
  c.depthTolerance = real(o.depthTolerance, limits::kDepthTolerance, "--depth-tolerance", c.depthTolerance);
  c.normalAngleDegrees = real(o.normalAngle, limits::kNormalAngleDegrees, "--normal-angle", c.normalAngleDegrees);
  c.colorTolerance = real(o.colorTolerance, limits::kColorTolerance, "--color-tolerance", c.colorTolerance);
  if (o.camera) {
    s.cameraOverride.enabled = false;
    s.camera = *o.camera;
    s.cameraSource = "option --camera";
  }
}

RenderOptions renderOptions(const RenderSettings& s, const RenderOverrides& o) {
  RenderOptions options;
  try {
    options.shading = parseShadingMode(s.shading);
  } catch (const Error& e) {
    throw BadOverride(std::string("option --shading: ") + e.what());
  }
  try {
    options.shadeAt = parseShadeAt(s.shadeAt);
  } catch (const Error& e) {
    throw BadOverride(std::string("option --shade-at: ") + e.what());
  }
  options.width = s.width;
  options.height = s.height;
  options.raysPerCell = s.raysPerCell;
  options.seed = s.seed;
  options.shutter = glm::vec2(s.shutterOpen, s.shutterClose);
  options.maxLayers = s.maxLayers;
  options.cluster = s.clustering;
  options.threads = whole(o.threads, limits::kThreads, "--threads", options.threads);
  return options;
}

/// Output paths: an override, then the settings file's, then names beside the deep output.
void chooseOutputs(const std::string& input, const RenderSettings& s, const RenderOverrides& o, RenderJob& job) {
  const std::string stem = std::filesystem::path(input).stem().string();
  auto pick = [](const std::optional<std::string>& flag, const std::string& fromFile, const std::string& fallback) {
    if (flag) return *flag;
    return fromFile.empty() ? fallback : fromFile;
  };
  job.deepPath = pick(o.deepPath, s.outputs.deep, stem + ".deep.exr");
  const std::string base = withoutSuffix(withoutSuffix(job.deepPath, ".exr"), ".deep");
  const bool deepFromFlag = o.deepPath.has_value();
  job.beautyPath = pick(o.beautyPath, deepFromFlag ? "" : s.outputs.beauty, base + ".beauty.exr");
  job.previewPath = pick(o.previewPath, deepFromFlag ? "" : s.outputs.preview, base + ".png");
  job.reportPath = pick(o.reportPath, deepFromFlag ? "" : s.outputs.report, base + ".report.json");
  job.legacyPath = o.legacyPath.value_or("");
}

}  // namespace

Resolution parseResolution(const std::string& text) {
  std::istringstream in(text);
  long w = 0, h = 0;
  char x = 0;
  if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || !(in >> std::ws).eof() || !validResolution(w, h))
    badResolution(text);
  return Resolution{static_cast<int>(w), static_cast<int>(h)};
}

ShutterInterval parseShutter(const std::string& text) {
  std::istringstream in(text);
  double a = 0, b = 0;
  char comma = 0;
  if (!(in >> a >> comma >> b) || comma != ',' || !(in >> std::ws).eof() || !validShutter(a, b)) badShutter(text);
  return ShutterInterval{static_cast<float>(a), static_cast<float>(b)};
}

/// glTF's orthographic projection maps xmag and ymag to the image edges, so an xmag/ymag
/// that differs from the image's aspect would stretch; deepref keeps ymag (xmag = ymag *
/// aspect, as chooseCamera documents) and says so.
static void warnOrthographicAspect(RenderJob& job, const RenderSettings& settings) {
  if (job.camera.type != Camera::Type::kOrthographic || job.camera.node < 0) return;
  const float aspect = float(settings.width) / float(settings.height);
  for (const Camera& c : job.scene.cameras)
    if (c.node == job.camera.node && c.name == job.camera.name && std::fabs(c.xmag / c.ymag - aspect) > 1e-3f * aspect)
      job.scene.warnings.push_back("orthographic camera '" + c.name + "': xmag/ymag " + std::to_string(c.xmag / c.ymag) +
                                   " differs from the image aspect " + std::to_string(aspect) + "; ymag " +
                                   std::to_string(c.ymag) + " is kept and xmag becomes " +
                                   std::to_string(job.camera.xmag));
}

RenderJob prepareRenderJob(const std::string& sceneOrSettingsPath, const RenderOverrides& overrides) {
  RenderSettings settings = readInput(sceneOrSettingsPath);
  applyOverrides(overrides, settings);
  RenderJob job;
  job.options = renderOptions(settings, overrides);
  job.scenePath = settings.scenePath;
  job.scene = loadGltf(settings.scenePath, gltfLoadOptions(settings));
  applySettingsToScene(job.scene, settings);
  job.camera = chooseCamera(job.scene, settings, settings.width, settings.height);  // the one camera choice
  warnOrthographicAspect(job, settings);
  job.background = {settings.background.r, settings.background.g, settings.background.b};
  chooseOutputs(sceneOrSettingsPath, settings, overrides, job);
  return job;
}

}  // namespace deepref::renderer
