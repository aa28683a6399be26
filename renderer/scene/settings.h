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

#include "common/error.h"
#include "renderer/scene/render_limits.h"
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

/// Point radius or curve width and taper asked for one object (settings keys `points` and
/// `curves`): a node name (its instances) or a mesh name; negative = not given.
struct ObjectPrimitiveSize {
  std::string object;
  PrimitiveKind kind = PrimitiveKind::kPoints;  ///< kPoints (`points`) or kCurves (`curves`)
  float size = -1.0f;               ///< points: radius; curves: width (every vertex; replaces _RADIUS/_WIDTH and extras)
  float taper = -1.0f;              ///< curves: width at each strand's end as a fraction of its width
};

struct OutputPaths {
  std::string deep, beauty, preview, report;  ///< paths ("" = not written), relative paths resolved against the settings file
};

struct RenderSettings {
  std::string settingsPath;         ///< file the settings came from ("" = defaults), for messages
  std::string scenePath;            ///< the glTF file (resolved against the settings file's folder)
  std::string gltfScene;            ///< glTF scene name or index, "" = the file's default
  int gltfAnimation = 0;            ///< which glTF animation plays
  int width = static_cast<int>(limits::kWidth.def), height = static_cast<int>(limits::kHeight.def);
  /// The camera choice (resolveCamera): a camera name, the name of the node
  /// carrying a camera, or a decimal index into Scene::cameras; "" = the first.
  std::string camera;
  std::string cameraSource;         ///< who chose `camera`, for messages ("" = the settings file)
  CameraOverride cameraOverride;
  float apertureRadius = 0.0f;      ///< thin lens radius, scene units; 0 = pinhole
  float focusDistance = 0.0f;       ///< 0 = automatic (target, or the scene bounds' centre)
  float shutterOpen = 0.0f, shutterClose = 0.0f;  ///< animation seconds; equal = no motion blur
  double fps = limits::kFps.def;    ///< frames per second; used only by --frames (frame F's shutter is F/fps + shutter)
  int raysPerCell = static_cast<int>(limits::kRaysPerCell.def);  ///< rays in each of the 64 subpixel cells
  uint32_t seed = static_cast<uint32_t>(limits::kSeed.def);
  std::string shading = "lambert";  ///< one of kShadingModeNames (checked when read)
  std::string shadeAt = "hits";     ///< "hits" or "vertices" (diced meshes shaded at their vertices)
  int maxLayers = static_cast<int>(limits::kMaxLayers.def);  ///< hits collected per ray at most
  int motionSegments = static_cast<int>(limits::kMotionSegments.def);  ///< deformation motion blur segments
  bool cullBackFaces = true;        ///< back faces of single-sided materials unseen (false: debugging)
  uint64_t maxMemory = 0;  ///< the memory budget in bytes (settings key maxMemory); 0 = not given (common/memory_budget.h)
  std::vector<std::string> matteObjects;  ///< node (instance) or volume names
  std::vector<Volume> volumes;
  /// VDB files may lie outside the settings file's folder (--allow-external-paths; not a settings key).
  bool allowExternalPaths = false;
  std::vector<ObjectSubdivision> subdivision;
  std::vector<ObjectPrimitiveSize> primitiveSizes;  ///< the `points` and `curves` entries, in file order
  ClusterOptions clustering;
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
/// subdivision per object to `scene`. Throws deepref::Error naming the
/// settings file for any unknown name. (The camera is chooseCamera's.)
void applySettingsToScene(Scene& scene, const RenderSettings& settings);

/// The index into scene.cameras that `choice` names, by one rule: the camera of
/// that name, else the camera on the node of that name, else (decimal digits)
/// the index. Throws deepref::Error("<source>: unknown camera '...' (...)")
/// listing the scene's cameras and their nodes otherwise.
size_t resolveCamera(const Scene& scene, const std::string& choice, const std::string& source);

/// The camera choice that forces the automatic framing, whatever cameras the scene has.
inline constexpr const char* kAutoCamera = "auto";

/// The camera to render with: the override, settings.camera (resolveCamera), the
/// scene's first camera, or (none, or settings.camera == "auto") an automatic framing
/// of the scene's bounds at the shutter open time: yfov 40 degrees, the bounding sphere
/// fitted, seen from a three-quarter view above the front (45 degrees round from +Z
/// towards +X, 30 degrees up), so that neither a model in the XZ plane nor one in XY is
/// seen edge-on.
/// The result's aspectRatio is width/height (orthographic xmag = ymag * aspect)
/// and carries the settings' aperture and focus distance.
Camera chooseCamera(const Scene& scene, const RenderSettings& settings, int width, int height);

}  // namespace deepref::renderer
