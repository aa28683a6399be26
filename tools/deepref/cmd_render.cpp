// `deepref render`: a glTF scene (or a render-settings JSON naming one) to a
// deep EXR with subpixel masks, its beauty (flat EXR), an sRGB PNG preview of
// the beauty, a JSON report (timings, rays, fragments, samples per pixel,
// integrity error) and, with --legacy, the plain OpenEXR 2.0 form of the deep
// output (coverage folded into alpha, no mask or flag channels). Every output path is checked before rendering starts and
// every file is written atomically, so a failure leaves no output behind.
#include <chrono>
#include <cmath>
#include <future>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/legacy.h"
#include "renderer/render.h"
#include "renderer/render_report.h"
#include "renderer/scene/render_limits.h"
#include "tools/common/png.h"
#include "tools/deepref/cli.h"
#include "tools/deepref/render_setup.h"

namespace deepref::cli {

namespace {

using Clock = std::chrono::steady_clock;
using renderer::RenderJob;
namespace limits = renderer::limits;

/// Reads the finished deep file back and writes its legacy form (deep::toLegacy)
/// to `legacyPath` atomically; the whole image is held in memory meanwhile.
deep::LegacyStats writeLegacyForm(const std::string& deepPath, const std::string& legacyPath) {
  const deep::DeepImage image = deep::exr::readDeep(deepPath);
  deep::LegacyStats stats;
  const deep::DeepImage legacy = deep::toLegacy(image, &stats);
  deep::exr::WriteOptions options;
  options.writeMaskAndFlags = false;
  deep::exr::writeDeep(legacyPath, legacy, options);
  return stats;
}

void writeReport(const std::string& path, const nlohmann::json& report) {
  AtomicOutputFile out(path);
  {
    FILE* f = std::fopen(out.tempPath().c_str(), "wb");
    if (!f) throw Error(path + ": cannot open for writing");
    const std::string text = report.dump(2) + "\n";
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) throw Error(path + ": cannot write");
  }
  out.commit();
}

/// Every output must be writable before any work starts (nothing is created here).
void probeOutputs(const RenderJob& job) {
  std::set<std::string> distinct;
  for (const std::string* p : {&job.deepPath, &job.beautyPath, &job.previewPath, &job.reportPath, &job.legacyPath}) {
    if (p->empty()) continue;  // no --legacy
    AtomicOutputFile probe(*p);
    if (!distinct.insert(*p).second) throw UsageError("output '" + *p + "' is given for two outputs");
  }
}

std::string text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string orSettings(const std::string& value) { return value + ", or the settings file's"; }

/// "--resolution" and "--shutter": parsed by render_job.h, the validator's message from its limits.
CLI::Validator parsedBy(void (*parse)(const std::string&), const std::string& wants) {
  return CLI::Validator(
      [parse, wants](std::string& value) -> std::string {
        try {
          parse(value);
        } catch (const renderer::BadOverride&) {
          return "wants " + wants + ", not '" + value + "'";
        }
        return "";
      },
      "", "parsed");
}

void declareOutputs(CLI::App& app, renderer::RenderOverrides& o) {
  app.add_option("-o,--output", o.deepPath, "deep EXR output")->type_name("OUT.exr");
  app.add_option("--beauty", o.beautyPath, "beauty (flat RGBA + Z EXR)")->type_name("OUT.exr");
  app.add_option("--preview", o.previewPath, "sRGB PNG of the beauty over the background")->type_name("OUT.png");
  app.add_option("--report", o.reportPath, "JSON report")->type_name("OUT.json");
  app.add_option("--legacy", o.legacyPath, "also the legacy (OpenEXR 2.0, maskless) form of the deep output")
      ->type_name("OUT.exr");
}

void declareSampling(CLI::App& app, renderer::RenderOverrides& o) {
  const std::string sides = std::to_string(limits::kWidth.min) + ".." + std::to_string(limits::kWidth.max);
  app.add_option_function<std::string>(
         "--resolution", [&o](const std::string& t) { o.resolution = renderer::parseResolution(t); },
         "image size in pixels")
      ->type_name("WxH")
      ->default_str(orSettings(std::to_string(limits::kWidth.def) + "x" + std::to_string(limits::kHeight.def)))
      ->check(parsedBy([](const std::string& t) { renderer::parseResolution(t); },
                       "WxH with each in " + sides + " (e.g. 320x240)"));
  app.add_option("--spp-per-cell", o.raysPerCell, "rays per subpixel cell (64 x N rays per pixel)")
      ->type_name("N")
      ->default_str(std::to_string(limits::kRaysPerCell.def))
      ->check(wholeNumber(limits::kRaysPerCell.min, limits::kRaysPerCell.max));
  app.add_option("--shading", o.shading, "lambert, unlit, normals or ids")->type_name("MODE")->default_str("lambert");
  app.add_option("--shade-at", o.shadeAt, "hits, or vertices: subdivided meshes shaded per micropolygon vertex")
      ->type_name("WHERE")
      ->default_str(orSettings("hits"));
  app.add_option("--camera", o.camera,
                 "camera by name, by the name of its node, or by index; 'auto' frames the scene's bounds from a\n"
                 "three-quarter view above the front (default: the file's first camera, else 'auto')")
      ->type_name("NAME");
  app.add_option("--threads", o.threads,
                 "threads of the whole render: tracing, clustering and writing the bands (0 = all cores)")
      ->type_name("N")
      ->default_str(std::to_string(limits::kThreads.def))
      ->check(wholeNumber(limits::kThreads.min, limits::kThreads.max));
  app.add_option("--seed", o.seed, "sampling seed")
      ->type_name("N")
      ->default_str(std::to_string(limits::kSeed.def))
      ->check(wholeNumber(limits::kSeed.min, limits::kSeed.max));
  app.add_option_function<std::string>(
         "--shutter", [&o](const std::string& t) { o.shutter = renderer::parseShutter(t); },
         "shutter interval in animation seconds (motion blur)")
      ->type_name("OPEN,CLOSE")
      ->default_str("0,0")
      ->check(parsedBy([](const std::string& t) { renderer::parseShutter(t); }, "OPEN,CLOSE with OPEN <= CLOSE (seconds)"));
  app.add_option("--fps", o.fps, "frames per second of --frames (frame F is at F/fps seconds)")
      ->type_name("X")
      ->default_str(orSettings(text(limits::kFps.def)))
      ->check(finiteNumber(limits::kFps.min, limits::kFps.max));
  app.add_option("--max-layers", o.maxLayers, "surface hits per ray at most")
      ->type_name("N")
      ->default_str(orSettings(std::to_string(limits::kMaxLayers.def)))
      ->check(wholeNumber(limits::kMaxLayers.min, limits::kMaxLayers.max));
  app.add_option("--motion-segments", o.motionSegments,
                 "deformation motion blur: a skinned or morphed mesh moving over the shutter is posed at N+1 times")
      ->type_name("N")
      ->default_str(orSettings(std::to_string(limits::kMotionSegments.def)))
      ->check(wholeNumber(limits::kMotionSegments.min, limits::kMotionSegments.max));
  app.add_flag("--no-cull-back-faces", o.noCullBackFaces,
               "debugging: camera rays also see the back faces of single-sided (doubleSided false) materials");
}

void declareClustering(CLI::App& app, renderer::RenderOverrides& o) {
  app.add_option("--max-samples", o.maxSamples, "cap on deep samples per pixel (0 = none)")
      ->type_name("N")
      ->default_str(std::to_string(limits::kMaxSamples.def))
      ->check(wholeNumber(limits::kMaxSamples.min, limits::kMaxSamples.max));
  const auto real = [&app](const char* name, std::optional<double>& field, const char* metavar, const char* help,
                           const renderer::RealLimit& l) {
    app.add_option(name, field, help)
        ->type_name(metavar)
        ->default_str(orSettings(text(l.def)))
        ->check(finiteNumber(l.min, l.max));
  };
  real("--depth-tolerance", o.depthTolerance, "X", "relative depth range a surface sample may span (>= 0)",
       limits::kDepthTolerance);
  real("--normal-angle", o.normalAngle, "DEGREES", "largest normal angle that joins one sample (0..180)",
       limits::kNormalAngleDegrees);
  real("--color-tolerance", o.colorTolerance, "X", "largest premultiplied RGBA difference that joins (>= 0)",
       limits::kColorTolerance);
  real("--max-error", o.maxError, "X",
       "bound on |flatten(deep) - beauty| per pixel and channel; pixels over it are clustered again more "
       "finely (0 = unclustered output)",
       limits::kMaxError);
  real("--depth-band", o.depthBand, "X",
       "relative width of the depth bands a hard-surface sample is split into (0 = none)", limits::kDepthBand);
  app.add_flag("--no-cluster", o.noCluster, "one deep sample per fragment (no sample collapsing)");
  app.add_flag("--allow-external-paths", o.allowExternalPaths,
               "let the glTF read buffers and images outside its own folder tree (absolute URIs, ../, "
               "symlinks leading out), and the settings' volumes read .vdb files outside the settings "
               "file's folder tree; refused by default");
}

}  // namespace

namespace {

RenderJob prepare(const RenderCommandArgs& args, std::optional<int> frame) {
  try {
    return renderer::prepareRenderJob(args.input, args.overrides, frame);
  } catch (const renderer::BadOverride& e) {
    throw UsageError(e.what());
  }
}

/// The beauty (flat EXR) and its PNG preview, at the same time on two threads unless
/// the render was given one thread (--threads 1 is one thread throughout).
void writeBeautyAndPreview(const RenderJob& job, const deep::FlatImage& beauty,
                           const std::map<std::string, std::string>& attributes) {
  const auto preview = [&] {
    PngOptions png;
    png.alpha = PngAlpha::kOverBackground;
    png.background = job.background;
    writePngSrgb(job.previewPath, beauty, png);
  };
  std::future<void> previewDone;
  if (job.options.threads != 1) previewDone = std::async(std::launch::async, preview);
  try {
    deep::exr::writeFlat(job.beautyPath, beauty, deep::exr::Compression::kZips, attributes);
  } catch (...) {
    if (previewDone.valid()) previewDone.wait();
    throw;
  }
  if (previewDone.valid())
    previewDone.get();  // rethrows the preview's error
  else
    preview();
}

/// One frame (or the one image without --frames): every output of the job.
void renderOne(const RenderCommandArgs& args, std::optional<int> frame) {
  const Clock::time_point start = Clock::now();
  const RenderJob job = prepare(args, frame);
  const double loadSeconds = std::chrono::duration<double>(Clock::now() - start).count();
  for (const std::string& w : job.scene.warnings) std::cerr << "deepref: warning: " << w << "\n";
  probeOutputs(job);
  // Nothing is put in place until every output is complete; then, in this order: the deep
  // file, its legacy form, the beauty, the preview and last the report, the sign that the
  // render finished (docs/robustness.md).
  OutputSet outputSet({job.deepPath, job.legacyPath, job.beautyPath, job.previewPath, job.reportPath});

  renderer::RenderOutputs outputs;
  outputs.deepPath = job.deepPath;
  outputs.attributes = renderer::renderAttributes(job, DEEPREF_VERSION);
  const std::map<std::string, std::string> beautyAttributes = outputs.attributes;
  if (!args.quiet) outputs.progress = [](const std::string& line) { std::cerr << line << "\n"; };

  const renderer::RenderResult result = renderer::render(job.scene, job.camera, job.options, outputs);
  for (const std::string& w : result.stats.warnings) std::cerr << "deepref: warning: " << w << "\n";
  writeBeautyAndPreview(job, result.beauty, beautyAttributes);
  if (!job.legacyPath.empty()) {
    const deep::LegacyStats legacy = writeLegacyForm(outputSet.readablePath(job.deepPath), job.legacyPath);
    if (!args.quiet)
      std::cerr << "render: legacy form " << legacy.inputSamples << " -> " << legacy.outputSamples << " samples\n";
  }
  const double totalSeconds = std::chrono::duration<double>(Clock::now() - start).count();
  writeReport(job.reportPath, renderer::renderReport(job, result, loadSeconds, totalSeconds, true));
  outputSet.commit();

  const renderer::RenderStats& s = result.stats;
  std::cerr << "render: " << s.primaryRays << " rays, " << s.fragments << " fragments, " << s.deepSamples
            << " deep samples; integrity max |flatten(deep) - beauty| = " << s.integrityMaxAbs << "\n";
  std::cout << "deep:    " << job.deepPath << "\nbeauty:  " << job.beautyPath << "\npreview: " << job.previewPath
            << "\nreport:  " << job.reportPath << "\n";
  if (!job.legacyPath.empty()) std::cout << "legacy:  " << job.legacyPath << "\n";
}

/// --crop, --tile and --frames, each parsed by render_job.h.
void declarePartsAndFrames(CLI::App& app, RenderCommandArgs& args) {
  renderer::RenderOverrides& o = args.overrides;
  app.add_option_function<std::string>(
         "--crop", [&o](const std::string& t) { o.crop = renderer::parseCrop(t); },
         "render only columns X0..X1-1 and rows Y0..Y1-1 (half-open pixel ranges; the file keeps the whole "
         "image's display window, the part's data window); `deepref stitch` assembles the parts")
      ->type_name("X0,Y0,X1,Y1")
      ->check(parsedBy([](const std::string& t) { renderer::parseCrop(t); },
                       "X0,Y0,X1,Y1 with 0 <= X0 < X1 and 0 <= Y0 < Y1 (pixels, half-open)"));
  app.add_option_function<std::string>(
         "--tile", [&o](const std::string& t) { o.tile = renderer::parseTile(t); },
         "render only row band I of N (from 0): rows floor(I*H/N) .. floor((I+1)*H/N)-1")
      ->type_name("I/N")
      ->check(parsedBy([](const std::string& t) { renderer::parseTile(t); }, "I/N with 0 <= I < N"));
  app.add_option_function<std::string>(
         "--frames", [&args](const std::string& t) { args.frames = renderer::parseFrames(t); },
         "render frames A, A+STEP, .. B; each at F/fps seconds (the shutter relative to it), its number in the "
         "output names (#### or %04d)")
      ->type_name("A-B[:STEP]")
      ->check(parsedBy([](const std::string& t) { renderer::parseFrames(t); }, "A-B[:STEP] with A <= B, STEP >= 1"));
}

}  // namespace

int renderCommand(const RenderCommandArgs& args) {
  if (!args.frames) {
    renderOne(args, std::nullopt);
    return 0;
  }
  for (int frame : renderer::frameNumbers(*args.frames)) renderOne(args, frame);
  return 0;
}

Runner declareRender(CLI::App& app) {
  auto args = std::make_shared<RenderCommandArgs>();
  describe(app,
           "SCENE(.json|.gltf|.glb) [-o OUT.exr] [--beauty OUT.exr] [--preview OUT.png] [--report OUT.json]\n"
           "  [--legacy OUT.exr] ...",
           "Renders a glTF scene, or a render-settings JSON file naming one, to a deep OpenEXR file with\n"
           "8x8 subpixel masks, plus its beauty (the exact per-ray composite, flat EXR), an sRGB PNG\n"
           "preview of the beauty and a JSON report. Flags override the settings file. Outputs default to\n"
           "names beside -o: OUT.beauty.exr, OUT.png, OUT.report.json (OUT = -o without .exr); -o itself\n"
           "defaults to the settings' deep output, else SCENE's name with .deep.exr in the current folder.\n"
           "--legacy also writes the deep output in plain OpenEXR 2.0 form (no mask or flag channels,\n"
           "each sample's coverage folded into its alpha and colour, as `deepref legacy` does). The\n"
           "clustering flags override the settings file's clustering block.");
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last value given wins
  app.add_option("SCENE", args->input, "a .gltf/.glb file or a render-settings .json file")->required();
  declareOutputs(app, args->overrides);
  declareSampling(app, args->overrides);
  declareClustering(app, args->overrides);
  declarePartsAndFrames(app, *args);
  app.add_flag("--quiet", args->quiet, "no progress lines");
  return [args] { return renderCommand(*args); };
}

}  // namespace deepref::cli
