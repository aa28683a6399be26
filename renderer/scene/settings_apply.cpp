// Applying render settings to a loaded Scene (matte objects, volumes,
// subdivision per object) and choosing the camera, including the automatic
// framing used when neither the settings nor the glTF file give one.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <glm/gtc/matrix_transform.hpp>

#include "renderer/scene/settings.h"

namespace deepref::renderer {
namespace {

std::string settingsName(const RenderSettings& s) {
  return s.settingsPath.empty() ? std::string("render settings") : s.settingsPath;
}

std::string sceneName(const Scene& scene) {
  return scene.sourcePath.empty() ? std::string("the scene") : scene.sourcePath;
}

/// sRGB-encoded copy of a texture decoded to linear: the exact inverse transfer
/// function, for data (displacement) use of a texture that is also a colour.
Texture encodedCopy(const Texture& t) {
  Texture out = t;
  out.srgb = false;
  out.bytes.clear();
  out.bytesPerChannel = 0;
  out.texels.resize(t.texelCount());
  auto encode = [](float c) { return c <= 0.0031308f ? c * 12.92f : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f; };
  for (size_t i = 0; i < out.texels.size(); ++i) {
    const glm::vec4 v = t.texel(i);
    out.texels[i] = glm::vec4(encode(v.r), encode(v.g), encode(v.b), v.a);
  }
  out.name = t.name + " (data)";
  return out;
}

int resolveTexture(Scene& scene, const RenderSettings& s, const ObjectSubdivision& o) {
  const std::string& key = o.displacementTexture;
  if (key.empty()) return -1;
  int index = -1;
  for (size_t i = 0; i < scene.textures.size(); ++i)
    if (scene.textures[i].name == key) index = int(i);
  if (index < 0 && key.find_first_not_of("0123456789") == std::string::npos && key.size() < 9 &&
      size_t(std::stoi(key)) < scene.textures.size())
    index = std::stoi(key);
  if (index < 0)
    throw Error(settingsName(s) + ": subdivision." + o.object + ".displacement.texture: unknown texture '" + key +
                "' (" + sceneName(scene) + " has " + std::to_string(scene.textures.size()) + " textures)");
  if (scene.textures[size_t(index)].srgb) {
    scene.textures.push_back(encodedCopy(scene.textures[size_t(index)]));
    index = int(scene.textures.size() - 1);
  }
  return index;
}

std::string nodeName(const Scene& scene, const Camera& c) {
  return c.node >= 0 && size_t(c.node) < scene.nodes.size() ? scene.nodes[size_t(c.node)].name : std::string();
}

/// "'a' (node 'n'), 'b'" for every camera of the scene.
std::string cameraList(const Scene& scene) {
  std::string list;
  for (size_t i = 0; i < scene.cameras.size(); ++i) {
    const std::string node = nodeName(scene, scene.cameras[i]);
    list += (i ? ", " : "") + std::to_string(i) + " " + quotedName(scene.cameras[i].name) +
            (node.empty() ? "" : " on node " + quotedName(node));
  }
  return list;
}

/// The meshes the settings' object `name` means: its node's instances' meshes (a mesh shared
/// with instances of other names copied first, so only this node changes), else every mesh of that name.
std::vector<size_t> objectMeshes(Scene& scene, const std::string& name) {
  std::vector<size_t> out;
  std::map<int, int> copies;
  for (Instance& inst : scene.instances) {
    if (inst.name != name) continue;
    bool shared = false;
    for (const Instance& other : scene.instances) shared = shared || (other.mesh == inst.mesh && other.name != name);
    if (shared) {
      auto it = copies.find(inst.mesh);
      if (it == copies.end()) {
        scene.meshes.push_back(scene.meshes[size_t(inst.mesh)]);
        it = copies.emplace(inst.mesh, int(scene.meshes.size() - 1)).first;
      }
      inst.mesh = it->second;
    }
    out.push_back(size_t(inst.mesh));
  }
  if (!out.empty()) return out;
  for (size_t m = 0; m < scene.meshes.size(); ++m)
    if (scene.meshes[m].name == name) out.push_back(m);
  return out;
}

/// The settings' `points` and `curves` entries: radius, width and taper of the named objects' meshes.
void applyPrimitiveSizes(Scene& scene, const RenderSettings& s) {
  for (const ObjectPrimitiveSize& o : s.primitiveSizes) {
    const bool points = o.kind == PrimitiveKind::kPoints;
    bool found = false;
    for (size_t m : objectMeshes(scene, o.object)) {
      Mesh& mesh = scene.meshes[m];
      if (mesh.kind != o.kind) continue;
      found = true;
      if (o.size >= 0.0f) {
        mesh.size = o.size;
        mesh.sizes.clear();
      }
      if (o.taper >= 0.0f) mesh.taper = o.taper;
    }
    if (!found)
      throw Error(settingsName(s) + ": " + (points ? "points." : "curves.") + escapeText(o.object) + ": " +
                  sceneName(scene) + " has no node or mesh " + quotedName(o.object) + " with " +
                  (points ? "POINTS" : "LINES, LINE_STRIP or LINE_LOOP") + " primitives");
  }
}

}  // namespace

size_t resolveCamera(const Scene& scene, const std::string& choice, const std::string& source) {
  for (size_t i = 0; i < scene.cameras.size(); ++i)
    if (scene.cameras[i].name == choice) return i;
  for (size_t i = 0; i < scene.cameras.size(); ++i)
    if (!choice.empty() && nodeName(scene, scene.cameras[i]) == choice) return i;
  const bool digits = !choice.empty() && choice.size() < 9 && choice.find_first_not_of("0123456789") == std::string::npos;
  if (digits && size_t(std::stoul(choice)) < scene.cameras.size()) return size_t(std::stoul(choice));
  throw Error(source + ": unknown camera " + quotedName(choice) + " (" +
              (scene.cameras.empty() ? sceneName(scene) + " has no cameras"
                                     : sceneName(scene) + " has cameras " + cameraList(scene)) +
              "; give a camera name, the name of its node, or its index)");
}

namespace {

/// True when `path` (symlinks followed) lies inside the folder tree of the settings file.
bool insideSettingsFolder(const RenderSettings& s, const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path folder = fs::path(s.settingsPath).parent_path();
  const fs::path root = fs::weakly_canonical(fs::absolute(folder.empty() ? fs::path(".") : folder, ec), ec);
  const fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  if (ec) return false;
  auto a = root.begin(), b = p.begin();
  for (; a != root.end(); ++a, ++b)
    if (b == p.end() || *a != *b) return false;
  return true;
}

/// The smallest voxel edge of `v`'s grid in world units, under `transform`.
double worldVoxelEdge(const Volume& v, const glm::mat4& transform) {
  const glm::dmat4 m = glm::dmat4(transform) * v.grid->indexToLocal();
  return std::min({glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2]))});
}

/// Loads the grid of VDB volume `v` (item `item`, "volumes[2]") and settles its step.
void loadVdbVolume(const RenderSettings& s, Volume& v, const std::string& item) {
  const std::string where = settingsName(s) + ": " + item;
  if (!s.allowExternalPaths && !insideSettingsFolder(s, v.vdbPath))
    throw Error(where + ".vdb: " + quotedName(v.vdbPath) +
                " is outside the settings file's folder (--allow-external-paths allows it)");
  for (const glm::mat4* m : {&v.transform, &v.transformClose})
    if (!(std::fabs(glm::determinant(glm::mat3(*m))) > 1e-30f))
      throw Error(where + ": the transform is singular (or not finite)");
  v.grid = volume::VdbGrid::load(v.vdbPath, v.gridName, where);
  if (v.grid->empty()) return;
  const double edge = std::min(worldVoxelEdge(v, v.transform), worldVoxelEdge(v, v.transformClose));
  if (v.step == 0.0f) v.step = float(std::max(limits::kVolumeStep.min, edge / 2.0));
  const glm::dmat4 m = glm::dmat4(v.transform) * v.grid->indexToLocal();
  const double diagonal = glm::length(glm::dvec3(m * glm::dvec4(v.grid->indexMax() - v.grid->indexMin(), 0.0)));
  if (diagonal / v.step > volume::kMaxMarchSteps)
    throw Error(where + ".step: " + std::to_string(v.step) + " is too small for the grid: a ray through it would take " +
                std::to_string(diagonal / v.step) + " steps (at most " + std::to_string(volume::kMaxMarchSteps) + ")");
}

}  // namespace

void applySettingsToScene(Scene& scene, const RenderSettings& s) {
  uint32_t nextId = 1;
  for (const Instance& inst : scene.instances) nextId = std::max(nextId, inst.objectId + 1);
  for (size_t i = 0; i < s.volumes.size(); ++i) {
    const Volume& v = s.volumes[i];
    for (const Instance& inst : scene.instances)
      if (inst.name == v.name)
        throw Error(settingsName(s) + ": volume " + quotedName(v.name) + " has the name of a node in " + sceneName(scene));
    for (const Volume& existing : scene.volumes)
      if (existing.name == v.name) throw Error(settingsName(s) + ": two volumes are named " + quotedName(v.name));
    Volume added = v;
    if (added.shape == Volume::Shape::kVdb) loadVdbVolume(s, added, "volumes[" + std::to_string(i) + "]");
    added.objectId = nextId++;
    scene.volumes.push_back(added);
  }

  for (const std::string& name : s.matteObjects) {
    bool found = false;
    for (Instance& inst : scene.instances)
      if (inst.name == name) inst.matte = found = true;
    for (Volume& v : scene.volumes)
      if (v.name == name) v.matte = found = true;
    if (!found)
      throw Error(settingsName(s) + ": matte object " + quotedName(name) + " is neither a node with a mesh in " +
                  sceneName(scene) + " nor a volume");
  }

  for (const ObjectSubdivision& o : s.subdivision) {
    SubdivisionSettings settings = o.settings;
    settings.displacementTexture = resolveTexture(scene, s, o);
    const std::vector<size_t> meshes = objectMeshes(scene, o.object);
    const bool found = !meshes.empty();
    for (size_t m : meshes) scene.meshes[m].subdivision = settings;
    for (Mesh& m : scene.meshes)  // points and curves are not subdivided
      if (m.subdivision.enabled && m.kind != PrimitiveKind::kTriangles) {
        m.subdivision.enabled = false;
        scene.warnings.push_back(settingsName(s) + ": subdivision." + escapeText(o.object) +
                                 ": points and curves are not subdivided (mesh " + quotedName(m.name) + ")");
      }
    if (!found)
      throw Error(settingsName(s) + ": subdivision: unknown object " + quotedName(o.object) + " (no node or mesh of that name in " +
                  sceneName(scene) + ")");
  }  applyPrimitiveSizes(scene, s);
}

Camera chooseCamera(const Scene& scene, const RenderSettings& s, int width, int height) {
  if (width <= 0 || height <= 0)
    throw Error(settingsName(s) + ": resolution " + std::to_string(width) + "x" + std::to_string(height) + " is empty");
  const float aspect = float(width) / float(height);
  const float t = s.shutterOpen;
  Camera cam;
  float autoFocus = 1.0f;
  glm::vec3 lo, hi;
  const bool haveBounds = scene.worldBounds(t, lo, hi);
  const glm::vec3 centre = haveBounds ? 0.5f * (lo + hi) : glm::vec3(0.0f);

  if (s.cameraOverride.enabled) {
    const CameraOverride& o = s.cameraOverride;
    cam.name = "settings";
    cam.type = o.type;
    cam.yfov = glm::radians(o.yfovDegrees);
    cam.ymag = o.ymag;
    cam.node = -1;
    cam.transform = glm::inverse(glm::lookAt(o.position, o.target, o.up));
    autoFocus = glm::length(o.target - o.position);
    const float reach = haveBounds ? glm::length(centre - o.position) + 0.5f * glm::length(hi - lo) : autoFocus * 2;
    cam.znear = 1e-3f * std::max(autoFocus, 1e-3f);
    cam.zfar = std::max(reach * 2.0f, cam.znear * 10.0f);
  } else if (s.camera != kAutoCamera && (!s.camera.empty() || !scene.cameras.empty())) {
    const std::string source = s.cameraSource.empty() ? settingsName(s) : s.cameraSource;
    cam = scene.cameras[s.camera.empty() ? 0 : resolveCamera(scene, s.camera, source)];
    if (haveBounds) {
      const glm::mat4 m = cam.node >= 0 ? scene.worldTransform(cam.node, t) : cam.transform;
      autoFocus = std::max(glm::length(centre - glm::vec3(m[3])), 1e-3f);
    }
  } else {
    if (!haveBounds) throw Error(sceneName(scene) + ": nothing to frame (no meshes or volumes) and no camera");
    const float radius = std::max(0.5f * glm::length(hi - lo), 1e-3f);
    const float halfY = glm::radians(40.0f) * 0.5f;
    const float halfX = std::atan(std::tan(halfY) * aspect);
    const float distance = radius / std::sin(std::min(halfX, halfY));
    cam.name = "auto";
    cam.type = Camera::Type::kPerspective;
    cam.yfov = glm::radians(40.0f);
    cam.node = -1;
    // A three-quarter view from above the front (glTF's front faces +Z): 45 degrees
    // round towards +X, 30 degrees up, looking at the centre with +Y up.
    const glm::vec3 towardsEye(std::cos(glm::radians(30.0f)) * std::sin(glm::radians(45.0f)), std::sin(glm::radians(30.0f)),
                               std::cos(glm::radians(30.0f)) * std::cos(glm::radians(45.0f)));
    cam.transform = glm::inverse(glm::lookAt(centre + distance * towardsEye, centre, glm::vec3(0.0f, 1.0f, 0.0f)));
    cam.znear = std::max(distance - radius, distance * 1e-3f) * 0.5f;
    cam.zfar = (distance + radius) * 2.0f;
    autoFocus = distance;
  }
  cam.aspectRatio = aspect;
  if (cam.type == Camera::Type::kOrthographic) cam.xmag = cam.ymag * aspect;
  cam.apertureRadius = s.apertureRadius;
  cam.focusDistance = s.focusDistance > 0.0f ? s.focusDistance : autoFocus;
  return cam;
}

}  // namespace deepref::renderer
