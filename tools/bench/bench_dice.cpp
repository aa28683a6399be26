// Dicing benchmark: time and micropolygon counts of renderer/tessellate for a
// Catmull-Clark torus cage, per uniform level and per adaptive shading rate and
// camera distance, with and without displacement; then a render of the same
// torus displaced and motion-blurred, and of the shipped scene
// scenes/displaced_blob.json (renderer::render dices both), for dicing time,
// micropolygon count and rays per second. Prints tables; no assertions.
// Usage: bench_dice [--quick] [--no-render]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "common/error.h"
#include "renderer/render.h"
#include "renderer/render_job.h"
#include "renderer/tessellate/diced_mesh.h"

namespace {

using namespace deepref::renderer;
using Clock = std::chrono::steady_clock;

/// A torus of n x m quads (major radius 1, minor 0.35) around the y axis.
Mesh torusCage(int n, int m) {
  Mesh mesh;
  mesh.name = "torus" + std::to_string(n) + "x" + std::to_string(m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const float a = 2.0f * float(M_PI) * i / n, b = 2.0f * float(M_PI) * j / m;
      const float r = 1.0f + 0.35f * std::cos(b);
      mesh.positions.emplace_back(r * std::cos(a), 0.35f * std::sin(b), r * std::sin(a));
      mesh.uv0.emplace_back(float(i) / n, float(j) / m);
    }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const uint32_t a = i * m + j, b = ((i + 1) % n) * m + j;
      const uint32_t c = ((i + 1) % n) * m + (j + 1) % m, d = i * m + (j + 1) % m;
      mesh.indices.insert(mesh.indices.end(), {a, d, c, b});
      mesh.faceSizes.push_back(4);
    }
  mesh.subdivision.enabled = true;
  return mesh;
}

ShutterSample cameraAt(float distance, int width, int height) {
  Camera camera;
  camera.yfov = 0.6f;
  const glm::mat4 cameraToWorld =
      glm::inverse(glm::lookAt(glm::vec3(0.0f, 0.8f * distance, distance), glm::vec3(0.0f), glm::vec3(0, 1, 0)));
  ShutterSample s;
  s.worldToRaster = rasterFromCamera(camera, cameraToWorld, width, height);
  return s;
}

/// Best of `repeats` wall times (seconds) of dice(), its CPU time (the machine may
/// be shared: CPU time is the steadier figure), and its result.
double timeDice(const Mesh& mesh, const DicingParams& params, int repeats, DicedMesh& out,
                std::vector<std::string>& warnings, double& cpuSeconds) {
  double best = 1e30;
  cpuSeconds = 1e30;
  for (int r = 0; r < repeats; ++r) {
    DicingBudget budget;
    budget.sceneRemaining = params.maxMicropolygonsPerMesh;
    const auto t0 = Clock::now();
    const std::clock_t c0 = std::clock();
    out = dice(mesh, params, budget);
    cpuSeconds = std::min(cpuSeconds, double(std::clock() - c0) / CLOCKS_PER_SEC);
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
    warnings = budget.warnings;
  }
  return best;
}

/// Renders `scene` with `options` and prints what the render loop measured (it
/// dices subdivision meshes itself): dicing time, micropolygons, rays per second.
void printRender(const std::string& title, const Scene& scene, const Camera& camera, const RenderOptions& options) {
  RenderOutputs outputs;  // nothing written: the figures are the point
  const auto t0 = Clock::now();
  const RenderResult r = render(scene, camera, options, outputs);
  const double total = std::chrono::duration<double>(Clock::now() - t0).count();
  const RenderStats& s = r.stats;
  const int width = options.width, height = options.height;
  std::printf("\nrender: %s, %dx%d, %d rays/pixel, %d threads\n", title.c_str(), width, height,
              64 * options.raysPerCell, s.threads);
  std::printf("  micropolygons %llu (diced in %.3f s), faces given to Embree %llu, build %.3f s, trace %.3f s, total %.3f s\n",
              static_cast<unsigned long long>(s.micropolygons), s.diceSeconds,
              static_cast<unsigned long long>(s.triangles), s.buildSeconds, s.traceSeconds, total);
  for (const std::string& w : s.warnings) std::printf("  warning: %s\n", w.c_str());
  std::printf("  primary rays %llu, shadow rays %llu: %.0f primary rays/s, %.0f rays/s\n",
              static_cast<unsigned long long>(s.primaryRays), static_cast<unsigned long long>(s.shadowRays),
              s.primaryRays / s.traceSeconds, (s.primaryRays + s.shadowRays) / s.traceSeconds);
  std::printf("  fragments %llu, deep samples %llu (%.2f per pixel), integrity max |flatten - beauty| %.3g\n",
              static_cast<unsigned long long>(s.fragments), static_cast<unsigned long long>(s.deepSamples),
              double(s.deepSamples) / (double(width) * height), s.integrityMaxAbs);
  std::fflush(stdout);
}

/// The displaced torus crossing the frame during the shutter.
void benchTorus(const Mesh& cage, int width, int height) {
  Scene scene;
  scene.meshes = {cage};
  Mesh& m = scene.meshes[0];
  m.subdivision.shadingRate = 1.0f;
  m.subdivision.displacementAmplitude = 0.05f;
  m.subdivision.displacementFrequency = 6.0f;
  Node node;
  node.name = "torus";
  AnimationChannel move;
  move.times = {0.0f, 1.0f};
  move.values = {glm::vec4(-0.4f, 0, 0, 0), glm::vec4(0.4f, 0, 0, 0)};
  node.animation = {move};
  scene.nodes = {node};
  scene.instances = {{"torus", 0, 0, 1, false}};
  Light sun;
  sun.transform = glm::inverse(glm::lookAt(glm::vec3(0), glm::vec3(-0.4f, -0.8f, -0.5f), glm::vec3(0, 1, 0)));
  scene.lights = {sun};
  Camera camera;
  camera.yfov = 0.6f;
  camera.transform = glm::inverse(glm::lookAt(glm::vec3(0, 2.4f, 3.0f), glm::vec3(0), glm::vec3(0, 1, 0)));
  RenderOptions options;
  options.width = width;
  options.height = height;
  options.shutter = {0.0f, 0.5f};
  printRender("displaced torus, shading rate 1, moving over the shutter", scene, camera, options);
}

/// The shipped displaced, subdivided, motion-blurred scene, prepared exactly as
/// `deepref render scenes/displaced_blob.json` prepares it (its own resolution).
void benchShippedScene() {
  const std::string path = std::string(DEEPREF_SOURCE_DIR) + "/scenes/displaced_blob.json";
  const RenderJob job = prepareRenderJob(path, RenderOverrides{});
  printRender("shipped scene scenes/displaced_blob.json", job.scene, job.camera, job.options);
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, renderToo = true;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else if (std::strcmp(argv[i], "--no-render") == 0) renderToo = false;
    else {
      std::fprintf(stderr, "usage: bench_dice [--quick] [--no-render]\n");
      return 2;
    }
  }
  const int repeats = quick ? 1 : 3;
  try {
    const Mesh torus = torusCage(24, 12);
    std::printf("bench_dice: cage %s, %zu faces; best of %d runs; 1 thread\n", torus.name.c_str(),
                torus.faceSizes.size(), repeats);

    std::printf("\nuniform (Far RefineUniform + PrimvarRefiner::Limit)\n");
    std::printf("%6s %14s %10s %10s %14s\n", "level", "micropolygons", "wall ms", "cpu ms", "Mmpoly/cpu-s");
    for (int level = 1; level <= (quick ? 4 : 6); ++level) {
      Mesh m = torus;
      m.subdivision.level = level;
      DicingParams params;
      params.mode = DicingParams::Mode::kUniform;
      DicedMesh d;
      std::vector<std::string> warnings;
      double cpu = 0;
      const double s = timeDice(m, params, repeats, d, warnings, cpu);
      std::printf("%6d %14zu %10.2f %10.2f %14.2f\n", level, d.micropolygonCount(), 1e3 * s, 1e3 * cpu,
                  d.micropolygonCount() / cpu * 1e-6);
      std::fflush(stdout);
    }

    const int width = 640, height = 480;
    for (auto mode : {DicingParams::Mode::kUniform, DicingParams::Mode::kAdaptive}) {
      for (float amplitude : {0.0f, 0.05f}) {
        std::printf("\n%s at a shading rate, %dx%d image, displacement %.2f\n",
                    mode == DicingParams::Mode::kUniform ? "uniform level" : "adaptive (Bfr, per-edge rates)",
                    width, height, amplitude);
        std::printf("%9s %6s %14s %10s %10s %14s %12s\n", "distance", "rate", "micropolygons", "wall ms", "cpu ms",
                    "Mmpoly/cpu-s", "max edge px");
        for (float distance : {3.0f, 6.0f, 12.0f}) {
          for (float rate : {1.0f, 4.0f}) {
            Mesh m = torus;
            m.subdivision.shadingRate = rate;
            m.subdivision.displacementAmplitude = amplitude;
            m.subdivision.displacementFrequency = 6.0f;
            DicingParams params;
            params.mode = mode;
            params.shutter = {cameraAt(distance, width, height)};
            DicedMesh d;
            std::vector<std::string> warnings;
            double cpu = 0;
            const double s = timeDice(m, params, repeats, d, warnings, cpu);
            std::printf("%9.1f %6.1f %14zu %10.2f %10.2f %14.2f %12.3f%s\n", distance, rate, d.micropolygonCount(),
                        1e3 * s, 1e3 * cpu, d.micropolygonCount() / cpu * 1e-6, d.maxEdgePixels,
                        warnings.empty() ? "" : "  (capped)");
            std::fflush(stdout);
            std::fprintf(stderr, "bench_dice: distance %.1f rate %.1f done\n", distance, rate);
          }
        }
      }
    }
    if (renderToo) {
      benchTorus(torus, quick ? 160 : 320, quick ? 120 : 240);
      benchShippedScene();
    }
  } catch (const deepref::Error& e) {
    std::fprintf(stderr, "bench_dice: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
