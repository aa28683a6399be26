// libFuzzer target: the strict render-settings loader
// (renderer::parseRenderSettings) on arbitrary text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/error.h"
#include "fuzz/fuzz_support.h"
#include "renderer/scene/settings.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const deepref::renderer::RenderSettings settings =
        deepref::renderer::parseRenderSettings(text, "/nonexistent/fuzz/settings.json");
    (void)settings;
  } catch (const deepref::Error&) {
    // rejected cleanly
  }
  return 0;
}
