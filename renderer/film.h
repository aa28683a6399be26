// The film: what becomes of a pixel's fragments. Two results per pixel from
// the same fragments: the deep samples (deep::clusterPixel, or one sample per
// fragment with clustering off) and the BEAUTY, each ray's own fragments
// composited exactly front to back and averaged over the pixel's rays. The
// beauty is the ground truth the deep output must reproduce when flattened.
// Compositing follows the exact flattener of docs/deep-format.md on the
// non-overlapping fragments of one ray: "over" in depth order; matte
// fragments hold out (they attenuate what is behind but add no colour or
// alpha); volume pieces of overlapping volumes that cover exactly the same
// depth range merge as coincident homogeneous volumes do. Finished pixels are
// gathered into row bands (deep::DeepImage) for streaming to the EXR writer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "deep/cluster.h"
#include "deep/flat_image.h"
#include "deep/fragment.h"
#include "deep/image.h"

namespace deepref::renderer {

/// Premultiplied RGBA of one ray's composite, plus its nearest visible depth.
struct RayComposite {
  double r = 0.0, g = 0.0, b = 0.0, a = 0.0;
  float z = 0.0f;
  bool hasZ = false;  ///< some non-matte fragment with alpha > 0
};

/// Composites `count` fragments of ONE ray, given in depth order (as traced). Pure.
RayComposite compositeRay(const deep::Fragment* fragments, size_t count);

/// One finished pixel.
struct FilmPixel {
  deep::ClusteredPixel deep;     ///< samples sorted by (z, zBack), with object ids (fragmentSample left empty)
  deep::BoundOutcome bound;      ///< deep flattened (R G B A), its error against the beauty, the refinement
  float beauty[5] = {0, 0, 0, 0, 0};  ///< R G B A Z (Z = nearest visible depth, +inf when empty)
  size_t fragmentCount = 0;
};

/// Accumulates one pixel at a time; one per thread, reused (no allocation once warm).
class PixelFilm {
 public:
  explicit PixelFilm(const deep::ClusterSettings& settings) : settings_(settings) {}

  /// Starts a new pixel.
  void begin();
  /// The fragment list the tracer appends to.
  std::vector<deep::Fragment>& fragments() { return fragments_; }
  /// Composites the fragments appended since index `firstOfRay` as one ray.
  void endRay(size_t firstOfRay);
  /// endRay() of `count` rays appended one after another from index `first`: ray i's
  /// fragments end at ends[i] (non-decreasing, the last at most fragments().size()).
  void endRays(size_t first, const size_t* ends, size_t count);
  /// endRays() of `count` rays whose composites were made as their fragments were
  /// (RayFragmentTracer::fragmentsFromHitsBatch): the same sums, in ray order.
  void addComposites(const RayComposite* composites, size_t count);
  /// Averages the beauty over `rayCount` rays and clusters the fragments into `out`,
  /// within the settings' maxError of the beauty (deep::clusterPixelBounded).
  void finish(int rayCount, FilmPixel& out);

 private:
  deep::ClusterSettings settings_;
  std::vector<deep::Fragment> fragments_;
  inline void addRay(size_t first, size_t end);
  inline void add(const RayComposite& c);
  deep::ClusteredPixel clustered_;  ///< the pixel as clustered (with fragmentSample), reused
  double sum_[4] = {0, 0, 0, 0};
  float nearest_ = 0.0f;
  bool hasZ_ = false;
};

/// The deep band of `rows` rows of `width` pixels starting at absolute pixel
/// (x0, y0) from finished pixels (row-major, width*rows of them); one UINT id
/// channel "objectid". Throws deepref::Error on a size mismatch.
deep::DeepImage makeDeepBand(const std::vector<FilmPixel>& pixels, int x0, int width, int y0, int rows,
                             const deep::Box2i& displayWindow);

/// The channel layout of the deep images the renderer writes.
deep::ChannelLayout renderChannelLayout();

}  // namespace deepref::renderer
