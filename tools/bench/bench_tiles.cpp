// bench_tiles: what a tile costs next to its share of the whole image, and what
// stitching costs. Renders SCENE whole, then as 1, 4 and 16 row bands
// (render --tile I/N), each prepared, rendered and written (deep and beauty)
// as `deepref render` does in its own process, then stitches each set (deep
// and beauty). A process's fixed cost (load, dicing, BVH build, files) is that
// of the same job cropped to one pixel. Prints, per tile, wall and CPU seconds
// and tile / (whole / N + fixed); per N, the sum of the tiles over
// whole + N x fixed (the tiles' pixels are the whole render's, so this is the
// sum of "each tile against its own share + fixed"; <= 1.05 is what
// docs/farm.md asks; row bands differ in content, so one tile against whole/N
// is not its share) and the stitch times; no assertions. CPU seconds are the
// fairer figure on a shared machine. With --repeat K every render (whole, fixed,
// each tile) is done K times, interleaved (whole, then every tile set, K
// rounds), and the least time of each is used: the usual way to take a
// machine's passing noise (frequency changes, other processes) out of a
// comparison; each round's whole-render time is printed so drift shows.
//
//   bench_tiles [SCENE.json] [--resolution WxH] [--threads N] [--tiles 1,4,16] [--repeat K] [--dir DIR]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/exr/stitch.h"
#include "renderer/render.h"
#include "renderer/render_job.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace r = deepref::renderer;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Cost {
  double load = 0, build = 0, trace = 0, total = 0;  ///< wall seconds
  double cpu = 0;                                    ///< process CPU seconds (every thread)
};

double cpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

/// One process's worth of `deepref render` (no preview or report): prepare, render, write.
Cost renderOnce(const std::string& scene, r::RenderOverrides o, const std::string& deepPath) {
  const Clock::time_point start = Clock::now();
  const double cpuStart = cpuSeconds();
  o.deepPath = deepPath;
  const r::RenderJob job = r::prepareRenderJob(scene, o);
  Cost c;
  c.load = since(start);
  r::RenderOutputs outputs;
  outputs.deepPath = job.deepPath;
  outputs.attributes["deepref/fingerprint"] = job.fingerprint;
  const r::RenderResult result = r::render(job.scene, job.camera, job.options, outputs);
  deepref::deep::exr::writeFlat(job.beautyPath, result.beauty, deepref::deep::exr::Compression::kZips,
                                outputs.attributes);
  c.build = result.stats.buildSeconds;
  c.trace = result.stats.traceSeconds;
  c.total = since(start);
  c.cpu = cpuSeconds() - cpuStart;
  return c;
}

std::vector<int> parseList(const std::string& text) {
  std::vector<int> list;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) list.push_back(std::stoi(item));
  return list;
}

/// Keeps the lesser of two costs, field by field (each is a least time over rounds).
void keepLeast(Cost& best, const Cost& c, bool first) {
  if (first) {
    best = c;
    return;
  }
  best.load = std::min(best.load, c.load);
  best.build = std::min(best.build, c.build);
  best.trace = std::min(best.trace, c.trace);
  best.total = std::min(best.total, c.total);
  best.cpu = std::min(best.cpu, c.cpu);
}

std::string tilePath(const std::string& dir, int n, int i) {
  return dir + "/t" + std::to_string(n) + "_" + std::to_string(i) + ".exr";
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::string scene = std::string(DEEPREF_SOURCE_DIR) + "/scenes/demo.json";
    std::string dir = (std::filesystem::temp_directory_path() / "bench_tiles").string();
    r::RenderOverrides o;
    o.resolution = r::Resolution{1280, 720};
    std::vector<int> counts = {1, 4, 16};
    int repeat = 1;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      const bool more = i + 1 < argc;
      if (a == "--resolution" && more) o.resolution = r::parseResolution(argv[++i]);
      else if (a == "--threads" && more) o.threads = std::atoi(argv[++i]);
      else if (a == "--tiles" && more) counts = parseList(argv[++i]);
      else if (a == "--repeat" && more) repeat = std::max(1, std::atoi(argv[++i]));
      else if (a == "--dir" && more) dir = argv[++i];
      else if (a[0] != '-') scene = a;
      else throw deepref::Error("bench_tiles: unknown argument " + a);
    }
    std::filesystem::create_directories(dir);
    // A process's fixed cost: the same job for one pixel (load, dicing, BVH build, open and write the files).
    r::RenderOverrides one = o;
    one.crop = r::PixelCrop{0, 0, 1, 1};
    Cost whole, fixed;
    std::vector<std::vector<Cost>> tiles(counts.size());
    for (std::size_t k = 0; k < counts.size(); ++k) tiles[k].resize(counts[k]);
    for (int round = 0; round < repeat; ++round) {
      const bool first = round == 0;
      const Cost w = renderOnce(scene, o, dir + "/whole.exr");
      keepLeast(whole, w, first);
      keepLeast(fixed, renderOnce(scene, one, dir + "/pixel.exr"), first);
      std::fprintf(stderr, "round %d/%d: whole %.3f s wall, %.3f s CPU\n", round + 1, repeat, w.total, w.cpu);
      for (std::size_t k = 0; k < counts.size(); ++k) {
        for (int i = 0; i < counts[k]; ++i) {
          r::RenderOverrides t = o;
          t.tile = r::TileChoice{i, counts[k]};
          keepLeast(tiles[k][i], renderOnce(scene, t, tilePath(dir, counts[k], i)), first);
        }
      }
    }
    if (repeat > 1) std::printf("least of %d interleaved rounds of every render\n", repeat);
    std::printf("whole: %.3f s wall, %.3f s CPU (load %.3f, build %.3f, trace %.3f)\n", whole.total, whole.cpu,
                whole.load, whole.build, whole.trace);
    std::printf("fixed (a 1-pixel crop): %.3f s wall, %.3f s CPU (load %.3f, build %.3f)\n", fixed.total, fixed.cpu,
                fixed.load, fixed.build);
    for (std::size_t k = 0; k < counts.size(); ++k) {
      const int n = counts[k];
      std::vector<std::string> deep, beauty;
      double worst = 0, worstCpu = 0, sum = 0, sumCpu = 0;
      for (int i = 0; i < n; ++i) {
        const Cost& c = tiles[k][i];
        const std::string path = tilePath(dir, n, i);
        deep.push_back(path);
        beauty.push_back(path.substr(0, path.size() - 4) + ".beauty.exr");
        const double allowance = whole.total / n + fixed.total, allowanceCpu = whole.cpu / n + fixed.cpu;
        worst = std::max(worst, c.total / allowance);
        worstCpu = std::max(worstCpu, c.cpu / allowanceCpu);
        sum += c.total;
        sumCpu += c.cpu;
        std::printf("  %2d tiles, tile %2d: %.3f s wall, %.3f s CPU (load %.3f, build %.3f, trace %.3f); "
                    "tile / (share + fixed): wall %.3f, CPU %.3f\n",
                    n, i, c.total, c.cpu, c.load, c.build, c.trace, c.total / allowance, c.cpu / allowanceCpu);
      }
      Clock::time_point s = Clock::now();
      deepref::deep::exr::stitchParts(deep, dir + "/s" + std::to_string(n) + ".exr");
      const double stitchDeep = since(s);
      s = Clock::now();
      deepref::deep::exr::stitchParts(beauty, dir + "/s" + std::to_string(n) + ".beauty.exr");
      const double stitchBeauty = since(s);
      std::printf("%2d tiles: sum %.3f s wall, %.3f s CPU; sum / (whole + %d x fixed): wall %.3f, CPU %.3f; "
                  "worst tile / (whole/%d + fixed): wall %.3f, CPU %.3f; stitch deep %.3f s, beauty %.3f s (%.4f x whole)\n",
                  n, sum, sumCpu, n, sum / (whole.total + n * fixed.total), sumCpu / (whole.cpu + n * fixed.cpu), n, worst,
                  worstCpu, stitchDeep, stitchBeauty, (stitchDeep + stitchBeauty) / whole.total);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_tiles: %s\n", e.what());
    return 1;
  }
}
