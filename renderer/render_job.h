// One render job: a glTF scene or a render-settings file naming one
// (docs/render-settings.md), with overrides in the shape of `deepref render`'s
// flags, turned into everything render() needs: the loaded scene with the
// settings applied, the camera (chosen once, by resolveCamera's one rule), the
// options and the output paths. Precedence: an override, then the settings
// file, then the defaults of renderer/scene/render_limits.h, whose limits every value
// is checked against. `deepref render`, `deepref prove` and the benchmarks all
// prepare their renders here, so they render a scene alike. Prints nothing.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "common/error.h"
#include "renderer/render.h"
#include "renderer/scene/scene.h"

namespace deepref::renderer {

/// An override with a value outside its limit or malformed (the command line
/// reports it as a usage error). The message names the flag, e.g. "option
/// --spp-per-cell wants a whole number from 1 to 255, not '256'".
class BadOverride : public Error {
 public:
  using Error::Error;
};

struct Resolution {
  int width = 0, height = 0;
};

struct ShutterInterval {
  float open = 0.0f, close = 0.0f;  ///< animation seconds, open <= close
};

/// What the command line may set over the settings file; an empty optional
/// keeps the file's value (or the default). Each field is one flag of
/// `deepref render`, named in its comment.
struct RenderOverrides {
  std::optional<Resolution> resolution;     ///< --resolution WxH
  std::optional<int> raysPerCell;           ///< --spp-per-cell N
  std::optional<std::string> shading;       ///< --shading lambert|unlit|normals|ids
  std::optional<std::string> shadeAt;       ///< --shade-at hits|vertices
  std::optional<uint32_t> seed;             ///< --seed N
  std::optional<ShutterInterval> shutter;   ///< --shutter OPEN,CLOSE
  std::optional<int> maxLayers;             ///< --max-layers N
  std::optional<int> maxSamples;            ///< --max-samples N
  bool noCluster = false;                   ///< --no-cluster
  std::optional<double> depthTolerance;     ///< --depth-tolerance X
  std::optional<double> normalAngle;        ///< --normal-angle DEGREES
  std::optional<double> colorTolerance;     ///< --color-tolerance X
  std::optional<std::string> camera;        ///< --camera NAME (name, node name or index); replaces the file's choice
  std::optional<int> threads;               ///< --threads N
  std::optional<std::string> deepPath;      ///< -o, --output
  std::optional<std::string> beautyPath;    ///< --beauty
  std::optional<std::string> previewPath;   ///< --preview
  std::optional<std::string> reportPath;    ///< --report
  std::optional<std::string> legacyPath;    ///< --legacy
};

struct RenderJob {
  std::string scenePath;             ///< the glTF file rendered
  Scene scene;
  Camera camera;
  RenderOptions options;
  std::string deepPath, beautyPath, previewPath, reportPath;
  std::string legacyPath;            ///< plain OpenEXR 2.0 form of the deep output; empty = none
  std::array<float, 3> background{0.0f, 0.0f, 0.0f};  ///< linear RGB under the PNG preview
};

/// Loads `sceneOrSettingsPath` (a .json settings file, else a .gltf/.glb) and
/// resolves every setting. Outputs: an override, then the settings file's
/// (only when -o is not overridden), then names beside the deep output
/// (OUT.beauty.exr, OUT.png, OUT.report.json), the deep output defaulting to
/// the input's stem + ".deep.exr". Throws BadOverride for an override outside
/// its limit, deepref::Error for a bad file, a bad scene or an unknown camera.
RenderJob prepareRenderJob(const std::string& sceneOrSettingsPath, const RenderOverrides& overrides);

/// "WxH" (or "WXH") within the resolution limits; BadOverride naming --resolution otherwise.
Resolution parseResolution(const std::string& text);
/// "OPEN,CLOSE", finite, OPEN <= CLOSE, within the shutter limits; BadOverride naming --shutter otherwise.
ShutterInterval parseShutter(const std::string& text);

}  // namespace deepref::renderer
