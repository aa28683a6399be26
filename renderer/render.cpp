#include "renderer/render.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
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

/// Every option against renderer/scene/render_limits.h.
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
  const deep::Box2i whole = deep::Box2i::fromSize(o.width, o.height);
  if (!o.region.isEmpty() && (!whole.contains(o.region.minX, o.region.minY) || !whole.contains(o.region.maxX, o.region.maxY)))
    throw Error("render: region x " + std::to_string(o.region.minX) + ".." + std::to_string(o.region.maxX) + ", y " +
                std::to_string(o.region.minY) + ".." + std::to_string(o.region.maxY) + " is not inside the " +
                sizeText(o.width, o.height) + " image");
  if (!limits::kMotionSegments.contains(o.motionSegments))
    throw Error("render: motion segments " + std::to_string(o.motionSegments) + " is not in " +
                rangeText(limits::kMotionSegments));
  if (!std::isfinite(o.shutter.x) || !std::isfinite(o.shutter.y) || o.shutter.y < o.shutter.x)
    throw Error("render: shutter [" + std::to_string(o.shutter.x) + ", " + std::to_string(o.shutter.y) +
                "] is not an interval");
}

/// The "objectid" manifest: each object's id and name (objectName, else name). Its hash
/// scheme is MurmurHash3_32 when every id is the hash of its name, as assignObjectIds()
/// makes them in a render job; a scene numbered otherwise (built by hand) says "none".
deep::DeepImage::IdManifest objectManifest(const Scene& scene) {
  std::map<uint32_t, std::string> names;
  for (const Instance& inst : scene.instances)
    if (inst.objectId != 0) names[inst.objectId] = inst.objectName.empty() ? inst.name : inst.objectName;
  for (const Volume& v : scene.volumes)
    if (v.objectId != 0) names[v.objectId] = v.objectName.empty() ? v.name : v.objectName;
  deep::DeepImage::IdManifest manifest;
  if (names.empty()) return manifest;
  manifest["objectid"] = names;
  bool hashed = true;
  for (const auto& [id, name] : names) hashed = hashed && deep::exr::objectIdHash(name) == id;
  if (hashed) manifest.hashSchemes["objectid"] = deep::DeepImage::kHashMurmur3_32;
  return manifest;
}

struct ThreadState {
  ThreadState(const deep::ClusterSettings& cs, uint32_t seed, bool lens) : film(cs), sampler(0, 0, cs.raysPerCell, seed) {
    sampler.setLensSamples(lens);  // a pinhole camera reads no lens positions: they are not drawn
  }
  PixelFilm film;
  PixelSampler sampler;  ///< moved from pixel to pixel (no allocation per pixel)
  RayScratch scratch;
  RayCounters counters;
  std::vector<SubpixelSample> samples;
  std::vector<CameraRay> cameraRays;
  std::vector<size_t> rayEnds;  ///< per ray of a pixel: the end of its fragments in the film's list
  std::vector<RayComposite> composites;  ///< per ray of a pixel, made with its fragments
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


/// Stage 1: the deep output, opened before any work so that an unwritable path fails first.
std::unique_ptr<deep::exr::DeepScanlineWriter> openOutput(const Scene& scene, const RenderOutputs& outputs,
                                                          const deep::Box2i& region, const deep::Box2i& display) {
  if (outputs.deepPath.empty()) return nullptr;
  deep::exr::WriteOptions wo;
  wo.attributes = outputs.attributes;
  return std::make_unique<deep::exr::DeepScanlineWriter>(outputs.deepPath, region, display, renderChannelLayout(), wo,
                                                         false, objectManifest(scene));
}

/// Stage 2: subdivision meshes become micropolygons at their shading rate,
/// as seen through the camera over the shutter (renderer/tessellate).
DicedScene dice(const Scene& scene, const Camera& camera, const CameraModel& cameraModel, const RenderOptions& options,
                const ProgressCallback& progress) {
  SceneDicingOptions dicing;
  dicing.width = options.width;
  dicing.height = options.height;
  dicing.shutter = options.shutter;
  const bool cameraMoves = camera.node >= 0 && scene.isAnimated(camera.node) && options.shutter.y > options.shutter.x;
  const int cameraSteps = cameraMoves ? std::max(2, options.motionSteps) : 1;
  for (int s = 0; s < cameraSteps; ++s)
    dicing.cameraToWorld.push_back(cameraModel.cameraToWorld(cameraSteps > 1 ? float(s) / float(cameraSteps - 1) : 0.0f));
  dicing.timeSamples = std::max(2, options.motionSteps);
  dicing.progress = progress;
  return diceScene(scene, camera, dicing);
}

/// Stage 3: every mesh (the diced ones in place of their source) into Embree, committed.
void buildAccel(TraceScene& traceScene, const Scene& scene, const DicedScene& diced, ShadeAt shadeAt,
                RenderStats& stats) {
  traceScene.addSceneInstances(diced.diced);
  for (size_t m = 0; m < diced.meshes.size(); ++m) {
    if (!diced.diced[m]) continue;
    const int index = traceScene.addMesh(diced.meshes[m]);
    if (shadeAt == ShadeAt::kVertices) traceScene.markVertexShaded(index);
    for (const Instance& inst : scene.instances)
      if (inst.mesh == static_cast<int>(m)) traceScene.addInstance(index, inst);
  }
  stats.micropolygons = diced.micropolygons;
  stats.diceSeconds = diced.seconds;
  stats.warnings = diced.warnings;
  traceScene.commit();
  stats.triangles = traceScene.faceCount();
}

/// Stage 4 (ShadeAt::kVertices): every diced vertex shaded once, before tracing.
void shadeDicedVertices(tbb::task_arena& arena, TraceScene& traceScene, const Shader& shader,
                        const CameraModel& cameraModel, const ProgressCallback& progress, RenderStats& stats) {
  const Clock::time_point shadeStart = Clock::now();
  if (progress) progress("render: shading the vertices of diced meshes");
  arena.execute([&] { stats.shadowRays += shadeVertices(traceScene, shader, cameraModel); });
  stats.vertexShadeSeconds = secondsSince(shadeStart);
}

/// One row of one tile: every pixel's 64 x raysPerCell rays to Embree as one coherent
/// stream (Embree traces it 64 rays at a time from its start, so each pixel's rays are
/// traced together as when each pixel was a stream of its own), then pixel by pixel their
/// hits into fragments ray by ray, clustered into deep samples and the beauty.
class PixelTracer {
 public:
  PixelTracer(const TraceScene& traceScene, const RayFragmentTracer& tracer, const CameraModel& camera,
              const RenderOptions& options)
      : traceScene_(traceScene), tracer_(tracer), camera_(camera), raysPerCell_(options.raysPerCell),
        streamPixels_(std::clamp(kStreamRays / (64 * options.raysPerCell), 1, 16)) {}

  /// Pixels traced as one stream: up to 16, and up to kStreamRays rays unless one pixel has more.
  int streamPixels() const { return streamPixels_; }

  /// Pixels (x0 .. x1 - 1, y): out[i] gets pixel x0 + i, flatOut[i] its deep samples
  /// flattened (R G B A). Thread safe per ThreadState.
  void traceRow(int x0, int x1, int y, ThreadState& st, FilmPixel* out, std::array<float, 4>* flatOut) const {
    const size_t perPixel = static_cast<size_t>(64 * raysPerCell_);
    const size_t k = generateRays(x0, x1, y, st);
    AccelCounters ac;
    traceScene_.accel().allHitsBatch(st.scratch.batchRays.data(), k, traceScene_.classifier(), st.scratch.batchHits,
                                     st.scratch.batchOpaque, &ac);
    st.counters.candidates += ac.candidates;
    for (int x = x0; x < x1; ++x) {
      const size_t p = static_cast<size_t>(x - x0), r0 = p * perPixel;
      st.film.begin();
      st.rayEnds.resize(perPixel);
      st.composites.resize(perPixel);
      const bool composited = tracer_.fragmentsFromHitsBatch(
          &st.cameraRays[r0], &st.scratch.batchRays[r0], &st.samples[r0], &st.scratch.batchHits[r0],
          &st.scratch.batchOpaque[r0], perPixel, st.scratch, st.film.fragments(), st.rayEnds.data(),
          st.composites.data(), st.counters);
      if (composited)
        st.film.addComposites(st.composites.data(), perPixel);
      else
        st.film.endRays(0, st.rayEnds.data(), perPixel);
      FilmPixel& px = out[p];
      st.film.finish(64 * raysPerCell_, px);
      flatOut[p] = {px.bound.flat[0], px.bound.flat[1], px.bound.flat[2], px.bound.flat[3]};
    }
  }

 private:
  /// The row's subpixel samples, camera rays and Embree rays into `st`, pixel after
  /// pixel; returns their count.
  size_t generateRays(int x0, int x1, int y, ThreadState& st) const {
    PixelSampler& sampler = st.sampler;
    const size_t perPixel = static_cast<size_t>(64 * raysPerCell_);
    const size_t count = perPixel * static_cast<size_t>(x1 - x0);
    st.samples.resize(count);
    st.cameraRays.resize(count);
    st.scratch.batchRays.resize(count);
    for (int x = x0; x < x1; ++x) {
      const size_t r0 = static_cast<size_t>(x - x0) * perPixel;
      sampler.moveTo(x, y);
      sampler.samplePixel(&st.samples[r0]);
      camera_.generatePixel(x, y, &st.samples[r0], perPixel, &st.cameraRays[r0]);
    }
    for (size_t i = 0; i < count; ++i) {
      const CameraRay& c = st.cameraRays[i];
      AccelRay& a = st.scratch.batchRays[i];
      a.origin = c.origin;
      a.direction = c.direction;
      a.tnear = c.tnear;
      a.tfar = c.tfar;
      a.time = st.samples[i].time;
      a.cullBackFaces = true;
    }
    return count;
  }

  const TraceScene& traceScene_;
  const RayFragmentTracer& tracer_;
  static constexpr int kStreamRays = 1024;
  const CameraModel& camera_;
  const int raysPerCell_;
  const int streamPixels_;
};

/// Band slots: band b is traced into slot b % kBandSlots while band b - 1 is
/// finished (written) from the other, by one of the render's own threads.
constexpr int kBandSlots = 2;
struct BandBuffers {
  explicit BandBuffers(size_t pixels) {
    for (int slot = 0; slot < kBandSlots; ++slot) {
      pixels_[slot].resize(pixels);
      flat_[slot].resize(pixels);
    }
  }
  std::vector<FilmPixel> pixels_[kBandSlots];
  std::vector<std::array<float, 4>> flat_[kBandSlots];
};

/// Stage 6, per finished band in band order: the beauty, the samples-per-pixel
/// statistics and the integrity measurement (flatten(deep) against the beauty),
/// then the band's deep rows to the writer.
class BandFinisher {
 public:
  BandFinisher(RenderResult& result, deep::exr::DeepScanlineWriter* writer, const deep::Box2i& region,
               const deep::Box2i& display)
      : beauty_(result.beauty), stats_(result.stats), writer_(writer), region_(region), display_(display),
        width_(region.width()) {}

  void finish(const std::vector<FilmPixel>& pixels, const std::vector<std::array<float, 4>>& flat, int y0, int rows) {
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < width_; ++x) {
        const size_t i = static_cast<size_t>(y) * static_cast<size_t>(width_) + static_cast<size_t>(x);
        keep(pixels[i], region_.minX + x, y0 + y);
        measure(pixels[i], flat[i], region_.minX + x, y0 + y);
      }
    if (writer_) {
      const Clock::time_point writeStart = Clock::now();
      writer_->writeRows(makeDeepBand(pixels, region_.minX, width_, y0, rows, display_));
      writeSeconds_ += secondsSince(writeStart);
    }
  }

  /// Stage 7: the deep file closed and renamed into place, the integrity mean.
  void finishOutput() {
    if (writer_) {
      const Clock::time_point writeStart = Clock::now();
      writer_->finish();
      writeSeconds_ += secondsSince(writeStart);
    }
    stats_.writeSeconds = writeSeconds_;
    const double values = 4.0 * static_cast<double>(width_) * static_cast<double>(region_.height());
    stats_.integrityMeanAbs = integritySum_ / values;
  }

 private:
  void keep(const FilmPixel& p, int x, int y) {
    for (int c = 0; c < 5; ++c) beauty_.at(x, y, static_cast<size_t>(c)) = p.beauty[c];
    const size_t n = p.deep.samples.size();
    stats_.deepSamples += n;
    stats_.samplesPerPixel[std::min<size_t>(n, kHistogramBins - 1)]++;
    stats_.maxSamplesInPixel = std::max(stats_.maxSamplesInPixel, static_cast<int>(n));
    if (p.bound.level > 0) {
      stats_.refinedPixels++;
      stats_.refinedAtLevel[static_cast<size_t>(p.bound.level)]++;
      stats_.extraSamples += n - p.bound.firstSamples;
    }
  }

  void measure(const FilmPixel& p, const std::array<float, 4>& flat, int x, int y) {
    static const char* kChannels[4] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c) {
      const double d = std::fabs(static_cast<double>(flat[static_cast<size_t>(c)]) - p.beauty[c]);
      integritySum_ += d;
      if (stats_.integrityMaxX < 0 || d > stats_.integrityMaxAbs) {
        stats_.integrityMaxAbs = d;
        stats_.integrityMaxX = x;
        stats_.integrityMaxY = y;
        stats_.integrityMaxChannel = kChannels[c];
      }
    }
  }

  deep::FlatImage& beauty_;
  RenderStats& stats_;
  deep::exr::DeepScanlineWriter* writer_;
  const deep::Box2i region_, display_;
  const int width_;
  double integritySum_ = 0.0;
  double writeSeconds_ = 0.0;
};

using ThreadStates = tbb::enumerable_thread_specific<ThreadState>;

/// One band's pixels traced in parallel into `slot`'s buffers; pixel (x0 + i, y0 + y) at y * width + i.
/// The work items are one row of one tile each (tile pixels), so that the threads run out of
/// work together at the end of the band even when the tiles cost very different amounts.
void traceBand(const PixelTracer& tracer, ThreadStates& states, BandBuffers& buffers, int slot, int x0Region,
               int y0, int rows, int width, int tile) {
  const int tilesX = (width + tile - 1) / tile;
  tbb::parallel_for(0, tilesX * rows, 1, [&](int item) {
    ThreadState& st = states.local();
    const int y = item / tilesX, x0 = (item % tilesX) * tile, x1 = std::min(width, x0 + tile);
    for (int xs = x0; xs < x1; xs += tracer.streamPixels()) {
      const int xe = std::min(x1, xs + tracer.streamPixels());
      const size_t i = static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(xs);
      tracer.traceRow(x0Region + xs, x0Region + xe, y0 + y, st, &buffers.pixels_[slot][i], &buffers.flat_[slot][i]);
    }
  });
}

/// A band waiting to be finished: its slot and rows.
struct PendingBand {
  int slot = -1, y0 = 0, rows = 0;
};

/// Stage 5: every band traced in the arena while the band before it is finished
/// (the beauty, the statistics, the deep rows written) as one more task of the same
/// arena, so the bands are finished one at a time in band order and `--threads N`
/// is N threads in all (the finishing task is work for whichever of them is free).
/// Returns the seconds spent tracing, the last band's finishing included.
double traceBands(tbb::task_arena& arena, const PixelTracer& tracer, ThreadStates& states, BandFinisher& finisher,
                  const RenderOptions& options, const ProgressCallback& progress) {
  const deep::Box2i region = renderRegion(options);
  const int width = region.width(), height = region.height(), tile = options.tileSize;
  const int tilesX = (width + tile - 1) / tile;
  const int bands = (height + tile - 1) / tile;
  const size_t totalTiles = static_cast<size_t>(tilesX) * static_cast<size_t>(bands);
  BandBuffers buffers(static_cast<size_t>(width) * static_cast<size_t>(tile));
  const Clock::time_point traceStart = Clock::now();
  Clock::time_point lastReport = traceStart;
  PendingBand pending;
  const auto finishPending = [&] {
    if (pending.slot >= 0) finisher.finish(buffers.pixels_[pending.slot], buffers.flat_[pending.slot], pending.y0, pending.rows);
  };
  for (int b = 0; b < bands; ++b) {
    const int y0 = region.minY + b * tile, rows = std::min(tile, region.maxY + 1 - y0), slot = b % kBandSlots;
    arena.execute([&] {
      tbb::parallel_invoke(finishPending, [&] { traceBand(tracer, states, buffers, slot, region.minX, y0, rows, width, tile); });
    });
    pending = PendingBand{slot, y0, rows};
    const size_t done = static_cast<size_t>(b + 1) * static_cast<size_t>(tilesX);
    if (progress && (b + 1 == bands || std::chrono::duration<double>(Clock::now() - lastReport).count() >= 0.3)) {
      lastReport = Clock::now();
      progress(formatProgress(done, totalTiles, secondsSince(traceStart)));
    }
  }
  arena.execute(finishPending);
  return secondsSince(traceStart);
}

void sumCounters(const ThreadStates& states, RenderStats& stats) {
  for (const ThreadState& st : states) {
    stats.primaryRays += st.counters.primaryRays;
    stats.shadowRays += st.counters.shadowRays;
    stats.fragments += st.counters.fragments;
  }
}

}  // namespace

deep::Box2i renderRegion(const RenderOptions& options) {
  return options.region.isEmpty() ? deep::Box2i::fromSize(options.width, options.height) : options.region;
}

RenderResult render(const Scene& input, const Camera& camera, const RenderOptions& options,
                    const RenderOutputs& outputs) {
  checkOptions(options);
  // Skinned and morphed meshes are posed on the CPU before dicing and the BVH.
  const bool deforming = std::any_of(input.instances.begin(), input.instances.end(),
                                     [&](const Instance& i) { return input.deforms(i); });
  const Scene posed = deforming ? posedScene(input, options.shutter, options.motionSegments) : Scene{};
  const Scene& scene = deforming ? posed : input;
  const int threads = options.threads > 0 ? options.threads : std::max(1, tbb::info::default_concurrency());
  const deep::Box2i display = deep::Box2i::fromSize(options.width, options.height);
  const deep::Box2i region = renderRegion(options);
  const std::unique_ptr<deep::exr::DeepScanlineWriter> writer = openOutput(scene, outputs, region, display);

  RenderResult result;
  RenderStats& stats = result.stats;
  stats.threads = threads;
  const CameraModel cameraModel(scene, camera, options.width, options.height, options.shutter);
  const Clock::time_point buildStart = Clock::now();
  TraceScene traceScene(scene, options.shutter, threads, options.motionSteps, options.cullBackFaces);
  buildAccel(traceScene, scene, dice(scene, camera, cameraModel, options, outputs.progress), options.shadeAt, stats);
  if (deforming)  // what posing warned about (a deforming mesh that is diced)
    stats.warnings.insert(stats.warnings.end(), posed.warnings.begin() + std::ptrdiff_t(input.warnings.size()),
                          posed.warnings.end());
  stats.buildSeconds = secondsSince(buildStart);

  const Shader shader(traceScene, options.shading, options.shutter);
  RayTraceSettings traceSettings;
  traceSettings.maxLayers = options.maxLayers;
  result.beauty = deep::FlatImage(region, display, {"R", "G", "B", "A", "Z"});
  stats.samplesPerPixel.assign(kHistogramBins, 0);

  tbb::task_arena arena(threads);
  std::optional<VolumeLighting> volumeLighting;  // VDB volumes' in-scattered light, on the render's threads
  arena.execute([&] { volumeLighting.emplace(scene.volumes, traceScene, shader, options.shading); });
  const RayFragmentTracer tracer(traceScene, shader, scene.volumes, traceSettings, &*volumeLighting);
  if (options.shadeAt == ShadeAt::kVertices)
    shadeDicedVertices(arena, traceScene, shader, cameraModel, outputs.progress, stats);
  ThreadStates states{
      ThreadState(clusterSettings(options.cluster, options.raysPerCell), options.seed, cameraModel.usesLens())};
  BandFinisher finisher(result, writer.get(), region, display);
  stats.traceSeconds = traceBands(arena, PixelTracer(traceScene, tracer, cameraModel, options), states, finisher,
                                  options, outputs.progress);
  finisher.finishOutput();
  sumCounters(states, stats);
  if (stats.deepSamples == 0)
    stats.warnings.push_back("the image has no samples at all: camera '" + camera.name +
                             "' sees nothing of the scene (try --camera auto)");
  return result;
}

}  // namespace deepref::renderer
