#include "tools/common/png.h"

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "common/atomic_file.h"
#include "common/error.h"

namespace deepref::cli {

namespace {

constexpr int kMaxPngSide = 1 << 16;  // far beyond any preview; guards against absurd windows
constexpr double kPi = 3.14159265358979323846;

// libpng reports errors through a callback that must not return: copy the
// message and longjmp back into writeRows(), which holds only plain C data.
struct PngErrorState {
  std::jmp_buf jump;
  char message[256] = {0};
};

void pngError(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngErrorState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof state->message, "%s", message ? message : "libpng error");
  std::longjmp(state->jump, 1);
}

void pngWarning(png_structp, png_const_charp) {}

// Writes the rows to an open FILE*. Returns an empty string on success, else
// the libpng message. No C++ object with a destructor lives in this frame.
std::string writeRows(std::FILE* file, int width, int height, int channels, const uint8_t* pixels) {
  PngErrorState state;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, pngError, pngWarning);
  if (!png) return "cannot create libpng writer";
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return "cannot create libpng info";
  }
  if (setjmp(state.jump)) {
    png_destroy_write_struct(&png, &info);
    return state.message;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               channels == 4 ? PNG_COLOR_TYPE_RGBA : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_write_info(png, info);
  const size_t stride = static_cast<size_t>(width) * static_cast<size_t>(channels);
  for (int y = 0; y < height; ++y) png_write_row(png, const_cast<png_bytep>(pixels + stride * y));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return "";
}

void checkSize(const std::string& path, int width, int height) {
  if (width <= 0 || height <= 0)
    throw Error(path + ": cannot write an empty " + std::to_string(width) + "x" + std::to_string(height) + " PNG");
  if (width > kMaxPngSide || height > kMaxPngSide)
    throw Error(path + ": image " + std::to_string(width) + "x" + std::to_string(height) +
                " is too large for a PNG preview (limit " + std::to_string(kMaxPngSide) + " per side)");
}

float clamp01(float v) { return v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f; }  // NaN -> 0

uint8_t toByte(float unit) { return static_cast<uint8_t>(std::lround(clamp01(unit) * 255.0f)); }

}  // namespace

float linearToSrgb(float linear) {
  const double v = clamp01(linear);
  const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
  return static_cast<float>(s);
}

uint8_t linearToSrgb8(float linear) { return toByte(linearToSrgb(linear)); }

void writePngRgba8(const std::string& path, int width, int height, const std::vector<uint8_t>& pixels) {
  checkSize(path, width, height);
  const size_t count = static_cast<size_t>(width) * static_cast<size_t>(height);
  int channels = 0;
  if (pixels.size() == count * 4) channels = 4;
  else if (pixels.size() == count * 3) channels = 3;
  else
    throw Error(path + ": PNG buffer holds " + std::to_string(pixels.size()) + " bytes, expected " +
                std::to_string(count * 3) + " (RGB) or " + std::to_string(count * 4) + " (RGBA) for " +
                std::to_string(width) + "x" + std::to_string(height));
  AtomicOutputFile out(path);
  std::FILE* file = std::fopen(out.tempPath().c_str(), "wb");
  if (!file) throw Error(path + ": cannot create '" + out.tempPath() + "': " + std::strerror(errno));
  const std::string problem = writeRows(file, width, height, channels, pixels.data());
  const bool flushed = std::fflush(file) == 0;
  const bool closed = std::fclose(file) == 0;
  if (!problem.empty()) throw Error(path + ": PNG write failed: " + problem);
  if (!flushed || !closed) throw Error(path + ": PNG write failed: " + std::strerror(errno));
  out.commit();
}

void writePngSrgb(const std::string& path, const deep::FlatImage& image, const PngOptions& options) {
  const int ri = image.channelIndex("R"), gi = image.channelIndex("G"), bi = image.channelIndex("B");
  const int ai = image.channelIndex("A");
  if (ri < 0 && gi < 0 && bi < 0) throw Error(path + ": image has no R, G or B channel to write as PNG");
  const deep::Box2i& win = options.displayWindow && !image.displayWindow.isEmpty() ? image.displayWindow
                                                                                  : image.dataWindow;
  checkSize(path, win.width(), win.height());
  if (options.zoom < 1 || options.zoom > kMaxPngZoom)
    throw Error(path + ": PNG zoom " + std::to_string(options.zoom) + " is outside 1.." + std::to_string(kMaxPngZoom));
  checkSize(path, static_cast<int>(std::min<long>(long{win.width()} * options.zoom, kMaxPngSide + 1L)),
            static_cast<int>(std::min<long>(long{win.height()} * options.zoom, kMaxPngSide + 1L)));
  if (image.data.size() != static_cast<size_t>(image.width()) * image.height() * image.channelCount())
    throw Error(path + ": flat image holds " + std::to_string(image.data.size()) + " values, not width*height*channels");
  const bool keepAlpha = options.alpha == PngAlpha::kKeep && ai >= 0;
  const int channels = keepAlpha ? 4 : 3;
  std::vector<uint8_t> pixels(static_cast<size_t>(win.width()) * win.height() * channels, 0);
  auto value = [&](int x, int y, int c) { return c < 0 ? 0.0f : image.at(x, y, static_cast<size_t>(c)); };
  for (int y = win.minY; y <= win.maxY; ++y) {
    for (int x = win.minX; x <= win.maxX; ++x) {
      uint8_t* p = &pixels[(static_cast<size_t>(y - win.minY) * win.width() + (x - win.minX)) * channels];
      const bool inside = image.dataWindow.contains(x, y);
      float rgb[3] = {0.0f, 0.0f, 0.0f};
      float alpha = 0.0f;
      if (inside) {
        rgb[0] = value(x, y, ri);
        rgb[1] = value(x, y, gi);
        rgb[2] = value(x, y, bi);
        alpha = ai >= 0 ? clamp01(value(x, y, ai)) : 1.0f;
      }
      if (keepAlpha) {
        for (int c = 0; c < 3; ++c) p[c] = alpha > 0.0f ? linearToSrgb8(rgb[c] / alpha) : 0;
        p[3] = toByte(alpha);
      } else {
        for (int c = 0; c < 3; ++c) p[c] = linearToSrgb8(rgb[c] + (1.0f - alpha) * options.background[c]);
      }
    }
  }
  if (options.zoom == 1) {
    writePngRgba8(path, win.width(), win.height(), pixels);
    return;
  }
  const int zoom = options.zoom;
  const int width = win.width() * zoom, height = win.height() * zoom;
  std::vector<uint8_t> zoomed(static_cast<size_t>(width) * height * channels);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      std::memcpy(&zoomed[(static_cast<size_t>(y) * width + x) * channels],
                  &pixels[(static_cast<size_t>(y / zoom) * win.width() + x / zoom) * channels], channels);
  writePngRgba8(path, width, height, zoomed);
}

std::array<uint8_t, 3> heatColor(float t) {
  const double lambda = clamp01(t);
  const double start = 0.5, rotations = -1.5, hue = 1.0;
  const double amplitude = hue * lambda * (1.0 - lambda) / 2.0;
  const double phi = 2.0 * kPi * (start / 3.0 + rotations * lambda);
  const double c = std::cos(phi), s = std::sin(phi);
  const double r = lambda + amplitude * (-0.14861 * c + 1.78277 * s);
  const double g = lambda + amplitude * (-0.29227 * c - 0.90649 * s);
  const double b = lambda + amplitude * (1.97294 * c);
  return {toByte(static_cast<float>(r)), toByte(static_cast<float>(g)), toByte(static_cast<float>(b))};
}

}  // namespace deepref::cli
