// Reading the render-settings JSON file (docs/render-settings.md) with
// nlohmann_json. Every object's keys are checked against the keys it may have,
// every value's type and range is checked, and each message names the file and
// the key path ("volumes[1].density").
#include "renderer/scene/settings.h"

#include "common/memory_budget.h"

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

namespace deepref::renderer {
namespace {

using nlohmann::json;

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& keyPath, const std::string& what) const {
    throw Error(file_ + ": " + quotedName(keyPath) + " " + what);
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  void requireObject(const json& v, const std::string& path) const {
    if (!v.is_object()) fail(path, std::string("must be an object (got ") + v.type_name() + ")");
  }

  /// Every key of object `v` must be one of `allowed`.
  void checkKeys(const json& v, const std::string& path, std::initializer_list<const char*> allowed) const {
    requireObject(v, path.empty() ? "(top level)" : path);
    for (auto it = v.begin(); it != v.end(); ++it) {
      bool known = false;
      for (const char* a : allowed) known = known || it.key() == a;
      if (!known) throw Error(file_ + ": unknown key " + quotedName(join(path, it.key())));
    }
  }

  double number(const json& v, const std::string& path, double lo, double hi) const {
    if (!v.is_number()) fail(path, std::string("must be a number (got ") + v.type_name() + ")");
    const double d = v.get<double>();
    if (!(d >= lo && d <= hi)) {
      std::ostringstream s;
      s << "must be in [" << lo << ", " << hi << "] (got " << d << ")";
      fail(path, s.str());
    }
    return d;
  }

  long long integer(const json& v, const std::string& path, long long lo, long long hi) const {
    if (!v.is_number_integer()) fail(path, std::string("must be an integer (got ") + v.type_name() + ")");
    const long long i = v.get<long long>();
    if (i < lo || i > hi)
      fail(path, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + " (got " + std::to_string(i) + ")");
    return i;
  }

  bool boolean(const json& v, const std::string& path) const {
    if (!v.is_boolean()) fail(path, std::string("must be true or false (got ") + v.type_name() + ")");
    return v.get<bool>();
  }

  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) fail(path, std::string("must be a string (got ") + v.type_name() + ")");
    return v.get<std::string>();
  }

  /// An array of `minSize`..`maxSize` finite numbers into out[0..].
  size_t numbers(const json& v, const std::string& path, size_t minSize, size_t maxSize, float* out) const {
    const std::string shape = minSize == maxSize ? std::to_string(minSize) : std::to_string(minSize) + " or " +
                                                                                  std::to_string(maxSize);
    if (!v.is_array() || v.size() < minSize || v.size() > maxSize)
      fail(path, "must be an array of " + shape + " numbers");
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number()) fail(path, "must be an array of " + shape + " numbers");
      out[i] = float(number(v[i], path + "[" + std::to_string(i) + "]", -limits::kWorldSize, limits::kWorldSize));
    }
    return v.size();
  }

  glm::vec3 vec3(const json& v, const std::string& path) const {
    float f[3];
    numbers(v, path, 3, 3, f);
    return glm::vec3(f[0], f[1], f[2]);
  }

  /// A path relative to the settings file's folder.
  std::string resolve(const std::string& p) const {
    namespace fs = std::filesystem;
    if (p.empty() || fs::path(p).is_absolute()) return p;
    const fs::path dir = fs::path(file_).parent_path();
    return dir.empty() ? p : (dir / p).lexically_normal().string();
  }

 private:
  std::string file_;
};

void readCamera(const Reader& r, const json& v, RenderSettings& s) {
  if (v.is_string()) {
    s.camera = v.get<std::string>();
    if (s.camera.empty()) r.fail("camera", "must not be empty");
  } else if (v.is_number_integer()) {
    s.camera = std::to_string(r.integer(v, "camera", 0, 1 << 20));  // an index, by resolveCamera's rule
  } else if (v.is_object()) {
    r.checkKeys(v, "camera", {"type", "position", "target", "up", "yfovDegrees", "ymag"});
    CameraOverride& c = s.cameraOverride;
    c.enabled = true;
    if (v.contains("type")) {
      const std::string t = r.string(v["type"], "camera.type");
      if (t == "perspective") c.type = Camera::Type::kPerspective;
      else if (t == "orthographic") c.type = Camera::Type::kOrthographic;
      else r.fail("camera.type", "must be \"perspective\" or \"orthographic\" (got \"" + escapeText(t) + "\")");
    }
    if (v.contains("position")) c.position = r.vec3(v["position"], "camera.position");
    if (v.contains("target")) c.target = r.vec3(v["target"], "camera.target");
    if (v.contains("up")) c.up = r.vec3(v["up"], "camera.up");
    if (v.contains("yfovDegrees")) c.yfovDegrees = float(r.number(v["yfovDegrees"], "camera.yfovDegrees", 0.01, 179));
    if (v.contains("ymag")) c.ymag = float(r.number(v["ymag"], "camera.ymag", 1e-6, 1e9));
    if (glm::length(c.target - c.position) == 0.0f) r.fail("camera.target", "must differ from camera.position");
    if (glm::length(glm::cross(c.target - c.position, c.up)) == 0.0f)
      r.fail("camera.up", "must not be parallel to the view direction");
  } else {
    r.fail("camera", std::string("must be a camera name, an index or an object (got ") + v.type_name() + ")");
  }
}

/// A 4x4 matrix: 16 numbers, column-major as glTF, or {translation, rotation (quaternion x, y, z, w), scale}.
glm::mat4 readTransform(const Reader& r, const json& v, const std::string& path) {
  if (v.is_array()) {
    float m[16];
    r.numbers(v, path, 16, 16, m);
    glm::mat4 out;
    for (int c = 0; c < 4; ++c)
      for (int row = 0; row < 4; ++row) out[c][row] = m[c * 4 + row];
    if (out[0][3] != 0.0f || out[1][3] != 0.0f || out[2][3] != 0.0f || out[3][3] != 1.0f)
      r.fail(path, "must be an affine matrix (last row 0, 0, 0, 1)");
    return out;
  }
  r.checkKeys(v, path, {"translation", "rotation", "scale"});
  glm::vec3 t(0.0f), sc(1.0f);
  glm::quat q(1.0f, 0.0f, 0.0f, 0.0f);
  if (v.contains("translation")) t = r.vec3(v["translation"], path + ".translation");
  if (v.contains("scale")) {
    if (v["scale"].is_number()) sc = glm::vec3(float(r.number(v["scale"], path + ".scale", 1e-9, 1e9)));
    else sc = r.vec3(v["scale"], path + ".scale");
  }
  if (v.contains("rotation")) {
    float f[4];
    r.numbers(v["rotation"], path + ".rotation", 4, 4, f);
    q = glm::quat(f[3], f[0], f[1], f[2]);
    if (!(glm::length(q) > 1e-6f)) r.fail(path + ".rotation", "must be a non-zero quaternion [x, y, z, w]");
    q = glm::normalize(q);
  }
  return glm::translate(glm::mat4(1.0f), t) * glm::mat4_cast(q) * glm::scale(glm::mat4(1.0f), sc);
}

/// A colour of non-negative components.
glm::vec3 readColor(const Reader& r, const json& v, const std::string& path) {
  const glm::vec3 c = r.vec3(v, path);
  if (!(c.r >= 0.0f && c.g >= 0.0f && c.b >= 0.0f)) r.fail(path, "must have components of at least 0");
  return c;
}

/// {"vdb": FILE, "grid", "density" (scale), "scale", "step", "emission", "color", "transform", "transformClose"}.
void readVdbVolume(const Reader& r, const json& v, const std::string& path, Volume& vol) {
  r.checkKeys(v, path, {"name", "vdb", "grid", "scale", "step", "emission", "color", "transform", "transformClose",
                        "matte"});
  vol.shape = Volume::Shape::kVdb;
  vol.vdbPath = r.resolve(r.string(v["vdb"], path + ".vdb"));
  if (vol.vdbPath.empty()) r.fail(path + ".vdb", "must not be empty");
  if (v.contains("grid")) vol.gridName = r.string(v["grid"], path + ".grid");
  if (vol.gridName.empty()) r.fail(path + ".grid", "must not be empty");
  vol.density = float(limits::kVolumeScale.def);
  if (v.contains("scale"))
    vol.density = float(r.number(v["scale"], path + ".scale", limits::kVolumeScale.min, limits::kVolumeScale.max));
  if (v.contains("step"))
    vol.step = float(r.number(v["step"], path + ".step", limits::kVolumeStep.min, limits::kVolumeStep.max));
  if (v.contains("emission")) vol.emission = readColor(r, v["emission"], path + ".emission");
  if (v.contains("color")) vol.color = readColor(r, v["color"], path + ".color");
  if (v.contains("transform")) vol.transform = readTransform(r, v["transform"], path + ".transform");
  vol.transformClose = vol.transform;
  if (v.contains("transformClose")) vol.transformClose = readTransform(r, v["transformClose"], path + ".transformClose");
  if (v.contains("matte")) vol.matte = r.boolean(v["matte"], path + ".matte");
}

Volume readVolume(const Reader& r, const json& v, const std::string& path) {
  r.requireObject(v, path);
  Volume vol;
  if (!v.contains("name")) r.fail(path + ".name", "is required");
  vol.name = r.string(v["name"], path + ".name");
  if (v.contains("vdb")) {
    readVdbVolume(r, v, path, vol);
    return vol;
  }
  r.checkKeys(v, path, {"name", "shape", "min", "max", "center", "radius", "density", "color", "matte"});
  const std::string shape = v.contains("shape") ? r.string(v["shape"], path + ".shape") : "box";
  if (shape == "box") {
    vol.shape = Volume::Shape::kBox;
    if (v.contains("center") || v.contains("radius")) r.fail(path, "is a box: use min and max, not center/radius");
    if (v.contains("min")) vol.boxMin = r.vec3(v["min"], path + ".min");
    if (v.contains("max")) vol.boxMax = r.vec3(v["max"], path + ".max");
    if (!(vol.boxMin.x < vol.boxMax.x && vol.boxMin.y < vol.boxMax.y && vol.boxMin.z < vol.boxMax.z))
      r.fail(path + ".max", "must be greater than min on every axis");
  } else if (shape == "sphere") {
    vol.shape = Volume::Shape::kSphere;
    if (v.contains("min") || v.contains("max")) r.fail(path, "is a sphere: use center and radius, not min/max");
    if (v.contains("center")) vol.center = r.vec3(v["center"], path + ".center");
    if (v.contains("radius")) vol.radius = float(r.number(v["radius"], path + ".radius", 1e-9, 1e30));
  } else {
    r.fail(path + ".shape", "must be \"box\" or \"sphere\" (got \"" + escapeText(shape) + "\")");
  }
  if (v.contains("density")) vol.density = float(r.number(v["density"], path + ".density", 0, 1e30));
  if (v.contains("color")) vol.color = r.vec3(v["color"], path + ".color");
  if (v.contains("matte")) vol.matte = r.boolean(v["matte"], path + ".matte");
  return vol;
}

ObjectSubdivision readSubdivision(const Reader& r, const json& v, const std::string& object, const std::string& path) {
  r.checkKeys(v, path, {"scheme", "boundary", "level", "shadingRate", "displacement"});
  ObjectSubdivision o;
  o.object = object;
  SubdivisionSettings& s = o.settings;
  s.enabled = true;
  if (v.contains("scheme")) {
    const std::string scheme = r.string(v["scheme"], path + ".scheme");
    if (scheme == "catmark") s.scheme = SubdivisionSettings::Scheme::kCatmark;
    else if (scheme == "loop") s.scheme = SubdivisionSettings::Scheme::kLoop;
    else r.fail(path + ".scheme", "must be \"catmark\" or \"loop\" (got \"" + escapeText(scheme) + "\")");
  }
  if (v.contains("boundary")) {
    const std::string b = r.string(v["boundary"], path + ".boundary");
    if (b == "edgeOnly") s.boundary = SubdivisionSettings::Boundary::kEdgeOnly;
    else if (b == "edgeAndCorner") s.boundary = SubdivisionSettings::Boundary::kEdgeAndCorner;
    else r.fail(path + ".boundary", "must be \"edgeOnly\" or \"edgeAndCorner\" (got \"" + escapeText(b) + "\")");
  }
  if (v.contains("level") && v.contains("shadingRate")) r.fail(path, "give level or shadingRate, not both");
  if (v.contains("level")) s.level = int(r.integer(v["level"], path + ".level", 0, 10));
  if (v.contains("shadingRate")) s.shadingRate = float(r.number(v["shadingRate"], path + ".shadingRate", 0.01, 1000));
  if (v.contains("displacement")) {
    const json& d = v["displacement"];
    const std::string dp = path + ".displacement";
    r.checkKeys(d, dp, {"amplitude", "frequency", "texture"});
    if (d.contains("amplitude")) s.displacementAmplitude = float(r.number(d["amplitude"], dp + ".amplitude", -1e9, 1e9));
    if (d.contains("frequency")) s.displacementFrequency = float(r.number(d["frequency"], dp + ".frequency", 0, 1e9));
    if (d.contains("texture")) {
      const json& t = d["texture"];
      if (t.is_number_integer()) o.displacementTexture = std::to_string(r.integer(t, dp + ".texture", 0, 1 << 20));
      else o.displacementTexture = r.string(t, dp + ".texture");
    }
  }
  return o;
}

/// One entry of `points` ({"radius": R}) or `curves` ({"width": W, "taper": T}).
ObjectPrimitiveSize readPrimitiveSize(const Reader& r, const json& v, const std::string& object, PrimitiveKind kind,
                                      const std::string& path) {
  ObjectPrimitiveSize o;
  o.object = object;
  o.kind = kind;
  const double world = limits::kWorldSize;
  if (kind == PrimitiveKind::kPoints) {
    r.checkKeys(v, path, {"radius"});
    if (v.contains("radius")) o.size = float(r.number(v["radius"], path + ".radius", 0, world));
  } else {
    r.checkKeys(v, path, {"width", "taper"});
    if (v.contains("width")) o.size = float(r.number(v["width"], path + ".width", 0, world));
    if (v.contains("taper")) o.taper = float(r.number(v["taper"], path + ".taper", 0, 1));
  }
  return o;
}

void readResolution(const Reader& r, const json& v, RenderSettings& s) {
  if (!v.is_array() || v.size() != 2) r.fail("resolution", "must be an array of 2 integers [width, height]");
  s.width = int(r.integer(v[0], "resolution[0]", limits::kWidth.min, limits::kWidth.max));
  s.height = int(r.integer(v[1], "resolution[1]", limits::kHeight.min, limits::kHeight.max));
}

void readShutter(const Reader& r, const json& v, RenderSettings& s) {
  r.checkKeys(v, "shutter", {"open", "close"});
  const RealLimit& t = limits::kShutterTime;
  if (v.contains("open")) s.shutterOpen = float(r.number(v["open"], "shutter.open", t.min, t.max));
  s.shutterClose = s.shutterOpen;
  if (v.contains("close")) s.shutterClose = float(r.number(v["close"], "shutter.close", t.min, t.max));
  if (s.shutterClose < s.shutterOpen) r.fail("shutter.close", "must not be before shutter.open");
}

void readShading(const Reader& r, const json& root, RenderSettings& s) {
  if (root.contains("shading")) {
    const std::string m = r.string(root["shading"], "shading");
    bool found = false;
    for (const char* name : kShadingModeNames) found = found || m == name;
    s.shading = m;
    if (!found) r.fail("shading", "must be \"lambert\", \"unlit\", \"normals\" or \"ids\" (got \"" + escapeText(m) + "\")");
  }
  if (root.contains("shadeAt")) {
    s.shadeAt = r.string(root["shadeAt"], "shadeAt");
    if (s.shadeAt != "hits" && s.shadeAt != "vertices")
      r.fail("shadeAt", "must be \"hits\" or \"vertices\" (got \"" + escapeText(s.shadeAt) + "\")");
  }
}

/// matte, volumes and subdivision: the per-object parts.
void readObjects(const Reader& r, const json& root, RenderSettings& s) {
  if (root.contains("matte")) {
    const json& v = root["matte"];
    if (!v.is_array()) r.fail("matte", "must be an array of object names");
    for (size_t i = 0; i < v.size(); ++i) s.matteObjects.push_back(r.string(v[i], "matte[" + std::to_string(i) + "]"));
  }
  if (root.contains("volumes")) {
    const json& v = root["volumes"];
    if (!v.is_array()) r.fail("volumes", "must be an array of volume objects");
    for (size_t i = 0; i < v.size(); ++i) s.volumes.push_back(readVolume(r, v[i], "volumes[" + std::to_string(i) + "]"));
  }
  if (root.contains("subdivision")) {
    const json& v = root["subdivision"];
    r.requireObject(v, "subdivision");
    for (auto it = v.begin(); it != v.end(); ++it)
      s.subdivision.push_back(readSubdivision(r, it.value(), it.key(), "subdivision." + it.key()));
  }
  for (const char* key : {"points", "curves"}) {
    if (!root.contains(key)) continue;
    const json& v = root[key];
    r.requireObject(v, key);
    const PrimitiveKind kind = std::string(key) == "points" ? PrimitiveKind::kPoints : PrimitiveKind::kCurves;
    for (auto it = v.begin(); it != v.end(); ++it)
      s.primitiveSizes.push_back(readPrimitiveSize(r, it.value(), it.key(), kind, std::string(key) + "." + it.key()));
  }
}

void readClustering(const Reader& r, const json& v, ClusterOptions& c) {
  r.checkKeys(v, "clustering", {"enabled", "depthTolerance", "normalAngleDegrees", "colorTolerance", "maxSamples",
                                  "maxError", "depthBand"});
  auto real = [&](const char* key, const RealLimit& l) {
    return float(r.number(v[key], std::string("clustering.") + key, l.min, l.max));
  };
  if (v.contains("enabled")) c.enabled = r.boolean(v["enabled"], "clustering.enabled");
  if (v.contains("depthTolerance")) c.depthTolerance = real("depthTolerance", limits::kDepthTolerance);
  if (v.contains("normalAngleDegrees")) c.normalAngleDegrees = real("normalAngleDegrees", limits::kNormalAngleDegrees);
  if (v.contains("colorTolerance")) c.colorTolerance = real("colorTolerance", limits::kColorTolerance);
  if (v.contains("maxError")) c.maxError = real("maxError", limits::kMaxError);
  if (v.contains("depthBand")) c.depthBand = real("depthBand", limits::kDepthBand);
  if (v.contains("maxSamples"))
    c.maxSamples = int(r.integer(v["maxSamples"], "clustering.maxSamples", limits::kMaxSamples.min, limits::kMaxSamples.max));
}

void readOutputs(const Reader& r, const json& v, OutputPaths& o) {
  r.checkKeys(v, "outputs", {"deep", "beauty", "preview", "report"});
  if (v.contains("deep")) o.deep = r.resolve(r.string(v["deep"], "outputs.deep"));
  if (v.contains("beauty")) o.beauty = r.resolve(r.string(v["beauty"], "outputs.beauty"));
  if (v.contains("preview")) o.preview = r.resolve(r.string(v["preview"], "outputs.preview"));
  if (v.contains("report")) o.report = r.resolve(r.string(v["report"], "outputs.report"));
}

/// The keys that name the glTF file and its scene and animation.
void readSource(const Reader& r, const json& root, RenderSettings& s) {
  if (root.contains("scene")) s.scenePath = r.resolve(r.string(root["scene"], "scene"));
  if (root.contains("gltfScene")) {
    const json& g = root["gltfScene"];
    s.gltfScene = g.is_number_integer() ? std::to_string(r.integer(g, "gltfScene", 0, 1 << 20)) : r.string(g, "gltfScene");
  }
  if (root.contains("gltfAnimation")) s.gltfAnimation = int(r.integer(root["gltfAnimation"], "gltfAnimation", 0, 1 << 20));
}

/// raysPerCell, seed, maxLayers and motionSegments (whole numbers within render_limits.h), cullBackFaces.
void readCounts(const Reader& r, const json& root, RenderSettings& s) {
  auto whole = [&](const char* key, const IntLimit& l) { return r.integer(root[key], key, l.min, l.max); };
  if (root.contains("raysPerCell")) s.raysPerCell = int(whole("raysPerCell", limits::kRaysPerCell));
  if (root.contains("seed")) s.seed = uint32_t(whole("seed", limits::kSeed));
  if (root.contains("maxLayers")) s.maxLayers = int(whole("maxLayers", limits::kMaxLayers));
  if (root.contains("motionSegments")) s.motionSegments = int(whole("motionSegments", limits::kMotionSegments));
  if (root.contains("cullBackFaces")) s.cullBackFaces = r.boolean(root["cullBackFaces"], "cullBackFaces");
}

}  // namespace

RenderSettings parseRenderSettings(const std::string& text, const std::string& path) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number no double holds
    throw Error(path + ": invalid JSON: " + e.what());
  }
  const Reader r(path);
  r.checkKeys(root, "", {"maxMemory", "scene", "gltfScene", "gltfAnimation", "resolution", "camera", "apertureRadius", "focusDistance", "shutter", "fps",
                         "raysPerCell", "seed", "shading", "shadeAt", "maxLayers", "motionSegments", "cullBackFaces", "matte", "volumes", "subdivision", "points", "curves",
                         "clustering", "outputs", "background"});
  RenderSettings s;
  s.settingsPath = path;
  readSource(r, root, s);
  if (root.contains("resolution")) readResolution(r, root["resolution"], s);
  if (root.contains("camera")) readCamera(r, root["camera"], s);
  if (root.contains("apertureRadius"))
    s.apertureRadius = float(r.number(root["apertureRadius"], "apertureRadius", limits::kApertureRadius.min,
                                      limits::kApertureRadius.max));
  if (root.contains("focusDistance")) {  // 0 = automatic, else kFocusDistance
    s.focusDistance = float(r.number(root["focusDistance"], "focusDistance", 0, limits::kFocusDistance.max));
    if (s.focusDistance != 0.0f && !(s.focusDistance >= limits::kFocusDistance.min))
      r.fail("focusDistance", "must be 0 (automatic) or at least " + std::to_string(limits::kFocusDistance.min));
  }
  if (root.contains("shutter")) readShutter(r, root["shutter"], s);
  if (root.contains("maxMemory")) {
    const json& m = root["maxMemory"];
    if (!m.is_string() || !parseMemorySize(m.get<std::string>(), s.maxMemory))
      r.fail("maxMemory", "must be a size from 1M to 1024T as a string, e.g. \"256M\" or \"8G\"");
  }
  if (root.contains("fps")) s.fps = r.number(root["fps"], "fps", limits::kFps.min, limits::kFps.max);
  readCounts(r, root, s);
  readShading(r, root, s);
  readObjects(r, root, s);
  if (root.contains("clustering")) readClustering(r, root["clustering"], s.clustering);
  if (root.contains("outputs")) readOutputs(r, root["outputs"], s.outputs);
  if (root.contains("background")) {
    float f[4] = {0, 0, 0, 1};
    r.numbers(root["background"], "background", 3, 4, f);
    s.background = glm::vec4(f[0], f[1], f[2], f[3]);
  }
  return s;
}

GltfLoadOptions gltfLoadOptions(const RenderSettings& settings) {
  GltfLoadOptions options;
  options.scene = settings.gltfScene;
  options.animation = settings.gltfAnimation;
  return options;
}

RenderSettings loadRenderSettings(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open settings file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(path + ": cannot read settings file");
  return parseRenderSettings(text.str(), path);
}

}  // namespace deepref::renderer
