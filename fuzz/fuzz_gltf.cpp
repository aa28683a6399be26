// libFuzzer target: the glTF loader (renderer::loadGltf, .gltf or .glb by
// content) on arbitrary bytes, as a file in a private scratch folder so that
// relative buffer and image URIs resolve there.
#include <cstddef>
#include <cstdint>
#include <fstream>

#include "common/error.h"
#include "fuzz/fuzz_support.h"
#include "renderer/scene/gltf_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = deepref::fuzz::scratchFolder() + "/input.gltf";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out) std::abort();
  }
  try {
    const deepref::renderer::Scene scene = deepref::renderer::loadGltf(path);
    (void)scene;
  } catch (const deepref::Error&) {
    // rejected cleanly
  }
  return 0;
}
