// glTF textures and materials to Scene textures and materials. Images come
// decoded by tinygltf's stb_image loader (expanded to RGBA, 8 or 16 bits per
// channel) through decodeImage, which takes the pixels out of tinygltf's model,
// and are kept at that precision: colour textures (base colour, emissive) are
// decoded from sRGB to linear on lookup (Texture::texel).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "renderer/scene/gltf_context.h"

namespace deepref::renderer::gltf {
namespace {

Texture::Wrap wrapMode(const Context& ctx, int mode, int sampler) {
  switch (mode) {
    case TINYGLTF_TEXTURE_WRAP_REPEAT: return Texture::Wrap::kRepeat;
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE: return Texture::Wrap::kClamp;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT: return Texture::Wrap::kMirror;
  }
  ctx.fail("sampler " + std::to_string(sampler) + ": invalid wrap mode " + std::to_string(mode));
}

void checkTextureInfo(const Context& ctx, const tinygltf::TextureInfo& info, const std::string& where) {
  if (info.index < 0) return;
  if (size_t(info.index) >= ctx.model.textures.size())
    ctx.fail(where + ": texture " + std::to_string(info.index) + " does not exist (" +
             std::to_string(ctx.model.textures.size()) + " textures)");
  if (info.texCoord < 0 || info.texCoord > 1)
    ctx.fail(where + ": texCoord " + std::to_string(info.texCoord) + " is not supported (only 0 and 1)");
}

/// A number array of `n` entries from a KHR_texture_transform object, or `fallback`.
std::vector<float> transformNumbers(const Context& ctx, const tinygltf::Value& ext, const char* key, size_t n,
                                    std::vector<float> fallback, const std::string& where) {
  if (!ext.Has(key)) return fallback;
  const tinygltf::Value& v = ext.Get(key);
  std::vector<float> out;
  if (n == 1 && v.IsNumber()) out.push_back(float(v.GetNumberAsDouble()));
  for (size_t i = 0; v.IsArray() && i < v.ArrayLen(); ++i)
    if (v.Get(int(i)).IsNumber()) out.push_back(float(v.Get(int(i)).GetNumberAsDouble()));
  if (out.size() != n || (v.IsArray() && v.ArrayLen() != n))
    ctx.fail(where + ": KHR_texture_transform " + key + " must be " + (n == 1 ? "a number" : std::to_string(n) + " numbers"));
  for (float x : out)
    if (!std::isfinite(x)) ctx.fail(where + ": KHR_texture_transform " + key + " is not finite");
  return out;
}

/// KHR_texture_transform on a texture reference: uv' = T * R * S * (u, v, 1) with the
/// extension's offset, rotation (radians, counter-clockwise in UV) and scale; its
/// texCoord, when given, overrides the reference's.
void readTextureTransform(const Context& ctx, const tinygltf::TextureInfo& info, const std::string& where,
                          glm::mat3& transform, int& texCoord) {
  auto it = info.extensions.find("KHR_texture_transform");
  if (it == info.extensions.end()) return;
  const tinygltf::Value& ext = it->second;
  const std::vector<float> offset = transformNumbers(ctx, ext, "offset", 2, {0.0f, 0.0f}, where);
  const float rotation = transformNumbers(ctx, ext, "rotation", 1, {0.0f}, where)[0];
  const std::vector<float> scale = transformNumbers(ctx, ext, "scale", 2, {1.0f, 1.0f}, where);
  const float c = std::cos(rotation), s = std::sin(rotation);
  // Columns (GLM): u' = ox + c sx u + s sy v, v' = oy - s sx u + c sy v.
  transform = glm::mat3(glm::vec3(c * scale[0], -s * scale[0], 0.0f), glm::vec3(s * scale[1], c * scale[1], 0.0f),
                        glm::vec3(offset[0], offset[1], 1.0f));
  if (ext.Has("texCoord")) {
    const tinygltf::Value& t = ext.Get("texCoord");
    if (!t.IsInt() || t.Get<int>() < 0 || t.Get<int>() > 1)
      ctx.fail(where + ": KHR_texture_transform texCoord must be 0 or 1");
    texCoord = t.Get<int>();
  }
}

/// `img`'s pixels into `tex` as RGBA at the source precision (grey expanded): moved when
/// they are RGBA already and no later texture uses the image, else copied.
void takePixels(const Context& ctx, const std::string& iwho, DecodedImage& img, bool lastUser, Texture& tex) {
  const int comps = img.component;
  const int bytesPer = img.bits == 16 ? 2 : img.bits == 8 ? 1 : 0;
  if (comps < 1 || comps > 4 || bytesPer == 0)
    ctx.fail(iwho + ": unsupported pixel layout (" + std::to_string(comps) + " channels, " +
             std::to_string(img.bits) + " bits)");
  const size_t pixels = size_t(img.width) * size_t(img.height);
  if (img.pixels.size() < pixels * size_t(comps * bytesPer))
    ctx.fail(iwho + ": pixel data is shorter than " + std::to_string(img.width) + "x" + std::to_string(img.height) +
             "x" + std::to_string(comps));
  const size_t b = size_t(bytesPer);
  tex.bytesPerChannel = bytesPer;
  if (comps == 4 && lastUser) {
    img.pixels.resize(pixels * 4 * b);
    tex.bytes.swap(img.pixels);  // one decoded copy: tinygltf's buffer becomes the texture's
    return;
  }
  tex.bytes.assign(pixels * 4 * b, 0xff);
  for (size_t i = 0; i < pixels; ++i) {
    const unsigned char* src = &img.pixels[i * size_t(comps) * b];
    unsigned char* dst = &tex.bytes[i * 4 * b];
    const int grey = comps <= 2 ? 1 : 0;  // grey (+ alpha): R = G = B
    for (int c = 0; c < 3; ++c) std::memcpy(dst + size_t(c) * b, src + size_t(grey ? 0 : std::min(c, comps - 1)) * b, b);
    if (comps == 2 || comps == 4) std::memcpy(dst + 3 * b, src + size_t(comps - 1) * b, b);
  }
  if (lastUser) std::vector<unsigned char>().swap(img.pixels);
}

std::string materialLabel(const Context& ctx, size_t m) {
  const std::string& name = ctx.model.materials[m].name;
  return name.empty() ? "material " + std::to_string(m) : "material " + std::to_string(m) + " '" + name + "'";
}

}  // namespace

bool decodeImage(tinygltf::Image* image, int imageIndex, std::string* err, std::string* warn, int reqWidth,
                 int reqHeight, const unsigned char* bytes, int size, void* user) {
  if (!tinygltf::LoadImageData(image, imageIndex, err, warn, reqWidth, reqHeight, bytes, size, nullptr)) return false;
  auto& store = *static_cast<std::vector<DecodedImage>*>(user);
  if (imageIndex < 0) return true;
  if (store.size() <= size_t(imageIndex)) store.resize(size_t(imageIndex) + 1);
  DecodedImage& d = store[size_t(imageIndex)];
  d.width = image->width;
  d.height = image->height;
  d.component = image->component;
  d.bits = image->bits;
  d.pixels.swap(image->image);
  std::vector<unsigned char>().swap(image->image);
  return true;
}

void loadTextures(Context& ctx, Scene& scene) {
  const tinygltf::Model& model = ctx.model;
  std::set<int> colour;
  for (size_t m = 0; m < model.materials.size(); ++m) {
    const tinygltf::Material& mat = model.materials[m];
    checkTextureInfo(ctx, mat.pbrMetallicRoughness.baseColorTexture, materialLabel(ctx, m) + " baseColorTexture");
    checkTextureInfo(ctx, mat.emissiveTexture, materialLabel(ctx, m) + " emissiveTexture");
    if (mat.pbrMetallicRoughness.baseColorTexture.index >= 0)
      colour.insert(mat.pbrMetallicRoughness.baseColorTexture.index);
    if (mat.emissiveTexture.index >= 0) colour.insert(mat.emissiveTexture.index);
  }

  for (size_t t = 0; t < model.textures.size(); ++t) {
    const tinygltf::Texture& gt = model.textures[t];
    const std::string who = "texture " + std::to_string(t);
    Texture tex;
    tex.name = gt.name;
    if (gt.sampler >= 0) {
      if (size_t(gt.sampler) >= model.samplers.size())
        ctx.fail(who + ": sampler " + std::to_string(gt.sampler) + " does not exist");
      const tinygltf::Sampler& s = model.samplers[size_t(gt.sampler)];
      tex.wrapS = wrapMode(ctx, s.wrapS, gt.sampler);
      tex.wrapT = wrapMode(ctx, s.wrapT, gt.sampler);
      tex.nearest = s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
    }
    if (gt.source < 0) {
      // A texture whose image comes only from an extension (e.g. KHR_texture_basisu).
      ctx.warnings.add(who, who + " has no image we can decode; it is ignored (treated as white)");
      tex.width = tex.height = 1;
      tex.texels.assign(1, glm::vec4(1.0f));
      scene.textures.push_back(std::move(tex));
      continue;
    }
    if (size_t(gt.source) >= model.images.size())
      ctx.fail(who + ": image " + std::to_string(gt.source) + " does not exist (" +
               std::to_string(model.images.size()) + " images)");
    const tinygltf::Image& img = model.images[size_t(gt.source)];
    const std::string iwho = "image " + std::to_string(gt.source) + (img.uri.empty() || img.uri.rfind("data:", 0) == 0
                                                                        ? std::string()
                                                                        : " ('" + img.uri + "')");
    if (tex.name.empty()) tex.name = img.name.empty() ? "texture" + std::to_string(t) : img.name;
    DecodedImage* decoded = size_t(gt.source) < ctx.images.size() ? &ctx.images[size_t(gt.source)] : nullptr;
    if (decoded == nullptr || decoded->width <= 0 || decoded->height <= 0 || decoded->pixels.empty())
      ctx.fail(iwho + ": could not be decoded (no pixel data)");
    tex.width = decoded->width;
    tex.height = decoded->height;
    tex.srgb = colour.count(int(t)) != 0;
    const bool lastUser = std::none_of(model.textures.begin() + std::ptrdiff_t(t) + 1, model.textures.end(),
                                       [&](const tinygltf::Texture& o) { return o.source == gt.source; });
    takePixels(ctx, iwho, *decoded, lastUser, tex);
    scene.textures.push_back(std::move(tex));
  }
}

void loadMaterials(Context& ctx, Scene& scene) {
  for (size_t m = 0; m < ctx.model.materials.size(); ++m) {
    const tinygltf::Material& gm = ctx.model.materials[m];
    const std::string who = materialLabel(ctx, m);
    Material mat;
    mat.name = gm.name.empty() ? "material" + std::to_string(m) : gm.name;
    const auto& pbr = gm.pbrMetallicRoughness;
    if (pbr.baseColorFactor.size() != 4) ctx.fail(who + ": baseColorFactor must have 4 numbers");
    for (int c = 0; c < 4; ++c) mat.baseColorFactor[c] = float(pbr.baseColorFactor[size_t(c)]);
    mat.baseColorTexture = pbr.baseColorTexture.index;
    mat.baseColorTexCoord = pbr.baseColorTexture.texCoord;
    if (!gm.emissiveFactor.empty()) {
      if (gm.emissiveFactor.size() != 3) ctx.fail(who + ": emissiveFactor must have 3 numbers");
      for (int c = 0; c < 3; ++c) mat.emissiveFactor[c] = float(gm.emissiveFactor[size_t(c)]);
    }
    auto strength = gm.extensions.find("KHR_materials_emissive_strength");
    if (strength != gm.extensions.end() && strength->second.Has("emissiveStrength")) {
      const tinygltf::Value& v = strength->second.Get("emissiveStrength");
      if (!v.IsNumber() || v.GetNumberAsDouble() < 0)
        ctx.fail(who + ": KHR_materials_emissive_strength emissiveStrength must be a number >= 0");
      mat.emissiveFactor *= float(v.GetNumberAsDouble());
    }
    mat.emissiveTexture = gm.emissiveTexture.index;
    mat.emissiveTexCoord = gm.emissiveTexture.texCoord;
    readTextureTransform(ctx, pbr.baseColorTexture, who + " baseColorTexture", mat.baseColorTransform,
                         mat.baseColorTexCoord);
    readTextureTransform(ctx, gm.emissiveTexture, who + " emissiveTexture", mat.emissiveTransform,
                         mat.emissiveTexCoord);
    if (gm.alphaMode == "OPAQUE") mat.alphaMode = Material::AlphaMode::kOpaque;
    else if (gm.alphaMode == "MASK") mat.alphaMode = Material::AlphaMode::kMask;
    else if (gm.alphaMode == "BLEND") mat.alphaMode = Material::AlphaMode::kBlend;
    else ctx.fail(who + ": unknown alphaMode '" + gm.alphaMode + "'");
    mat.alphaCutoff = float(gm.alphaCutoff);
    if (!(mat.alphaCutoff >= 0.0f)) ctx.fail(who + ": alphaCutoff must be >= 0");
    mat.doubleSided = gm.doubleSided;
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(mat.baseColorFactor[c])) ctx.fail(who + ": baseColorFactor is not finite");
    scene.materials.push_back(std::move(mat));
  }
}

}  // namespace deepref::renderer::gltf
