// Small control cages and cameras shared by the tessellate tests.
#pragma once

#include <cstring>
#include <map>
#include <tuple>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "renderer/scene/scene.h"
#include "renderer/tessellate/diced_mesh.h"

namespace deepref::testing {

/// The cube [-1,1]^3 as 6 counter-clockwise (outward) quads, Catmull-Clark.
inline renderer::Mesh cubeMesh(float half = 1.0f) {
  renderer::Mesh m;
  m.name = "cube";
  for (int i = 0; i < 8; ++i)
    m.positions.emplace_back((i & 1) ? half : -half, (i & 2) ? half : -half, (i & 4) ? half : -half);
  m.indices = {0, 2, 3, 1,  4, 5, 7, 6,  0, 1, 5, 4,  2, 6, 7, 3,  0, 4, 6, 2,  1, 3, 7, 5};
  m.faceSizes.assign(6, 4);
  m.subdivision.enabled = true;
  return m;
}

/// A flat 3x3-quad grid over [0,3]^2 in z = 0 with uv = (x, y) / 3.
inline renderer::Mesh gridMesh() {
  renderer::Mesh m;
  m.name = "grid";
  for (int y = 0; y <= 3; ++y)
    for (int x = 0; x <= 3; ++x) {
      m.positions.emplace_back(float(x), float(y), 0.0f);
      m.uv0.emplace_back(x / 3.0f, y / 3.0f);
    }
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 3; ++x) {
      const uint32_t a = y * 4 + x;
      m.indices.insert(m.indices.end(), {a, a + 1, a + 5, a + 4});
      m.faceSizes.push_back(4);
    }
  m.subdivision.enabled = true;
  return m;
}

/// A pinhole camera at `eye` looking at the origin, as one shutter sample over
/// `width` x `height` pixels (glm::lookAt/perspective, independent of rasterFromCamera).
inline renderer::ShutterSample lookAtSample(const glm::vec3& eye, int width, int height,
                                            const glm::mat4& objectToWorld = glm::mat4(1.0f),
                                            float yfov = 0.8f) {
  const glm::mat4 view = glm::lookAt(eye, glm::vec3(0.0f), glm::vec3(0, 1, 0));
  const glm::mat4 proj = glm::perspective(yfov, float(width) / height, 0.1f, 100.0f);
  // NDC x,y in [-1,1] -> raster pixels, y down; w stays the view depth.
  glm::mat4 viewport(1.0f);
  viewport[0][0] = 0.5f * width;
  viewport[3][0] = 0.5f * width;
  viewport[1][1] = -0.5f * height;
  viewport[3][1] = 0.5f * height;
  renderer::ShutterSample s;
  s.objectToWorld = objectToWorld;
  s.worldToRaster = viewport * proj * view;
  return s;
}

/// Positions welded bit for bit: point id per vertex of `d`.
inline std::vector<uint32_t> weldedPoints(const renderer::DicedMesh& d) {
  std::map<std::tuple<uint32_t, uint32_t, uint32_t>, uint32_t> ids;
  std::vector<uint32_t> out;
  for (const glm::vec3& p : d.positions) {
    uint32_t b[3];
    std::memcpy(b, &p.x, 12);
    out.push_back(ids.emplace(std::make_tuple(b[0], b[1], b[2]), uint32_t(ids.size())).first->second);
  }
  return out;
}

}  // namespace deepref::testing

namespace deepref::testing {

/// The octahedron with vertices at +-1 on each axis: 8 outward triangles, Loop scheme.
inline renderer::Mesh octahedronMesh() {
  renderer::Mesh m;
  m.name = "octahedron";
  m.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int sx = 0; sx < 2; ++sx)
    for (int sy = 0; sy < 2; ++sy)
      for (int sz = 0; sz < 2; ++sz) {
        const uint32_t x = sx, y = 2 + sy, z = 4 + sz;
        // (+,+,+) ordered x, y, z is counter-clockwise from outside; each sign flip mirrors.
        if ((sx + sy + sz) % 2 == 0) m.indices.insert(m.indices.end(), {x, y, z});
        else m.indices.insert(m.indices.end(), {x, z, y});
      }
  m.subdivision.enabled = true;
  m.subdivision.scheme = renderer::SubdivisionSettings::Scheme::kLoop;
  return m;
}

}  // namespace deepref::testing
