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
#include <vector>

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

/// --crop X0,Y0,X1,Y1: pixel columns X0..X1-1 and rows Y0..Y1-1 (half-open, y down from the top row 0).
struct PixelCrop {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// --tile I/N: part I (from 0) of N row bands, rows [floor(I*H/N), floor((I+1)*H/N)).
struct TileChoice {
  int index = 0, count = 1;
};

/// --frames A-B[:STEP]: frames A, A+STEP, ... up to B (inclusive).
struct FrameRange {
  int first = 0, last = 0, step = 1;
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
  std::optional<ShutterInterval> shutter;   ///< --shutter OPEN,CLOSE (with --frames: relative to each frame's time)
  std::optional<double> fps;                ///< --fps X (frames per second of --frames)
  std::optional<PixelCrop> crop;            ///< --crop X0,Y0,X1,Y1
  std::optional<TileChoice> tile;           ///< --tile I/N (not with --crop)
  std::optional<int> maxLayers;             ///< --max-layers N
  std::optional<int> motionSegments;        ///< --motion-segments N
  bool noCullBackFaces = false;             ///< --no-cull-back-faces
  std::optional<int> maxSamples;            ///< --max-samples N
  bool noCluster = false;                   ///< --no-cluster
  std::optional<double> depthTolerance;     ///< --depth-tolerance X
  std::optional<double> normalAngle;        ///< --normal-angle DEGREES
  std::optional<double> colorTolerance;     ///< --color-tolerance X
  std::optional<double> maxError;           ///< --max-error X
  std::optional<double> depthBand;          ///< --depth-band X
  std::optional<std::string> camera;        ///< --camera NAME (name, node name or index); replaces the file's choice
  std::optional<int> threads;               ///< --threads N
  std::optional<std::string> deepPath;      ///< -o, --output
  std::optional<std::string> beautyPath;    ///< --beauty
  std::optional<std::string> previewPath;   ///< --preview
  std::optional<std::string> reportPath;    ///< --report
  std::optional<std::string> legacyPath;    ///< --legacy
  bool allowExternalPaths = false;          ///< --allow-external-paths (the glTF may read files outside its folder)
};

struct RenderJob {
  std::string scenePath;             ///< the glTF file rendered
  Scene scene;
  Camera camera;
  RenderOptions options;
  std::string deepPath, beautyPath, previewPath, reportPath;
  std::string legacyPath;            ///< plain OpenEXR 2.0 form of the deep output; empty = none
  std::array<float, 3> background{0.0f, 0.0f, 0.0f};  ///< linear RGB under the PNG preview
  std::optional<int> frame;          ///< the frame rendered (--frames), its number in the output paths
  double fps = limits::kFps.def;
  /// "fnv1a64:" + 16 hex digits over the input files' bytes and every setting
  /// that shapes a pixel (renderFingerprintText); the same for every part of one image.
  std::string fingerprint;
};

/// What the fingerprint hashes (docs/farm.md): a version line, the size and
/// FNV-1a 64 of each input file (settings file, glTF and its external files),
/// then every pixel-shaping setting, floats printed exactly (%a); no paths, no
/// thread count, no region.
std::string renderFingerprintText(const RenderJob& job, const std::vector<std::string>& inputFiles);
/// The bytes a render holds at once, estimated before it starts: the flat
/// beauty and preview (24 bytes a pixel of the region), one pixel's fragments
/// and samples per running thread (at most the machine's cores) at `layers`
/// hits on every ray, and, unclustered (one sample per fragment), the two row
/// bands of deep samples the streaming writer holds at the same worst case.
/// prepareRenderJob refuses a job over the memory budget with it.
uint64_t renderMemoryEstimate(const RenderOptions& options, uint64_t layers);
/// Hits a ray can have at most: maxLayers, or fewer when the scene has fewer
/// triangles (a ray hits each once); maxLayers when a mesh is subdivided or there are volumes.
uint64_t layersBound(const Scene& scene, int maxLayers);

/// FNV-1a 64-bit of `bytes` (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
/// FNV-1a 64's offset basis: the hash of no bytes, where every hash starts.
constexpr uint64_t kFnv1a64Basis = 0xcbf29ce484222325ull;
uint64_t fnv1a64(const std::string& bytes, uint64_t hash = kFnv1a64Basis);
/// The same over `size` bytes at `bytes`, continuing from `hash` (so a file can be hashed in pieces).
uint64_t fnv1a64(const char* bytes, size_t size, uint64_t hash);

/// Loads `sceneOrSettingsPath` (a .json settings file, else a .gltf/.glb) and
/// resolves every setting. Outputs: an override, then the settings file's
/// (only when -o is not overridden), then names beside the deep output
/// (OUT.beauty.exr, OUT.png, OUT.report.json), the deep output defaulting to
/// the input's stem + ".deep.exr". Throws BadOverride for an override outside
/// its limit, deepref::Error for a bad file, a bad scene or an unknown camera.
/// With `frame`: the shutter is moved to the frame's time (frame / fps seconds
/// later) and every output path has its frame pattern ('#' runs padded to
/// their length, or printf's %d / %0Nd) replaced by the number; a path without
/// one is a BadOverride. Crop or tile: RenderOptions::region (BadOverride when
/// outside the image). The fingerprint is set.
RenderJob prepareRenderJob(const std::string& sceneOrSettingsPath, const RenderOverrides& overrides,
                           std::optional<int> frame = std::nullopt);

/// "X0,Y0,X1,Y1", 0 <= X0 < X1, 0 <= Y0 < Y1 (checked against the image later); BadOverride naming --crop otherwise.
PixelCrop parseCrop(const std::string& text);
/// "I/N", 0 <= I < N; BadOverride naming --tile otherwise.
TileChoice parseTile(const std::string& text);
/// "A-B[:STEP]" or "A", A <= B, STEP >= 1 (negative frames as "-5--1"); BadOverride naming --frames otherwise.
FrameRange parseFrames(const std::string& text);
/// The frame numbers of a range, in order.
std::vector<int> frameNumbers(const FrameRange& range);
/// `pattern` with its frame pattern replaced by `frame`; false when it has none.
bool substituteFrame(const std::string& pattern, int frame, std::string& out);

/// "WxH" (or "WXH") within the resolution limits; BadOverride naming --resolution otherwise.
Resolution parseResolution(const std::string& text);
/// "OPEN,CLOSE", finite, OPEN <= CLOSE, within the shutter limits; BadOverride naming --shutter otherwise.
ShutterInterval parseShutter(const std::string& text);

}  // namespace deepref::renderer
