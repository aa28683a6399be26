// Render settings: what a render needs that glTF cannot say (resolution, camera
// choice or override, shutter, rays per cell, shading mode, matte objects,
// volumes, subdivision per object, clustering, outputs), read from a JSON file
// (docs/render-settings.md) strictly: an unknown key or a wrong type is an
// error naming the key path and the file, never silently ignored. Also applies
// the settings to a loaded Scene and picks (or frames) the camera.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "deep/cluster.h"
#include "common/error.h"
#include "renderer/scene/gltf_loader.h"
#include "renderer/scene/scene.h"

namespace deepref::renderer {

/// The shading modes a settings file may name (renderer/shade.h parses them into its ShadingMode).
inline const char* const kShadingModeNames[] = {"lambert", "unlit", "normals", "ids"};

/// A camera given in the settings instead of one from the glTF file.
struct CameraOverride {
  bool enabled = false;
  Camera::Type type = Camera::Type::kPerspective;
  glm::vec3 position{0.0f, 0.0f, 5.0f};
  glm::vec3 target{0.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float yfovDegrees = 40.0f;        ///< perspective
  float ymag = 1.0f;                ///< orthographic half height (scene units)
};

/// Subdivision asked for one object: a node name (its instances) or a mesh name.
struct ObjectSubdivision {
  std::string object;
  SubdivisionSettings settings;     ///< enabled = true; displacementTexture resolved by applySettingsToScene
  std::string displacementTexture;  ///< glTF texture name or decimal index, "" = procedural noise
};

struct OutputPaths {
  std::string deep, beauty, preview, report;  ///< paths ("" = not written), relative paths resolved against the settings file
};

struct RenderSettings {
  std::string settingsPath;         ///< file the settings came from ("" = defaults), for messages
  std::string scenePath;            ///< the glTF file (resolved against the settings file's folder)
  std::string gltfScene;            ///< glTF scene name or index, "" = the file's default
  int gltfAnimation = 0;            ///< which glTF animation plays
  int width = 320, height = 240;
  std::string cameraName;           ///< a camera (or camera node) name, or ""
  int cameraIndex = -1;             ///< index into Scene::cameras, or -1
  CameraOverride cameraOverride;
  float apertureRadius = 0.0f;      ///< thin lens radius, scene units; 0 = pinhole
  float focusDistance = 0.0f;       ///< 0 = automatic (target, or the scene bounds' centre)
  float shutterOpen = 0.0f, shutterClose = 0.0f;  ///< animation seconds; equal = no motion blur
  int raysPerCell = 1;              ///< 1..16 rays in each of the 64 subpixel cells
  uint32_t seed = 0;
  std::string shading = "lambert";  ///< one of kShadingModeNames (checked when read)
  std::string shadeAt = "hits";     ///< "hits" or "vertices" (diced meshes shaded at their vertices)
  int maxLayers = 64;               ///< hits collected per ray at most
  std::vector<std::string> matteObjects;  ///< node (instance) or volume names
  std::vector<Volume> volumes;
  std::vector<ObjectSubdivision> subdivision;
  deep::ClusterSettings clustering; ///< its raysPerCell mirrors raysPerCell
  OutputPaths outputs;
  glm::vec4 background{0.0f};       ///< linear premultiplied RGBA behind everything
};

/// Reads a settings file. Throws deepref::Error("<path>: ...") for unreadable
/// files, bad JSON, unknown keys ("unknown key 'resolutoin'"), wrong types or
/// values out of range, naming the key path (e.g. "volumes[1].density").
RenderSettings loadRenderSettings(const std::string& path);

/// Same from JSON text; `path` is used for messages and to resolve relative paths.
RenderSettings parseRenderSettings(const std::string& jsonText, const std::string& path);

/// The loader options the settings ask for (glTF scene and animation).
GltfLoadOptions gltfLoadOptions(const RenderSettings& settings);

/// Applies matte names, volumes (given object ids after the instances') and
/// subdivision per object to `scene`, and checks the camera choice exists.
/// Throws deepref::Error naming the settings file for any unknown name.
void applySettingsToScene(Scene& scene, const RenderSettings& settings);

/// The camera to render with: the override, the named or indexed camera, the
/// scene's first camera, or (none) an automatic framing from +Z of the scene's
/// bounds at the shutter open time (yfov 40 degrees, bounding sphere fitted).
/// The result's aspectRatio is width/height (orthographic xmag = ymag * aspect)
/// and carries the settings' aperture and focus distance.
Camera chooseCamera(const Scene& scene, const RenderSettings& settings, int width, int height);

}  // namespace deepref::renderer
