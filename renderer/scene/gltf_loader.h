// The glTF 2.0 loader: the only code in deepref that uses tinygltf. It turns a
// .gltf (embedded or external buffers and images) or .glb file into the plain
// Scene of scene.h, validating every index, offset and value on the way, so the
// tracer can trust what it gets. Skins and morph targets are loaded (posed by
// deform.cpp). Features the renderer cannot honour (points and lines, unknown
// optional extensions) are dropped
// with one warning each in Scene::warnings; anything malformed, or a required
// extension we do not know, throws deepref::Error naming the file and element.
#pragma once

#include <string>

#include "common/error.h"
#include "renderer/scene/scene.h"

namespace deepref::renderer {

struct GltfLoadOptions {
  /// Which glTF scene to load: empty = the file's `scene` property (or scene 0);
  /// otherwise a scene name, or a decimal index.
  std::string scene;
  /// Which glTF animation to play (index); the others are ignored with a warning.
  int animation = 0;
  /// Buffers and images may be read from outside the glTF file's own folder tree
  /// (absolute URIs, `../` escapes, symlinks leading out). Off: such a URI is refused
  /// with a message that reveals nothing of the file it names (render --allow-external-paths).
  bool allowExternalPaths = false;
};

/// Loads a .gltf or .glb file (chosen by its content, not its extension).
/// Throws deepref::Error("<path>: <element>: <problem>") for any bad input.
Scene loadGltf(const std::string& path, const GltfLoadOptions& options);

/// Same, with default options (the file's default scene, its first animation).
Scene loadGltf(const std::string& path);

/// The glTF extensions the loader understands (others in extensionsRequired are errors).
bool isSupportedGltfExtension(const std::string& name);

}  // namespace deepref::renderer
