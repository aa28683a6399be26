// REYES-style dicing of subdivision surfaces into micropolygons about
// `shadingRate` pixels across. The paper's renderer is a micropolygon/ray
// hybrid: highly tessellated, motion-blurred micropolygons are what makes naive
// deep output explode, so the tracer needs a dense, crack-free mesh whose every
// edge is at most the shading rate on screen at any time of the shutter. This
// module is the only OpenSubdiv user: it refines a renderer::Mesh with Far
// (uniform levels) or Bfr (per-edge adaptive rates), evaluates limit positions,
// limit normals and face-varying UVs, displaces along the normal, and returns
// plain arrays that the Embree accel consumes as quads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace deepref::renderer {

/// One time sample of the shutter: where the object is and how the world maps to raster.
struct ShutterSample {
  glm::mat4 objectToWorld{1.0f};
  /// Homogeneous world -> raster: raster (x, y) = (c.x / c.w, c.y / c.w) of M * (p, 1),
  /// in pixels; c.w > 0 in front of the camera (1 for orthographic). See rasterFromCamera().
  glm::mat4 worldToRaster{1.0f};
};

struct DicingParams {
  /// Shutter time samples (camera and object motion). Empty: no screen-space
  /// measure, so only a fixed level (mesh.subdivision.level >= 0) can be used.
  std::vector<ShutterSample> shutter;
  enum class Mode {
    kUniform,   ///< one Far uniform level per mesh
    kAdaptive,  ///< Bfr tessellation, one rate per base edge shared by both faces
  } mode = Mode::kAdaptive;
  std::size_t maxMicropolygonsPerMesh = 2'000'000;
  int maxLevel = 10;                     ///< uniform: highest refinement level
  int maxEdgeRate = 1024;                ///< adaptive: most segments per base edge
  float minDepth = 1e-3f;                ///< clip space w below this is clipped (behind the eye)
  /// Image size in pixels for off-screen culling; {0, 0}: every segment counts as on screen.
  /// A segment entirely beyond one side of the image (grown by kOffscreenMargin) at a
  /// sample counts 1/offscreenCoarsening of its length there: off-screen parts (seen only
  /// by shadow rays) are diced that much coarser.
  glm::vec2 rasterSize{0.0f};
  float offscreenCoarsening = 8.0f;
  const std::vector<Texture>* textures = nullptr;  ///< for a displacement texture
};

/// Micropolygons per scene and the warnings of every dice() call sharing it.
struct DicingBudget {
  std::size_t sceneRemaining = 8'000'000;
  std::vector<std::string> warnings;     ///< one per mesh that hit a cap; the caller prints them
};

/// The diced mesh in object space. Micropolygon i is quads[4i..4i+3]; a triangle
/// repeats its third vertex (Embree's quad convention). Counter-clockwise as the input.
struct DicedMesh {
  std::string name;
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;        ///< unit, per vertex (limit normal, or of the displaced grid)
  std::vector<glm::vec2> uvs;            ///< from uv0 (face-varying), or empty when the mesh has none
  std::vector<glm::vec2> uv1s;           ///< from uv1, likewise
  std::vector<glm::vec4> colors;         ///< from colors (COLOR_0), likewise
  std::vector<uint32_t> quads;
  std::vector<uint32_t> baseFaces;       ///< per micropolygon: the input face it came from
  /// Per vertex: where it lies on the limit surface, as OpenSubdiv's Ptex face
  /// index (Far::PtexIndices) and (u, v) in that face's [0,1]^2.
  std::vector<uint32_t> ptexFaces;
  std::vector<glm::vec2> ptexUVs;
  int level = -1;                        ///< uniform refinement level used, or -1 (adaptive)
  float displacementBound = 0.0f;        ///< no point moved farther than this (object space)
  /// Longest diced edge on screen over the shutter (0: no shutter); off-screen edges count
  /// divided by DicingParams::offscreenCoarsening, as when dicing.
  float maxEdgePixels = 0.0f;

  std::size_t micropolygonCount() const { return quads.size() / 4; }
};

/// Dices `mesh` (object space) per its SubdivisionSettings and `params`; takes its
/// micropolygons from `budget` and appends a warning naming the mesh when a cap lowers
/// the rate. Throws deepref::Error naming the mesh for bad topology or indices.
/// Deterministic; thread-safe for distinct budgets.
DicedMesh dice(const Mesh& mesh, const DicingParams& params, DicingBudget& budget);

/// Longest projected edge (pixels) of any micropolygon of `diced` at any shutter
/// sample; an edge with an end behind minDepth is clipped to it, an off-screen one
/// divided by offscreenCoarsening (with rasterSize set). 0 without samples.
float maxProjectedEdgePixels(const DicedMesh& diced, const DicingParams& params);

/// World -> raster matrix for ShutterSample: `camera` (looking down its -Z) placed by
/// `cameraToWorld`, an image of width x height pixels, y down (raster 0..width across),
/// square pixels (the horizontal field follows width / height, as the tracer's camera).
glm::mat4 rasterFromCamera(const Camera& camera, const glm::mat4& cameraToWorld, int width,
                           int height);

}  // namespace deepref::renderer
