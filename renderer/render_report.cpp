#include "renderer/render_report.h"

#include <sstream>
#include <string>

namespace deepref::renderer {

namespace {

/// The "deepref/renderSettings" attribute: every option that shapes the output.
std::string settingsText(const RenderOptions& o) {
  std::ostringstream text;
  text << "resolution=" << o.width << "x" << o.height << " raysPerCell=" << o.raysPerCell << " seed=" << o.seed
       << " shading=" << shadingModeName(o.shading) << " shadeAt=" << shadeAtName(o.shadeAt)
       << " shutter=" << o.shutter.x << "," << o.shutter.y << " motionSegments=" << o.motionSegments
       << " cullBackFaces=" << (o.cullBackFaces ? "on" : "off") << " cluster=" << (o.cluster.enabled ? "on" : "off")
       << " maxSamples=" << o.cluster.maxSamples << " depthTolerance=" << o.cluster.depthTolerance
       << " normalAngle=" << o.cluster.normalAngleDegrees << " colorTolerance=" << o.cluster.colorTolerance
       << " maxError=" << o.cluster.maxError << " depthBand=" << o.cluster.depthBand
       << " maxLayers=" << o.maxLayers;
  return text.str();
}

}  // namespace

std::map<std::string, std::string> renderAttributes(const RenderJob& job, const std::string& version) {
  return {{"deepref/version", version},
          {"deepref/scene", job.scenePath},
          {"deepref/camera", job.camera.name},
          {"deepref/renderSettings", settingsText(job.options)},
          {"deepref/fingerprint", job.fingerprint}};
}

nlohmann::json renderReport(const RenderJob& job, const RenderResult& result, double loadSeconds,
                            double totalSeconds, bool withPreview) {
  const RenderStats& s = result.stats;
  const RenderOptions& o = job.options;
  nlohmann::json j;
  j["scene"] = job.scenePath;
  j["camera"] = job.camera.name;
  j["resolution"] = {o.width, o.height};
  j["raysPerCell"] = o.raysPerCell;
  j["raysPerPixel"] = 64 * o.raysPerCell;
  j["shading"] = shadingModeName(o.shading);
  j["shadeAt"] = shadeAtName(o.shadeAt);
  j["seed"] = o.seed;
  j["shutter"] = {o.shutter.x, o.shutter.y};
  j["motionSegments"] = o.motionSegments;   // deformation motion blur (docs/render-settings.md)
  j["cullBackFaces"] = o.cullBackFaces;
  const deep::Box2i region = renderRegion(o);
  j["region"] = {{"x0", region.minX}, {"y0", region.minY}, {"x1", region.maxX + 1}, {"y1", region.maxY + 1},
                 {"note", "half-open pixel ranges of the part rendered"}};
  j["fingerprint"] = job.fingerprint;
  if (job.frame) j["frame"] = {{"number", *job.frame}, {"fps", job.fps}};
  j["threads"] = s.threads;
  j["clustering"] = {{"enabled", o.cluster.enabled}, {"maxSamples", o.cluster.maxSamples},
                     {"depthTolerance", o.cluster.depthTolerance}, {"normalAngleDegrees", o.cluster.normalAngleDegrees},
                     {"colorTolerance", o.cluster.colorTolerance},
                     {"maxError", o.cluster.maxError}, {"depthBand", o.cluster.depthBand}};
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
  const double pixels = static_cast<double>(region.width()) * region.height();
  j["samplesPerPixel"] = {{"mean", static_cast<double>(s.deepSamples) / pixels},
                          {"max", s.maxSamplesInPixel},
                          {"histogram", s.samplesPerPixel},
                          {"histogramNote", "entry k = pixels with k samples; the last entry counts pixels with 64 or more"}};
  j["integrity"] = {{"meanAbs", s.integrityMeanAbs},
                    {"maxAbs", s.integrityMaxAbs},
                    {"at", {{"x", s.integrityMaxX}, {"y", s.integrityMaxY}, {"channel", s.integrityMaxChannel}}},
                    {"note", "flatten(deep) against the beauty, over R G B A of every pixel"}};
  j["errorBound"] = {{"bound", o.cluster.maxError},
                     {"achievedMax", s.integrityMaxAbs},
                     {"achievedMean", s.integrityMeanAbs},
                     {"pixelsRefined", s.refinedPixels},
                     {"pixelsRefinedByLevel", {{"tighter4", s.refinedAtLevel[1]}, {"tighter32", s.refinedAtLevel[2]},
                                               {"cellsSplit", s.refinedAtLevel[3]}, {"unclustered", s.refinedAtLevel[4]}}},
                     {"extraSamples", s.extraSamples},
                     {"note", "|flatten(deep) - beauty| <= bound per pixel and channel R G B A; pixels over it were "
                              "clustered again more finely (docs/clustering.md)"}};
  j["outputs"] = {{"deep", job.deepPath}, {"beauty", job.beautyPath}};
  if (withPreview) j["outputs"]["preview"] = job.previewPath;
  j["outputs"]["report"] = job.reportPath;
  if (!job.legacyPath.empty()) j["outputs"]["legacy"] = job.legacyPath;
  j["warnings"] = job.scene.warnings;
  for (const std::string& w : s.warnings) j["warnings"].push_back(w);
  return j;
}

}  // namespace deepref::renderer
