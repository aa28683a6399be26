// The JSON report of a finished render: what `deepref render` writes beside its
// outputs and what Python's deepref.render returns, in one place so the two can
// never disagree (settings, the part rendered, timings, rays, samples per pixel,
// the integrity error of flatten(deep) against the beauty, outputs, warnings).
#pragma once

#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "renderer/render.h"
#include "renderer/render_job.h"

namespace deepref::renderer {

/// The report of `job` rendered as `result`; `loadSeconds` (scene loading) and
/// `totalSeconds` (the whole command) are the caller's clocks. `withPreview`:
/// the outputs list the PNG preview (the command writes one, Python does not).
nlohmann::json renderReport(const RenderJob& job, const RenderResult& result, double loadSeconds,
                            double totalSeconds, bool withPreview);

/// The header attributes of every file a render writes (deep, beauty), the same from the
/// command and from Python: deepref/version (`version`, the caller's build), deepref/scene,
/// deepref/camera, deepref/renderSettings (every option that shapes the output, as text) and
/// deepref/fingerprint (what `deepref stitch` compares).
std::map<std::string, std::string> renderAttributes(const RenderJob& job, const std::string& version);

}  // namespace deepref::renderer
