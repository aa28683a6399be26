// ExrInput (deep/exr/exr_input.h): an EXR file opened once, its header read
// once, checked, and served to OpenEXR from memory. The tests make the input
// first and change the file on disk before reading it (a rename over it, a
// rewrite in place), so the read meets the file as it is after the check. The
// cursor's contract is held to OpenEXR's own Imf::StdIFStream on the same file,
// and the refusals' lines to what OpenEXR says when it opens a file by name.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfStdIO.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/memory_budget.h"
#include "deep/exr/deep_exr.h"
#include "deep/exr/stitch.h"
#include "tests/test_support.h"

namespace {

namespace exr = deepref::deep::exr;
using deepref::Error;
using deepref::deep::Box2i;
using deepref::deep::DeepImage;
using deepref::deep::DeepSample;
using deepref::deep::FlatImage;
using deepref::testing::readFileText;
using deepref::testing::sameSampleBits;
using deepref::testing::scratchDir;
using deepref::testing::writeFileText;

/// 96x64 pixels, two samples each, every value different: about 520 KB uncompressed,
/// so its chunks lie well past the 64 KB block of header bytes ExrInput keeps.
DeepImage bigImage() {
  std::vector<std::vector<DeepSample>> pixels;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      DeepSample front, back;
      front.z = 1.0f + 0.01f * x;
      front.zBack = front.z + 0.5f;
      front.r = 0.001f * y, front.g = 0.002f * x, front.b = 0.25f, front.a = 0.5f;
      back = front;
      back.z = front.zBack + 1.0f;
      back.zBack = back.z;
      back.a = 1.0f;
      pixels.push_back({front, back});
    }
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(96, 64), pixels);
  image.attributes()["note"] = "hello";
  return image;
}

exr::WriteOptions uncompressed() {
  exr::WriteOptions o;
  o.compression = exr::Compression::kNone;
  return o;
}

/// The bytes of a deep file whose "note" attribute (a string) declares 2^31-1 bytes:
/// the pre-check refuses it ("declares 2147483647 bytes, but only ...").
std::string withHostileNote(std::string bytes) {
  const std::string key("note\0string\0", 12);
  const size_t at = bytes.find(key);
  EXPECT_NE(at, std::string::npos);
  const int32_t size = 0x7FFFFFFF;
  bytes.replace(at + key.size(), 4, reinterpret_cast<const char*>(&size), 4);
  return bytes;
}

std::string errorOf(const std::function<void()>& body) {
  try {
    body();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

void expectSameImage(const DeepImage& want, const DeepImage& got) {
  ASSERT_EQ(got.dataWindow().width(), want.dataWindow().width());
  ASSERT_EQ(got.dataWindow().height(), want.dataWindow().height());
  ASSERT_EQ(got.sampleCounts(), want.sampleCounts());
  for (size_t i = 0; i < want.totalSamples(); ++i)
    ASSERT_TRUE(sameSampleBits(want.allSamples()[i], got.allSamples()[i])) << "sample " << i;
}

TEST(ExrInput, AFileSwappedByRenameAfterTheCheckIsStillReadAsTheCheckedOne) {
  const std::string dir = scratchDir("swap");
  const std::string path = dir + "/a.exr", hostile = dir + "/hostile.exr";
  const DeepImage image = bigImage();
  exr::writeDeep(path, image, uncompressed());
  writeFileText(hostile, withHostileNote(readFileText(path)));

  const exr::ExrInput input(path);  // checked: a good header
  ASSERT_EQ(std::rename(hostile.c_str(), path.c_str()), 0);
  const std::string refusal = errorOf([&] { exr::readDeep(path); });
  EXPECT_NE(refusal.find("header attribute 'note' (string) declares 2147483647 bytes"), std::string::npos)
      << "the swap happened: read by name now, the file is the hostile one: " << refusal;

  DeepImage read;
  ASSERT_NO_THROW(read = exr::readDeep(input));
  expectSameImage(image, read);
  EXPECT_EQ(exr::readDeepInfo(input).attributes.at("note"), "hello");
}

TEST(ExrInput, AFlatFileSwappedByRenameAfterTheCheckIsStillReadAsTheCheckedOne) {
  const std::string dir = scratchDir("swap_flat");
  const std::string path = dir + "/f.exr", other = dir + "/other.exr";
  FlatImage first(Box2i::fromSize(2, 1), Box2i::fromSize(2, 1), {"R"});
  first.data = {0.25f, 0.75f};
  FlatImage second = first;
  second.data = {5.0f, 6.0f};
  exr::writeFlat(path, first);
  exr::writeFlat(other, second);
  const exr::ExrInput input(path);
  ASSERT_EQ(std::rename(other.c_str(), path.c_str()), 0);
  EXPECT_EQ(exr::readFlat(path).data, second.data) << "the swap happened";
  EXPECT_EQ(exr::readFlat(input).data, first.data);
}

TEST(ExrInput, ABadFileSwappedForAGoodOneAfterTheCheckIsStillRefused) {
  const std::string dir = scratchDir("swap_back");
  const std::string path = dir + "/a.exr", good = dir + "/good.exr";
  exr::writeDeep(good, bigImage(), uncompressed());
  const std::string bytes = readFileText(good);

  // A hostile header is refused when the input is made: there is nothing left to read by name.
  writeFileText(path, withHostileNote(bytes));
  const std::string refusal = errorOf([&] { exr::ExrInput input(path); });
  EXPECT_EQ(refusal.rfind(path + ": header attribute 'note' (string) declares 2147483647 bytes, but only ", 0), 0u)
      << refusal;

  // A file cut inside its header passes the check (it is left to OpenEXR's own message);
  // swapped for a good file before the read, it is still the cut file OpenEXR reads.
  const size_t cut = bytes.find(std::string("note\0string\0", 12)) + 14;
  writeFileText(path, bytes.substr(0, cut));
  std::string expected;  // OpenEXR's own words for the cut file, opening it by name
  try {
    Imf::MultiPartInputFile byName(path.c_str(), 0, true);
  } catch (const std::exception& e) {
    expected = path + ": " + e.what();
  }
  ASSERT_FALSE(expected.empty());
  const exr::ExrInput input(path);
  EXPECT_EQ(input.size(), cut);
  ASSERT_EQ(std::rename(good.c_str(), path.c_str()), 0);
  EXPECT_EQ(errorOf([&] { exr::readDeep(input); }), expected);
  EXPECT_NO_THROW(exr::readDeep(path)) << "the good file is in place now";
}

TEST(ExrInput, AHeaderRewrittenInPlaceAfterTheCheckIsNotWhatOpenExrParses) {
  const std::string dir = scratchDir("rewrite");
  const std::string path = dir + "/a.exr";
  const DeepImage image = bigImage();
  exr::writeDeep(path, image, uncompressed());
  const std::string original = readFileText(path);
  const std::string hostile = withHostileNote(original);
  ASSERT_EQ(hostile.size(), original.size());

  const exr::ExrInput input(path);
  EXPECT_EQ(input.pinnedBytes(), 65536u) << "the header's 64 KB block, of a " << original.size() << "-byte file";
  {  // the same inode, its header bytes overwritten (no truncation, no rename)
    const int fd = ::open(path.c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::pwrite(fd, hostile.data(), 4096, 0), 4096);
    ::close(fd);
  }
  EXPECT_NE(errorOf([&] { exr::readDeep(path); }).find("declares 2147483647 bytes"), std::string::npos)
      << "the file on disk is hostile now";
  // The read succeeds: OpenEXR parses the header bytes read and checked when the input was
  // made (held in memory), and the chunks past them, read from the same inode, are unchanged.
  DeepImage read;
  ASSERT_NO_THROW(read = exr::readDeep(input));
  expectSameImage(image, read);
}

// A header longer than one 64 KB block (a 300,000-byte string attribute, whose value the
// pre-check skips) is kept whole: its value rewritten in place after the check is still read
// as checked. The header ends near byte 300,600, inside the fifth 65,536-byte block
// (327,680 bytes), which the file (one pixel after the header) ends in too: all of it is kept.
TEST(ExrInput, AHeaderLongerThanOneBlockIsKeptWhole) {
  const std::string dir = scratchDir("long_header");
  const std::string path = dir + "/a.exr";
  DeepSample s;
  s.z = s.zBack = 1.0f;
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{s}});
  image.attributes()["big"] = std::string(300000, 'x');
  exr::writeDeep(path, image);
  const std::string bytes = readFileText(path);
  const size_t value = bytes.find(std::string(300000, 'x'));
  ASSERT_NE(value, std::string::npos);
  const exr::ExrInput input(path);
  ASSERT_LT(bytes.size(), 327680u);
  ASSERT_GT(value + 300000, 4 * 65536u) << "the value ends past the fourth block";
  EXPECT_EQ(input.pinnedBytes(), bytes.size());
  {
    const int fd = ::open(path.c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    const std::string other(1000, 'y');
    ASSERT_EQ(::pwrite(fd, other.data(), other.size(), off_t(value + 200000)), ssize_t(other.size()));
    ::close(fd);
  }
  EXPECT_EQ(exr::readDeepInfo(path).attributes.at("big").substr(200000, 3), "yyy") << "rewritten on disk";
  EXPECT_EQ(exr::readDeep(input).attributes().at("big"), std::string(300000, 'x'));
}

// Keeping a header costs memory: one over the memory budget is refused before it is read.
TEST(ExrInput, AHeaderOverTheMemoryBudgetIsRefused) {
  const std::string dir = scratchDir("budget");
  const std::string path = dir + "/a.exr";
  DeepSample s;
  s.z = s.zBack = 1.0f;
  DeepImage image = DeepImage::fromPixels(Box2i::fromSize(1, 1), {{s}});
  image.attributes()["big"] = std::string(1500000, 'x');
  exr::writeDeep(path, image);
  const uint64_t saved = deepref::memoryBudget();
  deepref::setMemoryBudget(uint64_t{1} << 20, false);
  const std::string message = errorOf([&] { exr::ExrInput input(path); });
  deepref::setMemoryBudget(saved, false);
  EXPECT_EQ(message.rfind(path + ": its header of ", 0), 0u) << message;
  EXPECT_NE(message.find("more than the memory budget of 1.0 MiB (--max-memory)"), std::string::npos) << message;
  std::printf("the refusal: %s\n", message.c_str());
  EXPECT_NO_THROW(exr::ExrInput input(path)) << "under the default budget";
}

// Past the pinned bytes nothing is frozen: chunks rewritten in place after the check reach
// OpenEXR as they are on disk, as a damaged file's would. Here the first chunk past the
// pinned block is overwritten with 0xFF (its row number and declared sizes included); the
// read must end in one line naming the file, the chunk-size check's or OpenEXR's.
TEST(ExrInput, ChunksRewrittenInPlaceAfterTheCheckFailWithOneLine) {
  const std::string dir = scratchDir("rewrite_chunk");
  const std::string path = dir + "/a.exr";
  exr::writeDeep(path, bigImage(), uncompressed());
  const exr::ExrInput input(path);
  {
    const int fd = ::open(path.c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    const std::string junk(200000, '\xff');
    ASSERT_EQ(::pwrite(fd, junk.data(), junk.size(), off_t(input.pinnedBytes())), ssize_t(junk.size()));
    ::close(fd);
  }
  const std::string message = errorOf([&] { exr::readDeep(input); });
  EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_NE(message, "(no error)");
  std::printf("the read's line: %s\n", message.c_str());
}

/// One step of a transcript: what a stream returned or threw, and the bytes it copied.
template <class Stream>
std::vector<std::string> transcript(Stream& s, uint64_t pinned, uint64_t size) {
  std::vector<std::string> lines;
  std::vector<char> buffer(70000, '\x55');
  auto read = [&](int n) {
    std::fill(buffer.begin(), buffer.end(), '\x55');
    std::string line = "read " + std::to_string(n) + ": ";
    try {
      line += s.read(buffer.data(), n) ? "true" : "false";
    } catch (const std::exception& e) {
      line += std::string("threw ") + e.what();
    }
    lines.push_back(line + " [" + std::string(buffer.data(), std::max(0, n)) + "]");
  };
  auto seek = [&](uint64_t pos) {
    std::string line = "seekg " + std::to_string(pos) + ": ";
    try {
      s.seekg(pos);
      line += "ok";
    } catch (const std::exception& e) {
      line += std::string("threw ") + e.what();
    }
    lines.push_back(line);
  };
  auto tell = [&] { lines.push_back("tellg " + std::to_string(s.tellg())); };
  read(8), tell();                                  // the magic and version, from the header
  seek(pinned - 3), read(10), tell();               // across the end of the pinned bytes
  seek(2), read(4), tell();                         // back into the header
  seek(pinned - 100), read(40000), tell();          // a large read across the boundary
  seek(size - 5), read(5), tell();                  // the file's last bytes
  read(0), tell();
  read(1), tell();                                  // at the end: an early end, then failed
  read(1), seek(0), tell();                         // failed: read throws, seekg does nothing
  s.clear(), tell();
  seek(size - 2), read(6), tell();                  // two of six bytes left
  s.clear(), seek(size + 100), tell(), read(1);     // past the end
  s.clear(), seek(16), read(-1), tell(), read(1);   // a negative count
  s.clear(), seek(16), read(16), tell();
  s.clear(), seek(uint64_t{1} << 63), tell();       // no such offset
  s.clear(), seek(32), read(4), tell();
  return lines;
}

TEST(ExrInput, CursorBehavesAsOpenExrsStdIFStreamOnTheSameFile) {
  const std::string dir = scratchDir("cursor");
  const std::string path = dir + "/a.exr";
  exr::writeDeep(path, bigImage(), uncompressed());
  const exr::ExrInput input(path);
  ASSERT_EQ(input.pinnedBytes(), 65536u);
  exr::ExrInput::Cursor cursor(input);
  EXPECT_EQ(cursor.fileName(), path);
  Imf::StdIFStream reference(path.c_str());
  const std::vector<std::string> want = transcript(reference, input.pinnedBytes(), input.size());
  const std::vector<std::string> got = transcript(cursor, input.pinnedBytes(), input.size());
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_EQ(got[i].substr(0, 200), want[i].substr(0, 200)) << "step " << i;
  for (size_t i = 0; i < want.size(); ++i) EXPECT_TRUE(got[i] == want[i]) << "step " << i << " (bytes differ)";
  // The bytes themselves, independently of both: the file's content at those offsets.
  const std::string bytes = readFileText(path);
  exr::ExrInput::Cursor across(input);
  across.seekg(input.pinnedBytes() - 3);
  char ten[10];
  ASSERT_TRUE(across.read(ten, 10));
  EXPECT_EQ(std::string(ten, 10), bytes.substr(input.pinnedBytes() - 3, 10));
}

TEST(ExrInput, CursorsOnOneInputKeepTheirOwnPositionsAndStates) {
  const std::string dir = scratchDir("two");
  const std::string path = dir + "/a.exr";
  exr::writeDeep(path, bigImage(), uncompressed());
  const std::string bytes = readFileText(path);
  const exr::ExrInput input(path);
  exr::ExrInput::Cursor a(input), b(input);
  char x[8], y[8];
  a.seekg(100000);
  ASSERT_TRUE(b.read(y, 8));
  ASSERT_TRUE(a.read(x, 8));
  EXPECT_EQ(std::string(x, 8), bytes.substr(100000, 8));
  EXPECT_EQ(std::string(y, 8), bytes.substr(0, 8));
  EXPECT_EQ(a.tellg(), 100008u);
  EXPECT_EQ(b.tellg(), 8u);
  a.seekg(bytes.size());
  EXPECT_THROW(a.read(x, 1), std::exception);
  EXPECT_EQ(a.tellg(), UINT64_MAX) << "a failed";
  ASSERT_TRUE(b.read(y, 8)) << "b is not";
  EXPECT_EQ(std::string(y, 8), bytes.substr(8, 8));
}

TEST(ExrInput, TheRestOfTheFileIsReadFromTheInodeOpenedNotByName) {
  const std::string dir = scratchDir("tail");
  const std::string path = dir + "/a.exr", other = dir + "/b.exr";
  exr::writeDeep(path, bigImage(), uncompressed());
  const std::string bytes = readFileText(path);
  writeFileText(other, std::string(bytes.size(), '\x7f'));
  const exr::ExrInput input(path);
  ASSERT_EQ(std::rename(other.c_str(), path.c_str()), 0);
  exr::ExrInput::Cursor cursor(input);
  cursor.seekg(200000);
  std::vector<char> got(30000);
  ASSERT_TRUE(cursor.read(got.data(), int(got.size())));
  EXPECT_EQ(std::string(got.data(), got.size()), bytes.substr(200000, got.size()));
}

/// OpenEXR's own line for a file it cannot open by name, as the readers gave it before ExrInput.
std::string openExrLine(const std::string& path) {
  try {
    Imf::MultiPartInputFile file(path.c_str(), 0, true);
  } catch (const std::exception& e) {
    return path + ": " + e.what();
  }
  return "(opened)";
}

TEST(ExrInput, MissingFileDirectoryAndFifoAreOneLineEachWithoutBlocking) {
  const std::string dir = scratchDir("special");
  const std::string missing = dir + "/missing.exr", fifo = dir + "/fifo.exr";
  for (const std::string& path : {missing, dir}) {
    SCOPED_TRACE(path);
    const std::string line = openExrLine(path);
    EXPECT_NE(line, "(opened)");
    EXPECT_EQ(errorOf([&] { exr::ExrInput input(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::readDeep(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::readDeepInfo(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::readFlat(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::DeepRowReader reader(path); }), line);
    EXPECT_EQ(errorOf([&] { exr::FlatRowReader reader(path); }), line);
  }
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto refusal = std::async(std::launch::async, [&] {
    return std::vector<std::string>{errorOf([&] { exr::ExrInput input(fifo); }),
                                    errorOf([&] { exr::readDeep(fifo); }), errorOf([&] { exr::readFlat(fifo); })};
  });
  if (refusal.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    for (int i = 0; i < 3; ++i) {  // unblock the reader so the test can end, then fail
      const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
      if (fd >= 0) ::close(fd);
    }
    FAIL() << "opening a FIFO blocked";
  }
  for (const std::string& line : refusal.get()) EXPECT_EQ(line, fifo + ": is a FIFO, not a regular file");
}

TEST(ExrInput, ASmallFileIsHeldWholeAndAnEmptyOneIsOpenExrsEarlyEnd) {
  const std::string dir = scratchDir("small");
  const std::string path = dir + "/a.exr", empty = dir + "/empty.exr";
  DeepSample s;
  s.z = s.zBack = 1.0f;
  exr::writeDeep(path, DeepImage::fromPixels(Box2i::fromSize(1, 1), {{s}}));
  const exr::ExrInput input(path);
  EXPECT_EQ(input.pinnedBytes(), input.size());
  EXPECT_LT(input.size(), 65536u);
  writeFileText(empty, "");
  EXPECT_EQ(errorOf([&] { exr::readDeep(empty); }), openExrLine(empty));
}

}  // namespace

namespace {

/// A deep sample at pixel (x, y) of a 6x4 image; `tag` changes every value, so two
/// versions of a part differ in every sample.
DeepSample partSample(int x, int y, float tag) {
  DeepSample s;
  s.z = 1.0f + 0.125f * x + 0.0625f * y + tag;
  s.zBack = s.z + 0.5f;
  s.r = 0.01f * x + tag, s.g = 0.02f * y, s.b = 0.25f, s.a = 0.5f;
  return s;
}

/// Rows y0..y1 of the 6x4 image as a part (display window the whole image) with `tag` in its samples.
DeepImage stitchPart(int y0, int y1, float tag, const std::string& fingerprint = "scene-a") {
  std::vector<std::vector<DeepSample>> pixels;
  for (int y = y0; y <= y1; ++y)
    for (int x = 0; x < 6; ++x) pixels.push_back({partSample(x, y, tag)});
  DeepImage image = DeepImage::fromPixels(Box2i{0, y0, 5, y1}, Box2i::fromSize(6, 4), pixels);
  image.attributes()["deepref/fingerprint"] = fingerprint;
  return image;
}

/// The whole 6x4 image the two parts with tag 0 make: what a correct stitch of them reads back as.
DeepImage wholeOfPartsTaggedZero() {
  std::vector<std::vector<DeepSample>> pixels;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) pixels.push_back({partSample(x, y, 0.0f)});
  return DeepImage::fromPixels(Box2i::fromSize(6, 4), pixels);
}

}  // namespace

// Stitch opens each part once (ExrInput) and that one input serves the kind check,
// the header check and the rows: a part renamed over after the parts are checked
// (by another part's pixels, or by a hostile file) is not what is stitched.
TEST(ExrInput, AStitchPartSwappedAfterTheCheckIsStitchedFromTheCheckedFile) {
  const std::string dir = scratchDir("stitch_swap");
  const std::string top = dir + "/top.exr", bottom = dir + "/bottom.exr", other = dir + "/other.exr",
                    hostile = dir + "/hostile.exr", out = dir + "/out.exr";
  exr::writeDeep(top, stitchPart(0, 1, 0.0f));
  exr::writeDeep(bottom, stitchPart(2, 3, 0.0f));
  exr::writeDeep(other, stitchPart(2, 3, 7.0f));  // same header, other pixels
  DeepImage withNote = stitchPart(0, 1, 0.0f);
  withNote.attributes()["note"] = "hello";
  exr::writeDeep(hostile, withNote, uncompressed());
  writeFileText(hostile, withHostileNote(readFileText(hostile)));

  for (const std::string& swapIn : {other, hostile}) {
    SCOPED_TRACE(swapIn);
    const std::string bottomCopy = dir + "/bottom.copy.exr", swapCopy = dir + "/swap.copy.exr";
    std::filesystem::copy_file(bottom, bottomCopy, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::copy_file(swapIn, swapCopy, std::filesystem::copy_options::overwrite_existing);
    std::vector<std::string> steps;
    exr::stitchParts({top, bottomCopy}, out, 16, [&](exr::StitchStep step, size_t index) {
      steps.push_back((step == exr::StitchStep::kPartOpened ? "opened " : "checked ") + std::to_string(index));
      if (step == exr::StitchStep::kPartsChecked) {
        ASSERT_EQ(std::rename(swapCopy.c_str(), bottomCopy.c_str()), 0);
      }
    });
    EXPECT_EQ(steps, (std::vector<std::string>{"opened 0", "opened 1", "checked 2"}));
    ASSERT_EQ(readFileText(bottomCopy), readFileText(swapIn)) << "the swap happened";
    expectSameImage(wholeOfPartsTaggedZero(), exr::readDeep(out));
  }
}

// The reverse: a part refused (another scene's fingerprint, or a hostile header) and
// renamed over by a good part right after it is opened, before its check, stays refused
// with the line the refused file gets, and nothing is written.
TEST(ExrInput, AStitchPartSwappedBeforeItsCheckIsRefusedAsTheFileOpened) {
  const std::string dir = scratchDir("stitch_swap_back");
  const std::string top = dir + "/top.exr", bottom = dir + "/bottom.exr", foreign = dir + "/foreign.exr",
                    out = dir + "/out.exr";
  exr::writeDeep(top, stitchPart(0, 1, 0.0f));
  exr::writeDeep(bottom, stitchPart(2, 3, 0.0f));
  exr::writeDeep(foreign, stitchPart(2, 3, 0.0f, "scene-b"));
  const std::string part = dir + "/part.exr";
  const std::string goodCopy = dir + "/good.copy.exr";
  const exr::StitchObserver swapAfterOpen = [&](exr::StitchStep step, size_t index) {
    if (step != exr::StitchStep::kPartOpened || index != 1) return;
    std::filesystem::copy_file(bottom, goodCopy, std::filesystem::copy_options::overwrite_existing);
    ASSERT_EQ(std::rename(goodCopy.c_str(), part.c_str()), 0);
  };
  std::filesystem::copy_file(foreign, part);
  EXPECT_EQ(errorOf([&] { exr::stitchParts({top, part}, out, 16, swapAfterOpen); }),
            "stitch: " + part + ": fingerprint 'scene-b' differs from " + top +
                "'s 'scene-a' (another scene or other settings)");
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_EQ(readFileText(part), readFileText(bottom)) << "the swap happened";
  ASSERT_NO_THROW(exr::stitchParts({top, part}, out)) << "the file now at the path is a good part";

  // A part whose header the pre-check refuses cannot be swapped in after its open:
  // the refusal is the open itself, and the observer is never told of it.
  const std::string hostile = dir + "/hostile.exr";
  DeepImage withNote = stitchPart(2, 3, 0.0f);
  withNote.attributes()["note"] = "hello";
  exr::writeDeep(hostile, withNote, uncompressed());
  writeFileText(hostile, withHostileNote(readFileText(hostile)));
  std::vector<size_t> opened;
  const std::string refusal = errorOf([&] {
    exr::stitchParts({top, hostile}, dir + "/out2.exr", 16, [&](exr::StitchStep step, size_t index) {
      if (step == exr::StitchStep::kPartOpened) opened.push_back(index);
    });
  });
  EXPECT_EQ(refusal.rfind(hostile + ": header attribute 'note' (string) declares 2147483647 bytes", 0), 0u) << refusal;
  EXPECT_EQ(opened, std::vector<size_t>{0});
  EXPECT_FALSE(std::filesystem::exists(dir + "/out2.exr"));
}

// Flat parts take the same path: a beauty part swapped after the check is stitched as checked.
TEST(ExrInput, AFlatStitchPartSwappedAfterTheCheckIsStitchedFromTheCheckedFile) {
  const std::string dir = scratchDir("stitch_swap_flat");
  const std::string left = dir + "/left.exr", right = dir + "/right.exr", other = dir + "/other.exr",
                    out = dir + "/out.exr";
  FlatImage l(Box2i{0, 0, 0, 0}, Box2i::fromSize(2, 1), {"R"}), r(Box2i{1, 0, 1, 0}, Box2i::fromSize(2, 1), {"R"});
  l.data = {0.25f};
  r.data = {0.75f};
  FlatImage o = r;
  o.data = {9.0f};
  exr::writeFlat(left, l);
  exr::writeFlat(right, r);
  exr::writeFlat(other, o);
  exr::stitchParts({left, right}, out, 16, [&](exr::StitchStep step, size_t) {
    if (step == exr::StitchStep::kPartsChecked) {
      ASSERT_EQ(std::rename(other.c_str(), right.c_str()), 0);
    }
  });
  EXPECT_EQ(exr::readFlat(right).data, o.data) << "the swap happened";
  EXPECT_EQ(exr::readFlat(out).data, (std::vector<float>{0.25f, 0.75f}));
}
