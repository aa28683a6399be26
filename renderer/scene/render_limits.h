// The one table of every render setting's limits and default. The settings
// file parser (renderer/scene/settings.cpp), the defaults of RenderOptions and
// RenderSettings, the render job (renderer/render_job.h), the render loop's own
// checks and `deepref render`'s validators and help all read it, so that a
// value accepted on one path is accepted on every path (docs/render-settings.md
// lists the same numbers). Header only, no dependencies but deep/cluster.h.
#pragma once

#include <cstdint>

#include "deep/cluster.h"

namespace deepref::renderer {

/// A whole-number setting: accepted values min..max (inclusive) and its default.
struct IntLimit {
  long long min, max, def;
  constexpr bool contains(long long v) const { return v >= min && v <= max; }
};

/// A real-valued setting: accepted values [min, max] (finite) and its default.
struct RealLimit {
  double min, max, def;
  constexpr bool contains(double v) const { return v >= min && v <= max; }  // false for NaN
};

namespace limits {

/// Image width and height in pixels, each side. 16384 keeps the flat beauty
/// (5 floats a pixel) of the largest image at 5 GiB and every pixel index in 32 bits.
inline constexpr long long kMaxImageSide = 16384;
inline constexpr IntLimit kWidth{1, kMaxImageSide, 320};
inline constexpr IntLimit kHeight{1, kMaxImageSide, 240};
/// Rays per subpixel cell (64 x this per pixel): the sampler's limit (renderer/sampler.h);
/// a fragment's ray index is 8 bits (deep::Fragment::ray).
inline constexpr IntLimit kRaysPerCell{1, deep::kMaxRaysPerCell, 1};
inline constexpr IntLimit kSeed{0, 4294967295LL, 0};
/// Surface hits collected per ray (renderer/ray_fragments.h caps fragments at 4096).
inline constexpr IntLimit kMaxLayers{1, 4096, 64};
/// Deep samples per pixel after clustering, 0 = no cap.
inline constexpr IntLimit kMaxSamples{0, 1 << 20, 0};
/// Deformation motion blur: segments (time steps - 1) of a deforming mesh over the shutter.
/// Embree takes at most 129 time steps.
inline constexpr IntLimit kMotionSegments{1, 128, 4};
/// Render threads, 0 = every core.
inline constexpr IntLimit kThreads{0, 1024, 0};
/// Clustering tolerances (docs/clustering.md).
inline constexpr RealLimit kDepthTolerance{0.0, 1e9, 0.05};
inline constexpr RealLimit kNormalAngleDegrees{0.0, 180.0, 30.0};
inline constexpr RealLimit kColorTolerance{0.0, 1e9, 0.05};
/// Bound on |flatten(deep) - beauty| per pixel and channel; 0 = unclustered output.
inline constexpr RealLimit kMaxError{0.0, 1.0, 1e-3};
/// Width of the depth bands of hard-surface samples, relative; 0 = none.
inline constexpr RealLimit kDepthBand{0.0, 1e9, 0.0};
/// Shutter open and close times, animation seconds.
inline constexpr RealLimit kShutterTime{-1e9, 1e9, 0.0};
/// Frames per second of an animation rendered with --frames: frame F is at F / fps seconds.
inline constexpr RealLimit kFps{1e-3, 1e6, 24.0};
/// Frame numbers of --frames A-B[:STEP] (and STEP from 1 to this).
inline constexpr IntLimit kFrame{-1000000, 1000000, 0};

/// The world-size limit, in scene units: no coordinate may exceed it in absolute
/// value. It bounds camera positions and targets (settings and glTF), node
/// translations, matrix elements and scales (static and animated), vertex
/// positions and morph target offsets (checked per mesh after decoding) and
/// every vector of a settings file. Finite is not enough: scrambled buffer data
/// decodes to finite but huge numbers. 1e9 keeps the products of a transform and
/// a vertex far below 1.8e18, the largest coordinate Embree accepts in a ray;
/// the accelerator refuses any ray beyond that anyway (renderer/accel).
inline constexpr double kWorldSize = 1e9;
/// Thin lens radius, scene units (0 = pinhole).
inline constexpr RealLimit kApertureRadius{0.0, 1e6, 0.0};
/// Focus distance in scene units when given (0 in a settings file = automatic).
inline constexpr RealLimit kFocusDistance{1e-6, kWorldSize, 0.0};
/// A VDB volume's march step along a ray (scene units); the default (0 here) is
/// half the grid's smallest voxel edge in world units (docs/volumes.md).
inline constexpr RealLimit kVolumeStep{1e-6, kWorldSize, 0.0};
/// A VDB volume's density scale (extinction per scene unit = grid value * scale).
inline constexpr RealLimit kVolumeScale{0.0, 1e30, 1.0};

}  // namespace limits

/// The clustering choices of a render (docs/clustering.md). The rays per cell
/// that deep::ClusterSettings also needs is not here: it is the render's own
/// (RenderOptions::raysPerCell) and joins these in clusterSettings() only.
struct ClusterOptions {
  bool enabled = true;  ///< false: one deep sample per fragment
  float depthTolerance = static_cast<float>(limits::kDepthTolerance.def);
  float normalAngleDegrees = static_cast<float>(limits::kNormalAngleDegrees.def);
  float colorTolerance = static_cast<float>(limits::kColorTolerance.def);
  int maxSamples = static_cast<int>(limits::kMaxSamples.def);
  float maxError = static_cast<float>(limits::kMaxError.def);
  float depthBand = static_cast<float>(limits::kDepthBand.def);
};

static_assert(deep::ClusterSettings{}.depthTolerance == ClusterOptions{}.depthTolerance &&
                  deep::ClusterSettings{}.normalAngleDegrees == ClusterOptions{}.normalAngleDegrees &&
                  deep::ClusterSettings{}.colorTolerance == ClusterOptions{}.colorTolerance &&
                  deep::ClusterSettings{}.maxSamples == ClusterOptions{}.maxSamples &&
                  deep::ClusterSettings{}.maxError == ClusterOptions{}.maxError &&
                  deep::ClusterSettings{}.depthBand == ClusterOptions{}.depthBand,
              "deep/cluster.h and the limits table agree on the clustering defaults");

/// The settings deep::clusterPixel takes for a render of `raysPerCell` rays per cell.
inline deep::ClusterSettings clusterSettings(const ClusterOptions& o, int raysPerCell) {
  deep::ClusterSettings s;
  s.enabled = o.enabled;
  s.raysPerCell = raysPerCell;
  s.depthTolerance = o.depthTolerance;
  s.normalAngleDegrees = o.normalAngleDegrees;
  s.colorTolerance = o.colorTolerance;
  s.maxSamples = o.maxSamples;
  s.maxError = o.maxError;
  s.depthBand = o.depthBand;
  return s;
}

}  // namespace deepref::renderer
