// `deepref stats`: sample statistics of a deep file and a samples-per-pixel
// heatmap with a labelled colour bar.
#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/common/png.h"
#include "tools/deepref/cli.h"
#include "tools/deepref/image_stats.h"
#include "tools/deepref/raster.h"

namespace deepref::cli {

namespace {

Rgb8 heat(double t) {
  const std::array<uint8_t, 3> c = heatColor(static_cast<float>(t));
  return {c[0], c[1], c[2]};
}

// The heatmap: each pixel of the data window a zoom x zoom block coloured by
// count / scaleMax on the cubehelix ramp, above a colour bar with ticks at 0,
// scaleMax/2 and scaleMax labelled in the built-in font.
void writeHeatmap(const std::string& path, const deep::DeepImage& image, uint32_t scaleMax) {
  const int w = image.width(), h = image.height();
  if (w == 0 || h == 0) throw Error(path + ": the image has an empty data window, nothing to draw");
  const int zoom = std::clamp(256 / std::max(w, h), 1, 64);
  const int margin = 8, barHeight = 14, font = 2;
  const int width = std::max(w * zoom, 240) + 2 * margin;
  const int height = h * zoom + 2 * margin + barHeight + 6 + 5 * font + 6 + 5 * font + margin;
  Canvas canvas(width, height, {24, 24, 24});
  const deep::Box2i& dw = image.dataWindow();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      canvas.fill(margin + x * zoom, margin + y * zoom, zoom, zoom,
                  heat(static_cast<double>(image.sampleCount(dw.minX + x, dw.minY + y)) / scaleMax));
  const int barY = margin + h * zoom + margin, barWidth = width - 2 * margin;
  for (int x = 0; x < barWidth; ++x)
    canvas.fill(margin + x, barY, 1, barHeight, heat(static_cast<double>(x) / (barWidth - 1)));
  const Rgb8 white{235, 235, 235};
  const int tickY = barY + barHeight + 6;
  const std::string mid = shortNumber(scaleMax / 2.0), top = std::to_string(scaleMax);
  canvas.text(margin, tickY, "0", font, white);
  canvas.text(margin + barWidth / 2 - Canvas::textWidth(mid, font) / 2, tickY, mid, font, white);
  canvas.text(margin + barWidth - Canvas::textWidth(top, font) + font, tickY, top, font, white);
  canvas.text(margin, tickY + 5 * font + 6, "SAMPLES PER PIXEL", font, white);
  canvas.save(path);
}

struct StatsArgs {
  std::string input, heatmap;
  long max = 0;
  CLI::Option* maxGiven = nullptr;
};

int run(const StatsArgs& args) {
  const std::string& path = args.input;
  const deep::DeepImage image = deep::exr::readDeep(path);
  const ImageStats s = computeStats(image);
  std::cout << path << ": " << s.pixels << " pixels, " << s.totalSamples << " samples; per pixel min "
            << s.minPerPixel << ", max " << s.maxPerPixel << ", mean " << shortNumber(s.meanPerPixel, 4) << "\n"
            << "  samples per pixel:";
  for (size_t b = 0; b < ImageStats::kBuckets; ++b)
    if (s.histogram[b]) std::cout << "  " << ImageStats::kBucketLabels[b] << ": " << s.histogram[b];
  std::cout << "\n";
  if (!args.heatmap.empty()) {
    const uint32_t scaleMax = args.maxGiven->count() > 0 ? static_cast<uint32_t>(args.max)
                                                         : static_cast<uint32_t>(std::max<long>(1, s.maxPerPixel));
    writeHeatmap(args.heatmap, image, scaleMax);
    std::cout << "  heatmap: " << args.heatmap << " (black = 0 ... white = " << scaleMax
              << " samples per pixel)\n";
  }
  return 0;
}

}  // namespace

Runner declareStats(CLI::App& app) {
  auto args = std::make_shared<StatsArgs>();
  describe(app, "IN.exr [--heatmap OUT.png] [--max N]",
           "Prints how the samples of a deep file spread over its pixels (count, minimum, maximum,\n"
           "mean, a histogram) and, with --heatmap, writes a samples-per-pixel picture: black = 0,\n"
           "through blue, green and pink to white = the maximum (or --max), with a labelled colour\n"
           "bar below. Small images are enlarged by whole pixels.");
  app.add_option("IN.exr", args->input, "deep input")->required();
  app.add_option("--heatmap", args->heatmap, "write the samples-per-pixel heatmap")->type_name("OUT.png");
  args->maxGiven = app.add_option("--max", args->max, "sample count shown as white (default: the image's maximum)")
                       ->type_name("N")
                       ->check(wholeNumber(1, 1000000000L));
  return [args] { return run(*args); };
}

}  // namespace deepref::cli
