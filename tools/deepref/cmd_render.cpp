// `deepref render`: a glTF scene (or a render-settings JSON naming one) to a
// deep EXR with subpixel masks, its beauty (flat EXR), an sRGB PNG preview of
// the beauty, a JSON report (timings, rays, fragments, samples per pixel,
// integrity error) and, with --legacy, the plain OpenEXR 2.0 form of the deep
// output (coverage folded into alpha, no mask or flag channels). Every output path is checked before rendering starts and
// every file is written atomically, so a failure leaves no output behind.
#include <chrono>
#include <cmath>
#include <iostream>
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
#include "tools/common/png.h"
#include "tools/deepref/command_line.h"
#include "tools/deepref/render_setup.h"

namespace deepref::cli {

namespace {

using Clock = std::chrono::steady_clock;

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

nlohmann::json reportJson(const RenderJob& job, const renderer::RenderResult& result, double loadSeconds,
                          double totalSeconds) {
  const renderer::RenderStats& s = result.stats;
  const renderer::RenderOptions& o = job.options;
  nlohmann::json j;
  j["scene"] = job.scenePath;
  j["camera"] = job.camera.name;
  j["resolution"] = {o.width, o.height};
  j["raysPerCell"] = o.raysPerCell;
  j["raysPerPixel"] = 64 * o.raysPerCell;
  j["shading"] = renderer::shadingModeName(o.shading);
  j["shadeAt"] = renderer::shadeAtName(o.shadeAt);
  j["seed"] = o.seed;
  j["shutter"] = {o.shutter.x, o.shutter.y};
  j["threads"] = s.threads;
  j["clustering"] = {{"enabled", o.cluster.enabled}, {"maxSamples", o.cluster.maxSamples},
                     {"depthTolerance", o.cluster.depthTolerance}, {"normalAngleDegrees", o.cluster.normalAngleDegrees},
                     {"colorTolerance", o.cluster.colorTolerance}};
  j["seconds"] = {{"load", loadSeconds}, {"build", s.buildSeconds}, {"trace", s.traceSeconds},
                  {"write", s.writeSeconds}, {"total", totalSeconds}};
  const double raysPerSecond = s.traceSeconds > 0 ? static_cast<double>(s.primaryRays + s.shadowRays) / s.traceSeconds : 0;
  j["rays"] = {{"primary", s.primaryRays}, {"shadow", s.shadowRays}, {"perSecond", raysPerSecond},
               {"primaryPerSecond", s.traceSeconds > 0 ? static_cast<double>(s.primaryRays) / s.traceSeconds : 0.0}};
  j["triangles"] = s.triangles;
  j["micropolygons"] = s.micropolygons;  // faces diced from subdivision meshes (part of triangles)
  j["diceSeconds"] = s.diceSeconds;
  j["vertexShadeSeconds"] = s.vertexShadeSeconds;  // --shade-at vertices, before tracing
  j["fragments"] = s.fragments;
  j["deepSamples"] = s.deepSamples;
  const double pixels = static_cast<double>(o.width) * o.height;
  j["samplesPerPixel"] = {{"mean", static_cast<double>(s.deepSamples) / pixels},
                          {"max", s.maxSamplesInPixel},
                          {"histogram", s.samplesPerPixel},
                          {"histogramNote", "entry k = pixels with k samples; the last entry counts pixels with 64 or more"}};
  j["integrity"] = {{"meanAbs", s.integrityMeanAbs},
                    {"maxAbs", s.integrityMaxAbs},
                    {"at", {{"x", s.integrityMaxX}, {"y", s.integrityMaxY}, {"channel", s.integrityMaxChannel}}},
                    {"note", "flatten(deep) against the beauty, over R G B A of every pixel"}};
  j["outputs"] = {{"deep", job.deepPath}, {"beauty", job.beautyPath}, {"preview", job.previewPath},
                  {"report", job.reportPath}};
  if (!job.legacyPath.empty()) j["outputs"]["legacy"] = job.legacyPath;
  j["warnings"] = job.scene.warnings;
  for (const std::string& w : s.warnings) j["warnings"].push_back(w);
  return j;
}

}  // namespace

int runRender(const std::vector<std::string>& args) {
  CommandLine cl("render",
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
  cl.positional("SCENE", "a .gltf/.glb file or a render-settings .json file")
      .option("--output", "OUT.exr", "deep EXR output", "-o")
      .option("--beauty", "OUT.exr", "beauty (flat RGBA + Z EXR)")
      .option("--preview", "OUT.png", "sRGB PNG of the beauty over the background")
      .option("--report", "OUT.json", "JSON report")
      .option("--legacy", "OUT.exr", "also the legacy (OpenEXR 2.0, maskless) form of the deep output")
      .option("--resolution", "WxH", "image size in pixels", "", "320x240, or the settings file's")
      .option("--spp-per-cell", "N", "rays per subpixel cell (64 x N rays per pixel)", "", "1")
      .option("--shading", "MODE", "lambert, unlit, normals or ids", "", "lambert")
      .option("--shade-at", "WHERE", "hits, or vertices: subdivided meshes shaded per micropolygon vertex", "",
              "hits, or the settings file's")
      .option("--camera", "NAME", "camera by name or index (default: the first, else automatic framing)")
      .option("--threads", "N", "worker threads (0 = all cores)", "", "0")
      .option("--seed", "N", "sampling seed", "", "0")
      .option("--shutter", "OPEN,CLOSE", "shutter interval in animation seconds (motion blur)", "", "0,0")
      .option("--max-layers", "N", "surface hits per ray at most", "", "64, or the settings file's")
      .option("--max-samples", "N", "cap on deep samples per pixel (0 = none)", "", "0")
      .option("--depth-tolerance", "X", "relative depth range a surface sample may span (>= 0)", "",
              "0.05, or the settings file's")
      .option("--normal-angle", "DEGREES", "largest normal angle that joins one sample (0..180)", "",
              "30, or the settings file's")
      .option("--color-tolerance", "X", "largest premultiplied RGBA difference that joins (>= 0)", "",
              "0.05, or the settings file's")
      .flag("--no-cluster", "one deep sample per fragment (no sample collapsing)")
      .flag("--quiet", "no progress lines");
  if (!cl.parse(args)) return 0;

  const Clock::time_point start = Clock::now();
  RenderJob job = prepareRenderJob(cl);
  const double loadSeconds = std::chrono::duration<double>(Clock::now() - start).count();
  for (const std::string& w : job.scene.warnings) std::cerr << "deepref: warning: " << w << "\n";

  // Every output must be writable before any work starts (nothing is created here).
  std::set<std::string> distinct;
  for (const std::string* p : {&job.deepPath, &job.beautyPath, &job.previewPath, &job.reportPath, &job.legacyPath}) {
    if (p->empty()) continue;  // no --legacy
    AtomicOutputFile probe(*p);
    if (!distinct.insert(*p).second) throw UsageError("output '" + *p + "' is given for two outputs");
  }

  renderer::RenderOutputs outputs;
  outputs.deepPath = job.deepPath;
  outputs.attributes["deepref/version"] = DEEPREF_VERSION;
  outputs.attributes["deepref/scene"] = job.scenePath;
  outputs.attributes["deepref/camera"] = job.camera.name;
  std::ostringstream settingsText;
  settingsText << "resolution=" << job.options.width << "x" << job.options.height
               << " raysPerCell=" << job.options.raysPerCell << " seed=" << job.options.seed
               << " shading=" << renderer::shadingModeName(job.options.shading)
               << " shadeAt=" << renderer::shadeAtName(job.options.shadeAt) << " shutter=" << job.options.shutter.x
               << "," << job.options.shutter.y << " cluster=" << (job.options.cluster.enabled ? "on" : "off")
               << " maxSamples=" << job.options.cluster.maxSamples << " depthTolerance="
               << job.options.cluster.depthTolerance << " normalAngle=" << job.options.cluster.normalAngleDegrees
               << " colorTolerance=" << job.options.cluster.colorTolerance << " maxLayers=" << job.options.maxLayers;
  outputs.attributes["deepref/renderSettings"] = settingsText.str();
  if (!cl.has("--quiet")) outputs.progress = [](const std::string& line) { std::cerr << line << "\n"; };

  const renderer::RenderResult result = renderer::render(job.scene, job.camera, job.options, outputs);
  for (const std::string& w : result.stats.warnings) std::cerr << "deepref: warning: " << w << "\n";
  deep::exr::writeFlat(job.beautyPath, result.beauty);
  PngOptions png;
  png.alpha = PngAlpha::kOverBackground;
  png.background = job.background;
  writePngSrgb(job.previewPath, result.beauty, png);
  if (!job.legacyPath.empty()) {
    const deep::LegacyStats legacy = writeLegacyForm(job.deepPath, job.legacyPath);
    if (!cl.has("--quiet"))
      std::cerr << "render: legacy form " << legacy.inputSamples << " -> " << legacy.outputSamples << " samples\n";
  }
  const double totalSeconds = std::chrono::duration<double>(Clock::now() - start).count();
  writeReport(job.reportPath, reportJson(job, result, loadSeconds, totalSeconds));

  const renderer::RenderStats& s = result.stats;
  std::cerr << "render: " << s.primaryRays << " rays, " << s.fragments << " fragments, " << s.deepSamples
            << " deep samples; integrity max |flatten(deep) - beauty| = " << s.integrityMaxAbs << "\n";
  std::cout << "deep:    " << job.deepPath << "\nbeauty:  " << job.beautyPath << "\npreview: " << job.previewPath
            << "\nreport:  " << job.reportPath << "\n";
  if (!job.legacyPath.empty()) std::cout << "legacy:  " << job.legacyPath << "\n";
  return 0;
}

}  // namespace deepref::cli
