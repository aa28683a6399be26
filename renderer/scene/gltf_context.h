// Internal to the glTF loader (gltf_*.cpp): the state shared while one file is
// converted (the tinygltf model, the file name for messages, de-duplicated
// warnings) and the validated accessor readers every part of the loader uses.
// Nothing outside renderer/scene includes this header.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "common/error.h"
#include "renderer/scene/scene.h"

namespace deepref::renderer::gltf {

/// Warnings keyed by kind: the first message of each kind is kept, repeats counted.
class Warnings {
 public:
  /// Records `message` under `key` (first one wins; later ones only count).
  void add(const std::string& key, const std::string& message);
  /// The messages in first-seen order, with " (N times)" when repeated.
  std::vector<std::string> finish() const;

 private:
  std::vector<std::string> order_;
  std::map<std::string, std::pair<std::string, int>> byKey_;
};

/// One glTF image as decodeImage() left it: the decoded pixels, taken out of tinygltf's Image.
struct DecodedImage {
  int width = 0, height = 0, component = 0, bits = 0;
  std::vector<unsigned char> pixels;  ///< width * height * component * bits / 8 bytes, rows top to bottom
};

/// tinygltf's image callback (TinyGLTF::SetImageLoader; `user` is a std::vector<DecodedImage>
/// indexed by image): decodes with tinygltf's own loader (stb_image, expanded to RGBA) and
/// moves the pixels out of tinygltf's Image into `user`, so that a decoded image exists once
/// (loadTextures moves it on into the Texture), not as tinygltf's copy plus ours.
bool decodeImage(tinygltf::Image* image, int imageIndex, std::string* err, std::string* warn, int reqWidth,
                 int reqHeight, const unsigned char* bytes, int size, void* user);

struct Context {
  const tinygltf::Model& model;
  std::string file;  ///< the path as given, the prefix of every message
  Warnings warnings;
  bool quantized = false;  ///< KHR_mesh_quantization is used: integer positions, normals, UVs allowed
  std::vector<DecodedImage> images;  ///< per glTF image, from decodeImage (emptied as textures take them)

  /// Throws deepref::Error("<file>: <what>"), `what` escaped (escapeText: names from the file in it cannot break the line).
  [[noreturn]] void fail(const std::string& what) const;
  /// "mesh 'Name'" or "mesh 3" for messages.
  std::string meshLabel(int mesh) const;
  std::string nodeLabel(int node) const;
};

/// Allowed shape of an accessor for one use ("POSITION", "indices", ...).
struct AccessorRule {
  const char* use;
  std::vector<int> types;           ///< TINYGLTF_TYPE_* allowed
  std::vector<int> floatTypes;      ///< component types read as float as they are
  std::vector<int> normalizedTypes; ///< integer component types allowed when normalized
  std::vector<int> integerTypes;    ///< integer component types allowed when not normalized
};

/// A decoded accessor: `count` elements of `components` values each.
struct AccessorValues {
  size_t count = 0;
  int components = 0;
  std::vector<float> values;        ///< count * components, normalisation applied
};

/// Reads accessor `index` (dense data, then sparse substitution) as floats, after
/// checking it against `rule`, every byte range against its buffer view and buffer,
/// and that every value is finite. Throws naming the accessor.
AccessorValues readFloatAccessor(const Context& ctx, int index, const AccessorRule& rule);

/// Reads an index accessor (SCALAR unsigned byte/short/int, not normalized),
/// checking every index is below `vertexCount`. `where` names the user for messages.
std::vector<uint32_t> readIndexAccessor(const Context& ctx, int index, size_t vertexCount,
                                        const std::string& where);

// The loader's parts (each in its own gltf_*.cpp).

/// Decodes every glTF texture (sampler + image) into Scene::textures, same indices;
/// textures used as colour by a material are converted from sRGB to linear.
void loadTextures(Context& ctx, Scene& scene);
/// Every glTF material into Scene::materials, same indices.
void loadMaterials(Context& ctx, Scene& scene);
/// Every glTF mesh's renderable primitives into Scene::meshes; returns, per glTF
/// mesh, the Scene mesh indices of its primitives.
std::vector<std::vector<int>> loadMeshes(Context& ctx, Scene& scene);
/// Reads `extras.subdivision` (gltf_extras.cpp) into `out` and returns true, or
/// returns false when absent; a malformed one throws naming `where` (a mesh or node).
bool readSubdivisionExtras(const Context& ctx, const tinygltf::Value& extras, const std::string& where,
                           SubdivisionSettings& out);
/// Reads a points or curves mesh's `extras.radius` (points) or `extras.width` and
/// `extras.taper` (curves) into mesh.size and mesh.taper (gltf_extras.cpp); a value of the
/// wrong type or out of range throws naming `where`. Other keys are ignored.
void readSizeExtras(const Context& ctx, const tinygltf::Value& extras, const std::string& where, Mesh& mesh);
/// The chosen animation's node channels into Scene::nodes[*].animation.
void loadAnimation(Context& ctx, Scene& scene, int animation);

}  // namespace deepref::renderer::gltf
