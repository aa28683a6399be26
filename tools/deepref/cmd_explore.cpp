// `deepref explore`: a static web page for looking inside deep files, for
// learning and for debugging a composite. It writes DIR/index.html with the
// project's CSS and JavaScript (embedded in this executable) and DIR/data.js,
// which assigns the page's data to a global so that the page opens from the
// file system (browsers refuse fetch() on file://). Every number on the page
// is computed here by the deep library and formatted as `deepref inspect`
// prints it (tools/explore/explore_data.h).
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "tools/deepref/cli.h"
#include "tools/explore/explore_data.h"
#include "tools/explore/web_assets.h"

namespace deepref::cli {

namespace {

struct ExploreArgs {
  std::vector<std::string> paths;
  std::string crop;
  std::string outDir;
};

std::string boxText(const deep::Box2i& b) {
  return "(" + std::to_string(b.minX) + "," + std::to_string(b.minY) + ")-(" + std::to_string(b.maxX) + "," +
         std::to_string(b.maxY) + ")";
}

/// "X0,Y0,X1,Y1", inclusive absolute pixel coordinates.
deep::Box2i parseCrop(const std::string& text) {
  const std::string usage =
      "--crop wants X0,Y0,X1,Y1 (four whole numbers, inclusive pixel coordinates), not '" + text + "'";
  std::vector<int> v;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    const std::string part = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    char* end = nullptr;
    errno = 0;
    const long n = std::strtol(part.c_str(), &end, 10);
    if (part.empty() || *end != '\0' || errno == ERANGE || n < -100000000L || n > 100000000L) throw UsageError(usage);
    v.push_back(static_cast<int>(n));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (v.size() != 4) throw UsageError(usage);
  const deep::Box2i box{v[0], v[1], v[2], v[3]};
  if (box.isEmpty()) throw UsageError("--crop " + text + ": X0 must be <= X1 and Y0 <= Y1");
  return box;
}

void writeFile(const std::string& path, const void* data, size_t size) {
  AtomicOutputFile file(path);
  {
    std::ofstream out(file.tempPath(), std::ios::binary);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) throw Error(path + ": cannot write");
  }
  file.commit();
}

int runExplore(const ExploreArgs& args) {
  std::vector<explore::Input> inputs;
  deep::Box2i region;
  for (const std::string& path : args.paths) {
    explore::Input in;
    in.path = path;
    in.image = deep::exr::readDeep(path, {}, &in.info);
    region = region.united(in.image.dataWindow());
    inputs.push_back(std::move(in));
  }
  if (!args.crop.empty()) region = parseCrop(args.crop);
  if (region.isEmpty()) throw Error("the inputs' data windows are empty: nothing to show");
  const size_t pixels = static_cast<size_t>(region.width()) * static_cast<size_t>(region.height());
  if (pixels > explore::kMaxPixels)
    throw Error("the region " + boxText(region) + " has " + std::to_string(pixels) + " pixels, more than the " +
                std::to_string(explore::kMaxPixels) + " a page can show; pick a part with --crop X0,Y0,X1,Y1");
  size_t samples = 0;
  for (const explore::Input& in : inputs) samples += explore::samplesInRegion(in.image, region);
  if (samples > explore::kMaxSamples)
    throw Error("the region " + boxText(region) + " holds " + std::to_string(samples) + " samples, more than the " +
                std::to_string(explore::kMaxSamples) + " a page can show; pick a part with --crop X0,Y0,X1,Y1");

  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(args.outDir, ec);
  if (ec || !fs::is_directory(args.outDir)) throw Error(args.outDir + ": cannot create the output folder");
  const std::string data = "window.DEEPREF_EXPLORE = " + explore::buildDataJson(inputs, region) + ";\n";
  const fs::path dir(args.outDir);
  for (const explore::WebAsset& asset : explore::webAssets())
    writeFile((dir / asset.name).string(), asset.data, asset.size);
  writeFile((dir / "data.js").string(), data.data(), data.size());
  std::cout << "explore: " << (dir / "index.html").string() << " (" << inputs.size()
            << (inputs.size() == 1 ? " file, " : " files, ") << region.width() << "x" << region.height()
            << " pixels " << boxText(region) << ", " << samples << " samples)\n";
  return 0;
}

}  // namespace

Runner declareExplore(CLI::App& app) {
  auto args = std::make_shared<ExploreArgs>();
  describe(app, "IN.exr [MORE.exr ...] [--crop X0,Y0,X1,Y1] -o DIR/",
           "Writes a self-contained web page, DIR/index.html (open it from the file system in any\n"
           "browser; no network, no build step), for looking inside deep files: the flattened image\n"
           "(exact, or legacy), each subpixel flattened alone, samples per pixel, and the difference\n"
           "between two files. Click or hover a pixel for its samples front to back, their masks, a\n"
           "depth diagram and each sample's share of the flattened value; click a subpixel for the\n"
           "samples covering it. Arrow keys move between pixels; the URL keeps the selection.\n"
           "Every value is computed here and printed as deepref inspect prints it.\n"
           "The region is the union of the data windows, or --crop; it may hold at most " +
               std::to_string(explore::kMaxPixels) + " pixels\nand " + std::to_string(explore::kMaxSamples) +
               " samples over all files.");
  app.add_option("IN.exr", args->paths, "deep OpenEXR files (the difference view compares any two)")->required();
  app.add_option("--crop", args->crop, "show only pixels X0..X1, Y0..Y1 (inclusive, absolute as the data window)")
      ->type_name("X0,Y0,X1,Y1");
  app.add_option("-o,--output", args->outDir, "output folder (created if missing)")->type_name("DIR")->required();
  return [args] { return runExplore(*args); };
}

}  // namespace deepref::cli
