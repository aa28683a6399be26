// glTF meshes to Scene meshes: one Scene::Mesh per renderable primitive, with
// strips and fans converted to triangle lists (glTF 2.0 section 3.7.2.1),
// non-indexed primitives given 0..n-1 indices, and every attribute checked for
// its allowed accessor types and its count against POSITION.
#include <string>

#include "renderer/scene/gltf_context.h"

namespace deepref::renderer::gltf {
namespace {

constexpr int kUByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kUShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

const AccessorRule kPosition{"POSITION", {TINYGLTF_TYPE_VEC3}, {kFloat}, {}, {}};
const AccessorRule kNormal{"NORMAL", {TINYGLTF_TYPE_VEC3}, {kFloat}, {}, {}};
const AccessorRule kTexCoord{"TEXCOORD", {TINYGLTF_TYPE_VEC2}, {kFloat}, {kUByte, kUShort}, {}};
const AccessorRule kColor{"COLOR_0", {TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, {kFloat}, {kUByte, kUShort}, {}};

const char* modeName(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS: return "POINTS";
    case TINYGLTF_MODE_LINE: return "LINES";
    case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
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

  auto pos = p.attributes.find("POSITION");
  if (pos == p.attributes.end()) ctx.fail(where + ": no POSITION attribute");
  const AccessorValues positions = readFloatAccessor(ctx, pos->second, kPosition);
  const size_t n = positions.count;
  mesh.positions.resize(n);
  for (size_t i = 0; i < n; ++i)
    mesh.positions[i] = glm::vec3(positions.values[i * 3], positions.values[i * 3 + 1], positions.values[i * 3 + 2]);

  for (const auto& [name, accessor] : p.attributes) {
    if (name == "POSITION") continue;
    if (name == "NORMAL") {
      const AccessorValues v = readAttribute(ctx, accessor, kNormal, n, where);
      mesh.normals.resize(n);
      for (size_t i = 0; i < n; ++i)
        mesh.normals[i] = glm::vec3(v.values[i * 3], v.values[i * 3 + 1], v.values[i * 3 + 2]);
    } else if (name == "TEXCOORD_0" || name == "TEXCOORD_1") {
      const AccessorValues v = readAttribute(ctx, accessor, kTexCoord, n, where);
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
    } else if (name == "TANGENT" || name.rfind("JOINTS_", 0) == 0 || name.rfind("WEIGHTS_", 0) == 0) {
      // Tangents serve normal maps, joints and weights serve skins: neither is rendered.
    } else {
      ctx.warnings.add("attribute " + name, "attribute " + name + " is not used (first in " + where + ")");
    }
  }

  std::vector<uint32_t> indices;
  if (p.indices >= 0) {
    indices = readIndexAccessor(ctx, p.indices, n, where);
  } else {
    indices.resize(n);
    for (size_t i = 0; i < n; ++i) indices[i] = uint32_t(i);
  }
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (indices.size() % 3 != 0)
      ctx.fail(where + ": TRIANGLES with " + std::to_string(indices.size()) + " indices (not a multiple of 3)");
    mesh.indices = std::move(indices);
  } else {
    if (indices.size() < 3)
      ctx.fail(where + ": " + (mode == TINYGLTF_MODE_TRIANGLE_STRIP ? "TRIANGLE_STRIP" : "TRIANGLE_FAN") +
               " with " + std::to_string(indices.size()) + " vertices (at least 3 needed)");
    mesh.indices = toTriangleList(indices, mode);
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
    bool morph = !gm.weights.empty();
    for (size_t p = 0; p < gm.primitives.size(); ++p) {
      const tinygltf::Primitive& prim = gm.primitives[p];
      morph = morph || !prim.targets.empty();
      const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
          mode != TINYGLTF_MODE_TRIANGLE_FAN) {
        if (mode < 0 || mode > TINYGLTF_MODE_TRIANGLE_FAN)
          ctx.fail(ctx.meshLabel(int(m)) + " primitive " + std::to_string(p) + ": invalid mode " +
                   std::to_string(mode));
        ctx.warnings.add(std::string("mode ") + modeName(mode),
                         std::string(modeName(mode)) + " primitives are not supported and were skipped (first: " +
                             ctx.meshLabel(int(m)) + " primitive " + std::to_string(p) + ")");
        continue;
      }
      byGltfMesh[m].push_back(int(scene.meshes.size()));
      scene.meshes.push_back(loadPrimitive(ctx, int(m), int(p)));
    }
    if (morph)
      ctx.warnings.add("morph " + std::to_string(m), "morph targets are not supported; " + ctx.meshLabel(int(m)) +
                                                          " rendered with its base shape");
  }
  return byGltfMesh;
}

}  // namespace deepref::renderer::gltf
