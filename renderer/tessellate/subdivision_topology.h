// The control cage of a subdivision mesh as OpenSubdiv wants it. glTF meshes
// split vertices wherever a UV or normal changes, which would cut the surface
// into disconnected patches; here bit-identical positions are welded back into
// one control point and the original vertex index becomes the face-varying
// index of the UVs (and of TEXCOORD_1 and COLOR_0, carried the same way).
// Internal to renderer/tessellate.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <opensubdiv/far/topologyRefiner.h>

#include "renderer/scene/scene.h"

namespace deepref::renderer::tessellate {

constexpr int kMaxAttributes = 8;       ///< floats of face-varying data per vertex

struct Cage {
  std::vector<glm::vec3> points;         ///< welded control points
  std::vector<int> faceSizes;
  std::vector<int> faceVertices;         ///< indices into points
  /// Per face-vertex: the original vertex index, which indexes `attributes` (the
  /// face-varying channel); empty when the mesh has no UVs or colours.
  std::vector<int> faceAttrIndices;
  /// Per original vertex, interleaved: uv0 (2 floats), uv1 (2), colour (4), whichever exist.
  std::vector<float> attributes;
  int attributeWidth = 0;
  int uv0Offset = -1, uv1Offset = -1, colorOffset = -1;
  std::vector<int> creasePairs;          ///< welded point pairs
  std::vector<float> creaseWeights;
  std::vector<int> edgeVertexPairs;      ///< unique undirected edges (welded), sorted
  std::vector<int> faceEdges;            ///< per face-vertex i: the edge from corner i to i+1
  std::vector<int> faceOffsets;          ///< per face: its first face-vertex
  int ptexFaceCount = 0;                 ///< Ptex faces: 1 per quad, n per other n-gon (Catmark)
  /// Edges that two faces run along in the same direction (inconsistent winding):
  /// OpenSubdiv treats them as non-manifold (sharp). The first one, for the warning.
  int misorientedEdges = 0;
  int misorientedA = -1, misorientedB = -1;
};

/// Validates `mesh` and welds it into a cage. Throws deepref::Error naming the mesh
/// and the face, index or crease at fault.
Cage buildCage(const Mesh& mesh);

/// A Far refiner for `cage` with the scheme and boundary rule of `settings`, UVs as
/// face-varying channel 0 (linear at corners only) when present. Throws on failure.
std::unique_ptr<OpenSubdiv::Far::TopologyRefiner> createRefiner(
    const Cage& cage, const Mesh& mesh);

}  // namespace deepref::renderer::tessellate
