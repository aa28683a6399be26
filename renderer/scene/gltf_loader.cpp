// loadGltf: reads the file with tinygltf, checks extensions, then converts the
// chosen glTF scene (node hierarchy, instances, cameras, lights) and hands the
// meshes, materials, textures and animation to the other gltf_*.cpp parts.
#include "renderer/scene/gltf_loader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include "common/file_snapshot.h"
#include "common/memory_budget.h"
#include "renderer/scene/gltf_context.h"
#include "renderer/scene/render_limits.h"

namespace deepref::renderer {
namespace {

using gltf::Context;

const char* const kSupportedExtensions[] = {"KHR_lights_punctual", "KHR_materials_emissive_strength",
                                            "KHR_mesh_quantization", "KHR_texture_transform"};

/// tinygltf's multi-line messages as one line.
std::string oneLine(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n') c = ';';
  return escapeText(s);
}

unsigned char uchar(char c) { return static_cast<unsigned char>(c); }

/// Which files a glTF may read: those inside its own folder tree (after
/// following symlinks), or any with allowExternalPaths. Also tinygltf's file
/// access (FsCallbacks), so that nothing else is opened whatever the URI.
class ExternalFiles {
 public:
  ExternalFiles(const std::string& gltfPath, bool allowAny) : allowAny_(allowAny) {
    namespace fs = std::filesystem;
    std::error_code ec;
    folder_ = fs::path(gltfPath).parent_path();
    root_ = fs::weakly_canonical(fs::absolute(folder_.empty() ? fs::path(".") : folder_, ec), ec);
    self_ = fs::weakly_canonical(fs::absolute(gltfPath, ec), ec);  // the file itself (maybe through a symlink)
  }
  /// `uri` (decoded) as a path: relative to the glTF's folder.
  std::filesystem::path resolve(const std::string& uri) const {
    const std::filesystem::path p(uri);
    return p.is_absolute() || folder_.empty() ? p : folder_ / p;
  }
  bool allowed(const std::string& uri) const {
    return allowAny_ || (!std::filesystem::path(uri).is_absolute() && inside(resolve(uri)));
  }
  /// A path (as tinygltf builds it) lies inside the folder tree, symlinks followed.
  bool inside(const std::filesystem::path& p) const {
    if (allowAny_) return true;
    std::error_code ec;
    const std::filesystem::path c = std::filesystem::weakly_canonical(std::filesystem::absolute(p, ec), ec);
    if (ec) return false;
    if (c == self_) return true;
    auto a = root_.begin(), b = c.begin();
    for (; a != root_.end(); ++a, ++b)
      if (b == c.end() || *a != *b) return false;
    return true;
  }
  tinygltf::FsCallbacks callbacks() {
    tinygltf::FsCallbacks fs{};
    fs.FileExists = [](const std::string& p, void* self) {
      std::error_code ec;
      return static_cast<ExternalFiles*>(self)->inside(p) && std::filesystem::is_regular_file(p, ec);
    };
    fs.ExpandFilePath = [](const std::string& p, void*) { return p; };  // no ~ or shell expansion
    fs.ReadWholeFile = [](std::vector<unsigned char>* out, std::string* err, const std::string& p, void* self) {
      return static_cast<ExternalFiles*>(self)->read(out, err, p);
    };
    fs.WriteWholeFile = [](std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
      if (err) *err = "the glTF loader writes no files";
      return false;
    };
    fs.user_data = this;
    return fs;
  }

 private:
  bool read(std::vector<unsigned char>* out, std::string* err, const std::string& p) const {
    std::error_code ec;
    if (!inside(p) || !std::filesystem::is_regular_file(p, ec)) {
      if (err) *err = "refused (not a regular file inside the glTF file's folder)";
      return false;
    }
    // One sized read (a mesh's buffer can be hundreds of MB): the size from the open
    // stream, then whatever the file still holds after it, should it have grown.
    std::ifstream in(p, std::ios::binary | std::ios::ate);
    const std::streamoff size = in ? static_cast<std::streamoff>(in.tellg()) : std::streamoff(-1);
    if (size < 0 || !in.seekg(0)) {
      if (err) *err = "cannot read it";
      return false;
    }
    out->resize(static_cast<size_t>(size));
    in.read(reinterpret_cast<char*>(out->data()), size);
    out->resize(static_cast<size_t>(in.gcount()));
    if (in.gcount() == size) out->insert(out->end(), std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad() && err) *err = "cannot read it";
    return !in.bad();
  }

  bool allowAny_;
  std::filesystem::path folder_, root_, self_;
};

/// The file's JSON text (a .glb's first chunk), or "" when it cannot be had.
std::string jsonText(const std::string& path, bool binary) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!binary) return bytes;
  if (bytes.size() < 20) return "";
  uint32_t length = 0, type = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  std::memcpy(&type, bytes.data() + 16, 4);
  if (type != 0x4E4F534Au || length > bytes.size() - 20) return "";
  return bytes.substr(20, length);
}

/// JSON arrays and objects nested deeper than this are refused before any
/// parser sees them (tinygltf's recursive parser overflows the stack at about 20,000).
constexpr size_t kMaxJsonDepth = 512;
/// Bytes the two JSON documents (ours and tinygltf's) may take per byte of JSON
/// text, for the memory budget: a DOM node is 16-48 bytes, a value in the text 2 or more.
constexpr uint64_t kJsonMemoryPerByte = 32;

/// Refuses JSON nested deeper than kMaxJsonDepth: one pass over the text,
/// strings skipped (with their escapes), brackets counted.
void checkJsonDepth(const std::string& path, const std::string& text) {
  size_t depth = 0;
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      if (c == '\\') ++i;
      else if (c == '"') inString = false;
    } else if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        throw Error(path + ": JSON nests more than " + std::to_string(kMaxJsonDepth) + " arrays/objects deep (at byte " +
                    std::to_string(i) + ")");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

/// Refuses, before tinygltf parses (and fails on, say, Draco's accessors without a
/// bufferView), a file whose extensionsRequired names an extension deepref lacks:
/// one line naming every such extension.
void refuseRequiredExtensions(const std::string& path, const nlohmann::json& doc) {
  if (!doc.is_object() || !doc.contains("extensionsRequired") || !doc["extensionsRequired"].is_array()) return;
  std::vector<std::string> missing;
  for (const nlohmann::json& e : doc["extensionsRequired"])
    if (e.is_string() && !isSupportedGltfExtension(e.get<std::string>())) missing.push_back(e.get<std::string>());
  if (missing.empty()) return;
  std::string names;
  for (const std::string& m : missing) names += (names.empty() ? "" : ", ") + quotedName(m);
  throw Error(path + ": " + (missing.size() == 1 ? "extension " : "extensions ") + names +
              (missing.size() == 1 ? " is" : " are") + " required but not supported by deepref");
}

/// A URI's %XX escapes and '+' decoded, as tinygltf decodes them.
std::string decodeUri(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(uchar(uri[i + 1])) && std::isxdigit(uchar(uri[i + 2]))) {
      out += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i] == '+' ? ' ' : uri[i];
    }
  }
  return out;
}

/// Checks the external URIs of `list` ("buffers" or "images"): inside the file's
/// folder tree (unless allowed) and, when they exist, regular files. Returns the
/// byteLength sum of the list's entries (buffers).
uint64_t checkUris(const std::string& path, const nlohmann::json& doc, const char* list, const ExternalFiles& files) {
  if (!doc.is_object() || !doc.contains(list) || !doc[list].is_array()) return 0;
  uint64_t bytes = 0;
  for (size_t i = 0; i < doc[list].size(); ++i) {
    const nlohmann::json& item = doc[list][i];
    if (!item.is_object()) continue;
    if (item.contains("byteLength") && item["byteLength"].is_number_unsigned())
      bytes += std::min<uint64_t>(item["byteLength"].get<uint64_t>(), uint64_t{1} << 50);
    if (!item.contains("uri") || !item["uri"].is_string()) continue;
    const std::string uri = item["uri"].get<std::string>();
    if (uri.rfind("data:", 0) == 0) continue;
    const std::string who = std::string(list, std::strlen(list) - 1) + " " + std::to_string(i) + ": uri " + quotedName(uri);
    const std::string decoded = decodeUri(uri);
    if (!files.allowed(decoded))
      throw Error(path + ": " + who + " is outside the glTF file's folder (absolute, or leading out of it); "
                  "deepref reads a glTF's files only from its own folder tree unless --allow-external-paths is given");
    std::error_code ec;
    const auto status = std::filesystem::status(files.resolve(decoded), ec);
    if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
      throw Error(path + ": " + who + " names " +
                  (std::filesystem::is_directory(status) ? "a directory" : "something other than a regular file") +
                  ", not a file");
  }
  return bytes;
}

/// Everything checked on the raw file before tinygltf parses it: JSON depth,
/// the memory the parse and the buffers need, required extensions, external URIs.
void precheck(const std::string& path, bool binary, const ExternalFiles& files) {
  std::error_code ec;
  const uint64_t fileBytes = std::filesystem::file_size(path, ec);
  if (!ec) checkMemoryBudget(path + ": loading its " + std::to_string(fileBytes) + "-byte file", 2 * fileBytes);
  const std::string text = jsonText(path, binary);
  checkJsonDepth(path, text);
  checkMemoryBudget(path + ": parsing its " + std::to_string(text.size()) + " bytes of JSON",
                    kJsonMemoryPerByte * uint64_t(text.size()));
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) return;  // tinygltf gives the parse error
  refuseRequiredExtensions(path, doc);
  const uint64_t bufferBytes = checkUris(path, doc, "buffers", files);
  checkUris(path, doc, "images", files);
  checkMemoryBudget(path + ": loading its buffers (" + std::to_string(bufferBytes) + " bytes)", bufferBytes);
}

bool finiteAll(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

/// Every value finite and within the world-size limit (render_limits.h).
bool boundedAll(const std::vector<double>& v) {
  for (double x : v)
    if (!(std::fabs(x) <= limits::kWorldSize)) return false;
  return true;
}

bool bounded(const glm::vec3& v) {
  const float w = float(limits::kWorldSize);
  return std::fabs(v.x) <= w && std::fabs(v.y) <= w && std::fabs(v.z) <= w;  // false for NaN
}

std::string worldLimitText() {
  return "the world-size limit of " + std::to_string(int64_t(limits::kWorldSize)) + " scene units";
}

/// Decoded vertex positions and morph offsets within the world-size limit
/// (scrambled buffer data decodes to finite but huge values), naming the mesh.
void checkMeshBounds(const Context& ctx, const Scene& scene) {
  for (const Mesh& mesh : scene.meshes) {
    const std::string who = "mesh " + quotedName(mesh.name);
    for (size_t i = 0; i < mesh.positions.size(); ++i)
      if (!bounded(mesh.positions[i]))
        ctx.fail(who + ": vertex " + std::to_string(i) + " position is beyond " + worldLimitText() +
                 " (damaged or misaligned buffer data?)");
    for (size_t t = 0; t < mesh.morphTargets.size(); ++t)
      for (const glm::vec3& d : mesh.morphTargets[t].positions)
        if (!bounded(d)) ctx.fail(who + ": morph target " + std::to_string(t) + " moves a vertex beyond " + worldLimitText());
  }
}

/// Animated translations and scales within the world-size limit, naming the node.
void checkAnimationBounds(const Context& ctx, const Scene& scene) {
  for (size_t n = 0; n < scene.nodes.size(); ++n)
    for (const AnimationChannel& c : scene.nodes[n].animation) {
      if (c.path == AnimationChannel::Path::kRotation) continue;
      for (const glm::vec4& v : c.values)
        if (!bounded(glm::vec3(v)))
          ctx.fail(ctx.nodeLabel(int(n)) + ": an animated " +
                   (c.path == AnimationChannel::Path::kScale ? "scale" : "translation") + " is beyond " + worldLimitText());
    }
}

void loadNodes(Context& ctx, Scene& scene) {
  const auto& nodes = ctx.model.nodes;
  scene.nodes.resize(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    const tinygltf::Node& g = nodes[i];
    Node& n = scene.nodes[i];
    const std::string who = ctx.nodeLabel(int(i));
    n.name = g.name.empty() ? "node" + std::to_string(i) : g.name;
    if (!finiteAll(g.matrix) || !finiteAll(g.translation) || !finiteAll(g.rotation) || !finiteAll(g.scale))
      ctx.fail(who + ": transform is not finite");
    if (!boundedAll(g.matrix) || !boundedAll(g.translation) || !boundedAll(g.scale))
      ctx.fail(who + ": transform has a value beyond " + worldLimitText());
    if (!g.matrix.empty()) {
      if (g.matrix.size() != 16) ctx.fail(who + ": matrix must have 16 numbers");
      if (!g.translation.empty() || !g.rotation.empty() || !g.scale.empty())
        ctx.fail(who + ": has both a matrix and translation/rotation/scale");
      float m[16];
      for (int k = 0; k < 16; ++k) m[k] = float(g.matrix[size_t(k)]);
      n.hasMatrix = true;
      n.matrix = glm::make_mat4(m);  // glTF matrices are column-major, like GLM
    }
    if (!g.translation.empty()) {
      if (g.translation.size() != 3) ctx.fail(who + ": translation must have 3 numbers");
      n.translation = glm::vec3(float(g.translation[0]), float(g.translation[1]), float(g.translation[2]));
    }
    if (!g.rotation.empty()) {
      if (g.rotation.size() != 4) ctx.fail(who + ": rotation must have 4 numbers");
      glm::quat q(float(g.rotation[3]), float(g.rotation[0]), float(g.rotation[1]), float(g.rotation[2]));
      const float len = glm::length(q);
      if (!(len > 1e-6f)) ctx.fail(who + ": rotation is a zero quaternion");
      if (std::fabs(len - 1.0f) > 0.01f)
        ctx.warnings.add("unnormalized rotation", who + ": rotation is not a unit quaternion (length " +
                                                      std::to_string(len) + "); normalised");
      n.rotation = q / len;
    }
    if (!g.scale.empty()) {
      if (g.scale.size() != 3) ctx.fail(who + ": scale must have 3 numbers");
      n.scale = glm::vec3(float(g.scale[0]), float(g.scale[1]), float(g.scale[2]));
    }
  }
  for (size_t i = 0; i < nodes.size(); ++i)
    for (int child : nodes[i].children) {
      if (child < 0 || size_t(child) >= nodes.size())
        ctx.fail(ctx.nodeLabel(int(i)) + ": child " + std::to_string(child) + " does not exist");
      if (scene.nodes[size_t(child)].parent >= 0)
        ctx.fail(ctx.nodeLabel(child) + " has two parents (nodes " +
                 std::to_string(scene.nodes[size_t(child)].parent) + " and " + std::to_string(i) + ")");
      scene.nodes[size_t(child)].parent = int(i);
    }
  for (size_t i = 0; i < nodes.size(); ++i) {
    size_t steps = 0;
    for (int p = scene.nodes[i].parent; p >= 0; p = scene.nodes[size_t(p)].parent)
      if (++steps > nodes.size()) ctx.fail(ctx.nodeLabel(int(i)) + " is part of a cycle in the node hierarchy");
  }
}

int chooseScene(const Context& ctx, const GltfLoadOptions& options) {
  const auto& scenes = ctx.model.scenes;
  if (options.scene.empty()) return ctx.model.defaultScene >= 0 ? ctx.model.defaultScene : 0;
  for (size_t i = 0; i < scenes.size(); ++i)
    if (scenes[i].name == options.scene) return int(i);
  const bool digits = options.scene.find_first_not_of("0123456789") == std::string::npos;
  if (digits && options.scene.size() < 9) return std::stoi(options.scene);
  ctx.fail("no scene named '" + options.scene + "' (" + std::to_string(scenes.size()) + " scenes)");
}

Camera convertCamera(const Context& ctx, int cameraIndex, int node) {
  const tinygltf::Camera& g = ctx.model.cameras[size_t(cameraIndex)];
  const std::string who = "camera " + std::to_string(cameraIndex);
  Camera c;
  c.name = !g.name.empty() ? g.name : ctx.model.nodes[size_t(node)].name;
  if (c.name.empty()) c.name = "camera" + std::to_string(cameraIndex);
  c.node = node;
  if (g.type == "perspective") {
    const auto& p = g.perspective;
    if (!(p.yfov > 0.0 && p.yfov < M_PI)) ctx.fail(who + ": yfov " + std::to_string(p.yfov) + " is not in (0, pi)");
    if (!(p.znear > 0.0 && p.znear <= limits::kWorldSize)) ctx.fail(who + ": znear must be > 0 and within " + worldLimitText());
    if (p.zfar != 0.0 && !(p.zfar > p.znear)) ctx.fail(who + ": zfar must be greater than znear");
    if (p.aspectRatio < 0.0) ctx.fail(who + ": aspectRatio must be > 0");
    c.type = Camera::Type::kPerspective;
    c.yfov = float(p.yfov);
    c.aspectRatio = float(p.aspectRatio);
    c.znear = float(p.znear);
    c.zfar = p.zfar == 0.0 ? std::numeric_limits<float>::infinity() : float(p.zfar);
  } else if (g.type == "orthographic") {
    const auto& o = g.orthographic;
    if (o.xmag == 0.0 || o.ymag == 0.0) ctx.fail(who + ": xmag and ymag must not be zero");
    if (!(std::fabs(o.xmag) <= limits::kWorldSize && std::fabs(o.ymag) <= limits::kWorldSize && o.znear <= limits::kWorldSize))
      ctx.fail(who + ": xmag, ymag and znear must be within " + worldLimitText());
    if (!(o.zfar > o.znear) || o.znear < 0.0) ctx.fail(who + ": needs 0 <= znear < zfar");
    c.type = Camera::Type::kOrthographic;
    c.xmag = float(std::fabs(o.xmag));
    c.ymag = float(std::fabs(o.ymag));
    c.znear = float(o.znear);
    c.zfar = float(o.zfar);
  } else {
    ctx.fail(who + ": unknown type '" + g.type + "'");
  }
  return c;
}

Light convertLight(const Context& ctx, int lightIndex, int node) {
  const tinygltf::Light& g = ctx.model.lights[size_t(lightIndex)];
  const std::string who = "KHR_lights_punctual light " + std::to_string(lightIndex);
  Light l;
  l.name = !g.name.empty() ? g.name : ctx.model.nodes[size_t(node)].name;
  if (l.name.empty()) l.name = "light" + std::to_string(lightIndex);
  l.node = node;
  if (g.type == "directional") l.type = Light::Type::kDirectional;
  else if (g.type == "point") l.type = Light::Type::kPoint;
  else if (g.type == "spot") l.type = Light::Type::kSpot;
  else ctx.fail(who + ": unknown type '" + g.type + "'");
  if (!g.color.empty()) {
    if (g.color.size() != 3 || !finiteAll(g.color)) ctx.fail(who + ": color must be 3 finite numbers");
    l.color = glm::vec3(float(g.color[0]), float(g.color[1]), float(g.color[2]));
  }
  if (!(g.intensity >= 0.0) || !std::isfinite(g.intensity)) ctx.fail(who + ": intensity must be >= 0");
  if (g.range < 0.0) ctx.fail(who + ": range must be > 0");
  l.intensity = float(g.intensity);
  l.range = float(g.range);
  l.innerConeAngle = float(g.spot.innerConeAngle);
  l.outerConeAngle = float(g.spot.outerConeAngle);
  if (l.type == Light::Type::kSpot &&
      !(l.innerConeAngle >= 0.0f && l.innerConeAngle < l.outerConeAngle && l.outerConeAngle <= float(M_PI / 2) + 1e-6f))
    ctx.fail(who + ": needs 0 <= innerConeAngle < outerConeAngle <= pi/2");
  return l;
}

/// A node's skin must exist; its morph weights: one per morph target of its mesh, finite.
void checkNodeWeights(const Context& ctx, int node, Scene& scene) {
  const tinygltf::Node& g = ctx.model.nodes[size_t(node)];
  if (g.skin >= 0 && size_t(g.skin) >= ctx.model.skins.size())
    ctx.fail(ctx.nodeLabel(node) + ": skin " + std::to_string(g.skin) + " does not exist");
  if (g.weights.empty()) return;
  const tinygltf::Mesh& mesh = ctx.model.meshes[size_t(g.mesh)];
  for (const tinygltf::Primitive& p : mesh.primitives)
    if (p.targets.size() != g.weights.size())
      ctx.fail(ctx.nodeLabel(node) + ": has " + std::to_string(g.weights.size()) + " morph weights but " +
               ctx.meshLabel(g.mesh) + " has " + std::to_string(p.targets.size()) + " morph targets");
  if (!finiteAll(g.weights)) ctx.fail(ctx.nodeLabel(node) + ": a morph weight is not finite");
  for (double w : g.weights) scene.nodes[size_t(node)].weights.push_back(float(w));
}

/// A skinned instance's mesh must have joints within its skin; a skin without
/// JOINTS_0 is a warning (the mesh is drawn in its bind pose, placed by its node).
void checkSkinned(Context& ctx, const Scene& scene, Instance& inst) {
  if (inst.skin < 0) return;
  const Mesh& mesh = scene.meshes[size_t(inst.mesh)];
  if (mesh.influences == 0) {
    ctx.warnings.add("skin without joints", "skin " + std::to_string(inst.skin) + " on node '" + inst.name +
                                                "' but its mesh has no JOINTS_0/WEIGHTS_0; not skinned");
    inst.skin = -1;
    return;
  }
  const size_t joints = scene.skins[size_t(inst.skin)].joints.size();
  for (uint32_t j : mesh.skinJoints)
    if (j >= joints)
      ctx.fail("mesh '" + mesh.name + "': joint " + std::to_string(j) + " but skin " + std::to_string(inst.skin) +
               " has " + std::to_string(joints) + " joints");
}

/// Every glTF skin: joints must be nodes, inverseBindMatrices a MAT4 float accessor with one per joint.
void loadSkins(const Context& ctx, Scene& scene) {
  const gltf::AccessorRule kMatrices{"inverseBindMatrices", {TINYGLTF_TYPE_MAT4}, {TINYGLTF_COMPONENT_TYPE_FLOAT}, {}, {}};
  for (size_t si = 0; si < ctx.model.skins.size(); ++si) {
    const tinygltf::Skin& g = ctx.model.skins[si];
    const std::string who = "skin " + std::to_string(si);
    Skin skin;
    skin.name = g.name;
    if (g.joints.empty()) ctx.fail(who + ": has no joints");
    for (int j : g.joints) {
      if (j < 0 || size_t(j) >= scene.nodes.size()) ctx.fail(who + ": joint node " + std::to_string(j) + " does not exist");
      skin.joints.push_back(j);
    }
    skin.inverseBindMatrices.assign(g.joints.size(), glm::mat4(1.0f));
    if (g.inverseBindMatrices >= 0) {
      const gltf::AccessorValues m = gltf::readFloatAccessor(ctx, g.inverseBindMatrices, kMatrices);
      if (m.count != g.joints.size())
        ctx.fail(who + ": " + std::to_string(m.count) + " inverse bind matrices for " +
                 std::to_string(g.joints.size()) + " joints");
      for (size_t j = 0; j < m.count; ++j) skin.inverseBindMatrices[j] = glm::make_mat4(&m.values[j * 16]);
    }
    scene.skins.push_back(std::move(skin));
  }
}

/// Sets every instance's objectName (docs/gltf-support.md, "Object names"), over the nodes that
/// have instances: the node's name when no other such node has it; else, or when the node has no
/// name, its node path (the names from its root down, "/"-separated, an unnamed node as
/// "node<N>"); and "#<N>" added to a path that is still not unique (N: the glTF node index).
void nameObjects(const tinygltf::Model& model, Scene& scene) {
  std::map<int, std::string> names;  // object node -> name
  for (const Instance& inst : scene.instances) names[inst.node];
  std::map<std::string, int> count;
  for (const auto& entry : names)
    if (!model.nodes[size_t(entry.first)].name.empty()) ++count[model.nodes[size_t(entry.first)].name];
  std::set<int> isPath;
  for (auto& [node, name] : names) {
    const std::string& own = model.nodes[size_t(node)].name;
    if (!own.empty() && count[own] == 1) {
      name = own;
      continue;
    }
    isPath.insert(node);
    for (int n = node; n >= 0; n = scene.nodes[size_t(n)].parent)
      name = scene.nodes[size_t(n)].name + (name.empty() ? "" : "/" + name);
  }
  std::map<std::string, int> uses;
  for (const auto& entry : names) ++uses[entry.second];
  for (auto& [node, name] : names)
    if (isPath.count(node) && uses[name] > 1) name += "#" + std::to_string(node);
  for (Instance& inst : scene.instances) inst.objectName = names[inst.node];
}

/// Adds instances, cameras and lights for the nodes of the chosen scene, in node order.
void placeObjects(Context& ctx, Scene& scene, int sceneIndex, const std::vector<std::vector<int>>& meshMap) {
  const tinygltf::Model& model = ctx.model;
  std::vector<char> inScene(model.nodes.size(), 0);
  std::vector<int> stack;
  if (model.scenes.empty()) {
    ctx.warnings.add("no scenes", "the file has no scenes; every root node is rendered");
    for (size_t i = 0; i < scene.nodes.size(); ++i)
      if (scene.nodes[i].parent < 0) stack.push_back(int(i));
  } else {
    for (int root : model.scenes[size_t(sceneIndex)].nodes) {
      if (root < 0 || size_t(root) >= model.nodes.size())
        ctx.fail("scene " + std::to_string(sceneIndex) + ": node " + std::to_string(root) + " does not exist");
      if (scene.nodes[size_t(root)].parent >= 0)
        ctx.fail("scene " + std::to_string(sceneIndex) + ": " + ctx.nodeLabel(root) + " is not a root node");
      stack.push_back(root);
    }
  }
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    if (inScene[size_t(n)]) continue;
    inScene[size_t(n)] = 1;
    for (int child : model.nodes[size_t(n)].children) stack.push_back(child);
  }

  // Nodes of this scene using each glTF mesh: a node's own subdivision extras copy a shared mesh.
  std::vector<int> meshUsers(model.meshes.size(), 0);
  for (size_t i = 0; i < model.nodes.size(); ++i)
    if (inScene[i] && model.nodes[i].mesh >= 0 && size_t(model.nodes[i].mesh) < model.meshes.size())
      ++meshUsers[size_t(model.nodes[i].mesh)];

  uint32_t nextId = 1;
  for (size_t i = 0; i < model.nodes.size(); ++i) {
    if (!inScene[i]) continue;
    const tinygltf::Node& g = model.nodes[i];
    const std::string who = ctx.nodeLabel(int(i));
    if (g.mesh >= 0) {
      if (size_t(g.mesh) >= model.meshes.size()) ctx.fail(who + ": mesh " + std::to_string(g.mesh) + " does not exist");
      checkNodeWeights(ctx, int(i), scene);
      const std::vector<int>& parts = meshMap[size_t(g.mesh)];
      SubdivisionSettings nodeSubdivision;
      const bool subdivided = gltf::readSubdivisionExtras(ctx, g.extras, who, nodeSubdivision);
      if (!parts.empty()) {
        const uint32_t id = nextId++;
        for (int m : parts) {
          if (subdivided && meshUsers[size_t(g.mesh)] > 1) {
            scene.meshes.push_back(scene.meshes[size_t(m)]);
            m = int(scene.meshes.size() - 1);
          }
          if (subdivided) scene.meshes[size_t(m)].subdivision = nodeSubdivision;
          Instance inst;
          inst.name = scene.nodes[i].name;
          inst.mesh = m;
          inst.node = int(i);
          inst.objectId = id;
          inst.skin = g.skin;
          checkSkinned(ctx, scene, inst);
          scene.instances.push_back(inst);
        }
      }
    }
    if (g.camera >= 0) {
      if (size_t(g.camera) >= model.cameras.size())
        ctx.fail(who + ": camera " + std::to_string(g.camera) + " does not exist");
      scene.cameras.push_back(convertCamera(ctx, g.camera, int(i)));
    }
    auto light = g.extensions.find("KHR_lights_punctual");
    if (light != g.extensions.end()) {
      const tinygltf::Value& v = light->second.Get("light");
      if (!v.IsNumber()) ctx.fail(who + ": KHR_lights_punctual without a light index");
      const int li = v.GetNumberAsInt();
      if (li < 0 || size_t(li) >= model.lights.size())
        ctx.fail(who + ": KHR_lights_punctual light " + std::to_string(li) + " does not exist (" +
                 std::to_string(model.lights.size()) + " lights)");
      scene.lights.push_back(convertLight(ctx, li, int(i)));
    }
  }
}

}  // namespace

bool isSupportedGltfExtension(const std::string& name) {
  for (const char* e : kSupportedExtensions)
    if (name == e) return true;
  return false;
}

Scene loadGltf(const std::string& path) { return loadGltf(path, GltfLoadOptions{}); }

Scene loadGltf(const std::string& path, const GltfLoadOptions& options) {
  checkRegularInputFile(path, path);  // a settings file's scene may name a FIFO or a directory
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw Error(path + ": cannot open file");
  char magic[4] = {0, 0, 0, 0};
  probe.read(magic, 4);
  const bool binary = probe.gcount() == 4 && std::string(magic, 4) == "glTF";
  probe.close();
  ExternalFiles files(path, options.allowExternalPaths);
  precheck(path, binary, files);

  tinygltf::Model model;
  tinygltf::TinyGLTF reader;
  std::vector<gltf::DecodedImage> images;  // the decoded pixels, out of tinygltf's model
  reader.SetImageLoader(&gltf::decodeImage, &images);
  reader.SetFsCallbacks(files.callbacks());
  std::string err, warn;
  const bool ok = binary ? reader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : reader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok || !err.empty()) throw Error(path + ": " + oneLine(err.empty() ? warn : err));
  // tinygltf reports unreadable images and similar losses as warnings: refuse them.
  if (!warn.empty()) throw Error(path + ": " + oneLine(warn));

  Context ctx{model, path, {}, false, std::move(images)};
  for (const std::string& e : model.extensionsUsed) ctx.quantized = ctx.quantized || e == "KHR_mesh_quantization";
  for (const std::string& e : model.extensionsRequired)
    if (!isSupportedGltfExtension(e)) ctx.fail("extension '" + e + "' is required but not supported");
  for (const std::string& e : model.extensionsUsed)
    if (!isSupportedGltfExtension(e))
      ctx.warnings.add("extension " + e, "extension '" + e + "' is not supported; ignored");

  Scene scene;
  scene.sourcePath = path;
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  for (const tinygltf::Buffer& b : model.buffers)
    if (!b.uri.empty() && b.uri.rfind("data:", 0) != 0) scene.externalFiles.push_back((folder / b.uri).string());
  for (const tinygltf::Image& im : model.images)
    if (!im.uri.empty() && im.uri.rfind("data:", 0) != 0) scene.externalFiles.push_back((folder / im.uri).string());
  const int sceneIndex = chooseScene(ctx, options);
  if (!model.scenes.empty() && (sceneIndex < 0 || size_t(sceneIndex) >= model.scenes.size()))
    ctx.fail("scene " + std::to_string(sceneIndex) + " does not exist (" + std::to_string(model.scenes.size()) +
             " scenes)");
  if (!model.scenes.empty())
    scene.sceneName = model.scenes[size_t(sceneIndex)].name.empty() ? "scene" + std::to_string(sceneIndex)
                                                                    : model.scenes[size_t(sceneIndex)].name;

  loadNodes(ctx, scene);
  loadSkins(ctx, scene);
  gltf::loadTextures(ctx, scene);
  gltf::loadMaterials(ctx, scene);
  const std::vector<std::vector<int>> meshMap = gltf::loadMeshes(ctx, scene);
  checkMeshBounds(ctx, scene);
  placeObjects(ctx, scene, sceneIndex, meshMap);
  nameObjects(ctx.model, scene);
  gltf::loadAnimation(ctx, scene, options.animation);
  checkAnimationBounds(ctx, scene);
  scene.warnings = ctx.warnings.finish();
  return scene;
}

}  // namespace deepref::renderer
