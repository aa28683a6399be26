// Displacement of diced micropolygons along their normals, REYES style: a
// procedural gradient noise (amplitude, frequency) or a texture's red channel
// by UV. Displacement happens per geometric point (vertices split at UV seams
// move together), so a closed mesh stays closed; normals are then recomputed
// from the displaced grid, and the bound lets the tracer grow its boxes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"
#include "renderer/tessellate/diced_mesh.h"

namespace deepref::renderer {

/// Deterministic 3D gradient noise (Perlin's improved construction with a hashed
/// lattice): continuous, 0 at every integer lattice point, clamped to [-1, 1].
float gradientNoise(const glm::vec3& p);

/// Red channel of `texture` at glTF UV `uv` ((0,0) = top-left), with its wrap modes,
/// bilinear unless `nearest`. Throws deepref::Error if the texture has no texels.
float sampleRed(const Texture& texture, const glm::vec2& uv);

namespace tessellate {

/// Moves each point of `diced` along its normal by amplitude * h, h = gradientNoise
/// (frequency * P) or the red channel of the displacement texture at the point's UV;
/// recomputes normals and sets displacementBound. `pointOf` maps vertex -> point id.
void displace(DicedMesh& diced, const std::vector<uint32_t>& pointOf, const Mesh& mesh,
              const std::vector<Texture>* textures);

/// Area-weighted micropolygon normals per point; with `onlyDegenerate`, only
/// vertices whose normal is zero or not finite are replaced.
void gridNormals(DicedMesh& diced, const std::vector<uint32_t>& pointOf, bool onlyDegenerate);

}  // namespace tessellate
}  // namespace deepref::renderer
