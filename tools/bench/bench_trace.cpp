// bench_trace: how close deepref's tracing comes to Embree's own speed on the
// same rays. A fixed opaque scene (a UV sphere of about 100k triangles filling
// a 256x256 image, 64 rays per pixel: 4.2M primary rays) is rendered three ways
// in one run, each with the same thread count and the same rays (same camera,
// same stratified subpixel sampler):
//   1. deepref's full render loop (all-hits query, shading, fragments, film,
//      clustering; no file written);
//   2. deepref's accel, closest hit only (renderer::Accel::closestHit per ray);
//   3. Embree directly: the mesh in one BVH, rtcIntersect1M over each row's rays,
//      and the same rays one by one with rtcIntersect1.
// It prints rays per second for each and the ratios. For 2 and 3 only the
// queries are timed (each row's rays are generated first, outside the clock,
// and the per-row query times are summed and divided by the thread count); the
// render loop's figure includes generating its rays, whose cost 3 also prints. Usage:
//   bench_trace [--threads N] [--size PIXELS] [--segments N]
#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/info.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "renderer/accel/accel.h"
#include "renderer/camera.h"
#include "renderer/render.h"
#include "renderer/sampler.h"

namespace {

using Clock = std::chrono::steady_clock;
using namespace deepref;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

renderer::Mesh sphereMesh(int segments) {
  renderer::Mesh m;
  m.name = "bench_sphere";
  const int stacks = segments, slices = segments;
  for (int i = 0; i <= stacks; ++i) {
    const float theta = 3.14159265f * static_cast<float>(i) / static_cast<float>(stacks);
    for (int j = 0; j <= slices; ++j) {
      const float phi = 6.2831853f * static_cast<float>(j) / static_cast<float>(slices);
      const glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      m.positions.push_back(n);
      m.normals.push_back(n);
    }
  }
  for (int i = 0; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      const uint32_t a = static_cast<uint32_t>(i * (slices + 1) + j), b = a + static_cast<uint32_t>(slices + 1);
      m.indices.insert(m.indices.end(), {a, a + 1, b, a + 1, b + 1, b});
    }
  return m;
}

void fillRay(const renderer::CameraRay& c, float time, RTCRayHit& rh) {
  rh.ray.org_x = c.origin.x;
  rh.ray.org_y = c.origin.y;
  rh.ray.org_z = c.origin.z;
  rh.ray.dir_x = c.direction.x;
  rh.ray.dir_y = c.direction.y;
  rh.ray.dir_z = c.direction.z;
  rh.ray.tnear = c.tnear;
  rh.ray.tfar = c.tfar;
  rh.ray.time = time;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0, size = 256, segments = 224;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (a == "--threads") threads = v;
    else if (a == "--size") size = v;
    else if (a == "--segments") segments = v;
    else {
      std::fprintf(stderr, "usage: bench_trace [--threads N] [--size PIXELS] [--segments N]\n");
      return 2;
    }
  }
  if (threads <= 0) threads = tbb::info::default_concurrency();
  if (size < 1 || segments < 3) return 2;

  renderer::Scene scene;
  scene.meshes.push_back(sphereMesh(segments));
  renderer::Instance inst;
  inst.name = "sphere";
  inst.mesh = 0;
  inst.objectId = 1;
  scene.instances.push_back(inst);
  renderer::Camera camera;
  camera.name = "bench";
  camera.yfov = 0.75f;  // the unit sphere seen from z = 3 fills most of the frame
  camera.transform[3] = glm::vec4(0.0f, 0.0f, 3.0f, 1.0f);
  const size_t triangles = scene.meshes[0].indices.size() / 3;
  const uint64_t rayCount = static_cast<uint64_t>(size) * size * 64;
  std::printf("bench_trace: UV sphere of %zu triangles, %dx%d pixels, 64 rays per pixel (%llu rays), %d threads\n",
              triangles, size, size, static_cast<unsigned long long>(rayCount), threads);

  // 1. deepref's render loop.
  renderer::RenderOptions options;
  options.width = options.height = size;
  options.threads = threads;
  options.shading = renderer::ShadingMode::kUnlit;
  const renderer::RenderResult result = renderer::render(scene, camera, options, renderer::RenderOutputs{});
  const double oursRate = static_cast<double>(result.stats.primaryRays) / result.stats.traceSeconds;
  std::printf("  deepref render loop (all hits, shading, film, clustering): %8.2f Mrays/s  (%.2f s trace, %.2f s build)\n",
              oursRate * 1e-6, result.stats.traceSeconds, result.stats.buildSeconds);

  const renderer::CameraModel cam(scene, camera, size, size, glm::vec2(0.0f));
  tbb::task_arena arena(threads);

  // 2. deepref's accel, closest hit only, same rays.
  double accelRate = 0.0;
  {
    renderer::Accel accel(threads);
    renderer::AccelMesh am;
    am.name = "bench_sphere";
    am.positions = scene.meshes[0].positions.data();
    am.vertexCount = scene.meshes[0].positions.size();
    am.indices = scene.meshes[0].indices.data();
    am.faceCount = triangles;
    am.alwaysOpaque = true;  // as the render loop builds an OPAQUE material's mesh
    accel.addMesh(am);
    accel.addInstance(0, {glm::mat4(1.0f)});
    accel.commit();
    std::atomic<uint64_t> hits{0}, queryNanos{0};
    arena.execute([&] {
      tbb::parallel_for(0, size, [&](int y) {
        std::vector<renderer::AccelRay> rays(static_cast<size_t>(size) * 64);
        for (int x = 0; x < size; ++x) {
          const renderer::PixelSampler sampler(x, y, 1, 0);
          for (int cell = 0; cell < 64; ++cell) {
            const renderer::SubpixelSample s = sampler.sample(cell, 0);
            const renderer::CameraRay c = cam.generate(x + s.fx, y + s.fy, s.lensU, s.lensV, s.time);
            renderer::AccelRay& r = rays[static_cast<size_t>(x) * 64 + static_cast<size_t>(cell)];
            r.origin = c.origin;
            r.direction = c.direction;
            r.tnear = c.tnear;
            r.tfar = c.tfar;
          }
        }
        uint64_t local = 0;
        const Clock::time_point t0 = Clock::now();
        renderer::AccelHit h;
        for (const renderer::AccelRay& r : rays) local += accel.closestHit(r, h);
        queryNanos += static_cast<uint64_t>(since(t0) * 1e9);
        hits += local;
      });
    });
    const double querySeconds = static_cast<double>(queryNanos.load()) * 1e-9 / threads;
    accelRate = static_cast<double>(rayCount) / querySeconds;
    std::printf("  deepref accel closest hit (Accel::closestHit per ray):    %8.2f Mrays/s  (%.1f%% of rays hit)\n",
                accelRate * 1e-6, 100.0 * static_cast<double>(hits.load()) / static_cast<double>(rayCount));
  }

  // 3. Embree on its own: one BVH, rtcIntersect1M over each row's 64*size rays.
  double embreeRate = 0.0, embreeSingleRate = 0.0, generateSeconds = 0.0;
  {
    const std::string config = "threads=" + std::to_string(threads);
    RTCDevice device = rtcNewDevice(config.c_str());
    RTCScene rscene = rtcNewScene(device);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), scene.meshes[0].positions.size()));
    std::memcpy(v, scene.meshes[0].positions.data(), scene.meshes[0].positions.size() * 3 * sizeof(float));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(uint32_t), triangles));
    std::memcpy(idx, scene.meshes[0].indices.data(), triangles * 3 * sizeof(uint32_t));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(rscene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(rscene);
    if (rtcGetDeviceError(device) != RTC_ERROR_NONE) {
      std::fprintf(stderr, "bench_trace: embree error\n");
      return 1;
    }
    std::atomic<uint64_t> hits{0}, queryNanos{0}, generateNanos{0};
    arena.execute([&] {
      tbb::parallel_for(0, size, [&](int y) {
        const Clock::time_point g0 = Clock::now();
        std::vector<RTCRayHit> rays(static_cast<size_t>(size) * 64);
        for (int x = 0; x < size; ++x) {
          const renderer::PixelSampler sampler(x, y, 1, 0);
          for (int cell = 0; cell < 64; ++cell) {
            const renderer::SubpixelSample s = sampler.sample(cell, 0);
            fillRay(cam.generate(x + s.fx, y + s.fy, s.lensU, s.lensV, s.time), s.time,
                    rays[static_cast<size_t>(x) * 64 + static_cast<size_t>(cell)]);
          }
        }
        generateNanos += static_cast<uint64_t>(since(g0) * 1e9);
        const Clock::time_point t0 = Clock::now();
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        rtcIntersect1M(rscene, &context, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRayHit));
        queryNanos += static_cast<uint64_t>(since(t0) * 1e9);
        uint64_t local = 0;
        for (const RTCRayHit& r : rays) local += r.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        hits += local;
      });
    });
    generateSeconds = static_cast<double>(generateNanos.load()) * 1e-9 / threads;
    // The same rays one at a time (rtcIntersect1), as the render loop queries.
    std::atomic<uint64_t> singleNanos{0};
    arena.execute([&] {
      tbb::parallel_for(0, size, [&](int y) {
        std::vector<RTCRayHit> rays(static_cast<size_t>(size) * 64);
        for (int x = 0; x < size; ++x) {
          const renderer::PixelSampler sampler(x, y, 1, 0);
          for (int cell = 0; cell < 64; ++cell) {
            const renderer::SubpixelSample s = sampler.sample(cell, 0);
            fillRay(cam.generate(x + s.fx, y + s.fy, s.lensU, s.lensV, s.time), s.time,
                    rays[static_cast<size_t>(x) * 64 + static_cast<size_t>(cell)]);
          }
        }
        const Clock::time_point t0 = Clock::now();
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        for (RTCRayHit& r : rays) rtcIntersect1(rscene, &context, &r);
        singleNanos += static_cast<uint64_t>(since(t0) * 1e9);
      });
    });
    embreeSingleRate = static_cast<double>(rayCount) / (static_cast<double>(singleNanos.load()) * 1e-9 / threads);
    embreeRate = static_cast<double>(rayCount) / (static_cast<double>(queryNanos.load()) * 1e-9 / threads);
    std::printf("  embree rtcIntersect1M closest hit (same rays, 1M streams): %8.2f Mrays/s  (%.1f%% hit; generating the rays: %.2f s)\n",
                embreeRate * 1e-6, 100.0 * static_cast<double>(hits.load()) / static_cast<double>(rayCount),
                generateSeconds);
    std::printf("  embree rtcIntersect1 closest hit (same rays, one by one):  %8.2f Mrays/s\n", embreeSingleRate * 1e-6);
    rtcReleaseScene(rscene);
    rtcReleaseDevice(device);
  }
  std::printf("  ratio render loop / embree: %.3f   accel closest hit / embree: %.3f\n", oursRate / embreeRate,
              accelRate / embreeRate);
  return 0;
}
