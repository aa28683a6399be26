// Header attributes whose values hold lengths of their own (docs/robustness.md,
// "The header pre-check"): a stringvector (int32 length, then the bytes, per
// string) and the compressed idManifest (int32 uncompressed size, then a zlib
// stream of version, string table, mapping and channel groups, lengths as
// variable-length integers). Each hostile header is assembled here from the
// OpenEXR file layout; the zlib stream of a crafted manifest comes from
// Python's zlib (/usr/bin/python3), an encoder independent of the product. Valid
// attributes are written by OpenEXR's own API and must still read.
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIDManifest.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringVectorAttribute.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/memory_budget.h"
#include "deep/exr/deep_exr.h"
#include "tests/test_support.h"

namespace {

namespace exr = deepref::deep::exr;
using deepref::Error;
using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::testing::readFileText;
using deepref::testing::scratchDir;
using deepref::testing::writeFileText;

std::string errorOf(const std::function<void()>& body) {
  try {
    body();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a deepref::Error: ") + e.what();
  }
  return "(no error)";
}

std::string int32Bytes(int32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

/// name\0 type\0 int32 size, value: one header attribute as the file stores it.
std::string attribute(const std::string& name, const std::string& type, const std::string& value) {
  return name + std::string(1, '\0') + type + std::string(1, '\0') + int32Bytes(int32_t(value.size())) + value;
}

/// The bytes of a valid 1x1 deep file with one sample, written by deepref (OpenEXR's writer).
std::string validDeepFileBytes(const std::string& dir) {
  DeepSample d;
  d.z = d.zBack = 1.0f;
  exr::writeDeep(dir + "/ok.exr", DeepImage::fromPixels(Box2i::fromSize(1, 1), {{d}}));
  return readFileText(dir + "/ok.exr");
}

/// `extra` inserted into a valid 1x1 deep file's header (single part, one chunk) just
/// before the attribute named `before` (OpenEXR writes them sorted: an idManifest comes
/// before lineOrder), its one chunk offset moved by the bytes inserted; written to DIR/NAME.
std::string withAttribute(const std::string& dir, const std::string& name, const std::string& extra,
                          const std::string& before = "lineOrder") {
  std::string bytes = validDeepFileBytes(dir);
  size_t at = 8, insertAt = 0;  // magic, version; then name\0 type\0 int32 size value ... up to a NUL
  while (bytes.at(at) != '\0') {
    const size_t nameEnd = bytes.find('\0', at), typeEnd = bytes.find('\0', nameEnd + 1);
    if (bytes.compare(at, nameEnd - at, before) == 0) insertAt = at;
    int32_t size = 0;
    std::memcpy(&size, bytes.data() + typeEnd + 1, 4);
    at = typeEnd + 5 + size_t(size);
  }
  EXPECT_NE(insertAt, 0u) << before;
  uint64_t offset = 0;  // the offset table (one entry) right after the header's NUL
  std::memcpy(&offset, bytes.data() + at + 1, 8);
  offset += extra.size();
  bytes.replace(at + 1, 8, reinterpret_cast<const char*>(&offset), 8);
  const std::string path = dir + "/" + name;
  writeFileText(path, bytes.substr(0, insertAt) + extra + bytes.substr(insertAt));
  return path;
}

/// zlib's compress() of `raw`, as Python's zlib module makes it (an encoder independent of deepref).
std::string zlibCompress(const std::string& dir, const std::string& raw) {
  const std::string in = dir + "/raw.bin", out = dir + "/z.bin";
  writeFileText(in, raw);
  const std::string cmd = "/usr/bin/python3 -c 'import sys, zlib; open(sys.argv[2], \"wb\").write(zlib.compress("
                          "open(sys.argv[1], \"rb\").read()))' " + in + " " + out;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return readFileText(out);
}

std::string varint(uint64_t v) {
  std::string s;
  do {
    unsigned char b = v & 127;
    v >>= 7;
    if (v) b |= 128;
    s += char(b);
  } while (v);
  return s;
}

/// A string list of an ID manifest: int32 count, the lengths as variable-length integers, the strings.
/// `lengths` overrides the stored lengths (a lying one) when not empty.
std::string stringList(const std::vector<std::string>& strings, const std::vector<uint64_t>& lengths = {}) {
  std::string s = int32Bytes(int32_t(strings.size()));
  for (size_t i = 0; i < strings.size(); ++i) s += varint(lengths.empty() ? strings[i].size() : lengths[i]);
  for (const std::string& t : strings) s += t;
  return s;
}

/// An uncompressed ID manifest (OpenEXR's IDManifest::serialize layout, version 0): the string
/// table `table` (with `tableLengths` as its stored lengths), one mapping run over it, and one
/// channel group "object" (component "object", lifetime frame, hash "none", encoding "id",
/// 32-bit ids) mapping id 5 to string 0.
std::string rawManifest(const std::vector<std::string>& table, const std::vector<uint64_t>& tableLengths = {}) {
  std::string m = int32Bytes(0) + stringList(table, tableLengths);
  m += int32Bytes(1) + int32Bytes(0) + int32Bytes(int32_t(table.size()) - 1);  // one run: 0..n-1
  m += int32Bytes(1);                                                         // one channel group
  m += stringList({"object"}) + stringList({"object"}) + std::string(1, '\1');
  m += int32Bytes(4) + "none" + int32Bytes(2) + "id";
  m += std::string(1, '\1') + int32Bytes(1) + int32Bytes(5) + varint(0);
  return m;
}

/// The idManifest attribute of `raw` as OpenEXR 3.1 stores it (CompressedIDManifest: its size_t
/// uncompressed size as 8 bytes, then the zlib stream); `declared` replaces the real size.
std::string manifestAttribute(const std::string& dir, const std::string& raw,
                              std::optional<uint64_t> declared = std::nullopt) {
  const uint64_t size = declared.value_or(raw.size());
  return attribute("idManifest", "idmanifest",
                   std::string(reinterpret_cast<const char*>(&size), 8) + zlibCompress(dir, raw));
}

}  // namespace

/// OpenEXR's line for a file its header parse refuses, as the readers pass it on.
std::string openExrRefusal(const std::string& path, const std::string& what) {
  return path + ": Cannot read image file \"" + path + "\". " + what;
}

// OpenEXR 3.1 guards a stringvector's lengths itself (StringVectorAttribute::readValueFrom:
// each length must be 0..what is left of the declared size), so the pre-check adds nothing:
// a length past the value, a negative one, and a value ending inside a length field are
// OpenEXR's one line through every reader, before it allocates.
TEST(ExrAttributes, AStringVectorWithALyingLengthIsOpenExrsOwnOneLine) {
  const std::string dir = scratchDir("sv_lying");
  struct Case { std::string name, value; };
  for (const Case& c : {Case{"past.exr", int32Bytes(3) + "abc" + int32Bytes(1000) + "xyz"},
                        Case{"negative.exr", int32Bytes(-5) + "abcd"},
                        Case{"cut.exr", int32Bytes(3) + "abc" + "xy"}}) {
    SCOPED_TRACE(c.name);
    const std::string path = withAttribute(dir, c.name, attribute("names", "stringvector", c.value));
    const std::string line = openExrRefusal(path, "Invalid size field reading stringvector attribute");
    EXPECT_EQ(errorOf([&] { exr::readDeep(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::readDeepInfo(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::DeepRowReader r(path); }), line);
  }
}

// Valid stringvectors still read: one in a deep header (lengths as the layout gives them),
// and one OpenEXR's own writer put in a flat file.
TEST(ExrAttributes, ValidStringVectorsStillRead) {
  const std::string dir = scratchDir("sv_valid");
  const std::string value = int32Bytes(1) + "a" + int32Bytes(2) + "bc" + int32Bytes(0);
  const std::string deep = withAttribute(dir, "deep.exr", attribute("names", "stringvector", value));
  EXPECT_EQ(exr::readDeepInfo(deep).attributes.at("names"), "\"a\", \"bc\", \"\"");
  EXPECT_EQ(exr::readDeep(deep).sampleCounts(), std::vector<uint32_t>{1});

  const std::string flat = dir + "/flat.exr";
  {
    Imf::Header header(2, 1);
    header.channels().insert("R", Imf::Channel(Imf::FLOAT));
    header.insert("names", Imf::StringVectorAttribute({"first", "", "third one"}));
    Imf::OutputFile out(flat.c_str(), header);
    float pixels[2] = {0.5f, 2.0f};
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(pixels), sizeof(float), 2 * sizeof(float)));
    out.setFrameBuffer(fb);
    out.writePixels(1);
  }
  EXPECT_EQ(exr::readFlat(flat).data, (std::vector<float>{0.5f, 2.0f}));
  exr::FlatRowReader reader(flat);
  EXPECT_EQ(reader.readRows(0, 0).data, (std::vector<float>{0.5f, 2.0f}));
}

// An ID manifest written by OpenEXR's own API (writeDeep: Imf::CompressedIDManifest) reads back.
// OpenEXR 3.1 reads that attribute 4 bytes past its declared size (an 8-byte uncompressed size,
// then size - 4 bytes), into the next attribute's name: the "lineOrder" after it reads as an
// attribute "Order" as well. This pins that behaviour, which the pre-check follows: should an
// OpenEXR update read the attribute by its size, this fails, and the pre-check must stop following it.
TEST(ExrAttributes, AnIdManifestWrittenByOpenExrStillReads) {
  const std::string dir = scratchDir("manifest_valid");
  DeepSample d;
  d.z = d.zBack = 1.0f;
  deepref::deep::ChannelLayout layout;
  layout.idChannels = {"object"};
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{d}}, layout);
  image.idManifest()["object"][5] = "alpha";
  image.idManifest()["object"][9] = "beta";
  exr::writeDeep(dir + "/api.exr", image);
  const DeepImage read = exr::readDeep(dir + "/api.exr");
  EXPECT_EQ(read.idManifest().at("object"), (std::map<uint32_t, std::string>{{5, "alpha"}, {9, "beta"}}));
  const exr::DeepFileInfo info = exr::readDeepInfo(dir + "/api.exr");
  EXPECT_EQ(info.attributes.at("Order"), "increasing_y");

  // The same manifest assembled here from the layout and compressed by Python's zlib.
  const std::string path = withAttribute(dir, "built.exr", manifestAttribute(dir, rawManifest({"alpha"})));
  EXPECT_EQ(exr::readDeep(path).idManifest().at("object"), (std::map<uint32_t, std::string>{{5, "alpha"}}));
}

// The manifest is inflated and walked before OpenEXR builds it (exr_manifest.cpp): a string
// length past the end of the inflated bytes is one line naming the string. rawManifest({"alpha"},
// {200}) stores the version (4 bytes), the string count (4) and the length 200 (a 2-byte
// variable-length integer), so string 0 starts 10 bytes in.
TEST(ExrAttributes, AnIdManifestWithALyingStringLengthIsOneLine) {
  const std::string dir = scratchDir("manifest_lying");
  const std::string raw = rawManifest({"alpha"}, {200});
  const std::string path = withAttribute(dir, "lying.exr", manifestAttribute(dir, raw));
  const std::string line = path + ": header attribute 'idManifest' (idmanifest): the table's string 0 needs 200 "
                           "bytes, but the manifest ends " + std::to_string(raw.size() - 10) + " bytes on (it has " +
                           std::to_string(raw.size()) + ")";
  EXPECT_EQ(errorOf([&] { exr::readDeep(path); }), line);
  EXPECT_EQ(errorOf([&] { exr::DeepRowReader r(path); }), line);
  const std::string tiny = withAttribute(dir, "tiny.exr", attribute("idManifest", "idmanifest", "ab"));
  EXPECT_EQ(errorOf([&] { exr::readDeep(tiny); }), openExrRefusal(tiny, "Invalid size field reading idmanifest attribute"));
}

namespace {
/// The table {"alpha"} and one mapping run over it: the start of a manifest up to its group count.
std::string manifestUpToGroups() { return int32Bytes(0) + stringList({"alpha"}) + int32Bytes(1) + int32Bytes(0) + int32Bytes(0); }
}  // namespace

// OpenEXR 3.1.5 allocates from a manifest's counts before it meets the end of the data: a
// string count of 2^31 - 1 in an 8-byte manifest is 16 GiB of zero-filled lengths (about a
// minute here, measured with a throwaway program). Each count is held to the bytes that follow
// (a string needs at least its one-byte length, a channel group 22 bytes), and every other
// field that would send OpenEXR out of step or past the end is one line naming it.
TEST(ExrAttributes, AnIdManifestsCountsAreHeldToItsBytesBeforeOpenExrAllocates) {
  const std::string dir = scratchDir("manifest_counts");
  // A table string after the first begins with the count of characters it shares with the one before.
  std::string runs = int32Bytes(0) + stringList({"a", std::string("\0b", 2)}) + int32Bytes(2000);
  for (int k = 0; k < 2000; ++k) runs += int32Bytes(0) + int32Bytes(1);
  struct Case { std::string raw, line; };
  const Case cases[] = {
      {int32Bytes(0) + int32Bytes(0x7fffffff), "its string table declares 2147483647 strings, but only 0 bytes of the manifest follow"},
      {int32Bytes(0) + int32Bytes(-1), "its string table declares -1 strings"},
      {int32Bytes(7) + int32Bytes(0), "version 7 (0 expected)"},
      {manifestUpToGroups() + int32Bytes(0x7fffffff),
       "it declares 2147483647 channel groups, but only 0 bytes follow (at least 22 a group)"},
      {manifestUpToGroups() + int32Bytes(1) + int32Bytes(1000000) + std::string(30, '\0'),
       "channel group 0's channel list declares 1000000 strings, but only 30 bytes of the manifest follow"},
      {int32Bytes(0) + int32Bytes(1) + std::string(11, '\x80') + "a",
       "the table's length 0 is a variable-length integer of more than 10 bytes"},
      {int32Bytes(0) + stringList({"a", std::string("\0b", 2)}) + int32Bytes(1) + int32Bytes(0) + int32Bytes(2),
       "mapping run 0 (0 to 2) is not a range of the table's 2 strings"},
      // Runs of 2 entries each: past 16 x 2 + 1024 = 1056 entries at the 529th run.
      {runs, "its mapping runs name 1058 entries or more, for a table of 2 strings"},
      {int32Bytes(0) + stringList({"abc", "\x05x"}), "the table's string 1 shares 5 characters with the string before, which has 3"},
      {int32Bytes(0) + stringList({"abc", ""}), "the table's string 1 has 0 bytes, fewer than its 1-byte common-prefix count"},
      {manifestUpToGroups(), "its channel group count needs 4 bytes, but the manifest ends 0 bytes on (it has 26)"},
  };
  for (size_t i = 0; i < std::size(cases); ++i) {
    const std::string path = withAttribute(dir, "case" + std::to_string(i) + ".exr", manifestAttribute(dir, cases[i].raw));
    EXPECT_EQ(errorOf([&] { exr::readDeep(path); }), path + ": header attribute 'idManifest' (idmanifest): " + cases[i].line);
  }
}

// Manifests OpenEXR's own serializer writes (Imf::CompressedIDManifest of a random
// Imf::IDManifest: one to three channel groups of one or two channels and one to three
// components, every hash scheme and lifetime, ids from 0 to 2^64 - 1 so that each storage
// scheme is used, texts empty, short, over 255 characters and sharing prefixes) pass the walk
// and read back with every channel and id OpenEXR was given: the walk refuses nothing OpenEXR
// writes.
TEST(ExrAttributes, RandomManifestsWrittenByOpenExrPassTheWalk) {
  const std::string dir = scratchDir("manifest_random");
  std::mt19937_64 rng(20261218);
  const std::vector<std::string> hashes = {Imf::IDManifest::NOTHASHED, Imf::IDManifest::MURMURHASH3_32,
                                           Imf::IDManifest::MURMURHASH3_64, Imf::IDManifest::CUSTOMHASH};
  const std::string longStem(300, 'm');
  for (int trial = 0; trial < 40; ++trial) {
    Imf::IDManifest manifest;
    std::map<std::string, std::set<uint32_t>> expected;  // channel -> the ids (low words) it maps
    const int groups = 1 + int(rng() % 3);
    for (int g = 0; g < groups; ++g) {
      std::set<std::string> channels;
      const int channelCount = 1 + int(rng() % 2);
      for (int c = 0; c < channelCount; ++c) channels.insert("c" + std::to_string(trial) + "_" + std::to_string(g) + "_" + std::to_string(c));
      Imf::IDManifest::ChannelGroupManifest& group = manifest.add(channels);
      std::vector<std::string> components;
      for (int k = 0, n = 1 + int(rng() % 3); k < n; ++k) components.push_back("part" + std::to_string(k));
      group.setComponents(components);
      group.setHashScheme(hashes[rng() % hashes.size()]);
      group.setEncodingScheme(channelCount == 2 ? Imf::IDManifest::ID2_SCHEME : Imf::IDManifest::ID_SCHEME);
      group.setLifetime(Imf::IDManifest::IdLifetime(rng() % 3));
      const uint64_t idRange = trial % 3 == 0 ? 200 : trial % 3 == 1 ? uint64_t(1) << 32 : ~uint64_t(0);
      for (int e = 0, n = 1 + int(rng() % 40); e < n; ++e) {
        const uint64_t id = rng() % idRange;
        std::vector<std::string> text;
        for (size_t k = 0; k < components.size(); ++k) {
          const int form = int(rng() % 4);
          text.push_back(form == 0 ? std::string() : form == 1 ? "t" + std::to_string(rng() % 50)
                                                   : form == 2 ? longStem + std::to_string(rng() % 1000)
                                                               : "shared/prefix/" + std::to_string(rng() % 7));
        }
        if (group.find(id) != group.end()) continue;  // one text per id
        group.insert(id, text);
        const bool split = channelCount == 2;
        int word = 0;
        for (const std::string& channel : channels)
          expected[channel].insert(uint32_t(split && word++ == 1 ? id >> 32 : id));
      }
    }
    const Imf::CompressedIDManifest compressed(manifest);
    const uint64_t size = compressed._uncompressedDataSize;
    const std::string value = std::string(reinterpret_cast<const char*>(&size), 8) +
                              std::string(reinterpret_cast<const char*>(compressed._data), size_t(compressed._compressedDataSize));
    const std::string path = withAttribute(dir, "random" + std::to_string(trial) + ".exr",
                                           attribute("idManifest", "idmanifest", value));
    DeepImage read;
    ASSERT_NO_THROW(read = exr::readDeep(path)) << "trial " << trial << ": " << errorOf([&] { exr::readDeep(path); });
    std::map<std::string, std::set<uint32_t>> got;
    for (const auto& [channel, table] : read.idManifest())
      for (const auto& entry : table) got[channel].insert(entry.first);
    EXPECT_EQ(got, expected) << "trial " << trial;
  }
}

// A string of the table is stored as the count of characters it shares with the one before
// (2 bytes after a string of more than 255) and its own: 5000 strings of 3 stored bytes, each one
// character longer than the last, are 20 KB that OpenEXR expands into 14 MB of strings (300 +
// ... + 5299 characters). Over a 1 MiB budget that is one line before OpenEXR builds them;
// within the default budget the same file reads, id 5 naming string 0 (300 'a's).
TEST(ExrAttributes, AnIdManifestsExpandedStringsAreHeldToTheMemoryBudget) {
  const std::string dir = scratchDir("manifest_prefix");
  std::vector<std::string> table = {std::string(300, 'a')};
  for (int i = 1; i < 5000; ++i) {
    const int common = 299 + i;  // the whole of the string before
    table.push_back(std::string(1, char(common >> 8)) + char(common & 255) + "b");
  }
  const std::string path = withAttribute(dir, "prefix.exr", manifestAttribute(dir, rawManifest(table)));
  const uint64_t previous = deepref::memoryBudget();
  deepref::setMemoryBudget(uint64_t(1) << 20, false);
  const std::string refusal = errorOf([&] { exr::readDeep(path); });
  deepref::setMemoryBudget(previous, false);
  EXPECT_EQ(refusal.rfind(path + ": header attribute 'idManifest' (idmanifest): its tables as OpenEXR builds them needs ", 0), 0u)
      << refusal;
  EXPECT_NE(refusal.find("more than the memory budget of 1.0 MiB"), std::string::npos) << refusal;
  EXPECT_EQ(exr::readDeep(path).idManifest().at("object"), (std::map<uint32_t, std::string>{{5, std::string(300, 'a')}}));
}

// The uncompressed size OpenEXR allocates before inflating (8 bytes, a size_t) is held by the
// pre-check to what the stored zlib bytes can inflate to, and to the memory budget.
TEST(ExrAttributes, AnIdManifestDeclaringMoreThanItCanHoldIsRefused) {
  const std::string dir = scratchDir("manifest_huge");
  const std::string raw = rawManifest({"alpha"});
  const std::string z = zlibCompress(dir, raw);
  const uint64_t stored = z.size() + 4;  // OpenEXR reads size - 4 bytes after the 8-byte size
  for (uint64_t declared : {uint64_t(0x7fffffff), uint64_t(1) << 62, ~uint64_t(0)}) {
    const std::string path = withAttribute(dir, "huge.exr", manifestAttribute(dir, raw, declared));
    const std::string line = path + ": header attribute 'idManifest' (idmanifest) declares " + std::to_string(declared) +
                             " bytes uncompressed, more than its " + std::to_string(stored) +
                             " stored bytes can inflate to";
    EXPECT_EQ(errorOf([&] { exr::readDeep(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::readDeepInfo(path); }), line);
  }
  // Within what its stored bytes (1.6 KB of zlib) can hold, but over a 1 MiB budget.
  std::string filler;
  for (int i = 0; filler.size() < 3000; ++i) filler += std::to_string(i * 7919u % 100003u);
  const std::string big = rawManifest({filler});
  const std::string path = withAttribute(dir, "budget.exr", manifestAttribute(dir, big, 1200000));
  const uint64_t previous = deepref::memoryBudget();
  deepref::setMemoryBudget(uint64_t(1) << 20, false);
  const std::string refusal = errorOf([&] { exr::readDeep(path); });
  deepref::setMemoryBudget(previous, false);
  EXPECT_EQ(refusal.rfind(path + ": header attribute 'idManifest' (idmanifest): its uncompressed manifest of 1200000 "
                                 "bytes needs 1.1 MiB, more than the memory budget of 1.0 MiB", 0),
            0u)
      << refusal;
}

// After an idManifest the pre-check reads the header where OpenEXR 3.1 does (4 bytes on):
// an attribute "abc" (type "evil") there hides, from a scan by declared sizes, the attribute
// OpenEXR reads 4 bytes in, "evil" of type "x" declaring 2147418113 bytes (an opaque value
// OpenEXR would allocate). The pre-check sees what OpenEXR sees and refuses it.
TEST(ExrAttributes, TheHeaderAfterAnIdManifestIsCheckedWhereOpenExrReadsIt) {
  const std::string dir = scratchDir("manifest_shift");
  std::string hidden = std::string("abc\0evil\0", 9) + std::string("\x78\x00\x01\x00", 4);  // size 65656
  std::string value = std::string("\xff\x7f", 2) + std::string(65656 - 2, 'v');
  const std::string path = withAttribute(
      dir, "shift.exr", manifestAttribute(dir, rawManifest({"alpha"})) + hidden + value);
  const uint64_t fileSize = std::filesystem::file_size(path);
  const std::string refusal = errorOf([&] { exr::readDeepInfo(path); });
  EXPECT_EQ(refusal.rfind(path + ": header attribute 'evil' (x) declares 2147418113 bytes, but only ", 0), 0u)
      << refusal << " (file of " << fileSize << " bytes)";
}
