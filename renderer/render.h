// The render loop: builds the tracer's scene (Embree BVHs), then traces the
// image in 16x16 tiles on a TBB task arena of the requested thread count.
// Each pixel's 64 x raysPerCell rays are traced, their fragments clustered into
// deep samples and composited into the beauty; finished rows are assembled
// band by band and streamed to the deep EXR writer in order (band b-1 is
// written on one extra thread while band b is traced), so memory grows with
// two bands, not with the image (the flat beauty is kept whole: 5 floats a
// pixel). Every random number is a hash of the pixel and sample index, so the
// output is bit-identical for any thread count and tile order. As it goes the
// loop flattens each pixel's deep samples (deep::flattenPixel) and compares
// them with the beauty: the integrity error of the report.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "deep/flat_image.h"
#include "deep/image.h"
#include "renderer/scene/render_limits.h"
#include "renderer/scene/scene.h"
#include "renderer/shade.h"
#include "renderer/vertex_shading.h"

namespace deepref::renderer {

/// Defaults and limits come from renderer/scene/render_limits.h.
struct RenderOptions {
  int width = static_cast<int>(limits::kWidth.def), height = static_cast<int>(limits::kHeight.def);
  int raysPerCell = static_cast<int>(limits::kRaysPerCell.def);  ///< rays per subpixel cell (64 x this per pixel)
  uint32_t seed = static_cast<uint32_t>(limits::kSeed.def);
  glm::vec2 shutter{0.0f, 0.0f};     ///< [open, close] in animation seconds; equal = no motion blur
  ShadingMode shading = ShadingMode::kLambert;
  ShadeAt shadeAt = ShadeAt::kHits;  ///< vertices: diced meshes shaded at their vertices (vertex_shading.h)
  int threads = static_cast<int>(limits::kThreads.def);  ///< 0 = every core
  int maxLayers = static_cast<int>(limits::kMaxLayers.def);  ///< surface hits per ray
  int tileSize = 16;
  int motionSteps = 9;               ///< transform time steps of an animated instance over the shutter
  /// Deformation motion blur: a skinned or morphed mesh that moves over the shutter is
  /// posed at this many + 1 evenly spaced times (render_limits.h kMotionSegments).
  int motionSegments = static_cast<int>(limits::kMotionSegments.def);
  bool cullBackFaces = true;         ///< back faces of single-sided (doubleSided false) materials are not seen
  ClusterOptions cluster;            ///< with raysPerCell above: the deep::ClusterSettings of the render
  /// The part of the image to trace (inclusive pixel box inside width x height);
  /// empty = the whole image. Every pixel is a pure function of its position, so
  /// a part's pixels are the whole render's there, bit for bit (docs/farm.md).
  deep::Box2i region;
};

/// What the render loop measured.
struct RenderStats {
  double buildSeconds = 0.0;         ///< Embree BVH construction
  double traceSeconds = 0.0;         ///< wall time of the tracing, shading and clustering sections
  double writeSeconds = 0.0;         ///< time spent writing deep bands (overlaps tracing, but the last band)
  uint64_t primaryRays = 0, shadowRays = 0;
  uint64_t fragments = 0, deepSamples = 0;
  uint64_t triangles = 0;            ///< faces given to Embree
  uint64_t micropolygons = 0;        ///< faces diced from subdivision meshes (renderer/tessellate), part of triangles
  double diceSeconds = 0.0;          ///< dicing them (part of buildSeconds)
  double vertexShadeSeconds = 0.0;   ///< --shade-at vertices: shading the diced vertices (before tracing)
  std::vector<std::string> warnings; ///< from dicing: a micropolygon cap hit, naming the mesh
  int threads = 1;
  /// histogram[k] = pixels with k deep samples; the last bin counts every pixel with more.
  std::vector<uint64_t> samplesPerPixel;
  int maxSamplesInPixel = 0;
  // Integrity: flatten(deep) against the beauty, over R G B A of every pixel.
  double integrityMeanAbs = 0.0;
  double integrityMaxAbs = 0.0;
  int integrityMaxX = -1, integrityMaxY = -1;
  std::string integrityMaxChannel;
  // The error bound (deep::clusterPixelBounded): pixels clustered again to hold it,
  // how many at each level (1, 2: tighter tolerances; 3: cells split out; 4: unclustered),
  // and the samples they gained over their first clustering.
  uint64_t refinedPixels = 0, extraSamples = 0;
  std::array<uint64_t, 5> refinedAtLevel{};
};

/// Progress lines ("render: 45% (12/27 tiles) 3.2 s elapsed, ETA 4.0 s"), a few per second at most.
using ProgressCallback = std::function<void(const std::string& line)>;

struct RenderOutputs {
  std::string deepPath;              ///< deep scanline EXR, streamed; empty = no deep file
  std::map<std::string, std::string> attributes;  ///< extra header attributes for the deep file
  ProgressCallback progress;         ///< may be empty
};

struct RenderResult {
  deep::FlatImage beauty;            ///< R G B A Z over the region, display window the whole image (Z = nearest visible depth, +inf when empty)
  RenderStats stats;
};

/// The pixels `options` trace: options.region, or the whole width x height when it is empty.
deep::Box2i renderRegion(const RenderOptions& options);

/// Renders `scene` through `camera`: opens the deep output, dices subdivision
/// meshes, builds the BVHs, shades diced vertices (ShadeAt::kVertices), traces
/// the image band by band, measures integrity and finishes the file. Throws
/// deepref::Error for options outside render_limits.h, bad geometry (naming the
/// mesh), or an unwritable deep path (before tracing). No file is left behind
/// on failure.
RenderResult render(const Scene& scene, const Camera& camera, const RenderOptions& options,
                    const RenderOutputs& outputs);

/// Number of bins of RenderStats::samplesPerPixel (0 .. kHistogramBins-2, then "more").
constexpr int kHistogramBins = 65;

}  // namespace deepref::renderer
