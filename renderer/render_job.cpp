#include "renderer/render_job.h"

#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <algorithm>
#include <thread>
#include <vector>

#include "common/file_snapshot.h"
#include "common/memory_budget.h"
#include "deep/fragment.h"
#include "deep/sample.h"
#include "renderer/object_ids.h"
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
  checkRegularInputFile(input, input);  // missing, a directory or a FIFO: one line, nothing opened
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
  s.motionSegments = whole(o.motionSegments, limits::kMotionSegments, "--motion-segments", s.motionSegments);
  if (o.noCullBackFaces) s.cullBackFaces = false;
  ClusterOptions& c = s.clustering;
  c.maxSamples = whole(o.maxSamples, limits::kMaxSamples, "--max-samples", c.maxSamples);
  if (o.noCluster) c.enabled = false;
  c.depthTolerance = real(o.depthTolerance, limits::kDepthTolerance, "--depth-tolerance", c.depthTolerance);
  c.normalAngleDegrees = real(o.normalAngle, limits::kNormalAngleDegrees, "--normal-angle", c.normalAngleDegrees);
  c.colorTolerance = real(o.colorTolerance, limits::kColorTolerance, "--color-tolerance", c.colorTolerance);
  c.maxError = real(o.maxError, limits::kMaxError, "--max-error", c.maxError);
  c.depthBand = real(o.depthBand, limits::kDepthBand, "--depth-band", c.depthBand);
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
  options.motionSegments = s.motionSegments;
  options.cullBackFaces = s.cullBackFaces;
  options.cluster = s.clustering;
  options.threads = whole(o.threads, limits::kThreads, "--threads", options.threads);
  return options;
}

/// Output paths: an override, then the settings file's, then names beside the deep output.
void chooseOutputs(const std::string& input, const RenderSettings& s, const RenderOverrides& o, RenderJob& job,
                   bool frames) {
  const std::string stem = std::filesystem::path(input).stem().string() + (frames ? ".####" : "");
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

/// Every output path with its frame pattern replaced; BadOverride naming a path that has none.
void substituteFrames(RenderJob& job, int frame) {
  for (std::string* p : {&job.deepPath, &job.beautyPath, &job.previewPath, &job.reportPath, &job.legacyPath}) {
    if (p->empty()) continue;
    std::string named;
    if (!substituteFrame(*p, frame, named))
      throw BadOverride("option --frames: output '" + *p + "' has no frame pattern (#### or %04d)");
    *p = named;
  }
}

/// RenderOptions::region from --crop or --tile, checked against the image.
deep::Box2i chooseRegion(const RenderOverrides& o, int width, int height) {
  if (o.crop && o.tile) throw BadOverride("options --crop and --tile cannot be given together");
  if (o.crop) {
    const PixelCrop& c = *o.crop;
    if (c.x1 > width || c.y1 > height)
      throw BadOverride("option --crop " + std::to_string(c.x0) + "," + std::to_string(c.y0) + "," +
                        std::to_string(c.x1) + "," + std::to_string(c.y1) + " reaches outside the " +
                        std::to_string(width) + "x" + std::to_string(height) + " image");
    return deep::Box2i{c.x0, c.y0, c.x1 - 1, c.y1 - 1};
  }
  if (o.tile) {
    const TileChoice& t = *o.tile;
    if (t.count > height)
      throw BadOverride("option --tile " + std::to_string(t.index) + "/" + std::to_string(t.count) + ": more tiles than the " +
                        std::to_string(height) + " rows of the image");
    const auto row = [&](int i) { return static_cast<int>(static_cast<long long>(i) * height / t.count); };
    return deep::Box2i{0, row(t.index), width - 1, row(t.index + 1) - 1};
  }
  return deep::Box2i{};
}

/// The fnv1a64 hash and size of a file's bytes, read in 1 MB pieces (a large mesh's
/// buffer is hashed without a second whole copy of it in memory).
struct FileDigest {
  uint64_t hash = kFnv1a64Basis;
  size_t size = 0;
};
FileDigest fileDigest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot read (for the render fingerprint)");
  FileDigest d;
  std::vector<char> piece(size_t{1} << 20);
  while (in) {
    in.read(piece.data(), static_cast<std::streamsize>(piece.size()));
    const size_t got = static_cast<size_t>(in.gcount());
    d.hash = fnv1a64(piece.data(), got, d.hash);
    d.size += got;
  }
  if (in.bad()) throw Error(path + ": cannot read (for the render fingerprint)");
  return d;
}

std::string exact(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%a", v);
  return text;
}

}  // namespace

uint64_t fnv1a64(const char* bytes, size_t size, uint64_t hash) {
  for (size_t i = 0; i < size; ++i) {
    hash ^= static_cast<unsigned char>(bytes[i]);
    hash *= 0x100000001b3ull;
  }
  return hash;
}

uint64_t fnv1a64(const std::string& bytes, uint64_t hash) { return fnv1a64(bytes.data(), bytes.size(), hash); }

std::string renderFingerprintText(const RenderJob& job, const std::vector<std::string>& inputFiles) {
  std::ostringstream t;
  t << "deepref fingerprint 1\n";
  for (const std::string& f : inputFiles) {
    const FileDigest d = fileDigest(f);
    char line[64];
    std::snprintf(line, sizeof line, "file %zu %016" PRIx64 "\n", d.size, d.hash);
    t << line;
  }
  const RenderOptions& o = job.options;
  const ClusterOptions& c = o.cluster;
  t << "camera " << job.camera.name << "\nresolution " << o.width << "x" << o.height << "\nraysPerCell "
    << o.raysPerCell << "\nseed " << o.seed << "\nshading " << shadingModeName(o.shading) << "\nshadeAt "
    << shadeAtName(o.shadeAt) << "\nshutter " << exact(o.shutter.x) << " " << exact(o.shutter.y) << "\nmaxLayers "
    << o.maxLayers << "\ntileSize " << o.tileSize << "\nmotionSteps " << o.motionSteps << "\nmotionSegments "
    << o.motionSegments << "\ncullBackFaces " << (o.cullBackFaces ? "on" : "off") << "\ncluster "
    << (c.enabled ? "on" : "off") << " " << c.maxSamples << " " << exact(c.depthTolerance) << " "
    << exact(c.normalAngleDegrees) << " " << exact(c.colorTolerance) << " maxError " << exact(c.maxError)
    << " depthBand " << exact(c.depthBand) << "\n";
  if (job.frame) t << "frame " << *job.frame << " fps " << exact(job.fps) << "\n";
  return t.str();
}

bool substituteFrame(const std::string& pattern, int frame, std::string& out) {
  const size_t hash = pattern.find('#');
  const size_t percent = pattern.find('%');
  char number[32];
  if (hash != std::string::npos && (percent == std::string::npos || hash < percent)) {
    const size_t end = pattern.find_first_not_of('#', hash);
    const int width = static_cast<int>((end == std::string::npos ? pattern.size() : end) - hash);
    std::snprintf(number, sizeof number, "%0*d", width, frame);
    out = pattern.substr(0, hash) + number + (end == std::string::npos ? "" : pattern.substr(end));
    return true;
  }
  if (percent == std::string::npos) return false;
  size_t i = percent + 1;
  int width = 0;
  while (i < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[i])))
    width = width * 10 + (pattern[i++] - '0');
  if (i >= pattern.size() || pattern[i] != 'd' || width > 20) return false;
  std::snprintf(number, sizeof number, "%0*d", width, frame);
  out = pattern.substr(0, percent) + number + pattern.substr(i + 1);
  return true;
}

namespace {

[[noreturn]] void badFlag(const char* flag, const char* wants, const std::string& text) {
  throw BadOverride(std::string("option ") + flag + " wants " + wants + ", not '" + text + "'");
}

/// Reads `count` integers separated by `separator` (each may carry a sign); false on anything else.
bool readInts(const std::string& text, char separator, int count, long long* values) {
  std::istringstream in(text);
  for (int i = 0; i < count; ++i) {
    if (i > 0) {
      char c = 0;
      if (!(in >> c) || c != separator) return false;
    }
    if (!(in >> values[i])) return false;
  }
  return (in >> std::ws).eof();
}

}  // namespace

PixelCrop parseCrop(const std::string& text) {
  long long v[4] = {0, 0, 0, 0};
  const char* wants = "X0,Y0,X1,Y1 with 0 <= X0 < X1 and 0 <= Y0 < Y1 (pixels, half-open)";
  if (!readInts(text, ',', 4, v) || v[0] < 0 || v[1] < 0 || v[2] <= v[0] || v[3] <= v[1] ||
      v[2] > limits::kMaxImageSide || v[3] > limits::kMaxImageSide)
    badFlag("--crop", wants, text);
  return PixelCrop{int(v[0]), int(v[1]), int(v[2]), int(v[3])};
}

TileChoice parseTile(const std::string& text) {
  long long v[2] = {0, 0};
  if (!readInts(text, '/', 2, v) || v[0] < 0 || v[1] < 1 || v[0] >= v[1] || v[1] > limits::kMaxImageSide)
    badFlag("--tile", "I/N with 0 <= I < N (tiles numbered from 0)", text);
  return TileChoice{int(v[0]), int(v[1])};
}

FrameRange parseFrames(const std::string& text) {
  const char* wants = "A-B[:STEP] or A, whole frame numbers with A <= B and STEP >= 1";
  const size_t colon = text.find(':');
  const std::string range = text.substr(0, colon);
  long long step = 1, first = 0, last = 0;
  if (colon != std::string::npos && !readInts(text.substr(colon + 1), ',', 1, &step)) badFlag("--frames", wants, text);
  const size_t dash = range.find('-', 1);  // a leading '-' is a sign
  if (dash == std::string::npos) {
    if (!readInts(range, ',', 1, &first)) badFlag("--frames", wants, text);
    last = first;
  } else if (!readInts(range.substr(0, dash), ',', 1, &first) || !readInts(range.substr(dash + 1), ',', 1, &last)) {
    badFlag("--frames", wants, text);
  }
  if (first > last || step < 1 || !limits::kFrame.contains(first) || !limits::kFrame.contains(last) ||
      step > limits::kFrame.max)
    badFlag("--frames", wants, text);
  return FrameRange{int(first), int(last), int(step)};
}

std::vector<int> frameNumbers(const FrameRange& range) {
  std::vector<int> frames;
  for (long long f = range.first; f <= range.last; f += range.step) frames.push_back(static_cast<int>(f));
  return frames;
}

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
uint64_t renderMemoryEstimate(const RenderOptions& o, uint64_t layers) {
  const deep::Box2i region = o.region.isEmpty() ? deep::Box2i{0, 0, o.width - 1, o.height - 1} : o.region;
  const uint64_t pixels = uint64_t(region.width()) * uint64_t(region.height());
  const uint64_t fragmentsPerPixel = uint64_t(64) * uint64_t(o.raysPerCell) * layers;
  const uint64_t perSample = sizeof(deep::DeepSample) + 32;  // a sample and its normal and id channels
  const uint64_t cores = std::max(1u, std::thread::hardware_concurrency());
  const uint64_t threads = o.threads > 0 ? std::min<uint64_t>(uint64_t(o.threads), cores) : cores;
  const uint64_t bandRows = uint64_t(std::min(o.tileSize, region.height()));
  const uint64_t bands = o.cluster.enabled ? 0 : 2 * bandRows * uint64_t(region.width()) * fragmentsPerPixel * perSample;
  return pixels * (5 * sizeof(float) + 4) + threads * fragmentsPerPixel * (sizeof(deep::Fragment) + perSample) + bands;
}

uint64_t layersBound(const Scene& scene, int maxLayers) {
  const auto cap = uint64_t(std::max(1, maxLayers));
  if (!scene.volumes.empty()) return cap;  // volume pieces are split by their alpha, not counted here
  uint64_t hits = 0;
  for (const Instance& inst : scene.instances) {
    const Mesh& m = scene.meshes.at(size_t(inst.mesh));
    if (m.subdivision.enabled) return cap;  // diced: more faces than the mesh has
    if (m.kind == PrimitiveKind::kPoints) {
      hits += m.indices.size();  // one hit per sphere: no back faces
    } else if (m.kind == PrimitiveKind::kCurves) {
      hits += 2 * m.indices.size();  // a bent strand can be entered twice per segment
    } else if (m.faceSizes.empty()) {
      hits += m.indices.size() / 3;
    } else {
      for (uint32_t n : m.faceSizes) hits += n > 2 ? n - 2 : 0;
    }
    if (hits >= cap) return cap;
  }
  return std::max<uint64_t>(1, hits);
}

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

RenderJob prepareRenderJob(const std::string& sceneOrSettingsPath, const RenderOverrides& overrides,
                           std::optional<int> frame) {
  RenderSettings settings = readInput(sceneOrSettingsPath);
  if (settings.maxMemory != 0 && !memoryBudgetFromCommandLine()) setMemoryBudget(settings.maxMemory, false);
  applyOverrides(overrides, settings);
  RenderJob job;
  job.fps = settings.fps;
  if (overrides.fps) {
    real(overrides.fps, limits::kFps, "--fps", 0.0f);  // checks the limit
    job.fps = *overrides.fps;
  }
  if (frame) {
    job.frame = frame;
    const double time = static_cast<double>(*frame) / job.fps;
    settings.shutterOpen = static_cast<float>(time + settings.shutterOpen);
    settings.shutterClose = static_cast<float>(time + settings.shutterClose);
  }
  job.options = renderOptions(settings, overrides);
  job.options.region = chooseRegion(overrides, settings.width, settings.height);
  job.scenePath = settings.scenePath;
  GltfLoadOptions loadOptions = gltfLoadOptions(settings);
  loadOptions.allowExternalPaths = overrides.allowExternalPaths;
  job.scene = loadGltf(settings.scenePath, loadOptions);
  settings.allowExternalPaths = overrides.allowExternalPaths;  // for the volumes' VDB files
  applySettingsToScene(job.scene, settings);
  assignObjectIds(job.scene);  // after the settings' volumes are added: every object hashed once
  checkMemoryBudget(sceneOrSettingsPath + ": render of " + std::to_string(job.options.width) + "x" +
                        std::to_string(job.options.height) + " at maxLayers " + std::to_string(job.options.maxLayers) +
                        ", " + std::to_string(64 * job.options.raysPerCell) + " rays a pixel",
                    renderMemoryEstimate(job.options, layersBound(job.scene, job.options.maxLayers)));
  job.camera = chooseCamera(job.scene, settings, settings.width, settings.height);  // the one camera choice
  warnOrthographicAspect(job, settings);
  job.background = {settings.background.r, settings.background.g, settings.background.b};
  chooseOutputs(sceneOrSettingsPath, settings, overrides, job, frame.has_value());
  if (frame) substituteFrames(job, *frame);
  std::vector<std::string> inputs;
  if (sceneOrSettingsPath != settings.scenePath) inputs.push_back(sceneOrSettingsPath);
  inputs.push_back(settings.scenePath);
  inputs.insert(inputs.end(), job.scene.externalFiles.begin(), job.scene.externalFiles.end());
  job.fingerprint = "fnv1a64:";
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, fnv1a64(renderFingerprintText(job, inputs)));
  job.fingerprint += hex;
  return job;
}

}  // namespace deepref::renderer
