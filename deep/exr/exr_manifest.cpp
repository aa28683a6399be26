// The id manifest (OpenEXR's idManifest attribute): read into our per-channel map, and
// written from it. Before OpenEXR builds a manifest read from a file, it is inflated here
// and walked (docs/robustness.md, "Header attributes"): OpenEXR 3.1.5's IDManifest
// allocates from counts it has not yet held to the data (a string count of 2^31 - 1 in an
// 8-byte manifest is 16 GiB of zero-filled lengths, about a minute), copies strings by
// common prefixes that can grow a few hundred kilobytes into gigabytes, and walks every
// entry of every mapping run. The walk refuses a manifest that is cut short or out of
// step, plans what OpenEXR will allocate against the memory budget, and bounds the
// mapping runs; only then does OpenEXR parse the same inflated bytes.
#include <zlib.h>

#include <OpenEXR/ImfIDManifest.h>
#include <OpenEXR/ImfIDManifestAttribute.h>
#include <OpenEXR/ImfStandardAttributes.h>

#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/memory_budget.h"
#include "deep/exr/exr_support.h"

namespace deepref::deep::exr::detail {
namespace {

/// A reader over the inflated manifest, field by field as OpenEXR's Xdr reads them
/// (little-endian); every field past the end is refused, naming it.
class ManifestReader {
 public:
  ManifestReader(std::string what, const std::vector<char>& bytes) : what_(std::move(what)), bytes_(bytes) {}

  [[noreturn]] void refuse(const std::string& why) const { throw Error(what_ + ": " + why); }
  uint64_t left() const { return bytes_.size() - at_; }

  const char* take(uint64_t n, const std::string& item) {
    if (n > left())
      refuse(item + " needs " + std::to_string(n) + " bytes, but the manifest ends " + std::to_string(left()) +
             " bytes on (it has " + std::to_string(bytes_.size()) + ")");
    const char* p = bytes_.data() + at_;
    at_ += n;
    return p;
  }
  uint64_t little(int n, const std::string& item) {
    const auto* p = reinterpret_cast<const unsigned char*>(take(uint64_t(n), item));
    uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  int32_t int32(const std::string& item) { return static_cast<int32_t>(static_cast<uint32_t>(little(4, item))); }
  /// OpenEXR's variable-length integer: 7 bits a byte, low bits first. More than 10 bytes
  /// would shift past 64 bits in OpenEXR 3.1.5 (undefined behaviour there): refused.
  uint64_t varint(const std::string& item) {
    uint64_t value = 0;
    for (int shift = 0;; shift += 7) {
      if (shift >= 70) refuse(item + " is a variable-length integer of more than 10 bytes");
      const auto byte = static_cast<unsigned char>(*take(1, item));
      value |= uint64_t(byte & 127u) << shift;
      if (!(byte & 128u)) return value;
    }
  }

 private:
  std::string what_;
  const std::vector<char>& bytes_;
  uint64_t at_ = 0;
};

/// What OpenEXR will allocate for the manifest, summed without overflow and held to the
/// memory budget as it grows.
class PlannedBytes {
 public:
  explicit PlannedBytes(std::string what) : what_(std::move(what)) {}
  void add(uint64_t count, uint64_t each) {
    uint64_t product = 0, sum = 0;
    if (__builtin_mul_overflow(count, each, &product) || __builtin_add_overflow(total_, product, &sum))
      sum = std::numeric_limits<uint64_t>::max();
    total_ = sum;
    if (total_ > memoryBudget()) checkMemoryBudget(what_, total_);
  }

 private:
  std::string what_;
  uint64_t total_ = 0;
};

/// A std::string of n characters: the object, and its heap block beyond libstdc++'s 15
/// characters kept in place.
uint64_t stringBytes(uint64_t n) { return sizeof(std::string) + (n > 15 ? n + 1 : 0); }
/// A node of a std::set or std::map beside its value: the tree's links and colour.
constexpr uint64_t kTreeNode = 32;
/// The mapping runs together may name at most this many entries per string of the
/// table (a written manifest names each once; OpenEXR walks every entry of every run).
constexpr uint64_t kRunEntriesPerString = 16;

/// A string count OpenEXR reads as an int32 and allocates from: held to the bytes left,
/// each string needing at least its one-byte length.
uint64_t stringCount(ManifestReader& r, const std::string& list) {
  const int32_t n = r.int32(list + "'s string count");
  if (n < 0) r.refuse(list + " declares " + std::to_string(n) + " strings");
  if (uint64_t(n) > r.left())
    r.refuse(list + " declares " + std::to_string(n) + " strings, but only " + std::to_string(r.left()) +
             " bytes of the manifest follow");
  return uint64_t(n);
}

/// One string list (count, the lengths, then the strings) of a channel group: its strings'
/// memory planned at `perString` (a set's node or a vector's slot) each. Returns the count.
uint64_t groupList(ManifestReader& r, PlannedBytes& planned, std::vector<uint64_t>& lengths,
                   const std::string& list, uint64_t perString) {
  const uint64_t n = stringCount(r, list);
  planned.add(n, sizeof(size_t));  // OpenEXR's lengths
  lengths.resize(n);
  for (uint64_t i = 0; i < n; ++i) lengths[i] = r.varint(list + "'s length " + std::to_string(i));
  for (uint64_t i = 0; i < n; ++i) {
    r.take(lengths[i], list + "'s string " + std::to_string(i));
    planned.add(1, perString + stringBytes(lengths[i]));
  }
  return n;
}

/// The manifest's string table, each string expanded by its common prefix with the one
/// before (a 1-byte prefix count, or 2 bytes, high first, after a string of more than 255
/// characters): the expanded lengths into `sizes`.
void stringTable(ManifestReader& r, PlannedBytes& planned, std::vector<uint64_t>& sizes) {
  const uint64_t n = stringCount(r, "its string table");
  planned.add(n, sizeof(size_t) + sizeof(int) + 1);  // OpenEXR's lengths, mapping and seen flags
  sizes.resize(n);
  for (uint64_t i = 0; i < n; ++i) sizes[i] = r.varint("the table's length " + std::to_string(i));
  for (uint64_t i = 0; i < n; ++i) {
    const std::string item = "the table's string " + std::to_string(i);
    const auto* p = reinterpret_cast<const unsigned char*>(r.take(sizes[i], item));
    if (i > 0) {
      const uint64_t prefix = sizes[i - 1] > 255 ? 2 : 1;
      if (sizes[i] < prefix)
        r.refuse(item + " has " + std::to_string(sizes[i]) + " bytes, fewer than its " + std::to_string(prefix) +
                 "-byte common-prefix count");
      const uint64_t common = prefix == 2 ? (uint64_t(p[0]) << 8) + p[1] : p[0];
      if (common > sizes[i - 1])
        r.refuse(item + " shares " + std::to_string(common) + " characters with the string before, which has " +
                 std::to_string(sizes[i - 1]));
      sizes[i] = common + sizes[i] - prefix;
    }
    planned.add(2, stringBytes(sizes[i]));  // the stored string, then the expanded one
  }
}

/// The mapping runs (first, last: table indices, each taken once in order) into `mapping`
/// (the index of each position; positions no run reaches are 0, as OpenEXR leaves them).
void mappingRuns(ManifestReader& r, uint64_t strings, std::vector<uint64_t>& mapping) {
  const int32_t runs = r.int32("its mapping run count");
  mapping.assign(strings, 0);
  std::vector<bool> seen(strings, false);
  uint64_t named = 0, next = 0;
  for (int32_t k = 0; k < runs; ++k) {
    const std::string item = "mapping run " + std::to_string(k);
    const int32_t first = r.int32(item), last = r.int32(item);
    if (first < 0 || last < first || uint64_t(last) >= strings)
      r.refuse(item + " (" + std::to_string(first) + " to " + std::to_string(last) +
               ") is not a range of the table's " + std::to_string(strings) + " strings");
    named += uint64_t(last - first) + 1;
    if (named > kRunEntriesPerString * strings + 1024)
      r.refuse("its mapping runs name " + std::to_string(named) + " entries or more, for a table of " +
               std::to_string(strings) + " strings");
    for (int32_t e = first; e <= last; ++e)
      if (!seen[size_t(e)]) seen[size_t(e)] = true, mapping[next++] = uint64_t(e);
  }
}

/// One channel group: its channels (a set), its components (a vector), lifetime, hash and
/// encoding schemes, then its id table, each id mapping to one table string per component.
void channelGroup(ManifestReader& r, PlannedBytes& planned, const std::vector<uint64_t>& sizes,
                  const std::vector<uint64_t>& mapping, int32_t g, std::vector<uint64_t>& lengths) {
  const std::string group = "channel group " + std::to_string(g);
  groupList(r, planned, lengths, group + "'s channel list", kTreeNode);
  const uint64_t components = groupList(r, planned, lengths, group + "'s component list", 0);
  r.take(1, group + "'s lifetime");
  for (const char* scheme : {"'s hash scheme", "'s encoding scheme"}) {
    const uint64_t n = r.little(4, group + scheme + " length");
    r.take(n, group + scheme);
    planned.add(1, stringBytes(n));
  }
  const int storage = static_cast<unsigned char>(*r.take(1, group + "'s storage scheme"));
  const int32_t ids = r.int32(group + "'s id count");
  for (int32_t e = 0; e < ids; ++e) {
    const std::string item = group + "'s id " + std::to_string(e);
    if (storage == 0) r.take(8, item);
    else if (storage == 1) r.take(4, item);
    else r.varint(item);
    planned.add(1, kTreeNode + sizeof(uint64_t) + sizeof(std::vector<std::string>));
    for (uint64_t c = 0; c < components; ++c) {
      // OpenEXR keeps the index in an int: the low 32 bits of the integer read.
      const auto index = static_cast<int32_t>(static_cast<uint32_t>(r.varint(item + "'s string index")));
      if (index < 0 || uint64_t(index) >= sizes.size())
        r.refuse(item + "'s string index " + std::to_string(index) + " is outside the table's " +
                 std::to_string(sizes.size()) + " strings");
      planned.add(1, stringBytes(sizes[mapping[size_t(index)]]));
    }
  }
}

/// Walks the inflated manifest as OpenEXR 3.1.5's IDManifest::init reads it.
void checkManifest(const std::string& what, const std::vector<char>& bytes) {
  ManifestReader r(what, bytes);
  PlannedBytes planned(what + ": its tables as OpenEXR builds them");
  const uint32_t version = static_cast<uint32_t>(r.little(4, "its version"));
  if (version != 0) r.refuse("version " + std::to_string(version) + " (0 expected)");
  std::vector<uint64_t> sizes, mapping, lengths;
  stringTable(r, planned, sizes);
  mappingRuns(r, sizes.size(), mapping);
  const int32_t groups = r.int32("its channel group count");
  constexpr uint64_t kLeastGroup = 22;  // two empty lists, lifetime, two empty schemes, storage, id count
  if (groups < 0 || uint64_t(groups) > r.left() / kLeastGroup)
    r.refuse("it declares " + std::to_string(groups) + " channel groups, but only " + std::to_string(r.left()) +
             " bytes follow (at least " + std::to_string(kLeastGroup) + " a group)");
  planned.add(uint64_t(groups), sizeof(Imf::IDManifest::ChannelGroupManifest));
  for (int32_t g = 0; g < groups; ++g) channelGroup(r, planned, sizes, mapping, g, lengths);
}

/// The manifest's zlib stream inflated to exactly its declared size (the pre-check of the
/// header held that size to the budget and to what the stored bytes can inflate to).
std::vector<char> inflateManifest(const std::string& what, const Imf::CompressedIDManifest& compressed) {
  const uint64_t declared = compressed._uncompressedDataSize;
  if (declared < 4) throw Error(what + ": declares " + std::to_string(declared) + " bytes uncompressed (4 at least)");
  checkMemoryBudget(what + ": its uncompressed manifest of " + std::to_string(declared) + " bytes", declared);
  std::vector<char> bytes(static_cast<size_t>(declared));
  uLongf got = static_cast<uLongf>(declared);
  const int rc = uncompress(reinterpret_cast<Bytef*>(bytes.data()), &got, compressed._data,
                            static_cast<uLong>(compressed._compressedDataSize > 0 ? compressed._compressedDataSize : 0));
  if (rc == Z_BUF_ERROR && got == declared)
    throw Error(what + ": its zlib stream inflates to more than its declared " + std::to_string(declared) + " bytes");
  if (rc != Z_OK) throw Error(what + ": its zlib stream does not inflate (zlib: " + zError(rc) + ")");
  if (got != declared)
    throw Error(what + ": its zlib stream inflates to " + std::to_string(got) + " bytes, not its declared " +
                std::to_string(declared));
  return bytes;
}

}  // namespace

DeepImage::IdManifest readIdManifest(const std::string& path, const Imf::Header& header) {
  DeepImage::IdManifest result;
  if (!Imf::hasIDManifest(header)) return result;
  const std::string what = path + ": header attribute 'idManifest' (idmanifest)";
  const std::vector<char> bytes = inflateManifest(what, Imf::idManifestAttribute(header).value());
  checkManifest(what, bytes);
  const Imf::IDManifest manifest(bytes.data(), bytes.data() + bytes.size());
  for (size_t g = 0; g < manifest.size(); ++g) {
    const Imf::IDManifest::ChannelGroupManifest& group = manifest[g];
    const std::vector<std::string>& components = group.getComponents();
    // "id2" groups split 64-bit ids over two channels: the first channel name
    // (sorted) holds the low word, the second the high word.
    const bool split = group.getEncodingScheme() == Imf::IDManifest::ID2_SCHEME && group.getChannels().size() == 2;
    int word = 0;
    for (const std::string& channel : group.getChannels()) {
      std::map<uint32_t, std::string>& table = result[channel];
      result.hashSchemes[channel] = group.getHashScheme();
      for (auto it = group.begin(); it != group.end(); ++it) {
        std::string text;
        const std::vector<std::string>& parts = it.text();
        for (size_t i = 0; i < parts.size(); ++i) {
          if (parts.size() > 1 && i < components.size()) text += (i ? ", " : "") + components[i] + "=" + parts[i];
          else text += (i ? ", " : "") + parts[i];
        }
        const uint64_t id = it.id();
        table.emplace(static_cast<uint32_t>(split && word == 1 ? id >> 32 : id), text);
      }
      ++word;
    }
  }
  return result;
}

void writeIdManifest(Imf::Header& header, const DeepImage::IdManifest& manifest) {
  if (manifest.empty()) return;
  Imf::IDManifest out;
  for (const auto& [channel, table] : manifest) {
    Imf::IDManifest::ChannelGroupManifest& group = out.add(channel);
    group.setComponent(channel);
    group.setEncodingScheme(Imf::IDManifest::ID_SCHEME);
    // Only the two schemes deepref knows are written; anything else read from a file is not vouched for.
    const bool hashed = manifest.hashScheme(channel) == Imf::IDManifest::MURMURHASH3_32;
    group.setHashScheme(hashed ? Imf::IDManifest::MURMURHASH3_32 : Imf::IDManifest::NOTHASHED);
    group.setLifetime(hashed ? Imf::IDManifest::LIFETIME_STABLE : Imf::IDManifest::LIFETIME_FRAME);
    for (const auto& [id, text] : table) group.insert(id, text);
  }
  Imf::addIDManifest(header, Imf::CompressedIDManifest(out));
}

}  // namespace deepref::deep::exr::detail
