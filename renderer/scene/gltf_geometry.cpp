// glTF meshes to Scene meshes: one Scene::Mesh per renderable primitive, with
// strips and fans converted to triangle lists (glTF 2.0 section 3.7.2.1),
// POINTS kept as points and LINES, LINE_STRIP, LINE_LOOP as curve strands
// (Mesh::kind; their radius or width from _RADIUS/_WIDTH or extras),
// non-indexed primitives given 0..n-1 indices, and every attribute checked for
// its allowed accessor types and its count against POSITION.
#include <cmath>
#include <string>
#include <utility>

#include "renderer/scene/gltf_context.h"
#include "renderer/scene/render_limits.h"

namespace deepref::renderer::gltf {
namespace {

constexpr int kUByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kUShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

constexpr int kByte = TINYGLTF_COMPONENT_TYPE_BYTE;
constexpr int kShort = TINYGLTF_COMPONENT_TYPE_SHORT;

const AccessorRule kPosition{"POSITION", {TINYGLTF_TYPE_VEC3}, {kFloat}, {}, {}};
const AccessorRule kNormal{"NORMAL", {TINYGLTF_TYPE_VEC3}, {kFloat}, {}, {}};
const AccessorRule kTexCoord{"TEXCOORD", {TINYGLTF_TYPE_VEC2}, {kFloat}, {kUByte, kUShort}, {}};
// KHR_mesh_quantization: positions as (normalized or not) 8/16-bit integers, normals as
// normalized signed 8/16-bit, texture coordinates as any 8/16-bit integers.
const AccessorRule kPositionQ{"POSITION", {TINYGLTF_TYPE_VEC3}, {kFloat}, {kByte, kUByte, kShort, kUShort},
                              {kByte, kUByte, kShort, kUShort}};
const AccessorRule kNormalQ{"NORMAL", {TINYGLTF_TYPE_VEC3}, {kFloat}, {kByte, kShort}, {}};
const AccessorRule kTexCoordQ{"TEXCOORD", {TINYGLTF_TYPE_VEC2}, {kFloat}, {kByte, kUByte, kShort, kUShort},
                              {kByte, kUByte, kShort, kUShort}};
const AccessorRule kJoints{"JOINTS", {TINYGLTF_TYPE_VEC4}, {}, {}, {kUByte, kUShort}};
const AccessorRule kWeights{"WEIGHTS", {TINYGLTF_TYPE_VEC4}, {kFloat}, {kUByte, kUShort}, {}};
const AccessorRule kMorphDelta{"morph target", {TINYGLTF_TYPE_VEC3}, {kFloat},
                               {TINYGLTF_COMPONENT_TYPE_BYTE, kUByte, TINYGLTF_COMPONENT_TYPE_SHORT, kUShort}, {}};
const AccessorRule kColor{"COLOR_0", {TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, {kFloat}, {kUByte, kUShort}, {}};
const AccessorRule kRadius{"_RADIUS", {TINYGLTF_TYPE_SCALAR}, {kFloat}, {}, {}};
const AccessorRule kWidth{"_WIDTH", {TINYGLTF_TYPE_SCALAR}, {kFloat}, {}, {}};

const char* modeName(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS: return "POINTS";
    case TINYGLTF_MODE_LINE: return "LINES";
    case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
    case TINYGLTF_MODE_TRIANGLES: return "TRIANGLES";
    case TINYGLTF_MODE_TRIANGLE_STRIP: return "TRIANGLE_STRIP";
    case TINYGLTF_MODE_TRIANGLE_FAN: return "TRIANGLE_FAN";
  }
  return "unknown";
}

/// Reads an attribute whose count must equal the vertex count.
AccessorValues readAttribute(const Context& ctx, int accessor, const AccessorRule& rule, size_t vertices,
                             const std::string& where) {
  AccessorValues v = readFloatAccessor(ctx, accessor, rule);
  if (v.count != vertices)
    ctx.fail("accessor " + std::to_string(accessor) + ": " + rule.use + " has " + std::to_string(v.count) +
             " elements but POSITION has " + std::to_string(vertices) + " in " + where);
  return v;
}

/// Triangle list from a strip or fan index sequence; degenerate triangles dropped.
std::vector<uint32_t> toTriangleList(const std::vector<uint32_t>& in, int mode) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i + 2 < in.size(); ++i) {
    uint32_t a, b, c;
    if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      // p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)}}
      a = in[i];
      b = in[i + 1 + i % 2];
      c = in[i + 2 - i % 2];
    } else {
      // fan: p_i = {v_{i+1}, v_{i+2}, v_0}
      a = in[i + 1];
      b = in[i + 2];
      c = in[0];
    }
    if (a == b || b == c || a == c) continue;
    out.insert(out.end(), {a, b, c});
  }
  return out;
}

/// JOINTS_n and WEIGHTS_n for n = 0, 1, ... while both exist: 4 influences a set.
void readSkinSets(const Context& ctx, const tinygltf::Primitive& p, size_t n, const std::string& where, Mesh& mesh) {
  std::vector<std::pair<AccessorValues, AccessorValues>> sets;
  for (int set = 0;; ++set) {
    auto j = p.attributes.find("JOINTS_" + std::to_string(set));
    auto w = p.attributes.find("WEIGHTS_" + std::to_string(set));
    if (j == p.attributes.end() && w == p.attributes.end()) break;
    if (j == p.attributes.end() || w == p.attributes.end())
      ctx.fail(where + ": JOINTS_" + std::to_string(set) + " and WEIGHTS_" + std::to_string(set) +
               " must come together");
    sets.emplace_back(readAttribute(ctx, j->second, kJoints, n, where), readAttribute(ctx, w->second, kWeights, n, where));
  }
  if (sets.empty()) return;
  const size_t k = 4 * sets.size();
  mesh.influences = int(k);
  mesh.skinJoints.resize(n * k);
  mesh.skinWeights.resize(n * k);
  for (size_t v = 0; v < n; ++v)
    for (size_t s = 0; s < sets.size(); ++s)
      for (size_t i = 0; i < 4; ++i) {
        mesh.skinJoints[v * k + s * 4 + i] = uint32_t(sets[s].first.values[v * 4 + i]);
        mesh.skinWeights[v * k + s * 4 + i] = sets[s].second.values[v * 4 + i];
      }
}

/// The primitive's morph targets (POSITION and NORMAL displacements; TANGENT ones are
/// read for their checks only, tangents being unused) and its mesh's default weights.
void readMorphTargets(Context& ctx, const tinygltf::Primitive& p, size_t n, const std::string& where,
                      Mesh& mesh) {
  for (size_t t = 0; t < p.targets.size(); ++t) {
    MorphTarget target;
    const std::string twhere = where + " morph target " + std::to_string(t);
    for (const auto& [name, accessor] : p.targets[t]) {
      if (name != "POSITION" && name != "NORMAL" && name != "TANGENT") {
        ctx.warnings.add("morph attribute " + name, "morph target attribute " + name + " is not used (first in " +
                                                        twhere + ")");
        continue;
      }
      const AccessorValues v = readAttribute(ctx, accessor, kMorphDelta, n, twhere);
      if (name == "TANGENT") continue;
      std::vector<glm::vec3>& out = name == "POSITION" ? target.positions : target.normals;
      out.resize(n);
      for (size_t i = 0; i < n; ++i) out[i] = glm::vec3(v.values[i * 3], v.values[i * 3 + 1], v.values[i * 3 + 2]);
    }
    mesh.morphTargets.push_back(std::move(target));
  }
  const tinygltf::Mesh& gm = ctx.model.meshes[size_t(mesh.sourceMesh)];
  if (!gm.weights.empty() && gm.weights.size() != p.targets.size())
    ctx.fail(where + ": the mesh has " + std::to_string(gm.weights.size()) + " weights for " +
             std::to_string(p.targets.size()) + " morph targets");
  for (double w : gm.weights) {
    if (!std::isfinite(w)) ctx.fail(where + ": a morph weight is not finite");
    mesh.morphWeights.push_back(float(w));
  }
}

bool isCurveMode(int mode) {
  return mode == TINYGLTF_MODE_LINE || mode == TINYGLTF_MODE_LINE_STRIP || mode == TINYGLTF_MODE_LINE_LOOP;
}

/// TRIANGLES as they are; strips and fans as triangle lists.
void triangles(const Context& ctx, int mode, std::vector<uint32_t> indices, const std::string& where, Mesh& mesh) {
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (indices.size() % 3 != 0)
      ctx.fail(where + ": TRIANGLES with " + std::to_string(indices.size()) + " indices (not a multiple of 3)");
    mesh.indices = std::move(indices);
    return;
  }
  if (indices.size() < 3)
    ctx.fail(where + ": " + (mode == TINYGLTF_MODE_TRIANGLE_STRIP ? "TRIANGLE_STRIP" : "TRIANGLE_FAN") + " with " +
             std::to_string(indices.size()) + " vertices (at least 3 needed)");
  mesh.indices = toTriangleList(indices, mode);
}

/// POINTS: one point per index. LINES, LINE_STRIP, LINE_LOOP: strands (Mesh::faceSizes),
/// the segments of LINES chained into one strand where one starts at the vertex the last ended on.
void pointsOrCurves(const Context& ctx, int mode, std::vector<uint32_t> indices, const std::string& where,
                    Mesh& mesh) {
  const std::string count = std::to_string(indices.size());
  if (mode == TINYGLTF_MODE_POINTS) {
    mesh.kind = PrimitiveKind::kPoints;
    mesh.indices = std::move(indices);
    return;
  }
  mesh.kind = PrimitiveKind::kCurves;
  if (mode == TINYGLTF_MODE_LINE) {
    if (indices.size() < 2 || indices.size() % 2 != 0)
      ctx.fail(where + ": LINES with " + count + " vertices (an even number, at least 2, needed)");
    for (size_t i = 0; i < indices.size(); i += 2) {
      if (!mesh.faceSizes.empty() && mesh.indices.back() == indices[i]) {
        mesh.indices.push_back(indices[i + 1]);
        ++mesh.faceSizes.back();
        continue;
      }
      mesh.indices.insert(mesh.indices.end(), {indices[i], indices[i + 1]});
      mesh.faceSizes.push_back(2);
    }
    return;
  }
  const bool loop = mode == TINYGLTF_MODE_LINE_LOOP;
  if (indices.size() < (loop ? 3u : 2u))
    ctx.fail(where + ": " + modeName(mode) + " with " + count + " vertices (at least " + (loop ? "3" : "2") +
             " needed)");
  mesh.closedCurves = loop;
  mesh.faceSizes = {uint32_t(indices.size())};
  mesh.indices = std::move(indices);
}

/// The radius (points) or width (curves) per vertex from _RADIUS / _WIDTH, the mesh's
/// extras (radius, width, taper) and the defaults; every value finite, in [0, world size].
void readSizes(const Context& ctx, const tinygltf::Primitive& p, int mode, size_t n, const std::string& where,
               Mesh& mesh) {
  const bool points = mode == TINYGLTF_MODE_POINTS;
  const AccessorRule& rule = points ? kRadius : kWidth;
  mesh.size = points ? kDefaultPointRadius : kDefaultCurveWidth;
  readSizeExtras(ctx, ctx.model.meshes[size_t(mesh.sourceMesh)].extras, ctx.meshLabel(mesh.sourceMesh), mesh);
  auto attribute = p.attributes.find(rule.use);
  if (attribute == p.attributes.end()) return;
  AccessorValues v;
  try {
    v = readAttribute(ctx, attribute->second, rule, n, where);
  } catch (const Error& e) {  // a non-finite value: the accessor's message, and which primitive
    throw Error(std::string(e.what()) + " (" + escapeText(where) + ")");
  }
  mesh.sizes = std::move(v.values);
  for (size_t i = 0; i < mesh.sizes.size(); ++i)
    if (!(mesh.sizes[i] >= 0.0f && mesh.sizes[i] <= float(limits::kWorldSize)))
      ctx.fail(where + ": " + rule.use + " of vertex " + std::to_string(i) + " is " + std::to_string(mesh.sizes[i]) +
               " (a " + (points ? "radius" : "width") + " in [0, 1e9] needed)");
}

Mesh loadPrimitive(Context& ctx, int meshIndex, int primIndex) {
  const tinygltf::Mesh& gm = ctx.model.meshes[size_t(meshIndex)];
  const tinygltf::Primitive& p = gm.primitives[size_t(primIndex)];
  const std::string where = ctx.meshLabel(meshIndex) + " primitive " + std::to_string(primIndex);
  const int mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;

  Mesh mesh;
  mesh.name = gm.name.empty() ? "mesh" + std::to_string(meshIndex) : gm.name;
  mesh.sourceMesh = meshIndex;
  mesh.sourcePrimitive = primIndex;
  readSubdivisionExtras(ctx, gm.extras, ctx.meshLabel(meshIndex), mesh.subdivision);
  if (mesh.subdivision.enabled && mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    mesh.subdivision.enabled = false;
    ctx.warnings.add("subdivision of points or curves", std::string(modeName(mode)) +
                                                           " primitives are not subdivided (first: " + where + ")");
  }

  auto pos = p.attributes.find("POSITION");
  if (pos == p.attributes.end()) ctx.fail(where + ": no POSITION attribute");
  const AccessorValues positions = readFloatAccessor(ctx, pos->second, ctx.quantized ? kPositionQ : kPosition);
  const size_t n = positions.count;
  mesh.positions.resize(n);
  for (size_t i = 0; i < n; ++i)
    mesh.positions[i] = glm::vec3(positions.values[i * 3], positions.values[i * 3 + 1], positions.values[i * 3 + 2]);

  for (const auto& [name, accessor] : p.attributes) {
    if (name == "POSITION") continue;
    if (name == "NORMAL") {
      const AccessorValues v = readAttribute(ctx, accessor, ctx.quantized ? kNormalQ : kNormal, n, where);
      mesh.normals.resize(n);
      for (size_t i = 0; i < n; ++i)
        mesh.normals[i] = glm::vec3(v.values[i * 3], v.values[i * 3 + 1], v.values[i * 3 + 2]);
    } else if (name == "TEXCOORD_0" || name == "TEXCOORD_1") {
      const AccessorValues v = readAttribute(ctx, accessor, ctx.quantized ? kTexCoordQ : kTexCoord, n, where);
      std::vector<glm::vec2>& uv = name == "TEXCOORD_0" ? mesh.uv0 : mesh.uv1;
      uv.resize(n);
      for (size_t i = 0; i < n; ++i) uv[i] = glm::vec2(v.values[i * 2], v.values[i * 2 + 1]);
    } else if (name == "COLOR_0") {
      const AccessorValues v = readAttribute(ctx, accessor, kColor, n, where);
      const size_t c = size_t(v.components);
      mesh.colors.resize(n);
      for (size_t i = 0; i < n; ++i)
        mesh.colors[i] = glm::vec4(v.values[i * c], v.values[i * c + 1], v.values[i * c + 2],
                                   c == 4 ? v.values[i * c + 3] : 1.0f);
    } else if ((name == "_RADIUS" && mode == TINYGLTF_MODE_POINTS) || (name == "_WIDTH" && isCurveMode(mode))) {
      // Read by readSizes below.
    } else if (name.rfind("JOINTS_", 0) == 0 || name.rfind("WEIGHTS_", 0) == 0) {
      // Read by readSkinSets below, set by set.
    } else if (name == "TANGENT") {
      // Tangents serve normal maps, which the shading does not use.
    } else {
      ctx.warnings.add("attribute " + name, "attribute " + name + " is not used (first in " + where + ")");
    }
  }

  readSkinSets(ctx, p, n, where, mesh);
  readMorphTargets(ctx, p, n, where, mesh);

  std::vector<uint32_t> indices;
  if (p.indices >= 0) {
    indices = readIndexAccessor(ctx, p.indices, n, where);
  } else {
    indices.resize(n);
    for (size_t i = 0; i < n; ++i) indices[i] = uint32_t(i);
  }
  if (mode == TINYGLTF_MODE_POINTS || isCurveMode(mode)) {
    pointsOrCurves(ctx, mode, std::move(indices), where, mesh);
    readSizes(ctx, p, mode, n, where, mesh);
  } else {
    triangles(ctx, mode, std::move(indices), where, mesh);
  }

  if (p.material >= 0) {
    if (size_t(p.material) >= ctx.model.materials.size())
      ctx.fail(where + ": material " + std::to_string(p.material) + " does not exist (" +
               std::to_string(ctx.model.materials.size()) + " materials)");
    mesh.material = p.material;
  }
  return mesh;
}

}  // namespace

std::vector<std::vector<int>> loadMeshes(Context& ctx, Scene& scene) {
  std::vector<std::vector<int>> byGltfMesh(ctx.model.meshes.size());
  for (size_t m = 0; m < ctx.model.meshes.size(); ++m) {
    const tinygltf::Mesh& gm = ctx.model.meshes[m];
    for (size_t p = 0; p < gm.primitives.size(); ++p) {
      const tinygltf::Primitive& prim = gm.primitives[p];
      const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode < 0 || mode > TINYGLTF_MODE_TRIANGLE_FAN)
        ctx.fail(ctx.meshLabel(int(m)) + " primitive " + std::to_string(p) + ": invalid mode " + std::to_string(mode));
      byGltfMesh[m].push_back(int(scene.meshes.size()));
      scene.meshes.push_back(loadPrimitive(ctx, int(m), int(p)));
    }
  }
  return byGltfMesh;
}

}  // namespace deepref::renderer::gltf
