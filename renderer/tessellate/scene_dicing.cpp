#include "renderer/tessellate/scene_dicing.h"

#include <algorithm>
#include <chrono>
#include <sstream>

#include "common/error.h"

namespace deepref::renderer {

Mesh toQuadMesh(const DicedMesh& diced, const Mesh& source) {
  Mesh m;
  m.name = source.name;
  m.material = source.material;
  m.sourceMesh = source.sourceMesh;
  m.sourcePrimitive = source.sourcePrimitive;
  m.positions = diced.positions;
  m.normals = diced.normals;
  m.uv0 = diced.uvs;
  m.uv1 = diced.uv1s;
  m.colors = diced.colors;
  m.indices = diced.quads;
  m.faceSizes.assign(diced.micropolygonCount(), 4);
  return m;
}

DicedScene diceScene(const Scene& scene, const Camera& camera, const SceneDicingOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.cameraToWorld.empty())
    throw Error("diceScene: no camera transform given for camera '" + camera.name + "'");
  DicedScene out;
  out.diced.assign(scene.meshes.size(), false);
  out.meshes.resize(scene.meshes.size());
  DicingBudget budget = options.budget;
  const int steps = std::max(1, options.timeSamples);
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const Mesh& mesh = scene.meshes[m];
    if (!mesh.subdivision.enabled) continue;
    DicingParams params = options.dicing;
    params.textures = &scene.textures;
    params.rasterSize = glm::vec2(static_cast<float>(options.width), static_cast<float>(options.height));
    params.shutter.clear();
    for (const Instance& inst : scene.instances) {
      if (inst.mesh != static_cast<int>(m)) continue;
      const bool moving = options.shutter.y > options.shutter.x &&
                          ((inst.node >= 0 && scene.isAnimated(inst.node)) || options.cameraToWorld.size() > 1);
      const int count = moving ? steps : 1;
      for (int s = 0; s < count; ++s) {
        const float f = count > 1 ? static_cast<float>(s) / static_cast<float>(count - 1) : 0.0f;
        const float t = options.shutter.x + f * (options.shutter.y - options.shutter.x);
        // The camera transform nearest to this shutter fraction.
        const size_t c = static_cast<size_t>(f * static_cast<float>(options.cameraToWorld.size() - 1) + 0.5f);
        ShutterSample sample;
        sample.objectToWorld = inst.node >= 0 ? scene.worldTransform(inst.node, t) : glm::mat4(1.0f);
        sample.worldToRaster = rasterFromCamera(camera, options.cameraToWorld[c], options.width, options.height);
        params.shutter.push_back(sample);
      }
    }
    if (params.shutter.empty() && mesh.subdivision.level < 0) {
      out.warnings.push_back("mesh '" + mesh.name + "': marked for subdivision but not placed in the scene; not diced");
      continue;
    }
    const auto meshStart = std::chrono::steady_clock::now();
    const DicedMesh diced = dice(mesh, params, budget);
    out.meshes[m] = toQuadMesh(diced, mesh);
    out.diced[m] = true;
    out.micropolygons += diced.micropolygonCount();
    if (options.progress) {
      std::ostringstream line;
      line.precision(3);
      line << "dice: mesh '" << mesh.name << "': " << diced.micropolygonCount() << " micropolygons ("
           << (diced.level >= 0 ? "level " + std::to_string(diced.level) : std::string("adaptive"))
           << ", longest edge " << diced.maxEdgePixels << " px, rate " << mesh.subdivision.shadingRate << ") in "
           << std::chrono::duration<double>(std::chrono::steady_clock::now() - meshStart).count() << " s";
      options.progress(line.str());
    }
  }
  out.warnings.insert(out.warnings.end(), budget.warnings.begin(), budget.warnings.end());
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace deepref::renderer
