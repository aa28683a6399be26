#include "renderer/volume/openvdb/vdb_precheck.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <vector>

#include <openvdb/io/DelayedLoadMetadata.h>
#include <openvdb/io/GridDescriptor.h>
#include <openvdb/openvdb.h>

#include "common/error.h"
#include "renderer/volume/openvdb/openvdb_support.h"

// The facts below are OpenVDB 10's reader (io/Archive.cc, File.cc,
// GridDescriptor.cc, MetaMap.cc, Metadata.h, DelayedLoadMetadata.cc,
// Compression.h/.cc, math/Maps.h, tree/RootNode.h, InternalNode.h,
// LeafNode.h, Tree.h), read for what it reads; the walk is written here.

namespace deepref::renderer::volume {
namespace {

using detail::initializeOpenVdb;

using FloatTree = openvdb::FloatTree;
using UpperNode = FloatTree::RootNodeType::ChildNodeType;  // InternalNode<..., 5>
using LowerNode = UpperNode::ChildNodeType;                // InternalNode<LeafNode, 4>
using LeafNode = FloatTree::LeafNodeType;
using Key = std::array<int32_t, 3>;  // ordered as openvdb::Coord (x, then y, then z), like the root's std::map

constexpr uint32_t kMinVersion = openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION;  // 222: per-grid compression
constexpr uint32_t kMaxVersion = openvdb::OPENVDB_FILE_VERSION;                        // 224
constexpr uint64_t kUuidBytes = 16 * 2 + 4;  // the header's uuid: 32 hex digits and 4 hyphens
constexpr uint64_t kHeapOverhead = 32;       // per heap block: allocator header and rounding (generous)
constexpr uint64_t kRootEntryBytes = 96;     // one std::map<Coord, NodeStruct> node of the root, with overhead
constexpr uint64_t kMetaEntryBytes = 256;    // one metadata item: the map node, the Metadata object, its name
constexpr int64_t kMaxOrigin = int64_t{1} << 30;  // the marcher's index range (vdb_grid.cpp)
constexpr const char* kHalfSuffix = "_HalfFloat";  // GridDescriptor: a half-float grid's type name ends so
// Blosc 1.x chunk header (blosc.h): version, versionlz, flags, typesize, then
// little-endian uint32 nbytes, blocksize, cbytes; then, unless the chunk is a
// plain copy (flag BLOSC_MEMCPYED), one uint32 start offset per block.
constexpr uint64_t kBloscHeader = 16;  // BLOSC_MIN_HEADER_LENGTH
constexpr uint8_t kBloscMemcpyed = 0x2;
// points/StreamCompression's bloscCompress (DelayedLoadMetadata's arrays) pads
// arrays shorter than this with zeros before compressing them (BLOSC_PAD_BYTES).
constexpr uint64_t kBloscPadBytes = 128;

/// The file's bytes, read with every length checked against what is left.
class Cursor {
 public:
  Cursor(const std::string& path, const std::string& what) : what_(what), in_(path, std::ios::binary) {
    if (!in_) throw Error(what + ": cannot open the VDB file");
    in_.seekg(0, std::ios::end);
    const std::streamoff end = in_.tellg();
    if (end < 0) throw Error(what + ": cannot read the VDB file's size");
    size_ = uint64_t(end);
    in_.seekg(0);
  }
  uint64_t pos() const { return pos_; }
  uint64_t size() const { return size_; }
  uint64_t left() const { return size_ - pos_; }
  void setGrid(const std::string& grid) { grid_ = grid.empty() ? "" : ": grid " + quotedName(grid); }

  [[noreturn]] void fail(const std::string& item, const std::string& problem) const {
    throw Error(what_ + grid_ + ": " + item + " at byte " + std::to_string(mark_) + ": " + problem);
  }
  void need(uint64_t bytes, const char* item) {
    mark_ = pos_;
    if (bytes > left())
      fail(item, "needs " + std::to_string(bytes) + " bytes, the file has " + std::to_string(left()) +
                     " left (truncated or damaged)");
  }
  void read(void* out, uint64_t bytes, const char* item) {
    need(bytes, item);
    if (!in_.read(static_cast<char*>(out), std::streamsize(bytes))) fail(item, "read error");
    pos_ += bytes;
  }
  template <typename T>
  T get(const char* item) {
    T v{};
    read(&v, sizeof(T), item);
    return v;
  }
  void skip(uint64_t bytes, const char* item) {
    need(bytes, item);
    seek(pos_ + bytes, item);
  }
  void seek(uint64_t to, const char* item) {
    if (to > size_) fail(item, "offset " + std::to_string(to) + " is beyond the file's " + std::to_string(size_) + " bytes");
    if (!in_.seekg(std::streamoff(to))) fail(item, "seek error");
    pos_ = to;
  }
  /// A uint32 length and that many bytes (openvdb::readString).
  std::string string(const char* item) {
    const uint32_t length = get<uint32_t>(item);
    std::string s(0, '\0');
    need(length, item);
    s.resize(length);
    if (length > 0) read(s.data(), length, item);
    return s;
  }

 private:
  std::string what_, grid_;
  std::ifstream in_;
  uint64_t size_ = 0, pos_ = 0, mark_ = 0;
};

/// One grid descriptor of the file (io::GridDescriptor::read).
struct Descriptor {
  std::string uniqueName, gridName, type, parent;
  bool half = false;
  uint64_t gridPos = 0, blockPos = 0, endPos = 0;
};

/// The fixed-size metadata types OpenVDB registers (openvdb::initialize):
/// TypedMetadata<T>::readValue reads sizeof(T) bytes whatever the item's size field says.
const std::map<std::string, uint32_t>& fixedMetadataSizes() {
  static const std::map<std::string, uint32_t> sizes = [] {
    std::map<std::string, uint32_t> m;
    auto add = [&m](auto value) {
      using T = decltype(value);
      m[openvdb::TypedMetadata<T>::staticTypeName()] = uint32_t(sizeof(T));
    };
    add(bool{});
    add(double{});
    add(float{});
    add(int32_t{});
    add(int64_t{});
    add(openvdb::Vec2i{});
    add(openvdb::Vec2s{});
    add(openvdb::Vec2d{});
    add(openvdb::Vec3i{});
    add(openvdb::Vec3s{});
    add(openvdb::Vec3d{});
    add(openvdb::Vec4i{});
    add(openvdb::Vec4s{});
    add(openvdb::Vec4d{});
    add(openvdb::Mat4s{});
    add(openvdb::Mat4d{});
    return m;
  }();
  return sizes;
}

/// The bytes each linear map's read() takes (math/Maps.h); the frustum map is not read.
uint64_t mapBytes(const std::string& type) {
  using namespace openvdb::math;
  if (type == AffineMap::mapType() || type == UnitaryMap::mapType()) return sizeof(openvdb::Mat4d);
  if (type == ScaleMap::mapType() || type == UniformScaleMap::mapType()) return 5 * sizeof(openvdb::Vec3d);
  if (type == ScaleTranslateMap::mapType() || type == UniformScaleTranslateMap::mapType())
    return 6 * sizeof(openvdb::Vec3d);
  if (type == TranslationMap::mapType()) return sizeof(openvdb::Vec3d);
  return 0;
}

uint32_t popcount(const std::vector<uint64_t>& words) {
  uint32_t n = 0;
  for (const uint64_t w : words) n += uint32_t(__builtin_popcountll(w));
  return n;
}

/// The descriptors io::File::findDescriptor could pick for `name`: by grid
/// name, by the name without its "[N]" suffix, or by unique name.
std::vector<const Descriptor*> candidates(const std::vector<Descriptor>& all, const std::string& name) {
  using openvdb::io::GridDescriptor;
  const std::string unique = GridDescriptor::stringAsUniqueName(name);
  const std::string stripped = GridDescriptor::stripSuffix(unique);
  std::vector<const Descriptor*> out;
  for (const Descriptor& d : all)
    if (d.gridName == name || d.gridName == stripped || d.uniqueName == unique || d.uniqueName == name)
      out.push_back(&d);
  return out;
}

/// The first of `found` OpenVDB would pick (File::findDescriptor), for the grid type message.
const Descriptor& picked(const std::vector<const Descriptor*>& found, const std::string& name) {
  const std::string unique = openvdb::io::GridDescriptor::stringAsUniqueName(name);
  for (const Descriptor* d : found)
    if (d->gridName == name) return *d;
  for (const Descriptor* d : found)
    if (d->uniqueName == unique || d->uniqueName == name) return *d;
  return *found.front();
}

/// The walk over one file; `heap` adds up what OpenVDB keeps, `transient` the largest temporary.
class Walk {
 public:
  Walk(const std::string& path, const std::string& what) : in_(path, what) {}

  void header();
  void metaMap(uint64_t copies);
  std::vector<Descriptor> descriptors();
  void grid(const Descriptor& d, bool withTree);
  VdbPrecheck candidate(const Descriptor& c, const std::vector<Descriptor>& all);
  Cursor& in() { return in_; }
  uint64_t memory() const { return heap_ + transient_; }

 private:
  void metaItem(uint64_t copies);
  void delayedLoad(uint32_t numBytes, uint64_t copies);
  void delayedArray(uint32_t count, uint32_t elementBytes, uint32_t bytes, uint64_t copies, uint64_t& total);
  void transform();
  void tree();
  Key origin(const char* item, int32_t dim);
  void upper();
  void lower();
  template <typename NodeT>
  std::vector<uint64_t> internalNode(const std::string& node, uint64_t& count);
  std::vector<uint64_t> mask(uint64_t bytes, const char* item);
  void values(uint64_t destCount, uint64_t activeCount, uint64_t maskBytes, uint64_t destHeap);
  uint64_t chunk(uint64_t numBytes);
  void blosc(uint64_t size, uint64_t numBytes, bool padded = false);
  void buffers();

  Cursor in_;
  uint32_t version_ = 0, compression_ = 0;
  bool half_ = false;
  uint64_t heap_ = 0, transient_ = 0;
  VdbPrecheck counts_;
  std::vector<uint16_t> leafActive_;                         // per leaf, in topology order
  std::map<Key, std::pair<size_t, size_t>> rootChildren_;    // key order: leafActive_ range
};

void Walk::header() {
  const int64_t magic = in_.get<int64_t>("the magic number");
  if (magic != openvdb::OPENVDB_MAGIC) in_.fail("the magic number", "not a VDB file");
  version_ = in_.get<uint32_t>("the file version");
  if (version_ < kMinVersion || version_ > kMaxVersion)
    in_.fail("the file version", "version " + std::to_string(version_) + " is not read here (only " +
                                     std::to_string(kMinVersion) + " to " + std::to_string(kMaxVersion) +
                                     ", OpenVDB 3 to 10; write the file again with a current OpenVDB)");
  in_.skip(2 * sizeof(uint32_t), "the library version");
  if (in_.get<char>("the grid offsets flag") == 0)
    in_.fail("the grid offsets flag", "the file was written as a stream without grid offsets, which is not read here");
  in_.skip(kUuidBytes, "the file's uuid");
}

/// MetaMap::readMeta: a uint32 count, then per item a name, a type name and a value.
void Walk::metaMap(uint64_t copies) {
  const uint32_t count = in_.get<uint32_t>("the metadata count");
  constexpr uint64_t kMinItemBytes = 3 * sizeof(uint32_t);  // two empty strings and a size
  if (count > in_.left() / kMinItemBytes)
    in_.fail("the metadata count", std::to_string(count) + " items cannot fit in the " + std::to_string(in_.left()) +
                                       " bytes left");
  for (uint32_t i = 0; i < count; ++i) metaItem(copies);
}

void Walk::metaItem(uint64_t copies) {
  const std::string name = in_.string("a metadata name");
  const std::string type = in_.string("a metadata type name");
  heap_ += copies * (kMetaEntryBytes + name.size() + type.size());
  const uint32_t numBytes = in_.get<uint32_t>("a metadata size");
  const std::string item = "metadata " + quotedName(name) + " (" + quotedName(type) + ")";
  if (!openvdb::Metadata::isRegisteredType(type)) {  // UnknownMetadata: numBytes raw bytes
    in_.skip(numBytes, item.c_str());
    heap_ += copies * (numBytes + kHeapOverhead);
  } else if (type == openvdb::StringMetadata::staticTypeName()) {
    in_.skip(numBytes, item.c_str());
    heap_ += copies * (numBytes + kHeapOverhead);
  } else if (type == openvdb::io::DelayedLoadMetadata::staticTypeName()) {
    delayedLoad(numBytes, copies);
  } else {
    const auto it = fixedMetadataSizes().find(type);
    if (it == fixedMetadataSizes().end()) in_.fail(item.c_str(), "a metadata type whose size is not known here");
    in_.skip(it->second, item.c_str());
  }
}

/// DelayedLoadMetadata::readValue: a count, a mask array and a compressed-size array (each
/// blosc-compressed or raw), then whatever of numBytes is left, skipped.
void Walk::delayedLoad(uint32_t numBytes, uint64_t copies) {
  if (numBytes == 0) return;
  const uint32_t count = in_.get<uint32_t>("the delayed-load count");
  uint64_t total = 3 * sizeof(uint32_t);  // as OpenVDB counts: size, count and the first array's size
  const uint32_t maskBytes = in_.get<uint32_t>("the delayed-load mask size");
  delayedArray(count, sizeof(openvdb::io::DelayedLoadMetadata::MaskType), maskBytes, copies, total);
  const uint32_t sizesBytes = in_.get<uint32_t>("the delayed-load sizes size");
  if (sizesBytes != UINT32_MAX)  // the writer's mark for "no compressed sizes"
    delayedArray(count, sizeof(openvdb::io::DelayedLoadMetadata::CompressedSizeType), sizesBytes, copies, total);
  if (uint32_t(total) < numBytes) in_.skip(numBytes - uint32_t(total), "the delayed-load metadata's padding");
}

void Walk::delayedArray(uint32_t count, uint32_t elementBytes, uint32_t bytes, uint64_t copies, uint64_t& total) {
  const uint64_t raw = uint64_t(count) * elementBytes;
  heap_ += copies * (std::max(raw, kBloscPadBytes) + kBloscHeader + kHeapOverhead);
  if (bytes == 0) {
    in_.skip(raw, "the delayed-load array");
    total += raw;
    return;
  }
  total += bytes;
  transient_ = std::max<uint64_t>(transient_, bytes + kHeapOverhead);
  if (!openvdb::io::Archive::hasBloscCompression()) {  // read and dropped
    in_.skip(bytes, "the delayed-load array");
    return;
  }
  in_.need(bytes, "the delayed-load array");
  blosc(bytes, raw, true);
}

std::vector<Descriptor> Walk::descriptors() {
  const int32_t count = in_.get<int32_t>("the grid count");
  constexpr uint64_t kMinBytes = 3 * sizeof(uint32_t) + 3 * sizeof(int64_t);
  if (count < 0 || uint64_t(count) > in_.left() / kMinBytes)
    in_.fail("the grid count", std::to_string(count) + " grids cannot fit in the " + std::to_string(in_.left()) +
                                   " bytes left");
  std::vector<Descriptor> out;
  for (int32_t i = 0; i < count; ++i) {
    Descriptor d;
    d.uniqueName = in_.string("a grid name");
    d.gridName = openvdb::io::GridDescriptor::stripSuffix(d.uniqueName);
    d.type = in_.string("a grid type name");
    const size_t n = std::strlen(kHalfSuffix);
    if (d.type.size() >= n && d.type.compare(d.type.size() - n, n, kHalfSuffix) == 0) {
      d.half = true;
      d.type.resize(d.type.size() - n);
    }
    d.parent = in_.string("a grid's instance parent name");
    if (!openvdb::GridBase::isRegistered(d.type))
      in_.fail("a grid type name", "grid " + quotedName(d.uniqueName) + " has type " + quotedName(d.type) +
                                       ", which OpenVDB does not know");
    d.gridPos = uint64_t(in_.get<int64_t>("a grid's position"));
    d.blockPos = uint64_t(in_.get<int64_t>("a grid's position"));
    d.endPos = uint64_t(in_.get<int64_t>("a grid's position"));
    const uint64_t here = in_.pos();
    const bool blockOk = d.blockPos == 0 || (d.blockPos >= d.gridPos && d.blockPos <= d.endPos);
    if (d.gridPos < here || d.endPos < d.gridPos || d.endPos > in_.size() || !blockOk)
      in_.fail("a grid's position", "grid " + quotedName(d.uniqueName) + " is said to lie at bytes " +
                                        std::to_string(int64_t(d.gridPos)) + " to " + std::to_string(int64_t(d.endPos)) +
                                        ", outside the " + std::to_string(in_.size()) + "-byte file");
    heap_ += kMetaEntryBytes + d.uniqueName.size() + d.type.size() + d.parent.size();
    in_.seek(d.endPos, "the next grid descriptor");
    out.push_back(std::move(d));
  }
  return out;
}

void Walk::grid(const Descriptor& d, bool withTree) {
  in_.seek(d.gridPos, "the grid's position");
  compression_ = in_.get<uint32_t>("the grid's compression flags");
  if ((compression_ & openvdb::io::COMPRESS_BLOSC) && !openvdb::io::Archive::hasBloscCompression())
    in_.fail("the grid's compression flags", "blosc compression, which this OpenVDB cannot read");
  if ((compression_ & openvdb::io::COMPRESS_ZIP) && !openvdb::io::Archive::hasZLibCompression())
    in_.fail("the grid's compression flags", "zip compression, which this OpenVDB cannot read");
  half_ = d.half;
  rootChildren_.clear();
  leafActive_.clear();
  metaMap(2);  // held twice: by readGridMetadata's grid and by readGrid's
  transform();
  if (!withTree) return;
  tree();
  buffers();
}

/// Walks grid `c` (and, for an instance, every grid it may take its tree from)
/// on top of what the file's header and descriptors take; the walk's totals are
/// restored afterwards.
VdbPrecheck Walk::candidate(const Descriptor& c, const std::vector<Descriptor>& all) {
  const uint64_t heap = heap_, transient = transient_;
  counts_ = VdbPrecheck{};
  const bool isFloat = c.type == openvdb::FloatGrid::gridType();
  grid(c, isFloat && c.parent.empty());  // not a float grid: the loader refuses it after its metadata
  if (isFloat && !c.parent.empty()) {
    const std::string parentName = openvdb::io::GridDescriptor::nameAsString(c.parent);
    const std::vector<const Descriptor*> parents = candidates(all, parentName);
    if (parents.empty()) in_.fail("the grid's instance parent", "no grid " + quotedName(parentName) + " in the file");
    for (const Descriptor* p : parents) {
      if (p->type != c.type)
        in_.fail("the grid's instance parent", "grid " + quotedName(parentName) + " is not a float grid");
      grid(*p, p->parent.empty());
    }
  }
  VdbPrecheck out = counts_;
  out.found = true;
  out.halfFloat = c.half;
  out.instance = !c.parent.empty();
  out.memoryBytes = heap_ + transient_;
  heap_ = heap;
  transient_ = transient;
  return out;
}

void Walk::transform() {
  const std::string type = in_.string("the transform's map type");
  if (type == openvdb::math::NonlinearFrustumMap::mapType())
    in_.fail("the transform's map type", "a frustum map (not linear), which is not supported");
  const uint64_t bytes = mapBytes(type);
  if (bytes == 0) in_.fail("the transform's map type", "map type " + quotedName(type) + " is not known here");
  in_.skip(bytes, "the transform");
}

/// Tree::readTopology and RootNode::readTopology: a buffer count, the
/// background, the tile and child counts, the tiles, then each child's topology.
void Walk::tree() {
  // OpenVDB reads any count but logs a warning on stderr for one other than 1 (a second line).
  const int32_t bufferCount = in_.get<int32_t>("the tree's buffer count");
  if (bufferCount != 1)
    in_.fail("the tree's buffer count", std::to_string(bufferCount) + ", not 1 (multi-buffer trees are not read)");
  (void)in_.get<float>("the background");
  const uint32_t tiles = in_.get<uint32_t>("the root tile count");
  const uint32_t children = in_.get<uint32_t>("the root child count");
  constexpr uint64_t kTileBytes = 3 * sizeof(int32_t) + sizeof(float) + sizeof(bool);
  const uint64_t kChildBytes = 3 * sizeof(int32_t) + 2 * UpperNode::NodeMaskType::memUsage() + 1;
  if (uint64_t(tiles) * kTileBytes + uint64_t(children) * kChildBytes > in_.left())
    in_.fail("the root", std::to_string(tiles) + " tiles and " + std::to_string(children) +
                             " children cannot fit in the " + std::to_string(in_.left()) + " bytes left");
  std::set<Key> tileKeys;
  for (uint32_t i = 0; i < tiles; ++i) {
    const Key key = origin("a root tile", int32_t(UpperNode::DIM));
    (void)in_.get<float>("a root tile's value");
    if (in_.get<uint8_t>("a root tile's active flag") > 1)
      in_.fail("a root tile's active flag", "not 0 or 1 (a bool)");
    if (!tileKeys.insert(key).second) in_.fail("a root tile", "a second tile at the same coordinates");
    heap_ += kRootEntryBytes;
    ++counts_.rootTiles;
  }
  for (uint32_t i = 0; i < children; ++i) {
    const Key key = origin("a root child", int32_t(UpperNode::DIM));
    if (tileKeys.count(key) || rootChildren_.count(key))
      in_.fail("a root child", "a second root entry at the same coordinates");
    const size_t first = leafActive_.size();
    heap_ += kRootEntryBytes;
    upper();
    rootChildren_[key] = {first, leafActive_.size()};
  }
}

Key Walk::origin(const char* item, int32_t dim) {
  Key key{};
  for (int32_t& c : key) c = in_.get<int32_t>(item);
  for (const int32_t c : key) {
    if ((c & (dim - 1)) != 0) in_.fail(item, "coordinates not a multiple of " + std::to_string(dim));
    if (c < -kMaxOrigin || c > kMaxOrigin) in_.fail(item, "coordinates beyond index +-2^30");
  }
  return key;
}

std::vector<uint64_t> Walk::mask(uint64_t bytes, const char* item) {
  std::vector<uint64_t> words(bytes / sizeof(uint64_t));
  in_.read(words.data(), bytes, item);
  return words;
}

/// InternalNode::readTopology at either level: the child and value masks (no slot may be
/// both), the node's own heap, its tile values; returns the child mask. `node` names the
/// level in messages ("an upper node").
template <typename NodeT>
std::vector<uint64_t> Walk::internalNode(const std::string& node, uint64_t& count) {
  const uint64_t kMaskBytes = NodeT::NodeMaskType::memUsage();
  const std::string valueMask = node + "'s value mask";
  const std::vector<uint64_t> children = mask(kMaskBytes, (node + "'s child mask").c_str());
  const std::vector<uint64_t> active = mask(kMaskBytes, valueMask.c_str());
  for (size_t w = 0; w < children.size(); ++w)
    if (children[w] & active[w]) in_.fail(valueMask, "a child slot marked as an active tile");
  heap_ += sizeof(NodeT) + kHeapOverhead;
  ++count;
  values(NodeT::NUM_VALUES, popcount(active), kMaskBytes, NodeT::NUM_VALUES * sizeof(float) + kHeapOverhead);
  return children;
}

/// The upper level, then each child.
void Walk::upper() {
  const std::vector<uint64_t> children = internalNode<UpperNode>("an upper node", counts_.upperNodes);
  for (size_t w = 0; w < children.size(); ++w)
    for (int b = 0; b < 64; ++b)
      if (children[w] >> b & 1u) lower();
}

/// The lower level; a leaf's topology is its value mask.
void Walk::lower() {
  const std::vector<uint64_t> children = internalNode<LowerNode>("a lower node", counts_.lowerNodes);
  const uint32_t leaves = popcount(children);
  const uint64_t kLeafMaskBytes = LeafNode::NodeMaskType::memUsage();
  in_.need(uint64_t(leaves) * kLeafMaskBytes, "the leaves' value masks");
  for (uint32_t i = 0; i < leaves; ++i) {
    leafActive_.push_back(uint16_t(popcount(mask(kLeafMaskBytes, "a leaf's value mask"))));
    heap_ += sizeof(LeafNode) + kHeapOverhead + LeafNode::SIZE * sizeof(float) + kHeapOverhead;
    ++counts_.leaves;
  }
}

/// io::readCompressedValues: a flag, inactive values and a selection mask as
/// the flag says, then all or (mask compression) only the active values.
void Walk::values(uint64_t destCount, uint64_t activeCount, uint64_t maskBytes, uint64_t destHeap) {
  using namespace openvdb::io;
  const int8_t flag = in_.get<int8_t>("a value chunk's flag");
  if (flag == NO_MASK_AND_ONE_INACTIVE_VAL || flag == MASK_AND_ONE_INACTIVE_VAL || flag == MASK_AND_TWO_INACTIVE_VALS)
    in_.skip(sizeof(float) * (flag == MASK_AND_TWO_INACTIVE_VALS ? 2 : 1), "a value chunk's inactive values");
  if (flag == MASK_AND_NO_INACTIVE_VALS || flag == MASK_AND_ONE_INACTIVE_VAL || flag == MASK_AND_TWO_INACTIVE_VALS)
    in_.skip(maskBytes, "a value chunk's selection mask");
  const bool maskCompressed = compression_ & COMPRESS_ACTIVE_MASK;
  const uint64_t count = maskCompressed && flag != NO_MASK_AND_ALL_VALS ? activeCount : destCount;
  uint64_t temp = destHeap + (count != destCount ? count * sizeof(float) + kHeapOverhead : 0);
  if (half_) {
    if (count < 1) return;  // HalfReader reads nothing for no values
    temp += count * sizeof(openvdb::math::half) + kHeapOverhead;
    temp += chunk(count * sizeof(openvdb::math::half));
  } else {
    temp += chunk(count * sizeof(float));
  }
  transient_ = std::max(transient_, temp);
}

/// io::readData: blosc (which wins over zip), zip or raw; a compressed chunk is
/// an int64 size, non-positive meaning that many raw bytes. Returns the heap
/// bytes of the compressed buffer OpenVDB allocates.
uint64_t Walk::chunk(uint64_t numBytes) {
  using namespace openvdb::io;
  if (!(compression_ & (COMPRESS_BLOSC | COMPRESS_ZIP))) {
    in_.skip(numBytes, "uncompressed values");
    return 0;
  }
  const bool isBlosc = compression_ & COMPRESS_BLOSC;
  const char* item = isBlosc ? "a blosc chunk" : "a zip chunk";
  const int64_t size = in_.get<int64_t>(item);
  if (size <= 0) {
    const uint64_t raw = uint64_t(0) - uint64_t(size);
    if (raw != numBytes)
      in_.fail(item, "an uncompressed chunk of " + std::to_string(raw) + " bytes where OpenVDB expects " +
                         std::to_string(numBytes));
    in_.skip(raw, item);
    return 0;
  }
  in_.need(uint64_t(size), item);
  if (isBlosc) blosc(uint64_t(size), numBytes);
  else in_.skip(uint64_t(size), item);
  return uint64_t(size) + kHeapOverhead;
}

/// A blosc chunk of `size` bytes (checked to be in the file) that must hold
/// `numBytes`: its header's sizes and block offsets inside the chunk, since
/// blosc_decompress_ctx trusts them and is not told the chunk's size.
/// `padded`: a DelayedLoadMetadata array, which may hold kBloscPadBytes instead.
void Walk::blosc(uint64_t size, uint64_t numBytes, bool padded) {
  const uint64_t start = in_.pos();
  const char* item = "a blosc chunk's header";
  if (size < kBloscHeader) in_.fail(item, "a chunk of " + std::to_string(size) + " bytes, shorter than its header");
  uint8_t h[kBloscHeader];
  in_.read(h, kBloscHeader, item);
  uint32_t nbytes = 0, blocksize = 0, cbytes = 0;
  std::memcpy(&nbytes, h + 4, 4);
  std::memcpy(&blocksize, h + 8, 4);
  std::memcpy(&cbytes, h + 12, 4);
  if (nbytes != numBytes && !(padded && numBytes < kBloscPadBytes && nbytes == kBloscPadBytes))
    in_.fail(item, "the chunk holds " + std::to_string(nbytes) + " bytes where OpenVDB expects " + std::to_string(numBytes));
  if (cbytes != size)
    in_.fail(item, "the header says " + std::to_string(cbytes) + " bytes, the chunk has " + std::to_string(size));
  if (h[2] & kBloscMemcpyed) {
    if (size != uint64_t(nbytes) + kBloscHeader) in_.fail(item, "a plain copy whose size does not match");
  } else {
    if (blocksize == 0 || nbytes == 0) in_.fail(item, "an empty block size or data size");
    const uint64_t blocks = nbytes / blocksize + (nbytes % blocksize != 0 ? 1 : 0);
    const uint64_t first = kBloscHeader + 4 * blocks;
    if (first > size) in_.fail(item, "its block offsets do not fit in the chunk");
    for (uint64_t b = 0; b < blocks; ++b) {
      const uint32_t offset = in_.get<uint32_t>("a blosc block offset");
      if (offset < first || offset >= size) in_.fail("a blosc block offset", "outside the chunk");
    }
  }
  in_.seek(start + size, item);
}

/// Tree::readBuffers: per root child in key order, per leaf in mask order: the
/// value mask again (it must count as many active values) and the values.
void Walk::buffers() {
  const uint64_t kLeafMaskBytes = LeafNode::NodeMaskType::memUsage();
  for (const auto& [key, range] : rootChildren_) {
    for (size_t i = range.first; i < range.second; ++i) {
      const uint32_t active = popcount(mask(kLeafMaskBytes, "a leaf's buffer mask"));
      if (active != leafActive_[i])
        in_.fail("a leaf's buffer mask", "it differs from the leaf's topology (" + std::to_string(active) + " vs " +
                                             std::to_string(leafActive_[i]) + " active voxels)");
      values(LeafNode::SIZE, active, kLeafMaskBytes, 0);
    }
  }
}

}  // namespace

VdbPrecheck precheckVdbFile(const std::string& path, const std::string& gridName, const std::string& what) {
  initializeOpenVdb();  // the metadata, map and grid type registries
  Walk walk(path, what);
  walk.header();
  walk.metaMap(1);
  const std::vector<Descriptor> all = walk.descriptors();
  const std::vector<const Descriptor*> found = candidates(all, gridName);
  VdbPrecheck out;
  if (found.empty()) return out;
  walk.in().setGrid(gridName);
  const std::string gridWhat = what + ": grid " + quotedName(gridName);
  const Descriptor& d = picked(found, gridName);
  if (d.type != openvdb::FloatGrid::gridType())
    throw Error(gridWhat + " is a " + quotedName(d.type) + " grid, not a float grid (" +
                openvdb::FloatGrid::gridType() + ")");
  uint64_t most = 0;
  for (const Descriptor* c : found) {  // every grid OpenVDB could pick under that name
    const VdbPrecheck one = walk.candidate(*c, all);
    if (c == &d) out = one;
    most = std::max(most, one.memoryBytes);
  }
  out.memoryBytes = most;
  return out;
}

}  // namespace deepref::renderer::volume
