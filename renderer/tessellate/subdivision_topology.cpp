#include "renderer/tessellate/subdivision_topology.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <tuple>
#include <utility>

#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include "common/error.h"

namespace deepref::renderer::tessellate {
namespace {

using Key = std::tuple<uint32_t, uint32_t, uint32_t>;

Key bitsOf(const glm::vec3& p) {
  // +0 and -0 are the same point; compare the rest bit for bit.
  const glm::vec3 q = p + glm::vec3(0.0f);
  uint32_t x, y, z;
  std::memcpy(&x, &q.x, 4);
  std::memcpy(&y, &q.y, 4);
  std::memcpy(&z, &q.z, 4);
  return {x, y, z};
}

std::string where(const Mesh& mesh) { return "mesh '" + mesh.name + "'"; }

bool isLoopScheme(const Mesh& mesh) { return mesh.subdivision.scheme == SubdivisionSettings::Scheme::kLoop; }

/// The face sizes: the mesh's, checked, or all triangles.
void readFaces(const Mesh& mesh, Cage& cage) {
  const bool loop = isLoopScheme(mesh);
  if (mesh.faceSizes.empty()) {
    if (mesh.indices.size() % 3 != 0)
      throw Error(where(mesh) + ": " + std::to_string(mesh.indices.size()) +
                  " triangle indices is not a multiple of 3");
    cage.faceSizes.assign(mesh.indices.size() / 3, 3);
    return;
  }
  size_t total = 0;
  for (size_t f = 0; f < mesh.faceSizes.size(); ++f) {
    const uint32_t n = mesh.faceSizes[f];
    if (n < 3 || n > 64)
      throw Error(where(mesh) + ": face " + std::to_string(f) + " has " + std::to_string(n) +
                  " vertices (3 to 64 allowed)");
    if (loop && n != 3)
      throw Error(where(mesh) + ": Loop subdivision needs triangles, face " +
                  std::to_string(f) + " has " + std::to_string(n) + " vertices");
    cage.faceSizes.push_back(static_cast<int>(n));
    total += n;
  }
  if (total != mesh.indices.size())
    throw Error(where(mesh) + ": face sizes add up to " + std::to_string(total) +
                " but there are " + std::to_string(mesh.indices.size()) + " indices");
}

/// Welds bit-identical positions, in order of first use (deterministic); the point of each vertex.
std::vector<int> weldPoints(const Mesh& mesh, Cage& cage) {
  std::map<Key, int> welded;
  std::vector<int> pointOfVertex(mesh.positions.size(), -1);
  for (size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::vec3& p = mesh.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw Error(where(mesh) + ": vertex " + std::to_string(v) + " position is not finite");
    auto [it, inserted] = welded.emplace(bitsOf(p), static_cast<int>(cage.points.size()));
    if (inserted) cage.points.push_back(p);
    pointOfVertex[v] = it->second;
  }
  return pointOfVertex;
}

/// UVs and colours, per (unwelded) vertex, as face-varying attributes.
void readAttributes(const Mesh& mesh, Cage& cage) {
  const size_t vertexCount = mesh.positions.size();
  auto checkCount = [&](size_t n, const char* what) {
    if (n != 0 && n != vertexCount)
      throw Error(where(mesh) + ": " + std::to_string(n) + " " + what + " for " +
                  std::to_string(vertexCount) + " vertices");
  };
  checkCount(mesh.uv0.size(), "UVs (TEXCOORD_0)");
  checkCount(mesh.uv1.size(), "TEXCOORD_1 values");
  checkCount(mesh.colors.size(), "colours (COLOR_0)");
  if (!mesh.uv0.empty()) cage.uv0Offset = cage.attributeWidth, cage.attributeWidth += 2;
  if (!mesh.uv1.empty()) cage.uv1Offset = cage.attributeWidth, cage.attributeWidth += 2;
  if (!mesh.colors.empty()) cage.colorOffset = cage.attributeWidth, cage.attributeWidth += 4;
  const bool haveAttributes = cage.attributeWidth > 0;
  for (size_t v = 0; haveAttributes && v < vertexCount; ++v) {
    auto put = [&](const float* values, int n) {
      for (int i = 0; i < n; ++i) {
        if (!std::isfinite(values[i]))
          throw Error(where(mesh) + ": vertex " + std::to_string(v) + " has a non-finite UV or colour");
        cage.attributes.push_back(values[i]);
      }
    };
    if (cage.uv0Offset >= 0) put(&mesh.uv0[v].x, 2);
    if (cage.uv1Offset >= 0) put(&mesh.uv1[v].x, 2);
    if (cage.colorOffset >= 0) put(&mesh.colors[v].x, 4);
  }
}

using EdgeSet = std::set<std::pair<int, int>>;

/// Face vertices (welded) and attribute indices; the undirected edges, counting misoriented ones.
EdgeSet readFaceVertices(const Mesh& mesh, const std::vector<int>& pointOfVertex, Cage& cage) {
  const size_t vertexCount = mesh.positions.size();
  const bool loop = isLoopScheme(mesh), haveAttributes = cage.attributeWidth > 0;
  EdgeSet edges, directed;
  size_t corner = 0;
  for (size_t f = 0; f < cage.faceSizes.size(); ++f) {
    const int n = cage.faceSizes[f];
    cage.ptexFaceCount += (loop || n == 4) ? 1 : n;
    for (int i = 0; i < n; ++i) {
      const uint32_t index = mesh.indices[corner + i];
      if (index >= vertexCount)
        throw Error(where(mesh) + ": face " + std::to_string(f) + " uses vertex " +
                    std::to_string(index) + " of " + std::to_string(vertexCount));
      cage.faceVertices.push_back(pointOfVertex[index]);
      if (haveAttributes) cage.faceAttrIndices.push_back(static_cast<int>(index));
    }
    const int* fv = cage.faceVertices.data() + corner;
    for (int i = 0; i < n; ++i) {
      const int a = fv[i], b = fv[(i + 1) % n];
      if (a == b)
        throw Error(where(mesh) + ": face " + std::to_string(f) +
                    " has a zero-length edge (vertex " + std::to_string(a) + " twice)");
      edges.emplace(std::min(a, b), std::max(a, b));
      if (!directed.emplace(a, b).second && cage.misorientedEdges++ == 0) {
        cage.misorientedA = a;
        cage.misorientedB = b;
      }
    }
    corner += n;
  }
  return edges;
}

/// Edge indices (in sorted order) and each face's edges.
void indexEdges(const EdgeSet& edges, Cage& cage) {
  std::map<std::pair<int, int>, int> edgeIndex;
  for (const auto& [a, b] : edges) {
    edgeIndex[{a, b}] = static_cast<int>(cage.edgeVertexPairs.size() / 2);
    cage.edgeVertexPairs.push_back(a);
    cage.edgeVertexPairs.push_back(b);
  }
  size_t corner = 0;
  for (int n : cage.faceSizes) {
    cage.faceOffsets.push_back(static_cast<int>(corner));
    for (int i = 0; i < n; ++i) {
      const int a = cage.faceVertices[corner + i], b = cage.faceVertices[corner + (i + 1) % n];
      cage.faceEdges.push_back(edgeIndex.at({std::min(a, b), std::max(a, b)}));
    }
    corner += n;
  }
}

/// Creases, on welded points; each must be an edge of the cage.
void readCreases(const Mesh& mesh, const std::vector<int>& pointOfVertex, const EdgeSet& edges, Cage& cage) {
  const size_t vertexCount = mesh.positions.size();
  if (mesh.creaseEdges.size() % 2 != 0 || mesh.creaseEdges.size() / 2 != mesh.creaseWeights.size())
    throw Error(where(mesh) + ": " + std::to_string(mesh.creaseEdges.size()) +
                " crease indices and " + std::to_string(mesh.creaseWeights.size()) +
                " crease weights (need 2 indices per weight)");
  for (size_t c = 0; c < mesh.creaseWeights.size(); ++c) {
    const uint32_t a = mesh.creaseEdges[2 * c], b = mesh.creaseEdges[2 * c + 1];
    const float w = mesh.creaseWeights[c];
    if (a >= vertexCount || b >= vertexCount)
      throw Error(where(mesh) + ": crease " + std::to_string(c) + " uses a vertex out of range");
    if (!std::isfinite(w) || w < 0.0f)
      throw Error(where(mesh) + ": crease " + std::to_string(c) + " has sharpness " +
                  std::to_string(w) + " (need a finite value >= 0)");
    const int pa = pointOfVertex[a], pb = pointOfVertex[b];
    if (!edges.count({std::min(pa, pb), std::max(pa, pb)}))
      throw Error(where(mesh) + ": crease " + std::to_string(c) + " (" + std::to_string(a) +
                  ", " + std::to_string(b) + ") is not an edge of the mesh");
    cage.creasePairs.push_back(pa);
    cage.creasePairs.push_back(pb);
    cage.creaseWeights.push_back(w);
  }
}

}  // namespace

Cage buildCage(const Mesh& mesh) {
  Cage cage;
  if (mesh.positions.empty() || mesh.indices.empty())
    throw Error(where(mesh) + ": no vertices or faces to subdivide");
  readFaces(mesh, cage);
  const std::vector<int> pointOfVertex = weldPoints(mesh, cage);
  readAttributes(mesh, cage);
  const EdgeSet edges = readFaceVertices(mesh, pointOfVertex, cage);
  indexEdges(edges, cage);
  readCreases(mesh, pointOfVertex, edges, cage);
  return cage;
}

std::unique_ptr<OpenSubdiv::Far::TopologyRefiner> createRefiner(const Cage& cage,
                                                                const Mesh& mesh) {
  using namespace OpenSubdiv;
  using Descriptor = Far::TopologyDescriptor;
  const SubdivisionSettings& s = mesh.subdivision;

  Sdc::Options options;
  options.SetVtxBoundaryInterpolation(s.boundary == SubdivisionSettings::Boundary::kEdgeOnly
                                          ? Sdc::Options::VTX_BOUNDARY_EDGE_ONLY
                                          : Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
  options.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_CORNERS_ONLY);

  Descriptor desc;
  desc.numVertices = static_cast<int>(cage.points.size());
  desc.numFaces = static_cast<int>(cage.faceSizes.size());
  desc.numVertsPerFace = cage.faceSizes.data();
  desc.vertIndicesPerFace = cage.faceVertices.data();
  desc.numCreases = static_cast<int>(cage.creaseWeights.size());
  desc.creaseVertexIndexPairs = cage.creasePairs.data();
  desc.creaseWeights = cage.creaseWeights.data();

  Descriptor::FVarChannel uvChannel;
  if (!cage.faceAttrIndices.empty()) {
    uvChannel.numValues = static_cast<int>(mesh.positions.size());
    uvChannel.valueIndices = cage.faceAttrIndices.data();
    desc.numFVarChannels = 1;
    desc.fvarChannels = &uvChannel;
  }

  const Sdc::SchemeType scheme = s.scheme == SubdivisionSettings::Scheme::kLoop
                                     ? Sdc::SCHEME_LOOP
                                     : Sdc::SCHEME_CATMARK;
  using Factory = Far::TopologyRefinerFactory<Descriptor>;
  std::unique_ptr<Far::TopologyRefiner> refiner(
      Factory::Create(desc, Factory::Options(scheme, options)));
  if (!refiner)
    throw Error("mesh '" + mesh.name + "': OpenSubdiv rejected the topology (" +
                std::to_string(desc.numFaces) + " faces, " + std::to_string(desc.numVertices) +
                " points)");
  return refiner;
}

}  // namespace deepref::renderer::tessellate
