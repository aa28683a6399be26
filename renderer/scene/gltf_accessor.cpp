// Validated reading of glTF accessors: component types, normalisation (glTF 2.0
// section 3.11), byteStride, byteOffset, sparse substitution, and bounds checks
// of every byte range against its buffer view and buffer before any read.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "renderer/scene/gltf_context.h"

namespace deepref::renderer::gltf {

void Warnings::add(const std::string& key, const std::string& message) {
  auto it = byKey_.find(key);
  if (it != byKey_.end()) {
    ++it->second.second;
    return;
  }
  byKey_.emplace(key, std::make_pair(message, 1));
  order_.push_back(key);
}

std::vector<std::string> Warnings::finish() const {
  std::vector<std::string> out;
  for (const std::string& key : order_) {
    const auto& entry = byKey_.at(key);
    out.push_back(entry.second > 1 ? entry.first + " (" + std::to_string(entry.second) + " times)"
                                   : entry.first);
  }
  return out;
}

void Context::fail(const std::string& what) const { throw Error(file + ": " + escapeText(what)); }

std::string Context::meshLabel(int mesh) const {
  const std::string& name = model.meshes.at(size_t(mesh)).name;
  return name.empty() ? "mesh " + std::to_string(mesh) : "mesh " + quotedName(name);
}

std::string Context::nodeLabel(int node) const {
  const std::string& name = model.nodes.at(size_t(node)).name;
  return name.empty() ? "node " + std::to_string(node) : "node " + std::to_string(node) + " " + quotedName(name);
}

namespace {

const char* typeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
  }
  return "unknown type";
}

bool contains(const std::vector<int>& list, int v) {
  return std::find(list.begin(), list.end(), v) != list.end();
}

/// One component at `p` as a double, normalised per the spec when asked.
double readComponent(const unsigned char* p, int componentType, bool normalized) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v; std::memcpy(&v, p, 1);
      return normalized ? std::max(double(v) / 127.0, -1.0) : double(v);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      uint8_t v; std::memcpy(&v, p, 1);
      return normalized ? double(v) / 255.0 : double(v);
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v; std::memcpy(&v, p, 2);
      return normalized ? std::max(double(v) / 32767.0, -1.0) : double(v);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v; std::memcpy(&v, p, 2);
      return normalized ? double(v) / 65535.0 : double(v);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v; std::memcpy(&v, p, 4);
      return double(v);
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v; std::memcpy(&v, p, 4);
      return double(v);
    }
  }
  return 0.0;
}

/// The bytes of buffer view `view` after checking it lies inside its buffer.
const unsigned char* viewBytes(const Context& ctx, int view, const std::string& who, size_t& length) {
  const tinygltf::Model& m = ctx.model;
  if (view < 0 || size_t(view) >= m.bufferViews.size())
    ctx.fail(who + ": bufferView " + std::to_string(view) + " does not exist (" +
             std::to_string(m.bufferViews.size()) + " buffer views)");
  const tinygltf::BufferView& bv = m.bufferViews[size_t(view)];
  if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size())
    ctx.fail("bufferView " + std::to_string(view) + ": buffer " + std::to_string(bv.buffer) +
             " does not exist");
  const tinygltf::Buffer& buf = m.buffers[size_t(bv.buffer)];
  if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset)
    ctx.fail("bufferView " + std::to_string(view) + ": bytes [" + std::to_string(bv.byteOffset) + ", " +
             std::to_string(bv.byteOffset + bv.byteLength) + ") lie beyond buffer " +
             std::to_string(bv.buffer) + " (" + std::to_string(buf.data.size()) + " bytes)");
  length = bv.byteLength;
  return buf.data.data() + bv.byteOffset;
}

/// Checks that `count` elements of `elementSize` bytes at `offset` with `stride` fit in `length`.
void checkRange(const Context& ctx, const std::string& who, size_t offset, size_t stride,
                size_t count, size_t elementSize, size_t length, int view) {
  const size_t need = count == 0 ? 0 : offset + stride * (count - 1) + elementSize;
  if (count > 0 && (offset > length || need > length || (count - 1) > (length / std::max<size_t>(stride, 1))))
    ctx.fail(who + ": needs bytes [" + std::to_string(offset) + ", " + std::to_string(need) +
             ") but bufferView " + std::to_string(view) + " has " + std::to_string(length));
}

/// The accessor `index` after checking it exists and that its type and component type suit `rule`.
const tinygltf::Accessor& checkedAccessor(const Context& ctx, int index, const AccessorRule& rule,
                                          const std::string& who) {
  const tinygltf::Model& m = ctx.model;
  if (index < 0 || size_t(index) >= m.accessors.size())
    ctx.fail(std::string(rule.use) + ": " + who + " does not exist (" +
             std::to_string(m.accessors.size()) + " accessors)");
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  if (!contains(rule.types, a.type))
    ctx.fail(who + ": type " + typeName(a.type) + " is not allowed for " + rule.use);
  const int ct = a.componentType;
  const bool asFloat = contains(rule.floatTypes, ct);
  const bool asNormalized = a.normalized && contains(rule.normalizedTypes, ct);
  const bool asInteger = !a.normalized && contains(rule.integerTypes, ct);
  if (!asFloat && !asNormalized && !asInteger)
    ctx.fail(who + ": componentType " + std::to_string(ct) + (a.normalized ? " (normalized)" : "") +
             " is not allowed for " + rule.use);
  if (a.count == 0) ctx.fail(who + ": count is 0");
  return a;
}

/// How one accessor's elements are laid out, and where its values go.
struct ElementReader {
  const tinygltf::Accessor& a;
  size_t comps, compSize, elementSize;
  std::vector<float>& values;

  /// `count` elements from `base`, `stride` bytes apart, to element firstOut + i (or targets[i]).
  void read(const unsigned char* base, size_t stride, size_t count, size_t firstOut,
            const std::vector<uint32_t>* targets) const {
    for (size_t i = 0; i < count; ++i) {
      const size_t dst = targets ? (*targets)[i] : firstOut + i;
      for (size_t c = 0; c < comps; ++c)
        values[dst * comps + c] = float(readComponent(base + i * stride + c * compSize, a.componentType, a.normalized));
    }
  }
};

/// The sparse substitution of accessor `a` (glTF 2.0 section 3.6.2.3), checked, over `reader.values`.
void readSparse(const Context& ctx, const tinygltf::Accessor& a, const std::string& who, const ElementReader& reader) {
  const auto& sp = a.sparse;
  const std::string swho = who + " (sparse)";
  if (sp.count < 1 || size_t(sp.count) > a.count)
    ctx.fail(swho + ": count " + std::to_string(sp.count) + " is not in 1.." + std::to_string(a.count));
  const int ict = sp.indices.componentType;
  if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    ctx.fail(swho + ": indices componentType " + std::to_string(ict) + " is not an unsigned integer type");
  size_t ilen = 0, vlen = 0;
  const unsigned char* ib = viewBytes(ctx, sp.indices.bufferView, swho + " indices", ilen);
  const unsigned char* vb = viewBytes(ctx, sp.values.bufferView, swho + " values", vlen);
  const size_t isize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(ict)));
  if (sp.indices.byteOffset < 0 || sp.values.byteOffset < 0) ctx.fail(swho + ": negative byteOffset");
  checkRange(ctx, swho + " indices", size_t(sp.indices.byteOffset), isize, size_t(sp.count), isize, ilen,
             sp.indices.bufferView);
  checkRange(ctx, swho + " values", size_t(sp.values.byteOffset), reader.elementSize, size_t(sp.count),
             reader.elementSize, vlen, sp.values.bufferView);
  std::vector<uint32_t> targets(size_t(sp.count));
  for (size_t i = 0; i < targets.size(); ++i) {
    const double v = readComponent(ib + size_t(sp.indices.byteOffset) + i * isize, ict, false);
    if (v >= double(a.count))
      ctx.fail(swho + ": index " + std::to_string(uint64_t(v)) + " out of range (" +
               std::to_string(a.count) + " elements)");
    if (i > 0 && uint32_t(v) <= targets[i - 1])
      ctx.fail(swho + ": indices are not strictly increasing at position " + std::to_string(i));
    targets[i] = uint32_t(v);
  }
  reader.read(vb + size_t(sp.values.byteOffset), reader.elementSize, targets.size(), 0, &targets);
}

}  // namespace

AccessorValues readFloatAccessor(const Context& ctx, int index, const AccessorRule& rule) {
  const tinygltf::Model& m = ctx.model;
  const std::string who = "accessor " + std::to_string(index);
  const tinygltf::Accessor& a = checkedAccessor(ctx, index, rule, who);
  AccessorValues out;
  out.count = a.count;
  out.components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  const size_t comps = size_t(out.components);
  const size_t compSize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
  const ElementReader reader{a, comps, compSize, comps * compSize, out.values};
  const size_t elementSize = reader.elementSize;
  // At most 2^27 values (512 MB of floats): a count beyond that is refused before allocating.
  if (a.count > (size_t(1) << 27) / comps)
    ctx.fail(who + ": count " + std::to_string(a.count) + " is too large (at most " +
             std::to_string((size_t(1) << 27) / comps) + " elements)");
  // Byte ranges first, so that nothing is allocated for an accessor that does not fit.
  const unsigned char* dense = nullptr;
  size_t denseStride = elementSize;
  if (a.bufferView >= 0) {
    size_t length = 0;
    dense = viewBytes(ctx, a.bufferView, who, length);
    const size_t declared = m.bufferViews[size_t(a.bufferView)].byteStride;
    denseStride = declared ? declared : elementSize;
    if (denseStride < elementSize)
      ctx.fail(who + ": byteStride " + std::to_string(denseStride) + " of bufferView " +
               std::to_string(a.bufferView) + " is smaller than one element (" +
               std::to_string(elementSize) + " bytes)");
    checkRange(ctx, who, a.byteOffset, denseStride, a.count, elementSize, length, a.bufferView);
  }
  out.values.assign(a.count * comps, 0.0f);  // no bufferView: zeros (spec 3.6.2.3)
  if (dense) reader.read(dense + a.byteOffset, denseStride, a.count, 0, nullptr);
  if (a.sparse.isSparse) readSparse(ctx, a, who, reader);
  for (size_t i = 0; i < out.values.size(); ++i)
    if (!std::isfinite(out.values[i]))
      ctx.fail(who + ": element " + std::to_string(i / comps) + " of " + rule.use + " is not finite (" +
               (std::isnan(out.values[i]) ? "nan" : "inf") + ")");
  return out;
}

std::vector<uint32_t> readIndexAccessor(const Context& ctx, int index, size_t vertexCount,
                                        const std::string& where) {
  static const AccessorRule kIndices{
      "indices", {TINYGLTF_TYPE_SCALAR}, {}, {},
      {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
       TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT}};
  // The float path validates every range; unsigned int indices are exact in float
  // only below 2^24, so dense ones are re-read as integers (sparse substitutions
  // of index accessors keep the float values, exact below 2^24 vertices).
  const AccessorValues checked = readFloatAccessor(ctx, index, kIndices);
  const tinygltf::Accessor& a = ctx.model.accessors[size_t(index)];
  std::vector<uint32_t> out(checked.count);
  const bool exactInFloat = a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT || a.sparse.isSparse;
  if (exactInFloat || a.bufferView < 0) {
    for (size_t i = 0; i < out.size(); ++i) out[i] = uint32_t(checked.values[i]);
  } else {
    const tinygltf::BufferView& bv = ctx.model.bufferViews[size_t(a.bufferView)];
    const unsigned char* base = ctx.model.buffers[size_t(bv.buffer)].data.data() + bv.byteOffset + a.byteOffset;
    const size_t stride = bv.byteStride ? bv.byteStride : 4;
    for (size_t i = 0; i < out.size(); ++i) std::memcpy(&out[i], base + i * stride, 4);
  }
  for (size_t i = 0; i < out.size(); ++i)
    if (out[i] >= vertexCount)
      ctx.fail("accessor " + std::to_string(index) + ": index " + std::to_string(out[i]) +
               " out of range (" + std::to_string(vertexCount) + " vertices) at position " +
               std::to_string(i) + " in " + where);
  return out;
}

}  // namespace deepref::renderer::gltf
