// Shading at micropolygon vertices (REYES style, `--shade-at vertices`): every
// vertex of a diced mesh is shaded once, before tracing, with the same Shader
// as ray hits (shadow rays start at the vertex, offset along its normal); a ray
// hit on a micropolygon then takes the colour interpolated from its vertices
// with Embree's u, v (TraceScene::shadeFromVertices). Shading cost follows the
// micropolygon count, not the ray count, and the colour is continuous across
// micropolygons. A still instance seen by a still camera is shaded once (at
// shutter open); a moving instance (or any, under a moving camera) is shaded at
// each of its transform time steps over the shutter, seen from the camera at
// that time, and a hit blends the two steps around its ray's time. Non-diced
// meshes keep shading at hits.
#pragma once

#include <cstdint>
#include <string>

#include "renderer/camera.h"
#include "renderer/shade.h"
#include "renderer/trace_scene.h"

namespace deepref::renderer {

/// Where surfaces are shaded: at every ray hit, or at diced meshes' vertices.
enum class ShadeAt { kHits, kVertices };

/// "hits" or "vertices"; throws deepref::Error otherwise.
ShadeAt parseShadeAt(const std::string& name);
const char* shadeAtName(ShadeAt where);

/// Shades each vertex of every vertex-shaded instance of `scene` (TraceScene::markVertexShaded,
/// committed) with `shader`, seen from `camera`, at shutter open or at each time step (above), in parallel on the calling
/// task arena, and stores the colours in `scene`. Returns the shadow rays traced. The result
/// does not depend on the thread count.
uint64_t shadeVertices(TraceScene& scene, const Shader& shader, const CameraModel& camera);

}  // namespace deepref::renderer
