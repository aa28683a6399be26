#include "deep/exr/exr_support.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include <OpenEXR/ImfBoxAttribute.h>
#include <OpenEXR/ImfChannelListAttribute.h>
#include <OpenEXR/ImfCompressionAttribute.h>
#include <OpenEXR/ImfDeepImageStateAttribute.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFloatVectorAttribute.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfLineOrderAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfRationalAttribute.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfStringVectorAttribute.h>
#include <OpenEXR/ImfTileDescriptionAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <sstream>
#include <thread>
#include <utility>

#include "common/memory_budget.h"

namespace deepref::deep::exr::detail {

int codecThreads() {
  static const int threads = [] {
    const int hardware = static_cast<int>(std::thread::hardware_concurrency());
    if (hardware > 1 && Imf::globalThreadCount() < hardware) Imf::setGlobalThreadCount(hardware);
    return hardware > 1 ? Imf::globalThreadCount() : 0;
  }();
  return threads;
}

PixelType fromImfPixelType(Imf::PixelType type) {
  switch (type) {
    case Imf::UINT: return PixelType::kUint;
    case Imf::HALF: return PixelType::kHalf;
    default: return PixelType::kFloat;
  }
}

const char* pixelTypeName(PixelType type) {
  switch (type) {
    case PixelType::kUint: return "uint";
    case PixelType::kHalf: return "half";
    default: return "float";
  }
}

Imf::Compression toImfCompression(Compression c) {
  switch (c) {
    case Compression::kNone: return Imf::NO_COMPRESSION;
    case Compression::kRle: return Imf::RLE_COMPRESSION;
    case Compression::kZip: return Imf::ZIP_COMPRESSION;
    default: return Imf::ZIPS_COMPRESSION;
  }
}

std::string compressionName(Imf::Compression c) {
  switch (c) {
    case Imf::NO_COMPRESSION: return "none";
    case Imf::RLE_COMPRESSION: return "rle";
    case Imf::ZIPS_COMPRESSION: return "zips";
    case Imf::ZIP_COMPRESSION: return "zip";
    case Imf::PIZ_COMPRESSION: return "piz";
    case Imf::PXR24_COMPRESSION: return "pxr24";
    case Imf::B44_COMPRESSION: return "b44";
    case Imf::B44A_COMPRESSION: return "b44a";
    case Imf::DWAA_COMPRESSION: return "dwaa";
    case Imf::DWAB_COMPRESSION: return "dwab";
    default: return "unknown(" + std::to_string(static_cast<int>(c)) + ")";
  }
}

std::string lineOrderName(int lineOrder) {
  switch (lineOrder) {
    case Imf::INCREASING_Y: return "increasing_y";
    case Imf::DECREASING_Y: return "decreasing_y";
    case Imf::RANDOM_Y: return "random_y";
    default: return "unknown(" + std::to_string(lineOrder) + ")";
  }
}

namespace {

const char* deepStateName(Imf::DeepImageState s) {
  switch (s) {
    case Imf::DIS_MESSY: return "messy";
    case Imf::DIS_SORTED: return "sorted";
    case Imf::DIS_NON_OVERLAPPING: return "non_overlapping";
    case Imf::DIS_TIDY: return "tidy";
    default: return "unknown";
  }
}

template <class M>
void printMatrix(std::ostringstream& out, const M& m, int n) {
  out << "(";
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) out << (i || j ? " " : "") << m[i][j];
  out << ")";
}

}  // namespace

std::string attributeText(const Imf::Attribute& a) {
  std::ostringstream out;
  if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&a)) return s->value();
  if (auto* i = dynamic_cast<const Imf::IntAttribute*>(&a)) {
    out << i->value();
  } else if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&a)) {
    out << f->value();
  } else if (auto* d = dynamic_cast<const Imf::DoubleAttribute*>(&a)) {
    out << d->value();
  } else if (auto* b = dynamic_cast<const Imf::Box2iAttribute*>(&a)) {
    const auto& v = b->value();
    out << "(" << v.min.x << " " << v.min.y << ") - (" << v.max.x << " " << v.max.y << ")";
  } else if (auto* bf = dynamic_cast<const Imf::Box2fAttribute*>(&a)) {
    const auto& v = bf->value();
    out << "(" << v.min.x << " " << v.min.y << ") - (" << v.max.x << " " << v.max.y << ")";
  } else if (auto* v2i = dynamic_cast<const Imf::V2iAttribute*>(&a)) {
    out << "(" << v2i->value().x << " " << v2i->value().y << ")";
  } else if (auto* v2f = dynamic_cast<const Imf::V2fAttribute*>(&a)) {
    out << "(" << v2f->value().x << " " << v2f->value().y << ")";
  } else if (auto* v3f = dynamic_cast<const Imf::V3fAttribute*>(&a)) {
    out << "(" << v3f->value().x << " " << v3f->value().y << " " << v3f->value().z << ")";
  } else if (auto* m44 = dynamic_cast<const Imf::M44fAttribute*>(&a)) {
    printMatrix(out, m44->value(), 4);
  } else if (auto* m33 = dynamic_cast<const Imf::M33fAttribute*>(&a)) {
    printMatrix(out, m33->value(), 3);
  } else if (auto* c = dynamic_cast<const Imf::CompressionAttribute*>(&a)) {
    out << compressionName(c->value());
  } else if (auto* lo = dynamic_cast<const Imf::LineOrderAttribute*>(&a)) {
    out << lineOrderName(lo->value());
  } else if (auto* ds = dynamic_cast<const Imf::DeepImageStateAttribute*>(&a)) {
    out << deepStateName(ds->value());
  } else if (auto* r = dynamic_cast<const Imf::RationalAttribute*>(&a)) {
    out << r->value().n << "/" << r->value().d;
  } else if (auto* t = dynamic_cast<const Imf::TileDescriptionAttribute*>(&a)) {
    const auto& v = t->value();
    out << v.xSize << "x" << v.ySize << (v.mode == Imf::ONE_LEVEL ? " one_level" : " multi_level");
  } else if (auto* cl = dynamic_cast<const Imf::ChannelListAttribute*>(&a)) {
    bool first = true;
    for (auto it = cl->value().begin(); it != cl->value().end(); ++it) {
      out << (first ? "" : " ") << it.name() << ":"
          << pixelTypeName(fromImfPixelType(it.channel().type));
      first = false;
    }
  } else if (auto* sv = dynamic_cast<const Imf::StringVectorAttribute*>(&a)) {
    bool first = true;
    for (const auto& s : sv->value()) {
      out << (first ? "" : ", ") << "\"" << s << "\"";
      first = false;
    }
  } else if (auto* fv = dynamic_cast<const Imf::FloatVectorAttribute*>(&a)) {
    bool first = true;
    for (float x : fv->value()) {
      out << (first ? "" : " ") << x;
      first = false;
    }
  } else {
    out << "<" << a.typeName() << ">";
  }
  return out.str();
}

size_t checkedPixelCount(const std::string& path, const Imath::Box2i& box) {
  const int64_t w = int64_t{box.max.x} - box.min.x + 1;
  const int64_t h = int64_t{box.max.y} - box.min.y + 1;
  if (w <= 0 || h <= 0) return 0;
  if (w > int64_t(kMaxPixels) || h > int64_t(kMaxPixels) || w * h > int64_t(kMaxPixels)) {
    throw Error(path + ": data window (" + std::to_string(box.min.x) + " " + std::to_string(box.min.y) +
                ") - (" + std::to_string(box.max.x) + " " + std::to_string(box.max.y) + ") is " +
                std::to_string(w) + "x" + std::to_string(h) + " pixels, more than the limit of " +
                std::to_string(kMaxPixels));
  }
  return static_cast<size_t>(w * h);
}

Box2i fromImath(const Imath::Box2i& b) { return Box2i{b.min.x, b.min.y, b.max.x, b.max.y}; }

Imath::Box2i toImath(const Box2i& b) {
  return Imath::Box2i(Imath::V2i(b.minX, b.minY), Imath::V2i(b.maxX, b.maxY));
}

namespace {
const char* const kReservedAttributes[] = {"channels", "compression", "dataWindow", "displayWindow", "lineOrder",
                                           "pixelAspectRatio", "screenWindowCenter", "screenWindowWidth", "type",
                                           "name", "version", "chunkCount", "tiles", "deepImageState", "idManifest"};
}  // namespace

void insertStringAttributes(const std::string& path, Imf::Header& header,
                            const std::map<std::string, std::string>& attributes) {
  for (const auto& [name, value] : attributes) {
    if (name.empty()) throw Error(path + ": header attribute with an empty name");
    for (const char* reserved : kReservedAttributes)
      if (name == reserved) throw Error(path + ": header attribute '" + name + "' is reserved by OpenEXR");
    header.insert(name, Imf::StringAttribute(value));
  }
}

namespace {

/// The header bytes of a file, read in order from a HeaderBytes, never past its file size.
class HeaderScanner {
 public:
  explicit HeaderScanner(HeaderBytes& in) : in_(in), size_(in.fileSize()) {}
  uint64_t position() const { return pos_; }
  uint64_t size() const { return size_; }
  /// A NUL-terminated string; false at the end of the file. Throws when it is
  /// longer than `maxLength` (31, or 255 with the long-names flag): OpenEXR would
  /// read such a file's header differently from the format (and from here).
  bool text(const std::string& path, std::string& out, size_t maxLength, const char* what) {
    out.clear();
    for (char c; get(c);) {
      if (c == '\0') return true;
      if (out.size() == maxLength)
        throw Error(path + ": header " + what + " " + quotedName(out.substr(0, 16)) + "... is longer than " +
                    std::to_string(maxLength) + " bytes" +
                    (maxLength < 255 ? " (the file does not set the long-names flag)" : ""));
      out += c;
    }
    return false;
  }
  bool int32(int32_t& v) {
    if (!available(4)) return false;
    const unsigned char* b = reinterpret_cast<const unsigned char*>(in_.bytes().data() + pos_);
    pos_ += 4;
    v = int32_t(uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24);
    return true;
  }
  bool uint64(uint64_t& v) {
    int32_t lo = 0, hi = 0;
    if (!int32(lo) || !int32(hi)) return false;
    v = uint64_t(uint32_t(lo)) | uint64_t(uint32_t(hi)) << 32;
    return true;
  }
  bool byte(unsigned char& v) {
    char c = 0;
    if (!get(c)) return false;
    v = static_cast<unsigned char>(c);
    return true;
  }
  /// Skips n bytes, loading them (a skipped value is part of the header OpenEXR
  /// will parse). Past the end of the file the next read fails instead.
  bool skip(uint64_t n) {
    pos_ = n > size_ - std::min(pos_, size_) ? size_ + 1 : pos_ + n;
    if (pos_ <= size_) in_.reach(pos_);
    return true;
  }
  bool peekEnd() {  // a NUL where the next header would start: the end of a multi-part header list
    if (!available(1) || in_.bytes()[pos_] != '\0') return false;
    ++pos_;
    return true;
  }

 private:
  /// True when bytes [pos_, pos_ + n) are in the file and loaded.
  bool available(uint64_t n) {
    if (pos_ > size_ || size_ - pos_ < n) return false;
    return pos_ + n <= in_.bytes().size() || in_.reach(pos_ + n);
  }
  bool get(char& c) {
    if (!available(1)) return false;
    c = in_.bytes()[pos_++];
    return true;
  }

  HeaderBytes& in_;
  uint64_t size_;
  uint64_t pos_ = 0;
};

/// Largest tile side accepted (deepref's largest image side): OpenEXR sizes a
/// tile's buffers from the tile description in 32-bit arithmetic, so a crafted
/// side (16775744 rows, found by fuzz_deep_exr) gives it a negative allocation.
constexpr uint32_t kMaxTileSide = 16384;

/// A "tiledesc" attribute: 9 bytes (x size, y size, level and rounding mode),
/// sides 1..kMaxTileSide, a level mode OpenEXR knows (one level, mipmap, ripmap)
/// and a rounding mode (down, up); the tile's sample-count table (4 bytes a
/// pixel) within the memory budget.
void checkTileDescription(const std::string& path, HeaderScanner& s, const std::string& name, int32_t size) {
  const std::string what = path + ": header attribute " + quotedName(name) + " (tiledesc)";
  if (size != 9) throw Error(what + " declares " + std::to_string(size) + " bytes, not 9");
  int32_t x = 0, y = 0;
  unsigned char mode = 0;
  if (!s.int32(x) || !s.int32(y) || !s.byte(mode)) throw Error(what + " is cut short by the end of the file");
  const uint32_t ux = uint32_t(x), uy = uint32_t(y);
  if (ux < 1 || ux > kMaxTileSide || uy < 1 || uy > kMaxTileSide)
    throw Error(what + " gives tiles of " + std::to_string(ux) + "x" + std::to_string(uy) +
                " pixels; each side must be 1.." + std::to_string(kMaxTileSide));
  if ((mode & 0x0f) > 2 || (mode >> 4) > 1)
    throw Error(what + " has an unknown level or rounding mode (" + std::to_string(int(mode)) + ")");
  checkMemoryBudget(what + ": a tile's sample-count table of " + std::to_string(ux) + "x" + std::to_string(uy),
                    uint64_t(ux) * uy * 4);
}

/// OpenEXR reads an attribute of a fixed-size type by its type, whatever size it
/// declares, and then reads the rest of the header from there: a declared size
/// other than the type's (an `int` declaring 2 bytes, found by fuzz_deep_exr)
/// puts OpenEXR out of step with the file and with this check, and it read a
/// later "attribute" declaring 1.9 GB. Such an attribute is refused.
void checkFixedSize(const std::string& path, const std::string& name, const std::string& type, int32_t size) {
  static const std::pair<const char*, int32_t> kFixed[] = {
      {"int", 4},        {"float", 4},       {"double", 8},      {"box2i", 16},     {"box2f", 16},
      {"v2i", 8},        {"v2f", 8},         {"v2d", 16},        {"v3i", 12},       {"v3f", 12},
      {"v3d", 24},       {"m33f", 36},       {"m33d", 72},       {"m44f", 64},      {"m44d", 128},
      {"compression", 1}, {"lineOrder", 1},  {"envmap", 1},      {"deepImageState", 1}, {"rational", 8},
      {"timecode", 8},   {"keycode", 28},    {"chromaticities", 32}};
  for (const auto& [fixedType, fixedSize] : kFixed)
    if (type == fixedType && size != fixedSize)
      throw Error(path + ": header attribute " + quotedName(name) + " (" + type + ") declares " + std::to_string(size) +
                  " bytes, but the type " + type + " is " + std::to_string(fixedSize) + " bytes");
}

/// A "preview" attribute: width and height, then 4 bytes a pixel, which OpenEXR
/// allocates from the width and height before reading: they must fill the size.
void checkPreview(const std::string& path, HeaderScanner& s, const std::string& name, int32_t size) {
  const std::string what = path + ": header attribute " + quotedName(name) + " (preview)";
  int32_t w = 0, h = 0;
  if (size < 8 || !s.int32(w) || !s.int32(h)) throw Error(what + " is shorter than its width and height");
  const uint64_t pixels = uint64_t(uint32_t(w)) * uint32_t(h);
  if (8 + 4 * pixels != uint64_t(size))
    throw Error(what + " of " + std::to_string(uint32_t(w)) + "x" + std::to_string(uint32_t(h)) + " pixels declares " +
                std::to_string(size) + " bytes, not " + std::to_string(8 + 4 * pixels));
  if (!s.skip(uint64_t(size) - 8)) throw Error(what + " is cut short by the end of the file");
}

/// Most bytes a zlib stream of n bytes inflates to: deflate codes a 258-byte match in at
/// least one bit, so about 1032 times its size (plus a little for a tiny stream).
uint64_t mostInflatedBytes(uint64_t n) { return n * 1032 + 1024; }

/// An "idmanifest" attribute as OpenEXR 3.1 reads it (ImfIDManifestAttribute.cpp, with
/// CompressedIDManifest::_uncompressedDataSize a size_t): the uncompressed size as 8
/// bytes, then size - 4 bytes of zlib stream, so it reads 4 bytes past the declared
/// value, the start of the next attribute's name ("line" of the "lineOrder" that
/// follows in every file OpenEXR writes, which leaves an attribute "Order"). The scan
/// follows it there, so it reads the rest of the header where OpenEXR does. The
/// uncompressed size is allocated when the manifest is read (IDManifest's constructor):
/// refused beyond what the stored bytes can inflate to, or over the memory budget. A
/// size under 4 is OpenEXR's own line ("Invalid size field reading idmanifest attribute").
bool checkIdManifest(const std::string& path, HeaderScanner& s, const std::string& name, int32_t size) {
  if (size < 4) return s.skip(uint64_t(size));
  const std::string what = path + ": header attribute " + quotedName(name) + " (idmanifest)";
  uint64_t declared = 0;
  if (!s.uint64(declared)) return false;
  const uint64_t stored = uint64_t(size) - 4;  // what OpenEXR reads as the zlib stream
  if (declared > mostInflatedBytes(stored))
    throw Error(what + " declares " + std::to_string(declared) + " bytes uncompressed, more than its " +
                std::to_string(stored) + " stored bytes can inflate to");
  checkMemoryBudget(what + ": its uncompressed manifest of " + std::to_string(declared) + " bytes", declared);
  return s.skip(stored);
}

/// One header's attributes; false when the scan cannot go on (left to OpenEXR).
bool scanHeader(const std::string& path, HeaderScanner& s, size_t maxName) {
  std::string name, type;
  for (;;) {
    if (!s.text(path, name, maxName, "attribute name")) return false;
    if (name.empty()) return true;
    int32_t size = 0;
    if (!s.text(path, type, maxName, "attribute type name") || !s.int32(size)) return false;
    const uint64_t left = s.size() - s.position();
    if (size < 0 || uint64_t(size) > left)
      throw Error(path + ": header attribute " + quotedName(name) + " (" + escapeText(type) + ") declares " +
                  std::to_string(size) + " bytes, but only " + std::to_string(left) + " bytes of the " +
                  std::to_string(s.size()) + "-byte file follow");
    if (type == "chlist") {
      // OpenEXR reads a channel list by its own structure, not by the declared
      // size, so the two must agree or it reads the rest of the header elsewhere.
      const uint64_t start = s.position();
      std::string channel;
      for (;;) {  // name\0, then type, pLinear, 3 reserved bytes, xSampling, ySampling: 16 bytes
        if (!s.text(path, channel, maxName, "channel name")) return false;
        if (channel.empty()) break;
        if (!s.skip(16)) return false;
      }
      if (s.position() - start != uint64_t(size))
        throw Error(path + ": header attribute " + quotedName(name) + " (chlist) holds " +
                    std::to_string(s.position() - start) + " bytes of channels but declares " + std::to_string(size));
      continue;
    }
    if (type == "tiledesc") {
      checkTileDescription(path, s, name, size);
      continue;
    }
    checkFixedSize(path, name, type, size);
    if (type == "idmanifest") {
      if (!checkIdManifest(path, s, name, size)) return false;
      continue;
    }
    if (type == "preview") {
      checkPreview(path, s, name, size);
      continue;
    }
    if (!s.skip(uint64_t(size))) return false;
  }
}

}  // namespace

bool HeaderBytes::reach(uint64_t end) {
  if (end > size_) return false;
  if (end <= bytes_.size()) return true;
  if (failed_) return false;
  // Whole blocks (up to the file's size): the header and the start of the offset tables, usually one block.
  const uint64_t want = std::min(size_, (end + kHeaderBlock - 1) / kHeaderBlock * kHeaderBlock);
  if (want > kHeaderBlock) checkMemoryBudget(path_ + ": its header of " + std::to_string(end) + " bytes", want);
  const size_t have = bytes_.size();
  bytes_.resize(static_cast<size_t>(want));
  size_t got = have;
  while (got < bytes_.size()) {
    const ssize_t n = ::pread(fd_, bytes_.data() + got, bytes_.size() - got, static_cast<off_t>(got));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  if (got < bytes_.size()) failed_ = true;  // shrunk or unreadable: OpenEXR meets it and says so
  bytes_.resize(got);
  return end <= got;
}

void checkHeaderSizes(const std::string& path, HeaderBytes& header) {
  if (header.fileSize() < 8) return;
  HeaderScanner s(header);
  int32_t magic = 0, version = 0;
  if (!s.int32(magic) || !s.int32(version) || magic != 20000630) return;
  const bool longNames = (version & 0x400) != 0, multiPart = (version & 0x1000) != 0;
  const size_t maxName = longNames ? 255 : 31;
  for (;;) {
    if (!scanHeader(path, s, maxName) || !multiPart || s.peekEnd()) return;
  }
}

}  // namespace deepref::deep::exr::detail
