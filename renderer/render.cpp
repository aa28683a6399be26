#include "renderer/render.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <memory>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "renderer/camera.h"
#include "renderer/film.h"
#include "renderer/ray_fragments.h"
#include "renderer/sampler.h"
#include "renderer/tessellate/scene_dicing.h"
#include "renderer/trace_scene.h"

namespace deepref::renderer {

static_assert(RayTraceSettings{}.maxLayers == limits::kMaxLayers.def, "ray_fragments.h: maxLayers default");
static_assert(limits::kMaxLayers.max <= kMaxFragmentsPerRay, "every accepted maxLayers must be traceable");

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string sizeText(long long width, long long height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

std::string rangeText(const IntLimit& l) { return std::to_string(l.min) + ".." + std::to_string(l.max); }

/// Every option against renderer/render_limits.h.
void checkOptions(const RenderOptions& o) {
  if (!limits::kWidth.contains(o.width) || !limits::kHeight.contains(o.height))
    throw Error("render: resolution " + sizeText(o.width, o.height) + " is not in " +
                sizeText(limits::kWidth.min, limits::kHeight.min) + " .. " +
                sizeText(limits::kWidth.max, limits::kHeight.max));
  if (!limits::kRaysPerCell.contains(o.raysPerCell))
    throw Error("render: rays per cell " + std::to_string(o.raysPerCell) + " is not in " +
                rangeText(limits::kRaysPerCell));
  if (o.tileSize < 1 || o.tileSize > 4096) throw Error("render: tile size " + std::to_string(o.tileSize) + " is not in 1..4096");
  if (!limits::kThreads.contains(o.threads))
    throw Error("render: thread count " + std::to_string(o.threads) + " is not in " + rangeText(limits::kThreads));
  if (!limits::kMaxLayers.contains(o.maxLayers))
    throw Error("render: max layers " + std::to_string(o.maxLayers) + " is not in " + rangeText(limits::kMaxLayers));
  if (!limits::kMaxSamples.contains(o.cluster.maxSamples))
    throw Error("render: max samples " + std::to_string(o.cluster.maxSamples) + " is not in " +
                rangeText(limits::kMaxSamples));
  if (!limits::kDepthTolerance.contains(o.cluster.depthTolerance) ||
      !limits::kNormalAngleDegrees.contains(o.cluster.normalAngleDegrees) ||
      !limits::kColorTolerance.contains(o.cluster.colorTolerance))
    throw Error("render: a clustering tolerance is out of range (depth " + std::to_string(o.cluster.depthTolerance) +
                ", normal angle " + std::to_string(o.cluster.normalAngleDegrees) + ", colour " +
                std::to_string(o.cluster.colorTolerance) + ")");
  if (!std::isfinite(o.shutter.x) || !std::isfinite(o.shutter.y) || o.shutter.y < o.shutter.x)
    throw Error("render: shutter [" + std::to_string(o.shutter.x) + ", " + std::to_string(o.shutter.y) +
                "] is not an interval");
}

deep::DeepImage::IdManifest objectManifest(const Scene& scene) {
  std::map<uint32_t, std::string> names;
  for (const Instance& inst : scene.instances)
    if (inst.objectId != 0) names[inst.objectId] = inst.name;
  for (const Volume& v : scene.volumes)
    if (v.objectId != 0) names[v.objectId] = v.name;
  deep::DeepImage::IdManifest manifest;
  if (!names.empty()) manifest["objectid"] = names;
  return manifest;
}

struct ThreadState {
  explicit ThreadState(const deep::ClusterSettings& cs) : film(cs) {}
  PixelFilm film;
  RayScratch scratch;
  RayCounters counters;
  std::vector<SubpixelSample> samples;
  std::vector<CameraRay> cameraRays;
};

std::string formatProgress(size_t done, size_t total, double elapsed) {
  char line[160];
  const double percent = total ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0;
  if (done < total && done > 0) {
    const double eta = elapsed * static_cast<double>(total - done) / static_cast<double>(done);
    std::snprintf(line, sizeof line, "render: %.0f%% (%zu/%zu tiles) %.1f s elapsed, ETA %.1f s", percent, done, total,
                  elapsed, eta);
  } else {
    std::snprintf(line, sizeof line, "render: %.0f%% (%zu/%zu tiles) %.1f s elapsed", percent, done, total, elapsed);
  }
  return line;
}

}  // namespace

RenderResult render(const Scene& scene, const Camera& camera, const RenderOptions& options,
                    const RenderOutputs& outputs) {
  checkOptions(options);
  const int threads = options.threads > 0 ? options.threads : std::max(1, tbb::info::default_concurrency());
  const int width = options.width, height = options.height, tile = options.tileSize;
  const deep::Box2i display = deep::Box2i::fromSize(width, height);

  // The output first: an unwritable path fails before any work is done.
  std::unique_ptr<deep::exr::DeepScanlineWriter> writer;
  if (!outputs.deepPath.empty()) {
    deep::exr::WriteOptions wo;
    wo.attributes = outputs.attributes;
    writer = std::make_unique<deep::exr::DeepScanlineWriter>(outputs.deepPath, display, display, renderChannelLayout(),
                                                             wo, false, objectManifest(scene));
  }

  RenderResult result;
  RenderStats& stats = result.stats;
  stats.threads = threads;
  const CameraModel cameraModel(scene, camera, width, height, options.shutter);

  const Clock::time_point buildStart = Clock::now();
  TraceScene traceScene(scene, options.shutter, threads, options.motionSteps);
  // Subdivision meshes become micropolygons at their shading rate (renderer/tessellate).
  SceneDicingOptions dicing;
  dicing.width = width;
  dicing.height = height;
  dicing.shutter = options.shutter;
  const bool cameraMoves = camera.node >= 0 && scene.isAnimated(camera.node) && options.shutter.y > options.shutter.x;
  const int cameraSteps = cameraMoves ? std::max(2, options.motionSteps) : 1;
  for (int s = 0; s < cameraSteps; ++s)
    dicing.cameraToWorld.push_back(cameraModel.cameraToWorld(cameraSteps > 1 ? float(s) / float(cameraSteps - 1) : 0.0f));
  dicing.timeSamples = std::max(2, options.motionSteps);
  dicing.progress = outputs.progress;
  const DicedScene diced = diceScene(scene, camera, dicing);
  traceScene.addSceneInstances(diced.diced);
  for (size_t m = 0; m < diced.meshes.size(); ++m) {
    if (!diced.diced[m]) continue;
    const int index = traceScene.addMesh(diced.meshes[m]);
    if (options.shadeAt == ShadeAt::kVertices) traceScene.markVertexShaded(index);
    for (const Instance& inst : scene.instances)
      if (inst.mesh == static_cast<int>(m)) traceScene.addInstance(index, inst);
  }
  stats.micropolygons = diced.micropolygons;
  stats.diceSeconds = diced.seconds;
  stats.warnings = diced.warnings;
  traceScene.commit();
  stats.buildSeconds = secondsSince(buildStart);
  stats.triangles = traceScene.faceCount();

  const Shader shader(traceScene, options.shading, options.shutter);
  RayTraceSettings traceSettings;
  traceSettings.maxLayers = options.maxLayers;
  const RayFragmentTracer tracer(traceScene, shader, scene.volumes, traceSettings);
  const deep::ClusterSettings cluster = clusterSettings(options.cluster, options.raysPerCell);
  const int raysPerPixel = 64 * options.raysPerCell;

  result.beauty = deep::FlatImage(display, display, {"R", "G", "B", "A", "Z"});
  stats.samplesPerPixel.assign(kHistogramBins, 0);

  tbb::task_arena arena(threads);
  if (options.shadeAt == ShadeAt::kVertices) {
    const Clock::time_point shadeStart = Clock::now();
    if (outputs.progress) outputs.progress("render: shading the vertices of diced meshes");
    arena.execute([&] { stats.shadowRays += shadeVertices(traceScene, shader, cameraModel); });
    stats.vertexShadeSeconds = secondsSince(shadeStart);
  }
  tbb::enumerable_thread_specific<ThreadState> states{ThreadState(cluster)};
  const int tilesX = (width + tile - 1) / tile;
  const int bands = (height + tile - 1) / tile;
  const size_t totalTiles = static_cast<size_t>(tilesX) * static_cast<size_t>(bands);
  std::vector<FilmPixel> band(static_cast<size_t>(width) * static_cast<size_t>(tile));
  std::vector<std::array<float, 4>> flat(band.size());
  double integritySum = 0.0;

  auto renderPixel = [&](int x, int y, ThreadState& st, FilmPixel& out, std::array<float, 4>& flatOut) {
    const PixelSampler sampler(x, y, options.raysPerCell, options.seed);
    st.film.begin();
    // The pixel's rays go to Embree as one coherent stream, then become fragments one by one.
    st.samples.resize(static_cast<size_t>(raysPerPixel));
    st.cameraRays.resize(static_cast<size_t>(raysPerPixel));
    st.scratch.batchRays.resize(static_cast<size_t>(raysPerPixel));
    size_t k = 0;
    for (int cell = 0; cell < 64; ++cell)
      for (int r = 0; r < options.raysPerCell; ++r, ++k) {
        st.samples[k] = sampler.sample(cell, r);
        const SubpixelSample& s = st.samples[k];
        st.cameraRays[k] = cameraModel.generate(static_cast<float>(x) + s.fx, static_cast<float>(y) + s.fy, s.lensU,
                                                s.lensV, s.time);
        st.scratch.batchRays[k] = toAccelRay(st.cameraRays[k], s.time);
      }
    AccelCounters ac;
    traceScene.accel().allHitsBatch(st.scratch.batchRays.data(), k, traceScene.classifier(), st.scratch.batchHits,
                                    st.scratch.batchOpaque, &ac);
    st.counters.candidates += ac.candidates;
    for (size_t i = 0; i < k; ++i) {
      const SubpixelSample& s = st.samples[i];
      const size_t first = st.film.fragments().size();
      tracer.fragmentsFromHits(st.cameraRays[i], s.time, s.cell, s.ray, st.scratch.batchHits[i],
                               st.scratch.batchOpaque[i] != 0, st.scratch, st.film.fragments(), st.counters);
      st.film.endRay(first);
    }
    st.film.finish(raysPerPixel, out);
    const deep::FlatPixel f = deep::flattenPixel(out.deep.samples.data(), out.deep.samples.size());
    flatOut = {f.r, f.g, f.b, f.a};
  };

  // Band b is traced (in the arena) while band b-1 is accounted and written on
  // one extra thread, in band order: two band buffers, output unchanged.
  std::vector<FilmPixel> bandBuffers[2] = {std::move(band), {}};
  std::vector<std::array<float, 4>> flatBuffers[2] = {std::move(flat), {}};
  bandBuffers[1].resize(bandBuffers[0].size());
  flatBuffers[1].resize(flatBuffers[0].size());
  double writeSeconds = 0.0;
  auto finishBand = [&](int slot, int y0, int rows) {
    const std::vector<FilmPixel>& pixels = bandBuffers[slot];
    const std::vector<std::array<float, 4>>& flattened = flatBuffers[slot];
    static const char* kChannels[4] = {"R", "G", "B", "A"};
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < width; ++x) {
        const size_t i = static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x);
        const FilmPixel& p = pixels[i];
        for (int c = 0; c < 5; ++c) result.beauty.at(x, y0 + y, static_cast<size_t>(c)) = p.beauty[c];
        const size_t n = p.deep.samples.size();
        stats.deepSamples += n;
        stats.samplesPerPixel[std::min<size_t>(n, kHistogramBins - 1)]++;
        stats.maxSamplesInPixel = std::max(stats.maxSamplesInPixel, static_cast<int>(n));
        for (int c = 0; c < 4; ++c) {
          const double d = std::fabs(static_cast<double>(flattened[i][static_cast<size_t>(c)]) - p.beauty[c]);
          integritySum += d;
          if (stats.integrityMaxX < 0 || d > stats.integrityMaxAbs) {
            stats.integrityMaxAbs = d;
            stats.integrityMaxX = x;
            stats.integrityMaxY = y0 + y;
            stats.integrityMaxChannel = kChannels[c];
          }
        }
      }
    if (writer) {
      const Clock::time_point writeStart = Clock::now();
      writer->writeRows(makeDeepBand(pixels, width, y0, rows, display));
      writeSeconds += secondsSince(writeStart);
    }
  };

  const Clock::time_point traceStart = Clock::now();
  Clock::time_point lastReport = traceStart;
  double traceSeconds = 0.0;
  std::future<void> pending;  // destroyed (joined) before the buffers it reads
  for (int b = 0; b < bands; ++b) {
    const int y0 = b * tile, rows = std::min(tile, height - y0), slot = b % 2;
    const Clock::time_point bandStart = Clock::now();
    arena.execute([&] {
      tbb::parallel_for(0, tilesX, 1, [&](int tx) {
        ThreadState& st = states.local();
        const int x0 = tx * tile, x1 = std::min(width, x0 + tile);
        for (int y = 0; y < rows; ++y)
          for (int x = x0; x < x1; ++x) {
            const size_t i = static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x);
            renderPixel(x, y0 + y, st, bandBuffers[slot][i], flatBuffers[slot][i]);
          }
      });
    });
    traceSeconds += secondsSince(bandStart);
    if (pending.valid()) pending.get();  // band b-1 is written (rethrows its error)
    pending = std::async(std::launch::async, finishBand, slot, y0, rows);
    const size_t done = static_cast<size_t>(b + 1) * static_cast<size_t>(tilesX);
    if (outputs.progress && (b + 1 == bands || std::chrono::duration<double>(Clock::now() - lastReport).count() >= 0.3)) {
      lastReport = Clock::now();
      outputs.progress(formatProgress(done, totalTiles, secondsSince(traceStart)));
    }
  }
  if (pending.valid()) pending.get();
  if (writer) {
    const Clock::time_point writeStart = Clock::now();
    writer->finish();
    writeSeconds += secondsSince(writeStart);
  }
  stats.writeSeconds = writeSeconds;
  stats.traceSeconds = traceSeconds;
  for (const ThreadState& st : states) {
    stats.primaryRays += st.counters.primaryRays;
    stats.shadowRays += st.counters.shadowRays;
    stats.fragments += st.counters.fragments;
  }
  const double values = 4.0 * static_cast<double>(width) * static_cast<double>(height);
  stats.integrityMeanAbs = integritySum / values;
  return result;
}

}  // namespace deepref::renderer
