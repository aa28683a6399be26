// Depth-correct deep camera defocus (the paper's DeepCamDefocus): every sample
// is blurred by the circle of confusion of its own depth, not by one blur for
// the whole image, so out-of-focus foreground does not smear the background
// and occlusion stays right per subpixel. Each sample is splatted into the
// subpixels of the neighbouring pixels that its disc covers (binary masks,
// colour and alpha scaled by the share each subpixel receives), and the result
// is a deep image to composite or flatten with the exact flattener.
// What it approximates is in docs/toolset.md.
#pragma once

#include <cstddef>
#include <functional>

#include "deep/image.h"

namespace deepref::deep {

/// A thin-lens camera. Depths of the image are in scene units.
struct LensSettings {
  double fStop = 2.8;            ///< N: aperture diameter = focalLengthMm / N
  double focusDistance = 1.0;    ///< S, scene units: depth that is sharp
  double focalLengthMm = 50.0;   ///< f
  double sensorWidthMm = 36.0;   ///< spans the display window's width
  double unitMm = 1000.0;        ///< millimetres per scene unit (1000: metres)
  double maxCocPixels = 32.0;    ///< CoC diameters are clamped to this (cost grows with its square)
  /// Relative depth tolerance: in each output pixel, splats of one kind (point,
  /// hard, volume; matte or not) whose Z and ZBack lie within this fraction of
  /// the nearest one's Z are moved to its depth, so that the splats of one
  /// surface coincide and sum instead of thinning each other out with "over".
  /// 0 keeps every splat at its own depth.
  double surfaceTolerance = 0.01;
  /// At most this many samples per source sample and target pixel: subpixels whose
  /// shares fall in one of `shareLevels` equal bands of (0, largest] get one sample
  /// with their mean share (energy stays exact, the falloff inside a pixel is
  /// coarser, and coincident splats of one surface no longer sum to exactly 1 per
  /// subpixel). 0, the default, keeps one sample per distinct share: exact, but the
  /// output can hold hundreds of samples per input sample.
  int shareLevels = 0;
};

/// The circle-of-confusion diameter, in pixels of a display window `displayWidth`
/// pixels wide, of a point at depth z (scene units): f^2 |z - S| / (N z (S - f)),
/// converted from mm on the sensor; clamped to maxCocPixels. Throws deepref::Error
/// for z <= 0 or settings with S <= f, N <= 0 or non-positive sizes.
double cocDiameterPixels(const LensSettings& lens, double z, int displayWidth);

struct DefocusStats {
  size_t inputSamples = 0;
  size_t outputSamples = 0;
  double largestCocPixels = 0.0;  ///< after clamping
};

/// Defocuses `image`. For a sample whose CoC has radius R subpixels (R = 4 x
/// diameter in pixels), every subpixel t within distance R of one of its covered
/// subpixels s (centre to centre) receives the share count(s near t) / n(R), n(R)
/// being the number of lattice points in a disc of radius R, so energy is
/// conserved exactly. Per target pixel the subpixels of equal share become one
/// sample with that mask and colour/alpha times the share (or bands of shares,
/// see shareLevels), marked ADDITIVE (with
/// the nearest coverage count) so coincident splats sum; splats of one surface
/// are made coincident with `surfaceTolerance`. R < 0.5 leaves a sample exactly
/// as it is. The data window grows by the largest reach. `progress`
/// (optional) is called with the fraction of rows done. Deterministic.
DeepImage defocusImage(const DeepImage& image, const LensSettings& lens, DefocusStats* stats = nullptr,
                       const std::function<void(double)>& progress = {});

}  // namespace deepref::deep
