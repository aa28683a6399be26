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
// render loop's figure includes generating its rays, whose cost 3 also prints.
//
// The transparent scene: three nested double-sided UV spheres (radii 1, 0.8,
// 0.6) of a BLEND material with alpha 0.5, so a ray through the middle crosses
// six surfaces. The render loop gathers every hit, shades it, clusters with the
// error bound on (the default maxError); the Embree baseline is rtcIntersect1M
// over the same rays with an intersection filter that records every hit (t,
// geometry, primitive, u, v into a per-ray list indexed by ray id) and rejects
// it so traversal continues: the least work that gathers all hits. Usage:
//   bench_trace [--threads N] [--size PIXELS] [--segments N] [--scene opaque|transparent|both]
//               [--only render|embree|all] [--repeat R] [--embree-as robust,context,instance]
// (--only render: just the render loop, for profiling it with perf. --repeat R: every
// measurement R times, interleaved, and the ratio of the best rates, which a busy
// machine disturbs least. --embree-as: the Embree baseline built as deepref's accel builds
// its scenes, any of: the ROBUST scene flag, the CONTEXT_FILTER_FUNCTION flag, the mesh in an
// instance at the identity; for measuring what each costs Embree.)
#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/info.h>

#include <algorithm>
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

/// `m` scaled by `radius` about the origin (a copy).
renderer::Mesh scaled(const renderer::Mesh& m, float radius, const std::string& name) {
  renderer::Mesh out = m;
  out.name = name;
  for (glm::vec3& p : out.positions) p *= radius;
  return out;
}

struct BenchScene {
  renderer::Scene scene;
  size_t triangles = 0;
  bool transparent = false;
};

/// The opaque sphere, or the three nested BLEND spheres (alpha 0.5, double-sided).
BenchScene benchScene(bool transparent, int segments) {
  BenchScene b;
  b.transparent = transparent;
  const renderer::Mesh unit = sphereMesh(segments);
  if (!transparent) {
    b.scene.meshes.push_back(unit);
  } else {
    renderer::Material glass;
    glass.name = "glass";
    glass.baseColorFactor = glm::vec4(0.8f, 0.6f, 0.4f, 0.5f);
    glass.alphaMode = renderer::Material::AlphaMode::kBlend;
    glass.doubleSided = true;
    b.scene.materials.push_back(glass);
    const float radii[3] = {1.0f, 0.8f, 0.6f};
    for (int k = 0; k < 3; ++k) {
      b.scene.meshes.push_back(scaled(unit, radii[k], "bench_sphere_" + std::to_string(k)));
      b.scene.meshes.back().material = 0;
    }
  }
  for (size_t m = 0; m < b.scene.meshes.size(); ++m) {
    renderer::Instance inst;
    inst.name = "sphere" + std::to_string(m);
    inst.mesh = static_cast<int>(m);
    inst.objectId = static_cast<uint32_t>(m + 1);
    b.scene.instances.push_back(inst);
    b.triangles += b.scene.meshes[m].indices.size() / 3;
  }
  return b;
}

/// What the transparent baseline's filter records of one hit.
struct RecordedHit {
  float t, u, v;
  unsigned geomID, primID;
};

struct RecordContext {
  RTCIntersectContext base;  // first, so the filter can cast its argument back
  std::vector<RecordedHit>* lists = nullptr;  // one per ray id
};

/// Records every candidate in its ray's list and rejects it: traversal goes on.
void recordEveryHit(const RTCFilterFunctionNArguments* args) {
  auto* ctx = reinterpret_cast<RecordContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    ctx->lists[RTCRayN_id(args->ray, args->N, i)].push_back(
        {RTCRayN_tfar(args->ray, args->N, i), RTCHitN_u(args->hit, args->N, i), RTCHitN_v(args->hit, args->N, i),
         RTCHitN_geomID(args->hit, args->N, i), RTCHitN_primID(args->hit, args->N, i)});
    args->valid[i] = 0;
  }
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


/// 1. deepref's render loop over `b`; returns primary rays per second of trace time.
double renderLoopRate(const BenchScene& b, const renderer::Camera& camera, int size, int threads) {
  renderer::RenderOptions options;
  options.width = options.height = size;
  options.threads = threads;
  options.shading = renderer::ShadingMode::kUnlit;
  const renderer::RenderResult result = renderer::render(b.scene, camera, options, renderer::RenderOutputs{});
  const double rate = static_cast<double>(result.stats.primaryRays) / result.stats.traceSeconds;
  std::printf("  deepref render loop (all hits, shading, film, clustering): %8.2f Mrays/s  (%.2f s trace, %.2f s build; "
              "%.2f fragments and %.2f deep samples per pixel)\n",
              rate * 1e-6, result.stats.traceSeconds, result.stats.buildSeconds,
              static_cast<double>(result.stats.fragments) / (static_cast<double>(size) * size),
              static_cast<double>(result.stats.deepSamples) / (static_cast<double>(size) * size));
  return rate;
}

/// Row y's 64*size camera rays as Embree rays, ray ids 0, 1, ...
void rowRays(const renderer::CameraModel& cam, int size, int y, std::vector<RTCRayHit>& rays) {
  rays.resize(static_cast<size_t>(size) * 64);
  for (int x = 0; x < size; ++x) {
    const renderer::PixelSampler sampler(x, y, 1, 0);
    for (int cell = 0; cell < 64; ++cell) {
      const renderer::SubpixelSample s = sampler.sample(cell, 0);
      RTCRayHit& r = rays[static_cast<size_t>(x) * 64 + static_cast<size_t>(cell)];
      fillRay(cam.generate(x + s.fx, y + s.fy, s.lensU, s.lensV, s.time), s.time, r);
      r.ray.id = static_cast<unsigned>(x * 64 + cell);
    }
  }
}

/// 2. deepref's accel, closest hit only, same rays (opaque scene).
double accelRate(const BenchScene& b, const renderer::CameraModel& cam, int size, int threads,
                 tbb::task_arena& arena) {
  renderer::Accel accel(threads);
  renderer::AccelMesh am;
  am.name = "bench_sphere";
  am.positions = b.scene.meshes[0].positions.data();
  am.vertexCount = b.scene.meshes[0].positions.size();
  am.indices = b.scene.meshes[0].indices.data();
  am.faceCount = b.triangles;
  am.alwaysOpaque = true;  // as the render loop builds an OPAQUE material's mesh
  accel.addMesh(am);
  accel.addInstance(0, {glm::mat4(1.0f)});
  accel.commit();
  std::atomic<uint64_t> hits{0}, queryNanos{0};
  arena.execute([&] {
    tbb::parallel_for(0, size, [&](int y) {
      std::vector<RTCRayHit> rh;
      rowRays(cam, size, y, rh);
      std::vector<renderer::AccelRay> rays(rh.size());
      for (size_t i = 0; i < rh.size(); ++i) {
        rays[i].origin = glm::vec3(rh[i].ray.org_x, rh[i].ray.org_y, rh[i].ray.org_z);
        rays[i].direction = glm::vec3(rh[i].ray.dir_x, rh[i].ray.dir_y, rh[i].ray.dir_z);
        rays[i].tnear = rh[i].ray.tnear;
        rays[i].tfar = rh[i].ray.tfar;
        rays[i].time = rh[i].ray.time;
      }
      uint64_t local = 0;
      const Clock::time_point t0 = Clock::now();
      renderer::AccelHit h;
      for (const renderer::AccelRay& r : rays) local += accel.closestHit(r, h);
      queryNanos += static_cast<uint64_t>(since(t0) * 1e9);
      hits += local;
    });
  });
  const uint64_t rayCount = static_cast<uint64_t>(size) * size * 64;
  const double rate = static_cast<double>(rayCount) / (static_cast<double>(queryNanos.load()) * 1e-9 / threads);
  std::printf("  deepref accel closest hit (Accel::closestHit per ray):    %8.2f Mrays/s  (%.1f%% of rays hit)\n",
              rate * 1e-6, 100.0 * static_cast<double>(hits.load()) / static_cast<double>(rayCount));
  return rate;
}

/// How the Embree baseline's scene is built (--embree-as).
struct EmbreeAs {
  bool robust = false, contextFilter = false, instance = false;
};

/// The scene's meshes in one Embree BVH; the transparent scene's with the recording filter.
/// With `as.instance` that scene is placed by an instance at the identity in a top-level scene.
RTCScene embreeScene(RTCDevice device, const BenchScene& b, const EmbreeAs& as) {
  RTCScene rscene = rtcNewScene(device);
  rtcSetSceneFlags(rscene, RTCSceneFlags((as.robust ? RTC_SCENE_FLAG_ROBUST : 0) |
                                         (as.contextFilter ? RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION : 0)));
  for (const renderer::Mesh& mesh : b.scene.meshes) {
    const size_t triangles = mesh.indices.size() / 3;
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), mesh.positions.size()));
    std::memcpy(v, mesh.positions.data(), mesh.positions.size() * 3 * sizeof(float));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(uint32_t), triangles));
    std::memcpy(idx, mesh.indices.data(), triangles * 3 * sizeof(uint32_t));
    if (b.transparent) rtcSetGeometryIntersectFilterFunction(geom, &recordEveryHit);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(rscene, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(rscene);
  if (!as.instance) return rscene;
  RTCScene top = rtcNewScene(device);
  rtcSetSceneFlags(top, as.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
  RTCGeometry inst = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(inst, rscene);
  const glm::mat4 identity(1.0f);
  rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &identity[0][0]);
  rtcCommitGeometry(inst);
  rtcAttachGeometry(top, inst);
  rtcReleaseGeometry(inst);
  rtcReleaseScene(rscene);  // the instance holds it
  rtcCommitScene(top);
  return top;
}

/// 3. Embree on its own: rtcIntersect1M over each row's 64*size rays (closest hit, or
/// every hit recorded by the filter), and (opaque) the same rays by rtcIntersect1.
double embreeRate(const BenchScene& b, const renderer::CameraModel& cam, int size, int threads,
                  tbb::task_arena& arena, const EmbreeAs& as) {
  const std::string config = "threads=" + std::to_string(threads);
  RTCDevice device = rtcNewDevice(config.c_str());
  RTCScene rscene = embreeScene(device, b, as);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE) {
    std::fprintf(stderr, "bench_trace: embree error\n");
    std::exit(1);
  }
  const uint64_t rayCount = static_cast<uint64_t>(size) * size * 64;
  std::atomic<uint64_t> hits{0}, recorded{0}, queryNanos{0}, generateNanos{0};
  arena.execute([&] {
    tbb::parallel_for(0, size, [&](int y) {
      const Clock::time_point g0 = Clock::now();
      std::vector<RTCRayHit> rays;
      rowRays(cam, size, y, rays);
      std::vector<std::vector<RecordedHit>> lists(b.transparent ? rays.size() : 0);
      for (auto& l : lists) l.reserve(8);
      generateNanos += static_cast<uint64_t>(since(g0) * 1e9);
      const Clock::time_point t0 = Clock::now();
      RecordContext context;
      rtcInitIntersectContext(&context.base);
      context.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      context.lists = lists.data();
      rtcIntersect1M(rscene, &context.base, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRayHit));
      queryNanos += static_cast<uint64_t>(since(t0) * 1e9);
      uint64_t local = 0, localRecorded = 0;
      for (const RTCRayHit& r : rays) local += r.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      for (const auto& l : lists) localRecorded += l.size(), local += !l.empty();
      hits += local;
      recorded += localRecorded;
    });
  });
  const double rate = static_cast<double>(rayCount) / (static_cast<double>(queryNanos.load()) * 1e-9 / threads);
  std::printf("  embree rtcIntersect1M %s (same rays, 1M streams): %8.2f Mrays/s  (%.1f%% hit; %.2f hits per ray; "
              "generating the rays: %.2f s)\n",
              b.transparent ? "every hit, filter records" : "closest hit", rate * 1e-6,
              100.0 * static_cast<double>(hits.load()) / static_cast<double>(rayCount),
              static_cast<double>(recorded.load()) / static_cast<double>(rayCount),
              static_cast<double>(generateNanos.load()) * 1e-9 / threads);
  if (!b.transparent) {  // the same rays one at a time (rtcIntersect1)
    std::atomic<uint64_t> singleNanos{0};
    arena.execute([&] {
      tbb::parallel_for(0, size, [&](int y) {
        std::vector<RTCRayHit> rays;
        rowRays(cam, size, y, rays);
        const Clock::time_point t0 = Clock::now();
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        for (RTCRayHit& r : rays) rtcIntersect1(rscene, &context, &r);
        singleNanos += static_cast<uint64_t>(since(t0) * 1e9);
      });
    });
    const double single = static_cast<double>(rayCount) / (static_cast<double>(singleNanos.load()) * 1e-9 / threads);
    std::printf("  embree rtcIntersect1 closest hit (same rays, one by one):  %8.2f Mrays/s\n", single * 1e-6);
  }
  rtcReleaseScene(rscene);
  rtcReleaseDevice(device);
  return rate;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0, size = 256, segments = 224;
  int repeat = 1;
  std::string sceneChoice = "both", only = "all";
  EmbreeAs as;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (a == "--threads") threads = v;
    else if (a == "--size") size = v;
    else if (a == "--segments") segments = v;
    else if (a == "--scene") sceneChoice = argv[i + 1];
    else if (a == "--only") only = argv[i + 1];
    else if (a == "--repeat") repeat = v;
    else if (a == "--embree-as") {
      std::string list = argv[i + 1];
      for (size_t start = 0; start <= list.size();) {
        const size_t end = std::min(list.find(',', start), list.size());
        const std::string item = list.substr(start, end - start);
        if (item == "robust") as.robust = true;
        else if (item == "context") as.contextFilter = true;
        else if (item == "instance") as.instance = true;
        else {
          std::fprintf(stderr, "bench_trace: --embree-as item '%s' is not robust, context or instance\n", item.c_str());
          return 2;
        }
        start = end + 1;
      }
    } else {
      std::fprintf(stderr, "usage: bench_trace [--threads N] [--size PIXELS] [--segments N] "
                           "[--scene opaque|transparent|both] [--only render|embree|all] [--repeat R] "
                           "[--embree-as robust,context,instance]\n");
      return 2;
    }
  }
  if (threads <= 0) threads = tbb::info::default_concurrency();
  if (size < 1 || segments < 3 || repeat < 1) return 2;
  if (sceneChoice != "both" && sceneChoice != "opaque" && sceneChoice != "transparent") return 2;
  if (only != "all" && only != "render" && only != "embree") return 2;

  renderer::Camera camera;
  camera.name = "bench";
  camera.yfov = 0.75f;  // the unit sphere seen from z = 3 fills most of the frame
  camera.transform[3] = glm::vec4(0.0f, 0.0f, 3.0f, 1.0f);
  const uint64_t rayCount = static_cast<uint64_t>(size) * size * 64;
  tbb::task_arena arena(threads);
  for (const bool transparent : {false, true}) {
    if (sceneChoice == (transparent ? "opaque" : "transparent")) continue;
    const BenchScene b = benchScene(transparent, segments);
    std::printf("bench_trace: %s, %zu triangles, %dx%d pixels, 64 rays per pixel (%llu rays), %d threads\n",
                transparent ? "three nested BLEND spheres (alpha 0.5, double-sided)" : "opaque UV sphere", b.triangles,
                size, size, static_cast<unsigned long long>(rayCount), threads);
    const renderer::CameraModel cam(b.scene, camera, size, size, glm::vec2(0.0f));
    double ours = 0.0, accel = 0.0, embree = 0.0;
    for (int r = 0; r < repeat; ++r) {
      if (only != "embree") ours = std::max(ours, renderLoopRate(b, camera, size, threads));
      if (only == "render") continue;
      if (!transparent && only == "all") accel = std::max(accel, accelRate(b, cam, size, threads, arena));
      embree = std::max(embree, embreeRate(b, cam, size, threads, arena, as));
    }
    if (only != "all") continue;
    if (repeat > 1)
      std::printf("  best of %d runs: render loop %.2f Mrays/s, embree rtcIntersect1M %.2f Mrays/s\n", repeat,
                  ours * 1e-6, embree * 1e-6);
    if (!transparent)
      std::printf("  ratio render loop / embree: %.3f   accel closest hit / embree: %.3f\n", ours / embree,
                  accel / embree);
    else
      std::printf("  ratio render loop / embree (all hits): %.3f\n", ours / embree);
  }
  return 0;
}
