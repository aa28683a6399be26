// `deepref mask`: a zoomed picture of one pixel's samples: one 8x8 tile per
// sample (cell colour = the sample's colour where its mask covers the cell),
// then the pixel flattened per subpixel, then the flattened pixel.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "deep/pixel_work.h"
#include "tools/common/png.h"
#include "tools/deepref/cli.h"
#include "tools/deepref/raster.h"

namespace deepref::cli {

namespace {

constexpr int kCell = 10, kTile = 8 * kCell, kPitchX = kTile + 16, kPitchY = kTile + 34, kMargin = 10;

Rgb8 srgb(double r, double g, double b) {
  return {linearToSrgb8(static_cast<float>(r)), linearToSrgb8(static_cast<float>(g)),
          linearToSrgb8(static_cast<float>(b))};
}

// Draws an 8x8 grid whose cell (sx, sy) (sy from the bottom, as the mask bits) has colour(bit).
template <typename CellColor>
void drawGrid(Canvas& c, int x, int y, CellColor colour) {
  for (int bit = 0; bit < 64; ++bit) {
    const int sx = bit % 8, sy = bit / 8;
    c.fill(x + sx * kCell, y + (7 - sy) * kCell, kCell - 1, kCell - 1, colour(bit));
  }
}

std::string flagText(const deep::DeepSample& s) {
  std::string t = s.isPoint() ? "PT" : (s.flags.hardSurface() ? "HARD" : "VOL");
  if (s.flags.matte()) t += " MATTE";
  if (s.flags.additive()) t += " ADD";
  return t;
}

struct MaskArgs {
  std::string input, png;
  int x = 0, y = 0;
};

int run(const MaskArgs& args) {
  const std::string& path = args.input;
  const int x = args.x, y = args.y;
  const deep::DeepImage image = deep::exr::readDeep(path);
  const deep::Box2i& w = image.dataWindow();
  if (!w.contains(x, y))
    throw Error(path + ": pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside the data window (" +
                std::to_string(w.minX) + "," + std::to_string(w.minY) + ")-(" + std::to_string(w.maxX) + "," +
                std::to_string(w.maxY) + ")");
  deep::PixelWork px(image.layout().extraChannels.size(), image.layout().idChannels.size());
  px.pushPixel(image.pixel(x, y));
  for (const deep::DeepSample& s : px.samples)
    if (std::isnan(s.z) || std::isnan(s.zBack)) throw Error(path + ": a sample of this pixel has a NaN depth");
  px.sort();
  const std::vector<deep::DeepSample>& samples = px.samples;

  const int tiles = static_cast<int>(samples.size()) + 2, perRow = std::min(tiles, 6);
  const int rows = (tiles + perRow - 1) / perRow;
  Canvas canvas(2 * kMargin + perRow * kPitchX - 16, 2 * kMargin + rows * kPitchY, {24, 24, 24});
  const Rgb8 label{235, 235, 235}, empty{48, 48, 48};
  auto origin = [&](int tile) { return std::pair{kMargin + (tile % perRow) * kPitchX, kMargin + (tile / perRow) * kPitchY}; };

  std::cout << path << " pixel (" << x << ", " << y << "): " << samples.size() << " samples, front to back\n";
  for (size_t i = 0; i < samples.size(); ++i) {
    const deep::DeepSample& s = samples[i];
    const double inv = s.a > 0.0f ? 1.0 / s.a : 1.0;
    const Rgb8 colour = s.flags.matte() ? Rgb8{110, 110, 140} : srgb(s.r * inv, s.g * inv, s.b * inv);
    const auto [tx, ty] = origin(static_cast<int>(i));
    drawGrid(canvas, tx, ty, [&](int bit) { return s.mask.covers(bit) ? colour : empty; });
    canvas.text(tx, ty + kTile + 4, "#" + std::to_string(i) + " Z=" + shortNumber(s.z) +
                                        (s.isPoint() ? "" : "-" + shortNumber(s.zBack)), 1, label);
    canvas.text(tx, ty + kTile + 12, "A=" + shortNumber(s.a) + " " + flagText(s), 1, label);
    canvas.text(tx, ty + kTile + 20, s.mask.isEmpty() ? "MASK 0 (ALL)" : std::to_string(s.mask.count()) + "/64", 1,
                label);
    std::cout << "  #" << i << "  z " << s.z << (s.isPoint() ? "" : " - " + std::to_string(s.zBack)) << "  rgba ("
              << s.r << ", " << s.g << ", " << s.b << ", " << s.a << ")  mask " << s.mask.count() << "/64  "
              << flagText(s) << "\n";
  }
  std::vector<deep::FlatPixel> sub(64);
  for (int bit = 0; bit < 64; ++bit) {
    std::vector<deep::DeepSample> covering;
    for (deep::DeepSample s : samples)
      if (s.mask.covers(bit)) s.mask = deep::SubpixelMask::full(), covering.push_back(s);
    sub[bit] = deep::flattenPixel(covering.data(), covering.size());
  }
  const deep::FlatPixel whole = deep::flattenPixel(samples.data(), samples.size());
  auto [sx, sy] = origin(tiles - 2);
  drawGrid(canvas, sx, sy, [&](int bit) { return srgb(sub[bit].r, sub[bit].g, sub[bit].b); });
  canvas.text(sx, sy + kTile + 4, "SUBPIXELS", 1, label);
  canvas.text(sx, sy + kTile + 12, "FLATTENED", 1, label);
  auto [fx, fy] = origin(tiles - 1);
  canvas.fill(fx, fy, kTile - 1, kTile - 1, srgb(whole.r, whole.g, whole.b));
  canvas.text(fx, fy + kTile + 4, "PIXEL", 1, label);
  canvas.text(fx, fy + kTile + 12, "A=" + shortNumber(whole.a, 4), 1, label);
  canvas.save(args.png);
  std::cout << "  flattened: rgba (" << whole.r << ", " << whole.g << ", " << whole.b << ", " << whole.a << ")\n"
            << "  picture: " << args.png << "\n";
  return 0;
}

}  // namespace

Runner declareMask(CLI::App& app) {
  auto args = std::make_shared<MaskArgs>();
  describe(app, "IN.exr X Y --png OUT.png",
           "Draws the samples of pixel (X, Y) (absolute raster coordinates, y down) as 8x8 subpixel\n"
           "tiles, front to back: a cell shows the sample's un-premultiplied colour where its mask\n"
           "covers it (a mask of 0 covers every cell; matte samples are blue-grey), dark grey where\n"
           "it does not. Then a tile of the pixel flattened exactly in each subpixel and a tile of\n"
           "the flattened pixel, both over black. Rows of the tiles are drawn top row = sy 7.");
  app.add_option("IN.exr", args->input, "deep input")->required();
  app.add_option("X", args->x, "pixel column")->required()->check(wholeNumber(-1000000000L, 1000000000L));
  app.add_option("Y", args->y, "pixel row")->required()->check(wholeNumber(-1000000000L, 1000000000L));
  app.add_option("--png", args->png, "picture to write")->type_name("OUT.png")->required();
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
