// deepref.render(): a glTF scene or a render-settings JSON to a deep EXR, its
// beauty and a report, as `deepref render` does, with keyword settings in place
// of flags. Built on the renderer library alone (loadRenderSettings, loadGltf,
// applySettingsToScene, chooseCamera, render), not on tools/: the job
// preparation below follows tools/deepref/render_setup.cpp's precedence rules
// (keywords over the settings file over defaults). The GIL is released while
// the scene loads and the image is traced; progress lines reach the Python
// callback with the GIL held, and each one also checks for Ctrl-C, so
// KeyboardInterrupt stops a render (its deep file is not left behind).
#include <Python.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "deep/exr/deep_exr.h"
#include "deep/legacy.h"
#include "python/bindings.h"
#include "renderer/render.h"
#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"

namespace deepref::python {

namespace {

using Clock = std::chrono::steady_clock;

bool endsWithJson(const std::string& s) {
  if (s.size() < 5) return false;
  std::string tail = s.substr(s.size() - 5);
  for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return tail == ".json";
}

std::string withoutSuffix(const std::string& path, const std::string& suffix) {
  if (path.size() > suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0)
    return path.substr(0, path.size() - suffix.size());
  return path;
}

template <class T>
T inRange(const py::object& o, const char* name, T lo, T hi) {
  T v;
  try {
    v = o.cast<T>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(name) + " must be a number, not " + py::str(py::type::of(o)).cast<std::string>());
  }
  if (!(v >= lo && v <= hi))
    throw py::value_error(std::string(name) + " must be in " + std::to_string(lo) + ".." + std::to_string(hi) +
                          ", not " + py::str(o).cast<std::string>());
  return v;
}

std::string pathArg(const py::object& o) { return py::str(o).cast<std::string>(); }

struct Job {
  std::string scenePath;
  renderer::Scene scene;
  renderer::Camera camera;
  renderer::RenderOptions options;
  std::string deepPath, beautyPath, reportPath, legacyPath;
};

nlohmann::json reportJson(const Job& job, const renderer::RenderResult& result, double loadSeconds,
                          double totalSeconds) {
  // The same keys as `deepref render`'s report (tools/deepref/cmd_render.cpp); no preview PNG here.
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
  const double rays = static_cast<double>(s.primaryRays + s.shadowRays);
  j["rays"] = {{"primary", s.primaryRays}, {"shadow", s.shadowRays},
               {"perSecond", s.traceSeconds > 0 ? rays / s.traceSeconds : 0.0},
               {"primaryPerSecond", s.traceSeconds > 0 ? static_cast<double>(s.primaryRays) / s.traceSeconds : 0.0}};
  j["triangles"] = s.triangles;
  j["micropolygons"] = s.micropolygons;
  j["diceSeconds"] = s.diceSeconds;
  j["vertexShadeSeconds"] = s.vertexShadeSeconds;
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
  j["outputs"] = {{"deep", job.deepPath}, {"beauty", job.beautyPath}, {"report", job.reportPath}};
  if (!job.legacyPath.empty()) j["outputs"]["legacy"] = job.legacyPath;
  j["warnings"] = job.scene.warnings;
  for (const std::string& w : s.warnings) j["warnings"].push_back(w);
  return j;
}

void writeText(const std::string& path, const std::string& text) {
  AtomicOutputFile out(path);
  FILE* f = std::fopen(out.tempPath().c_str(), "wb");
  if (!f) throw Error(path + ": cannot open for writing");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) throw Error(path + ": cannot write");
  out.commit();
}

}  // namespace

void bindRender(py::module_& m) {
  m.def(
      "_render",
      [](const py::object& sceneArg, const py::object& output, const py::object& beauty, const py::object& report,
         const py::object& legacy, const py::object& resolution, const py::object& sppPerCell,
         const py::object& shading, const py::object& shadeAt, const py::object& camera, int threads,
         const py::object& seed, const py::object& shutter, const py::object& maxLayers,
         const py::object& maxSamples, bool cluster, const py::object& depthTolerance,
         const py::object& normalAngle, const py::object& colorTolerance, const py::object& progress) {
        const std::string input = pathArg(sceneArg);
        if (!std::filesystem::exists(input)) raise(errorClasses().missingFile, input + ": no such file");
        if (threads < 0 || threads > 1024) throw py::value_error("threads must be in 0..1024 (0 = every core)");
        if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
          throw py::type_error("progress must be a callable taking one line of text, or None");
        const Clock::time_point start = Clock::now();
        const py::handle renderError = errorClasses().renderError;

        renderer::RenderSettings settings;
        const bool fromSettings = endsWithJson(input);
        translate(renderError, [&] {
          if (fromSettings) {
            settings = renderer::loadRenderSettings(input);
            if (settings.scenePath.empty()) throw Error(input + ": the settings name no 'scene' to render");
          } else {
            settings.scenePath = input;
          }
        });

        // Keywords override the settings file (the ranges of deepref render's flags).
        if (!resolution.is_none()) {
          if (py::isinstance<py::str>(resolution)) {
            const std::string text = resolution.cast<std::string>();
            long w = 0, h = 0;
            char x = 0, extra = 0;
            if (std::sscanf(text.c_str(), "%ld%c%ld%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
              throw py::value_error("resolution wants 'WxH' or (width, height), not '" + text + "'");
            settings.width = static_cast<int>(inRange<long>(py::int_(w), "resolution width", 1, 65536));
            settings.height = static_cast<int>(inRange<long>(py::int_(h), "resolution height", 1, 65536));
          } else {
            py::sequence s = resolution.cast<py::sequence>();
            if (s.size() != 2) throw py::value_error("resolution wants (width, height)");
            settings.width = inRange<int>(s[0], "resolution width", 1, 65536);
            settings.height = inRange<int>(s[1], "resolution height", 1, 65536);
          }
        }
        if (!sppPerCell.is_none()) settings.raysPerCell = inRange<int>(sppPerCell, "spp_per_cell", 1, 255);
        if (!shading.is_none()) settings.shading = shading.cast<std::string>();
        if (!shadeAt.is_none()) settings.shadeAt = shadeAt.cast<std::string>();
        renderer::RenderOptions o;
        translate(py::handle(PyExc_ValueError), [&] {
          o.shading = renderer::parseShadingMode(settings.shading);
          o.shadeAt = renderer::parseShadeAt(settings.shadeAt);
        });
        if (!seed.is_none()) settings.seed = static_cast<uint32_t>(inRange<long long>(seed, "seed", 0, 4294967295LL));
        if (!shutter.is_none()) {
          py::sequence s = shutter.cast<py::sequence>();
          if (s.size() != 2) throw py::value_error("shutter wants (open, close) in seconds");
          settings.shutterOpen = static_cast<float>(inRange<double>(s[0], "shutter open", -1e30, 1e30));
          settings.shutterClose = static_cast<float>(inRange<double>(s[1], "shutter close", settings.shutterOpen, 1e30));
        }
        if (!maxLayers.is_none()) settings.maxLayers = inRange<int>(maxLayers, "max_layers", 1, 4096);
        if (!maxSamples.is_none()) settings.clustering.maxSamples = inRange<int>(maxSamples, "max_samples", 0, 1 << 20);
        if (!cluster) settings.clustering.enabled = false;
        if (!depthTolerance.is_none())
          settings.clustering.depthTolerance = static_cast<float>(inRange<double>(depthTolerance, "depth_tolerance", 0.0, 1e9));
        if (!normalAngle.is_none())
          settings.clustering.normalAngleDegrees = static_cast<float>(inRange<double>(normalAngle, "normal_angle", 0.0, 180.0));
        if (!colorTolerance.is_none())
          settings.clustering.colorTolerance = static_cast<float>(inRange<double>(colorTolerance, "color_tolerance", 0.0, 1e9));
        if (!camera.is_none()) {
          settings.cameraOverride.enabled = false;
          settings.cameraIndex = -1;
          settings.cameraName.clear();
          if (py::isinstance<py::int_>(camera)) settings.cameraIndex = inRange<int>(camera, "camera", 0, 1 << 20);
          else settings.cameraName = camera.cast<std::string>();
        }

        Job job;
        job.scenePath = settings.scenePath;
        // Outputs: keywords, then the settings file, then names beside the deep output.
        const std::string stem = std::filesystem::path(input).stem().string();
        job.deepPath = !output.is_none() ? pathArg(output)
                                         : (settings.outputs.deep.empty() ? stem + ".deep.exr" : settings.outputs.deep);
        const std::string base = withoutSuffix(withoutSuffix(job.deepPath, ".exr"), ".deep");
        auto pick = [&](const py::object& kw, const std::string& fromFile, const std::string& fallback) {
          if (!kw.is_none()) return pathArg(kw);
          return !output.is_none() || fromFile.empty() ? fallback : fromFile;
        };
        job.beautyPath = pick(beauty, settings.outputs.beauty, base + ".beauty.exr");
        job.reportPath = pick(report, settings.outputs.report, base + ".report.json");
        if (!legacy.is_none()) job.legacyPath = pathArg(legacy);
        std::set<std::string> distinct;
        for (const std::string* p : {&job.deepPath, &job.beautyPath, &job.reportPath, &job.legacyPath}) {
          if (p->empty()) continue;
          if (!distinct.insert(*p).second) throw py::value_error("two outputs share the path '" + *p + "'");
          translate(errorClasses().writeError, [&] { AtomicOutputFile probe(*p); });  // the folder must be writable
        }

        // The callback: progress lines to Python, and Ctrl-C checked on each one.
        renderer::RenderOutputs outputs;
        outputs.deepPath = job.deepPath;
        // It captures a borrowed pointer (`progress` outlives the render): the renderer copies the
        // std::function on threads that do not hold the GIL, so it must not own a Python reference.
        PyObject* callback = progress.is_none() ? nullptr : progress.ptr();
        outputs.progress = [callback](const std::string& line) {
          py::gil_scoped_acquire acquire;
          if (PyErr_CheckSignals() != 0) throw py::error_already_set();
          if (callback) py::handle{callback}(line);
        };

        renderer::RenderResult result;
        double loadSeconds = 0.0;
        translate(renderError, [&] {
          py::gil_scoped_release release;
          job.scene = renderer::loadGltf(settings.scenePath, renderer::gltfLoadOptions(settings));
          renderer::applySettingsToScene(job.scene, settings);
          job.camera = renderer::chooseCamera(job.scene, settings, settings.width, settings.height);
          o.width = settings.width;
          o.height = settings.height;
          o.raysPerCell = settings.raysPerCell;
          o.seed = settings.seed;
          o.shutter = glm::vec2(settings.shutterOpen, settings.shutterClose);
          o.maxLayers = settings.maxLayers;
          o.cluster = settings.clustering;
          o.cluster.raysPerCell = settings.raysPerCell;
          o.threads = threads;
          job.options = o;
          loadSeconds = std::chrono::duration<double>(Clock::now() - start).count();
          result = renderer::render(job.scene, job.camera, job.options, outputs);
        });
        translate(errorClasses().writeError, [&] {
          py::gil_scoped_release release;
          deep::exr::writeFlat(job.beautyPath, result.beauty);
          if (!job.legacyPath.empty()) {
            deep::exr::WriteOptions lo;
            lo.writeMaskAndFlags = false;
            deep::exr::writeDeep(job.legacyPath, deep::toLegacy(deep::exr::readDeep(job.deepPath)), lo);
          }
        });
        const double totalSeconds = std::chrono::duration<double>(Clock::now() - start).count();
        const nlohmann::json j = reportJson(job, result, loadSeconds, totalSeconds);
        translate(errorClasses().writeError, [&] { writeText(job.reportPath, j.dump(2) + "\n"); });
        return py::module_::import("json").attr("loads")(j.dump());
      },
      py::arg("scene"), py::kw_only(), py::arg("output") = py::none(), py::arg("beauty") = py::none(),
      py::arg("report") = py::none(), py::arg("legacy") = py::none(), py::arg("resolution") = py::none(),
      py::arg("spp_per_cell") = py::none(), py::arg("shading") = py::none(), py::arg("shade_at") = py::none(),
      py::arg("camera") = py::none(), py::arg("threads") = 0, py::arg("seed") = py::none(),
      py::arg("shutter") = py::none(), py::arg("max_layers") = py::none(), py::arg("max_samples") = py::none(),
      py::arg("cluster") = true, py::arg("depth_tolerance") = py::none(), py::arg("normal_angle") = py::none(),
      py::arg("color_tolerance") = py::none(), py::arg("progress") = py::none(),
      "The native render; use deepref.render().");
}

}  // namespace deepref::python
