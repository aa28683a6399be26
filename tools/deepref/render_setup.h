// Turning `deepref render`'s command line (and the render-settings file it may
// name) into one RenderJob: the loaded scene, the chosen camera, the render
// options and the output paths. Kept apart from cmd_render.cpp so the
// precedence rules (flags over settings over defaults) live in one place.
#pragma once

#include <array>
#include <string>

#include "renderer/render.h"
#include "renderer/scene/scene.h"
#include "tools/deepref/command_line.h"

namespace deepref::cli {

struct RenderJob {
  std::string scenePath;             ///< the glTF file rendered
  renderer::Scene scene;
  renderer::Camera camera;
  renderer::RenderOptions options;
  std::string deepPath, beautyPath, previewPath, reportPath;
  std::string legacyPath;            ///< plain OpenEXR 2.0 form of the deep output; empty = none
  std::array<float, 3> background{0.0f, 0.0f, 0.0f};  ///< linear RGB under the PNG preview
};

/// Loads the scene and resolves every option. Throws UsageError for malformed
/// flags and deepref::Error for bad scenes or an unknown camera name.
RenderJob prepareRenderJob(const CommandLine& cl);

/// The camera named `nameOrIndex` (a name, or a decimal index) among the scene's
/// cameras; throws deepref::Error listing the available names otherwise.
renderer::Camera findCamera(const renderer::Scene& scene, const std::string& nameOrIndex);

/// "WxH" -> width, height (each 1..65536); UsageError naming the option otherwise.
void parseResolution(const std::string& text, int& width, int& height);
/// "OPEN,CLOSE" with OPEN <= CLOSE, finite; UsageError otherwise.
void parseShutter(const std::string& text, float& open, float& close);

}  // namespace deepref::cli
