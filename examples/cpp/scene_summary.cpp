// scene_summary SCENE.gltf: loads a glTF file with deepref's renderer library
// and prints its meshes, instances, cameras and the camera a render would use.
#include <cstdio>
#include <exception>

#include "common/error.h"
#include "renderer/render.h"
#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/settings.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: scene_summary SCENE.gltf\n");
    return 2;
  }
  try {
    using namespace deepref::renderer;
    const Scene scene = loadGltf(argv[1]);
    RenderSettings settings;
    const Camera camera = chooseCamera(scene, settings, settings.width, settings.height);
    std::printf("%s: %zu meshes, %zu instances, %zu cameras; renders through '%s'\n", argv[1], scene.meshes.size(),
                scene.instances.size(), scene.cameras.size(), camera.name.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "scene_summary: error: %s\n", e.what());
    return 1;
  }
}
