// PNG output for previews, heatmaps and diagrams. Deep and flat EXRs hold
// linear, premultiplied floats; a PNG is what every browser, README and chat
// window shows. This module turns a FlatImage into an 8-bit sRGB PNG (keeping
// alpha or compositing over a background), writes plain 8-bit buffers, and
// offers a perceptual colour ramp for heatmaps. It is the only libpng user.
// Every file is written through AtomicOutputFile: a failure leaves nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "deep/flat_image.h"

namespace deepref::cli {

/// How the alpha channel of a premultiplied image reaches the PNG.
enum class PngAlpha {
  /// RGBA PNG with straight (un-premultiplied) colour, as PNG requires:
  /// rgb = sRGB(clamp(C / A)), alpha = A (linear). Pixels with A = 0 store rgb 0.
  kKeep,
  /// RGB PNG of the premultiplied image "over" a linear background:
  /// rgb = sRGB(clamp(C + (1 - A) * background)).
  kOverBackground,
};

struct PngOptions {
  PngAlpha alpha = PngAlpha::kKeep;
  std::array<float, 3> background{0.0f, 0.0f, 0.0f};  ///< linear RGB, used by kOverBackground
  /// true: the PNG covers the display window (pixels outside the data window
  /// are transparent / background); false: exactly the data window.
  bool displayWindow = true;
  /// Nearest-neighbour magnification, 1..kMaxPngZoom: each pixel becomes a
  /// zoom x zoom block (for looking at 4x4 test cases).
  int zoom = 1;
};

inline constexpr int kMaxPngZoom = 256;

/// The sRGB transfer function (IEC 61966-2-1) of a linear value; input clamped
/// to [0,1], NaN treated as 0.
float linearToSrgb(float linear);

/// The 8-bit code of linear value v: round(255 * linearToSrgb(v)). 0.5 -> 188.
uint8_t linearToSrgb8(float linear);

/// Writes `image` as an 8-bit sRGB PNG. Colour comes from channels R, G, B
/// (a missing one reads as 0) and alpha from A (missing: opaque, and the PNG is
/// RGB). Throws deepref::Error naming `path` when the image has no R, G or B
/// channel, is empty or too large, or the file cannot be written.
void writePngSrgb(const std::string& path, const deep::FlatImage& image, const PngOptions& options = {});

/// Writes an 8-bit PNG from a row-major buffer, top row first: RGBA when
/// pixels.size() == width*height*4, RGB when it is width*height*3 (anything else
/// is an Error). No colour conversion: the bytes are stored as given.
void writePngRgba8(const std::string& path, int width, int height, const std::vector<uint8_t>& pixels);

/// A perceptual colour ramp for heatmaps: t in [0,1] (clamped, NaN -> 0) to 8-bit
/// RGB, black at 0 through blue, green and pink to white at 1, with brightness
/// rising monotonically (Green's "cubehelix", 2011: start 0.5, rotations -1.5, hue 1).
std::array<uint8_t, 3> heatColor(float t);

}  // namespace deepref::cli
