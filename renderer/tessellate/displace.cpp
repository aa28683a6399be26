#include "renderer/tessellate/displace.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/hash.h"

namespace deepref::renderer {
namespace {

uint32_t hashLattice(int x, int y, int z) {
  // Integer mix of the three lattice coordinates (a 32-bit finaliser).
  return mix32(static_cast<uint32_t>(x) * 0x8da6b343u ^ static_cast<uint32_t>(y) * 0xd8163841u ^
               static_cast<uint32_t>(z) * 0xcb1ab31fu);
}

/// Dot product of one of the 12 cube-edge gradients with the offset (x, y, z).
float gradDot(uint32_t hash, float x, float y, float z) {
  switch (hash % 12u) {
    case 0: return x + y;
    case 1: return -x + y;
    case 2: return x - y;
    case 3: return -x - y;
    case 4: return x + z;
    case 5: return -x + z;
    case 6: return x - z;
    case 7: return -x - z;
    case 8: return y + z;
    case 9: return -y + z;
    case 10: return y - z;
    default: return -y - z;
  }
}

float fade(float t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

float wrapCoord(float t, int size, Texture::Wrap wrap) {
  const float n = static_cast<float>(size);
  switch (wrap) {
    case Texture::Wrap::kClamp: return std::clamp(t, 0.0f, n - 1.0f);
    case Texture::Wrap::kMirror: {
      float m = std::fmod(std::fabs(t), 2.0f * n);
      return m < n ? m : 2.0f * n - 1.0f - m;
    }
    default: {
      float m = std::fmod(t, n);
      return m < 0.0f ? m + n : m;
    }
  }
}

}  // namespace

float gradientNoise(const glm::vec3& p) {
  const glm::vec3 cell = glm::floor(p);
  const int ix = static_cast<int>(cell.x), iy = static_cast<int>(cell.y), iz = static_cast<int>(cell.z);
  const glm::vec3 f = p - cell;
  float corner[8];
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    corner[c] = gradDot(hashLattice(ix + dx, iy + dy, iz + dz), f.x - dx, f.y - dy, f.z - dz);
  }
  const float u = fade(f.x), v = fade(f.y), w = fade(f.z);
  auto lerp = [](float a, float b, float t) { return a + t * (b - a); };
  const float x00 = lerp(corner[0], corner[1], u), x10 = lerp(corner[2], corner[3], u);
  const float x01 = lerp(corner[4], corner[5], u), x11 = lerp(corner[6], corner[7], u);
  const float value = lerp(lerp(x00, x10, v), lerp(x01, x11, v), w);
  return std::clamp(value, -1.0f, 1.0f);
}

float sampleRed(const Texture& texture, const glm::vec2& uv) {
  if (texture.texelCount() == 0)
    throw Error("texture '" + texture.name + "': no texels to displace with");
  const float x = uv.x * texture.width - 0.5f, y = uv.y * texture.height - 0.5f;
  auto texel = [&](float tx, float ty) {
    const int ix = static_cast<int>(wrapCoord(tx, texture.width, texture.wrapS));
    const int iy = static_cast<int>(wrapCoord(ty, texture.height, texture.wrapT));
    return texture.texel(static_cast<size_t>(iy) * texture.width + ix).r;
  };
  if (texture.nearest) return texel(std::floor(x + 0.5f), std::floor(y + 0.5f));
  const float x0 = std::floor(x), y0 = std::floor(y);
  const float fx = x - x0, fy = y - y0;
  const float top = texel(x0, y0) * (1 - fx) + texel(x0 + 1, y0) * fx;
  const float bottom = texel(x0, y0 + 1) * (1 - fx) + texel(x0 + 1, y0 + 1) * fx;
  return top * (1 - fy) + bottom * fy;
}

namespace tessellate {

void gridNormals(DicedMesh& diced, const std::vector<uint32_t>& pointOf, bool onlyDegenerate) {
  uint32_t pointCount = 0;
  for (uint32_t p : pointOf) pointCount = std::max(pointCount, p + 1);
  std::vector<glm::dvec3> sum(pointCount, glm::dvec3(0.0));
  const auto& P = diced.positions;
  for (size_t q = 0; q + 3 < diced.quads.size(); q += 4) {
    const uint32_t* v = &diced.quads[q];
    // (c - a) x (d - b) is twice the vector area of a quad, and of a triangle (d == c).
    const glm::dvec3 n = glm::cross(glm::dvec3(P[v[2]] - P[v[0]]), glm::dvec3(P[v[3]] - P[v[1]]));
    for (int i = 0; i < 4; ++i) {
      if (i == 3 && v[3] == v[2]) continue;
      sum[pointOf[v[i]]] += n;
    }
  }
  for (size_t i = 0; i < diced.normals.size(); ++i) {
    glm::vec3& n = diced.normals[i];
    const bool bad = !(std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z)) ||
                     glm::dot(n, n) < 1e-24f;
    if (onlyDegenerate && !bad) continue;
    const glm::dvec3 s = sum[pointOf[i]];
    const double len = glm::length(s);
    n = len > 0.0 ? glm::vec3(s / len) : glm::vec3(0.0f, 0.0f, 1.0f);
  }
}

void displace(DicedMesh& diced, const std::vector<uint32_t>& pointOf, const Mesh& mesh,
              const std::vector<Texture>* textures) {
  const SubdivisionSettings& s = mesh.subdivision;
  if (s.displacementAmplitude == 0.0f) return;
  if (!std::isfinite(s.displacementAmplitude) || !std::isfinite(s.displacementFrequency))
    throw Error("mesh '" + mesh.name + "': displacement amplitude and frequency must be finite");
  const Texture* texture = nullptr;
  if (s.displacementTexture >= 0) {
    if (!textures || static_cast<size_t>(s.displacementTexture) >= textures->size())
      throw Error("mesh '" + mesh.name + "': displacement texture " +
                  std::to_string(s.displacementTexture) + " does not exist");
    if (diced.uvs.empty())
      throw Error("mesh '" + mesh.name + "': a displacement texture needs UVs (TEXCOORD_0)");
    texture = &(*textures)[s.displacementTexture];
  }
  float hMax = 1.0f;
  if (texture) {
    hMax = 0.0f;
    for (size_t i = 0; i < texture->texelCount(); ++i) hMax = std::max(hMax, std::fabs(texture->texel(i).r));
  }
  // One height and one direction per point: the first vertex of a point decides.
  uint32_t pointCount = 0;
  for (uint32_t p : pointOf) pointCount = std::max(pointCount, p + 1);
  std::vector<int64_t> firstVertex(pointCount, -1);
  for (size_t i = 0; i < pointOf.size(); ++i)
    if (firstVertex[pointOf[i]] < 0) firstVertex[pointOf[i]] = static_cast<int64_t>(i);
  std::vector<glm::vec3> moved(pointCount);
  for (uint32_t p = 0; p < pointCount; ++p) {
    const int64_t v = firstVertex[p];
    if (v < 0) continue;
    const glm::vec3 P = diced.positions[v];
    const float h = texture ? sampleRed(*texture, diced.uvs[v])
                            : gradientNoise(P * s.displacementFrequency);
    moved[p] = P + diced.normals[v] * (s.displacementAmplitude * h);
  }
  for (size_t i = 0; i < diced.positions.size(); ++i) diced.positions[i] = moved[pointOf[i]];
  diced.displacementBound = std::fabs(s.displacementAmplitude) * hMax;
  gridNormals(diced, pointOf, false);
}

}  // namespace tessellate
}  // namespace deepref::renderer
