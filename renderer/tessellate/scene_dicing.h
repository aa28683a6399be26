// Dicing a whole scene for one render: every mesh marked for subdivision is
// diced once, at the rate its closest instance needs at any time of the shutter
// (camera and object motion), against one shared micropolygon budget. The
// result is plain renderer::Mesh quads that the tracer adds like glTF meshes,
// so the tracer needs no OpenSubdiv types.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"
#include "renderer/tessellate/diced_mesh.h"

namespace deepref::renderer {

struct SceneDicingOptions {
  int width = 320, height = 240;         ///< image size in pixels
  glm::vec2 shutter{0.0f, 0.0f};         ///< [open, close] in animation seconds
  /// Camera-to-world at evenly spaced shutter fractions 0..1 (one entry: a still camera).
  std::vector<glm::mat4> cameraToWorld;
  int timeSamples = 5;                   ///< object-motion samples over the shutter (>= 1)
  DicingParams dicing;                   ///< mode and caps; shutter is filled in here
  DicingBudget budget;                   ///< scene-wide cap (sceneRemaining)
  /// Called after each diced mesh with a one-line summary (may be empty). The library prints nothing.
  std::function<void(const std::string& line)> progress;
};

struct DicedScene {
  std::vector<bool> diced;               ///< per scene mesh: replaced by `meshes[m]`
  std::vector<Mesh> meshes;              ///< per scene mesh: quads (empty unless diced)
  std::vector<std::string> warnings;     ///< caps hit, meshes without instances
  uint64_t micropolygons = 0;
  double seconds = 0.0;                  ///< wall time spent dicing
};

/// Dices every mesh with subdivision.enabled as seen through `camera`. Throws
/// deepref::Error (naming the mesh) for bad topology or settings. Deterministic.
DicedScene diceScene(const Scene& scene, const Camera& camera, const SceneDicingOptions& options);

/// The diced mesh as a quad Mesh for the tracer: `source`'s name and material,
/// limit normals, UVs and colours; one face (primitive id) per micropolygon.
Mesh toQuadMesh(const DicedMesh& diced, const Mesh& source);

}  // namespace deepref::renderer
