// Hand-built scenes for the render tests: axis-aligned squares and slabs at
// known places, seen by cameras at known places, so that every expected value
// (coverage, depth, alpha) follows from the geometry by hand.
#pragma once

#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "renderer/render.h"
#include "renderer/scene/scene.h"
#include "tests/test_support.h"

namespace deepref::testing {

/// A material; returns its index.
inline int addMaterial(renderer::Scene& scene, glm::vec4 color,
                       renderer::Material::AlphaMode mode = renderer::Material::AlphaMode::kOpaque) {
  renderer::Material m;
  m.name = "m" + std::to_string(scene.materials.size());
  m.baseColorFactor = color;
  m.alphaMode = mode;
  scene.materials.push_back(m);
  return static_cast<int>(scene.materials.size() - 1);
}

/// The rectangle [x0,x1] x [y0,y1] in the plane z (facing +Z), placed by `node`
/// (-1: world space). Returns the instance index; object ids count from 1.
inline size_t addRect(renderer::Scene& scene, float x0, float x1, float y0, float y1, float z, int material,
                      int node = -1) {
  renderer::Mesh mesh;
  mesh.name = "rect" + std::to_string(scene.meshes.size());
  mesh.positions = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
  mesh.indices = {0, 1, 2, 0, 2, 3};
  mesh.material = material;
  scene.meshes.push_back(mesh);
  renderer::Instance inst;
  inst.name = mesh.name;
  inst.mesh = static_cast<int>(scene.meshes.size() - 1);
  inst.node = node;
  inst.objectId = static_cast<uint32_t>(scene.instances.size() + 1);
  scene.instances.push_back(inst);
  return scene.instances.size() - 1;
}

/// An orthographic camera at the origin looking down -Z, seeing [-xmag,xmag] x [-ymag,ymag].
inline renderer::Camera orthoCamera(float xmag = 1.0f, float ymag = 1.0f) {
  renderer::Camera c;
  c.name = "ortho";
  c.type = renderer::Camera::Type::kOrthographic;
  c.xmag = xmag;
  c.ymag = ymag;
  c.znear = 0.0f;
  c.zfar = 1000.0f;
  return c;
}

/// A perspective camera at `position` looking down -Z.
inline renderer::Camera perspectiveCamera(glm::vec3 position, float yfov = 1.0f) {
  renderer::Camera c;
  c.name = "persp";
  c.yfov = yfov;
  c.transform = glm::mat4(1.0f);
  c.transform[3] = glm::vec4(position, 1.0f);
  return c;
}

/// Options for a tiny unclustered, unlit render.
inline renderer::RenderOptions tinyOptions(int width, int height) {
  renderer::RenderOptions o;
  o.width = width;
  o.height = height;
  o.shading = renderer::ShadingMode::kUnlit;
  o.threads = 1;
  o.cluster.enabled = false;
  return o;
}

/// Renders to `dir`/name.exr and returns the beauty; `deep` receives the file read back.
inline renderer::RenderResult renderToFile(const renderer::Scene& scene, const renderer::Camera& camera,
                                           const renderer::RenderOptions& options, const std::string& path,
                                           deep::DeepImage* deepOut = nullptr) {
  renderer::RenderOutputs outputs;
  outputs.deepPath = path;
  renderer::RenderResult result = renderer::render(scene, camera, options, outputs);
  if (deepOut) *deepOut = deep::exr::readDeep(path);
  return result;
}

}  // namespace deepref::testing
