// deepref.render(): a glTF scene or a render-settings JSON to a deep EXR, its
// beauty and a report, as `deepref render` does, with keyword settings in place
// of flags: the job is prepared by renderer::prepareRenderJob
// (renderer/render_job.h), the same as the command's, so both render a scene
// alike. The GIL is released while the scene loads and the image is traced;
// progress lines reach the Python callback with the GIL held, and each one also
// checks for Ctrl-C, so KeyboardInterrupt stops a render (its deep file is not
// left behind).
#include <Python.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "deep/exr/deep_exr.h"
#include "deep/legacy.h"
#include "python/bindings.h"
#include "renderer/render.h"
#include "renderer/render_job.h"
#include "renderer/render_report.h"
#include "renderer/scene/render_limits.h"

namespace deepref::python {

namespace {

using Clock = std::chrono::steady_clock;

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

namespace L = renderer::limits;  // every keyword's range is the render settings' own (renderer/scene/render_limits.h)

template <class T>
T inRange(const py::object& o, const char* name, const renderer::IntLimit& limit) {
  return static_cast<T>(inRange<long long>(o, name, limit.min, limit.max));
}
template <class T>
T inRange(const py::object& o, const char* name, const renderer::RealLimit& limit) {
  return static_cast<T>(inRange<double>(o, name, limit.min, limit.max));
}

std::string pathArg(const py::object& o) { return py::str(o).cast<std::string>(); }

/// deepref.render's keywords, checked and converted (messages name the keywords).
struct Keywords {
  std::optional<std::pair<int, int>> resolution;
  std::optional<int> raysPerCell, maxLayers, maxSamples, motionSegments;
  std::optional<std::string> shading, shadeAt, camera;
  std::optional<uint32_t> seed;
  std::optional<std::pair<float, float>> shutter;
  std::optional<double> depthTolerance, normalAngle, colorTolerance, maxError, depthBand;
  bool noCluster = false, noCullBackFaces = false;
  int threads = 0;
  std::optional<std::string> deepPath, beautyPath, reportPath, legacyPath;
};

using Job = renderer::RenderJob;

/// The job as `deepref render` prepares it (renderer/render_job.h).
Job prepareJob(const std::string& input, const Keywords& k) {
  renderer::RenderOverrides o;
  if (k.resolution) o.resolution = renderer::Resolution{k.resolution->first, k.resolution->second};
  o.raysPerCell = k.raysPerCell;
  o.shading = k.shading;
  o.shadeAt = k.shadeAt;
  o.seed = k.seed;
  if (k.shutter) o.shutter = renderer::ShutterInterval{k.shutter->first, k.shutter->second};
  o.maxLayers = k.maxLayers;
  o.maxSamples = k.maxSamples;
  o.noCluster = k.noCluster;
  o.depthTolerance = k.depthTolerance;
  o.normalAngle = k.normalAngle;
  o.colorTolerance = k.colorTolerance;
  o.maxError = k.maxError;
  o.depthBand = k.depthBand;
  o.motionSegments = k.motionSegments;
  o.noCullBackFaces = k.noCullBackFaces;
  o.camera = k.camera;
  o.threads = k.threads;
  o.deepPath = k.deepPath;
  o.beautyPath = k.beautyPath;
  o.reportPath = k.reportPath;
  o.legacyPath = k.legacyPath;
  return renderer::prepareRenderJob(input, o);
}

void writeText(const std::string& path, const std::string& text) {
  AtomicOutputFile out(path);
  FILE* f = std::fopen(out.tempPath().c_str(), "wb");
  if (!f) throw Error(path + ": cannot open for writing");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) throw Error(path + ": cannot write");
  out.commit();
}

std::optional<std::string> optionalPath(const py::object& o) {
  if (o.is_none()) return std::nullopt;
  return pathArg(o);
}

Keywords parseKeywords(const py::dict& kw) {
  Keywords k;
  auto get = [&](const char* name) { return kw.contains(name) ? py::object(kw[name]) : py::object(py::none()); };
  if (py::object r = get("resolution"); !r.is_none()) {
    if (py::isinstance<py::str>(r)) {
      const std::string text = r.cast<std::string>();
      long w = 0, h = 0;
      char x = 0, extra = 0;
      if (std::sscanf(text.c_str(), "%ld%c%ld%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
        throw py::value_error("resolution wants 'WxH' or (width, height), not '" + text + "'");
      r = py::make_tuple(w, h);
    }
    py::sequence s = r.cast<py::sequence>();
    if (s.size() != 2) throw py::value_error("resolution wants (width, height)");
    k.resolution = std::make_pair(inRange<int>(s[0], "resolution width", L::kWidth),
                                  inRange<int>(s[1], "resolution height", L::kHeight));
  }
  if (py::object v = get("spp_per_cell"); !v.is_none()) k.raysPerCell = inRange<int>(v, "spp_per_cell", L::kRaysPerCell);
  if (py::object v = get("shading"); !v.is_none()) k.shading = v.cast<std::string>();
  if (py::object v = get("shade_at"); !v.is_none()) k.shadeAt = v.cast<std::string>();
  translate(py::handle(PyExc_ValueError), [&] {  // the renderer's own parsers name the choices
    if (k.shading) renderer::parseShadingMode(*k.shading);
    if (k.shadeAt) renderer::parseShadeAt(*k.shadeAt);
  });
  if (py::object v = get("seed"); !v.is_none())
    k.seed = static_cast<uint32_t>(inRange<long long>(v, "seed", L::kSeed));
  if (py::object v = get("shutter"); !v.is_none()) {
    py::sequence s = v.cast<py::sequence>();
    if (s.size() != 2) throw py::value_error("shutter wants (open, close) in seconds");
    const double open = inRange<double>(s[0], "shutter open", L::kShutterTime);
    k.shutter = std::make_pair(static_cast<float>(open), static_cast<float>(inRange<double>(s[1], "shutter close", open, L::kShutterTime.max)));
  }
  if (py::object v = get("max_layers"); !v.is_none()) k.maxLayers = inRange<int>(v, "max_layers", L::kMaxLayers);
  if (py::object v = get("max_samples"); !v.is_none()) k.maxSamples = inRange<int>(v, "max_samples", L::kMaxSamples);
  if (py::object v = get("cluster"); !v.is_none()) k.noCluster = !v.cast<bool>();
  if (py::object v = get("depth_tolerance"); !v.is_none()) k.depthTolerance = inRange<double>(v, "depth_tolerance", L::kDepthTolerance);
  if (py::object v = get("normal_angle"); !v.is_none()) k.normalAngle = inRange<double>(v, "normal_angle", L::kNormalAngleDegrees);
  if (py::object v = get("color_tolerance"); !v.is_none()) k.colorTolerance = inRange<double>(v, "color_tolerance", L::kColorTolerance);
  if (py::object v = get("max_error"); !v.is_none()) k.maxError = inRange<double>(v, "max_error", L::kMaxError);
  if (py::object v = get("depth_band"); !v.is_none()) k.depthBand = inRange<double>(v, "depth_band", L::kDepthBand);
  if (py::object v = get("motion_segments"); !v.is_none())
    k.motionSegments = inRange<int>(v, "motion_segments", L::kMotionSegments);
  if (py::object v = get("cull_back_faces"); !v.is_none()) k.noCullBackFaces = !v.cast<bool>();
  if (py::object v = get("camera"); !v.is_none())
    k.camera = py::isinstance<py::int_>(v) ? std::to_string(inRange<int>(v, "camera", 0, 1 << 20)) : v.cast<std::string>();
  if (py::object v = get("threads"); !v.is_none()) k.threads = inRange<int>(v, "threads", L::kThreads);
  k.deepPath = optionalPath(get("output"));
  k.beautyPath = optionalPath(get("beauty"));
  k.reportPath = optionalPath(get("report"));
  k.legacyPath = optionalPath(get("legacy"));
  return k;
}

/// Every output path distinct and in a writable folder, before any work (nothing is created).
void probeOutputs(const Job& job) {
  std::set<std::string> distinct;
  for (const std::string* p : {&job.deepPath, &job.beautyPath, &job.reportPath, &job.legacyPath}) {
    if (p->empty()) continue;
    if (!distinct.insert(*p).second) throw py::value_error("two outputs share the path '" + *p + "'");
    translate(errorClasses().writeError, [&] { AtomicOutputFile probe(*p); });
  }
}

/// Progress lines to the Python callback, and Ctrl-C checked on each one. It captures a
/// borrowed pointer (the caller's argument outlives the render): the renderer copies the
/// std::function on threads that do not hold the GIL, so it must not own a Python reference.
renderer::ProgressCallback progressCallback(const py::object& progress) {
  PyObject* callback = progress.is_none() ? nullptr : progress.ptr();
  return [callback](const std::string& line) {
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (callback) py::handle{callback}(line);
  };
}

/// The job prepared (scene loaded) without the GIL; bad keyword values raise ValueError.
Job prepareWithoutGil(const std::string& input, const Keywords& k) {
  try {
    py::gil_scoped_release release;
    return prepareJob(input, k);
  } catch (const renderer::BadOverride& e) {
    raise(py::handle(PyExc_ValueError), e.what());
  } catch (const Error& e) {
    raise(errorClasses().renderError, e.what());
  }
}

py::object renderScene(const py::object& sceneArg, const py::object& progress, const py::dict& keywords) {
  const std::string input = pathArg(sceneArg);
  if (!std::filesystem::exists(input)) raise(errorClasses().missingFile, input + ": no such file");
  if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
    throw py::type_error("progress must be a callable taking one line of text, or None");
  const Keywords k = parseKeywords(keywords);
  const Clock::time_point start = Clock::now();
  Job job = prepareWithoutGil(input, k);
  probeOutputs(job);
  const double loadSeconds = std::chrono::duration<double>(Clock::now() - start).count();

  renderer::RenderOutputs outputs;
  outputs.deepPath = job.deepPath;
  outputs.attributes = renderer::renderAttributes(job, DEEPREF_VERSION);  // the same header as `deepref render`'s
  outputs.progress = progressCallback(progress);
  renderer::RenderResult result = translate(errorClasses().renderError, [&] {
    py::gil_scoped_release release;
    return renderer::render(job.scene, job.camera, job.options, outputs);
  });
  translate(errorClasses().writeError, [&] {
    py::gil_scoped_release release;
    deep::exr::writeFlat(job.beautyPath, result.beauty, deep::exr::Compression::kZips, outputs.attributes);
    if (!job.legacyPath.empty()) {
      deep::exr::WriteOptions lo;
      lo.writeMaskAndFlags = false;
      deep::exr::writeDeep(job.legacyPath, deep::toLegacy(deep::exr::readDeep(job.deepPath)), lo);
    }
  });
  const double totalSeconds = std::chrono::duration<double>(Clock::now() - start).count();
  const nlohmann::json j = renderer::renderReport(job, result, loadSeconds, totalSeconds, false);
  translate(errorClasses().writeError, [&] { writeText(job.reportPath, j.dump(2) + "\n"); });
  return py::module_::import("json").attr("loads")(j.dump());
}

}  // namespace

void bindRender(py::module_& m) {
  static const char* const kKeywords[] = {"output", "beauty", "report", "legacy", "resolution", "spp_per_cell",
                                          "shading", "shade_at", "camera", "threads", "seed", "shutter",
                                          "max_layers", "max_samples", "cluster", "depth_tolerance",
                                          "normal_angle", "color_tolerance", "max_error", "depth_band",
                                          "motion_segments", "cull_back_faces"};
  m.def(
      "_render",
      [](const py::object& scene, const py::object& progress, const py::kwargs& kwargs) {
        py::dict keywords;
        for (auto item : kwargs) {
          const std::string name = py::str(item.first);
          if (std::find(std::begin(kKeywords), std::end(kKeywords), name) == std::end(kKeywords))
            throw py::type_error("render() got an unexpected keyword argument '" + name + "'");
          keywords[item.first] = item.second;
        }
        return renderScene(scene, progress, keywords);
      },
      py::arg("scene"), py::kw_only(), py::arg("progress") = py::none(), "The native render; use deepref.render().");
  m.attr("_render_keywords") = py::cast(std::vector<std::string>(std::begin(kKeywords), std::end(kKeywords)));
}

}  // namespace deepref::python
