// Plain scene data: what the glTF loader (gltf_loader.h) and the render
// settings (settings.h) produce and what the tracer consumes. No tinygltf and
// no Embree types here. Units: scene units (metres in glTF), radians, seconds
// for animation time; colours linear. Object space -> world via node transforms.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "renderer/volume/vdb_grid.h"

namespace deepref::renderer {

/// An image at its source precision: decoded texels are made on lookup (texel()), so a
/// texture costs what its file decodes to (4 bytes a texel for 8-bit RGBA), not 16.
struct Texture {
  std::string name;
  int width = 0, height = 0;
  /// Source texels: RGBA (grey expanded), rows top to bottom (glTF image order),
  /// `bytesPerChannel` 1 or 2 (little-endian), values as stored (sRGB when `srgb`).
  std::vector<uint8_t> bytes;
  int bytesPerChannel = 0;          ///< 0: the texture is `texels` (hand-built, or converted)
  std::vector<glm::vec4> texels;    ///< linear RGBA when bytesPerChannel == 0
  /// Texel `index` (row * width + column) as linear RGBA: sRGB decoded for colour textures.
  glm::vec4 texel(size_t index) const;
  /// width * height when the texture holds that many texels, else 0.
  size_t texelCount() const;
  enum class Wrap { kRepeat, kClamp, kMirror } wrapS = Wrap::kRepeat, wrapT = Wrap::kRepeat;
  bool nearest = false;             ///< magFilter NEAREST; otherwise bilinear
  bool srgb = false;                ///< a colour texture: `bytes` are sRGB, decoded by texel()
};

struct Material {
  std::string name;
  glm::vec4 baseColorFactor{1.0f};  ///< linear RGBA
  int baseColorTexture = -1;        ///< index into Scene::textures, or -1
  int baseColorTexCoord = 0;        ///< which UV set
  glm::mat3 baseColorTransform{1.0f};  ///< KHR_texture_transform: uv' = M * (u, v, 1)
  glm::mat3 emissiveTransform{1.0f};
  glm::vec3 emissiveFactor{0.0f};   ///< linear, KHR_materials_emissive_strength already folded in
  int emissiveTexture = -1;
  int emissiveTexCoord = 0;
  enum class AlphaMode { kOpaque, kMask, kBlend } alphaMode = AlphaMode::kOpaque;
  float alphaCutoff = 0.5f;
  bool doubleSided = false;
};

/// How a mesh is subdivided (renderer/tessellate). Off unless the glTF mesh's or node's
/// `extras.subdivision` (docs/gltf-support.md) or the render settings ask; the settings win.
struct SubdivisionSettings {
  bool enabled = false;
  enum class Scheme { kCatmark, kLoop } scheme = Scheme::kCatmark;
  enum class Boundary { kEdgeOnly, kEdgeAndCorner } boundary = Boundary::kEdgeAndCorner;
  int level = -1;                   ///< fixed refinement level, or -1: chosen from the shading rate
  float shadingRate = 1.0f;         ///< target micropolygon edge length in pixels
  float displacementAmplitude = 0;  ///< along the normal, scene units; 0 = none
  float displacementFrequency = 1;  ///< procedural noise frequency (1/scene units)
  int displacementTexture = -1;     ///< texture index whose red channel displaces, or -1 for noise
};

/// One morph target of a primitive (glTF 2.0 section 3.7.2.2): per-vertex displacements,
/// each empty when the target does not move that attribute.
struct MorphTarget {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
};

/// What a Mesh's indices describe (glTF primitive modes, docs/gltf-support.md).
enum class PrimitiveKind {
  kTriangles,  ///< TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN, or polygons (faceSizes)
  kPoints,     ///< POINTS: one sphere per index, radius Mesh::sizes
  kCurves,     ///< LINES, LINE_STRIP, LINE_LOOP: round linear curves, width Mesh::sizes
};

/// Defaults of the point radius and the curve width (scene units) when neither the
/// render settings, the glTF extras nor a per-vertex attribute give one.
constexpr float kDefaultPointRadius = 0.01f;
constexpr float kDefaultCurveWidth = 0.005f;

/// One glTF primitive (or a polygon mesh from elsewhere), in object space.
struct Mesh {
  std::string name;
  /// Triangles (the default), points or curves. Points: `indices` lists the points' vertices
  /// (faceSizes empty). Curves: `indices` lists each strand's vertices in order, `faceSizes`
  /// the vertices of each strand (>= 2); consecutive vertices of a strand are joined.
  PrimitiveKind kind = PrimitiveKind::kTriangles;
  /// Points: radius per vertex; curves: width (diameter) per vertex; empty: `size` for all.
  std::vector<float> sizes;
  float size = 0.0f;                ///< points: radius, curves: width, for every vertex when `sizes` is empty
  float taper = 1.0f;               ///< curves: width at each strand's last vertex as a fraction of its width
  bool closedCurves = false;        ///< curves: every strand is a loop (LINE_LOOP), last vertex joined to the first
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;   ///< per vertex, or empty (flat shading from the geometry)
  std::vector<glm::vec2> uv0, uv1;  ///< per vertex, or empty
  std::vector<glm::vec4> colors;    ///< per vertex linear RGBA (COLOR_0), or empty
  std::vector<uint32_t> indices;    ///< faceSizes.empty(): triangles, 3 per face; else polygon vertex lists
  std::vector<uint32_t> faceSizes;  ///< vertices per face, empty for a pure triangle list
  /// Optional edge creases for subdivision: pairs of vertex indices and a sharpness each.
  std::vector<uint32_t> creaseEdges;
  std::vector<float> creaseWeights;
  int material = -1;                ///< index into Scene::materials, -1 = glTF's default material (white)
  SubdivisionSettings subdivision;
  std::vector<MorphTarget> morphTargets;  ///< empty: no morphing
  std::vector<float> morphWeights;  ///< the glTF mesh's default weights (one per target, or empty = all 0)
  /// Skinning (glTF 2.0 section 3.7.3): every JOINTS_n/WEIGHTS_n set, `influences` (4 per set)
  /// joint indices (into the skin's joint list) and weights per vertex; empty when not skinned.
  int influences = 0;
  std::vector<uint32_t> skinJoints;
  std::vector<float> skinWeights;
  /// Deformation motion blur (posedScene with segments): positions, and normals when the mesh
  /// has them, at evenly spaced shutter fractions 0..1, step by step; step 0 equals `positions`.
  /// Empty: the mesh is still (Embree interpolates linearly between steps).
  std::vector<std::vector<glm::vec3>> motionPositions, motionNormals;
  int sourceMesh = -1;              ///< glTF mesh index it came from, or -1
  int sourcePrimitive = -1;         ///< primitive index within that glTF mesh, or -1
};

enum class Interpolation { kLinear, kStep, kCubicSpline };

/// Keyframes of one node property (translation, rotation or scale).
struct AnimationChannel {
  enum class Path { kTranslation, kRotation, kScale } path = Path::kTranslation;
  Interpolation interpolation = Interpolation::kLinear;
  std::vector<float> times;         ///< seconds, increasing
  /// Values: vec4 per key (xyz for T/S, quaternion xyzw for R). For cubic
  /// spline, 3 per key: in-tangent, value, out-tangent (glTF order).
  std::vector<glm::vec4> values;
};

/// Keyframes of a node's morph weights: `count` weights per key (3 * count per key for
/// cubic spline: in-tangents, values, out-tangents).
struct WeightChannel {
  Interpolation interpolation = Interpolation::kLinear;
  std::vector<float> times;         ///< seconds, increasing; empty = not animated
  size_t count = 0;
  std::vector<float> values;
};

/// A glTF skin: the joints (nodes) and their inverse bind matrices (identity when the
/// file gives none). A skinned vertex is placed in world space by the joints alone.
struct Skin {
  std::string name;
  std::vector<int> joints;
  std::vector<glm::mat4> inverseBindMatrices;
};

struct Node {
  std::string name;
  int parent = -1;
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  ///< w, x, y, z (GLM order)
  glm::vec3 scale{1.0f};
  bool hasMatrix = false;           ///< glTF "matrix" form: static, not animatable
  glm::mat4 matrix{1.0f};
  std::vector<AnimationChannel> animation;
  std::vector<float> weights;       ///< the node's morph weights (override the mesh's), or empty
  WeightChannel weightAnimation;    ///< animated morph weights, if times is not empty
};

/// A mesh placed in the world by a node. One instance = one object id.
struct Instance {
  std::string name;                 ///< node name, or "node<N>" (what settings refer to)
  int mesh = -1;                    ///< index into Scene::meshes
  int node = -1;                    ///< index into Scene::nodes (its world transform, animated)
  /// The loader numbers objects from 1 (0 means "no object"); a render job replaces
  /// these by the hash of the object name (renderer/object_ids.h).
  uint32_t objectId = 0;
  bool matte = false;               ///< a holdout: written with the matte flag
  int skin = -1;                    ///< index into Scene::skins: posed by joints, the node's transform ignored
  /// The object's name in the id manifest, unique in the scene: the node name, or
  /// its node path where the name is missing or repeated (docs/gltf-support.md); "" = `name`.
  std::string objectName{};
};

struct Camera {
  std::string name;
  enum class Type { kPerspective, kOrthographic } type = Type::kPerspective;
  float yfov = 0.8f;                ///< radians (perspective)
  float aspectRatio = 0.0f;         ///< 0 = from the resolution
  float xmag = 1.0f, ymag = 1.0f;   ///< half extents (orthographic)
  float znear = 0.01f, zfar = 1e6f;
  int node = -1;                    ///< camera's node (looks down its -Z), or -1 with `transform`
  glm::mat4 transform{1.0f};        ///< camera-to-world when node == -1
  float apertureRadius = 0.0f;      ///< thin lens radius, scene units; 0 = pinhole
  float focusDistance = 1.0f;       ///< along the view axis
};

struct Light {
  std::string name;
  enum class Type { kDirectional, kPoint, kSpot } type = Type::kDirectional;
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
  float range = 0.0f;               ///< 0 = infinite
  float innerConeAngle = 0.0f, outerConeAngle = 0.7853982f;
  int node = -1;                    ///< light's node (points down its -Z), or -1 with `transform`
  glm::mat4 transform{1.0f};
};

/// A volume from the render settings (glTF has none): a homogeneous box or
/// sphere, or an OpenVDB grid (docs/volumes.md).
struct Volume {
  std::string name;
  enum class Shape { kBox, kSphere, kVdb } shape = Shape::kBox;
  glm::vec3 boxMin{-1.0f}, boxMax{1.0f};  ///< world space (box)
  glm::vec3 center{0.0f};                 ///< world space (sphere)
  float radius = 1.0f;
  float density = 1.0f;             ///< extinction per scene unit: alpha over length L is 1 - exp(-density L)
  glm::vec3 color{1.0f};            ///< emitted/scattered colour per unit alpha (unlit)
  uint32_t objectId = 0;
  bool matte = false;
  std::string objectName;           ///< name in the id manifest ("" = `name`; see Instance::objectName)

  // kVdb only. `density` scales the grid's values (extinction per scene unit =
  // value * density); `color` is the single-scattering albedo, `emission` the
  // emitted colour per unit alpha.
  std::string vdbPath;              ///< resolved against the settings file's folder
  std::string gridName = "density";
  float step = 0.0f;                ///< march step along a ray, scene units; 0 = half the smallest world voxel edge
  glm::vec3 emission{0.0f};
  glm::mat4 transform{1.0f};        ///< local (the grid's world) to scene world, at shutter open
  glm::mat4 transformClose{1.0f};   ///< at shutter close (linear between, as Embree's instance motion)
  std::shared_ptr<const volume::VdbGrid> grid;  ///< loaded by applySettingsToScene
};

struct Scene {
  std::string sourcePath;           ///< file it was loaded from, for messages
  /// Files the glTF refers to (external buffers and images), resolved against its folder, in file order.
  std::vector<std::string> externalFiles;
  std::string sceneName;            ///< the glTF scene chosen (name, or "scene<N>")
  std::vector<Texture> textures;
  std::vector<Material> materials;
  std::vector<Mesh> meshes;
  std::vector<Node> nodes;
  std::vector<Skin> skins;
  std::vector<Instance> instances;
  std::vector<Camera> cameras;
  std::vector<Light> lights;
  std::vector<Volume> volumes;
  std::vector<std::string> warnings; ///< one per ignored feature, already de-duplicated

  /// World transform of `node` at animation time `t` (seconds): parents first,
  /// each node's animated TRS (or static matrix). Implemented in animation.cpp.
  glm::mat4 worldTransform(int node, float t) const;
  /// True if `node` or any ancestor is animated (so it needs motion blur).
  bool isAnimated(int node) const;
  /// The [start, end] time range of all animation channels ({0,0} if none).
  glm::vec2 animationRange() const;
  /// True if `instance` changes shape over time or by weights (skin or morph targets).
  bool deforms(const Instance& instance) const;
  /// True if `instance` deforms differently at different times (animated joints or weights).
  bool deformsOverTime(const Instance& instance) const;
  /// The morph weights of `instance` at time `t`: animated, else the node's, else the mesh's.
  std::vector<float> morphWeights(const Instance& instance, float t) const;
  /// Vertex positions and normals of `instance` at time `t` (deform.cpp): morph targets,
  /// then the skin. Skinned vertices are in world space, the others in object space.
  void deformedVertices(const Instance& instance, float t, std::vector<glm::vec3>& positions,
                        std::vector<glm::vec3>& normals) const;
  /// Local (parent-relative) transform of `node` at time `t`: its animated TRS or its matrix.
  glm::mat4 localTransform(int node, float t) const;
  /// World-space axis-aligned bounds of every instance at time `t`; returns false
  /// (and leaves lo/hi alone) when the scene has no vertices.
  bool worldBounds(float t, glm::vec3& lo, glm::vec3& hi) const;
};

/// A copy of `scene` with every deforming instance given its own mesh posed at time `t`
/// (skinned ones in world space, their node dropped). Scenes without deformers are copied as they are.
Scene posedScene(const Scene& scene, float t);
/// posedScene at `shutter.x`, and every instance that deforms over [open, close] (animated
/// joints or weights, close > open) also posed at `segments` + 1 evenly spaced times
/// (Mesh::motionPositions/motionNormals) for deformation motion blur. Meshes marked for
/// subdivision keep the shutter-open pose only (they are diced once; docs/gltf-support.md).
Scene posedScene(const Scene& scene, glm::vec2 shutter, int segments);

/// The sRGB transfer function's inverse (IEC 61966-2-1), for one channel in [0, 1].
float srgbToLinear(float c);

/// Value of one animation channel at time `t` (seconds), per the glTF spec:
/// clamped to the first/last key outside the keys; rotations are unit quaternions (xyzw).
glm::vec4 sampleChannel(const AnimationChannel& channel, float t);

}  // namespace deepref::renderer
