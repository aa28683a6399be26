// glTF `extras` that the renderer understands: {"subdivision": {"scheme":
// "catmark"|"loop", "level": N, "shadingRate": R}} on a mesh or a node turns on
// subdivision for it; "radius" (POINTS) and "width", "taper" (LINES, LINE_STRIP,
// LINE_LOOP) on a mesh size its points and curves (docs/gltf-support.md). Anything
// else in `extras` is the author's business and ignored; a malformed value is an error.
#include <cmath>
#include <sstream>
#include <string>

#include "renderer/scene/gltf_context.h"
#include "renderer/scene/render_limits.h"

namespace deepref::renderer::gltf {

bool readSubdivisionExtras(const Context& ctx, const tinygltf::Value& extras, const std::string& where,
                           SubdivisionSettings& out) {
  if (!extras.IsObject() || !extras.Has("subdivision")) return false;
  const tinygltf::Value& v = extras.Get("subdivision");
  const std::string path = where + ": extras.subdivision";
  if (!v.IsObject()) ctx.fail(path + " must be an object");
  for (const std::string& key : v.Keys())
    if (key != "scheme" && key != "level" && key != "shadingRate")
      ctx.fail(path + ": unknown key '" + key + "' (allowed: scheme, level, shadingRate)");
  if (!v.Has("scheme")) ctx.fail(path + ": needs a \"scheme\" (\"catmark\" or \"loop\")");
  SubdivisionSettings s;
  s.enabled = true;
  const tinygltf::Value& scheme = v.Get("scheme");
  if (!scheme.IsString()) ctx.fail(path + ".scheme must be a string (\"catmark\" or \"loop\")");
  const std::string& name = scheme.Get<std::string>();
  if (name == "catmark") s.scheme = SubdivisionSettings::Scheme::kCatmark;
  else if (name == "loop") s.scheme = SubdivisionSettings::Scheme::kLoop;
  else ctx.fail(path + ".scheme must be \"catmark\" or \"loop\" (got \"" + name + "\")");
  if (v.Has("level") && v.Has("shadingRate")) ctx.fail(path + ": give level or shadingRate, not both");
  if (v.Has("level")) {
    const tinygltf::Value& level = v.Get("level");
    const double l = level.IsNumber() ? level.GetNumberAsDouble() : -1.0;
    if (!level.IsNumber() || l != std::floor(l) || l < 0.0 || l > 10.0)
      ctx.fail(path + ".level must be an integer in [0, 10]");
    s.level = int(l);
  }
  if (v.Has("shadingRate")) {
    const tinygltf::Value& rate = v.Get("shadingRate");
    const double r = rate.IsNumber() ? rate.GetNumberAsDouble() : 0.0;
    if (!rate.IsNumber() || !(r >= 0.01 && r <= 1000.0))
      ctx.fail(path + ".shadingRate must be a number in [0.01, 1000] (pixels)");
    s.shadingRate = float(r);
  }
  out = s;
  return true;
}

namespace {

/// extras[key] as a number in [lo, hi], or `fallback` when absent.
float extrasNumber(const Context& ctx, const tinygltf::Value& extras, const char* key, double lo, double hi,
                   const std::string& where, float fallback) {
  if (!extras.Has(key)) return fallback;
  const tinygltf::Value& v = extras.Get(key);
  const double d = v.IsNumber() ? v.GetNumberAsDouble() : std::nan("");
  if (!v.IsNumber() || !(d >= lo && d <= hi)) {
    std::ostringstream range;
    range << "[" << lo << ", " << hi << "]";
    ctx.fail(where + ": extras." + key + " must be a number in " + range.str());
  }
  return float(d);
}

}  // namespace

void readSizeExtras(const Context& ctx, const tinygltf::Value& extras, const std::string& where, Mesh& mesh) {
  if (!extras.IsObject()) return;
  if (mesh.kind == PrimitiveKind::kPoints) {
    mesh.size = extrasNumber(ctx, extras, "radius", 0.0, limits::kWorldSize, where, mesh.size);
  } else if (mesh.kind == PrimitiveKind::kCurves) {
    mesh.size = extrasNumber(ctx, extras, "width", 0.0, limits::kWorldSize, where, mesh.size);
    mesh.taper = extrasNumber(ctx, extras, "taper", 0.0, 1.0, where, mesh.taper);
  }
}

}  // namespace deepref::renderer::gltf
