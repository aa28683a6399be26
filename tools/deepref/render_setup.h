// `deepref render` as a function on its parsed arguments (cmd_render.cpp), so
// that `deepref prove` renders its scenes in-process exactly as the command
// does. The job itself (settings file, overrides, limits, camera) is
// renderer/render_job.h's; this is only the command's glue: printing, the
// PNG preview, the legacy form and the report.
#pragma once

#include <optional>
#include <string>

#include "renderer/render_job.h"

namespace deepref::cli {

/// `deepref render`'s arguments: SCENE, the flags that override the settings, --quiet.
struct RenderCommandArgs {
  std::string input;                    ///< SCENE: a .gltf/.glb or a render-settings .json
  renderer::RenderOverrides overrides;  ///< every other flag but --quiet and --frames
  std::optional<renderer::FrameRange> frames;  ///< --frames A-B[:STEP]: one render per frame
  bool quiet = false;                   ///< --quiet: no progress lines
};

/// Prepares the job, renders, writes every output and prints what it wrote.
/// Throws UsageError for an override outside its limit or one path given for
/// two outputs, deepref::Error for everything else; returns 0.
int renderCommand(const RenderCommandArgs& args);

}  // namespace deepref::cli
