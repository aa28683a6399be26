// loadGltf: reads the file with tinygltf, checks extensions, then converts the
// chosen glTF scene (node hierarchy, instances, cameras, lights) and hands the
// meshes, materials, textures and animation to the other gltf_*.cpp parts.
#include "renderer/scene/gltf_loader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <glm/gtc/type_ptr.hpp>

#include "renderer/scene/gltf_context.h"

namespace deepref::renderer {
namespace {

using gltf::Context;

const char* const kSupportedExtensions[] = {"KHR_lights_punctual", "KHR_materials_emissive_strength"};

/// tinygltf's multi-line messages as one line.
std::string oneLine(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n') c = ';';
  return s;
}

bool finiteAll(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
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
    if (!(p.znear > 0.0)) ctx.fail(who + ": znear must be > 0");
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
      if (g.skin >= 0)
        ctx.warnings.add("skin mesh " + std::to_string(g.mesh),
                         "skins are not supported; " + ctx.meshLabel(g.mesh) + " rendered in bind pose");
      if (!g.weights.empty() && model.meshes[size_t(g.mesh)].primitives.size() > 0 &&
          model.meshes[size_t(g.mesh)].primitives[0].targets.empty())
        ctx.fail(who + ": has morph weights but " + ctx.meshLabel(g.mesh) + " has no morph targets");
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
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw Error(path + ": cannot open file");
  char magic[4] = {0, 0, 0, 0};
  probe.read(magic, 4);
  const bool binary = probe.gcount() == 4 && std::string(magic, 4) == "glTF";
  probe.close();

  tinygltf::Model model;
  tinygltf::TinyGLTF reader;
  std::string err, warn;
  const bool ok = binary ? reader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : reader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok || !err.empty()) throw Error(path + ": " + oneLine(err.empty() ? warn : err));
  // tinygltf reports unreadable images and similar losses as warnings: refuse them.
  if (!warn.empty()) throw Error(path + ": " + oneLine(warn));

  Context ctx{model, path, {}};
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
  gltf::loadTextures(ctx, scene);
  gltf::loadMaterials(ctx, scene);
  const std::vector<std::vector<int>> meshMap = gltf::loadMeshes(ctx, scene);
  placeObjects(ctx, scene, sceneIndex, meshMap);
  gltf::loadAnimation(ctx, scene, options.animation);
  scene.warnings = ctx.warnings.finish();
  return scene;
}

}  // namespace deepref::renderer
