// `deepref stats`: sample statistics of a deep file and a samples-per-pixel
// heatmap with a labelled colour bar.
#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/common/png.h"
#include "tools/deepref/command_line.h"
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

}  // namespace

int runStats(const std::vector<std::string>& args) {
  CommandLine cl("stats", "IN.exr [--heatmap OUT.png] [--max N]",
                 "Prints how the samples of a deep file spread over its pixels (count, minimum, maximum,\n"
                 "mean, a histogram) and, with --heatmap, writes a samples-per-pixel picture: black = 0,\n"
                 "through blue, green and pink to white = the maximum (or --max), with a labelled colour\n"
                 "bar below. Small images are enlarged by whole pixels.");
  cl.positional("IN.exr", "deep input")
      .option("--heatmap", "OUT.png", "write the samples-per-pixel heatmap")
      .option("--max", "N", "sample count shown as white (default: the image's maximum)");
  if (!cl.parse(args)) return 0;
  const std::string path = cl.positionals()[0];
  const deep::DeepImage image = deep::exr::readDeep(path);
  const ImageStats s = computeStats(image);
  std::cout << path << ": " << s.pixels << " pixels, " << s.totalSamples << " samples; per pixel min "
            << s.minPerPixel << ", max " << s.maxPerPixel << ", mean " << shortNumber(s.meanPerPixel, 4) << "\n"
            << "  samples per pixel:";
  for (size_t b = 0; b < ImageStats::kBuckets; ++b)
    if (s.histogram[b]) std::cout << "  " << ImageStats::kBucketLabels[b] << ": " << s.histogram[b];
  std::cout << "\n";
  if (cl.has("--heatmap")) {
    const uint32_t scaleMax =
        static_cast<uint32_t>(cl.getInt("--max", std::max<long>(1, s.maxPerPixel), 1, 1000000000L));
    writeHeatmap(cl.get("--heatmap"), image, scaleMax);
    std::cout << "  heatmap: " << cl.get("--heatmap") << " (black = 0 ... white = " << scaleMax
              << " samples per pixel)\n";
  }
  return 0;
}

}  // namespace deepref::cli
