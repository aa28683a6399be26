// Reading and writing deep OpenEXR files in the deepref file contract
// (docs/deep-format.md section 1), and flat EXR files. This module is the only
// code in deepref that includes OpenEXR and the only one that knows channel
// names and types. It reads deep scanline and deep tiled files, any part of a
// multi-part file, the older OpenDCX channel names (spmask.1/2/flags), HALF or
// FLOAT colour and depth, UINT ID channels, and plain OpenEXR 2.0 files without
// masks. Every write goes through AtomicOutputFile.
//
// Results never depend on a thread count: readDeep decodes a band's chunks on
// OpenEXR's pool (each chunk alone, into its own rows) and places the bands on TBB
// tasks; writeFlat and FlatRowWriter encode on OpenEXR's pool (a scanline file's
// chunks are written in row order); the row readers and the deep writers work on
// the calling thread.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "deep/exr/exr_input.h"
#include "deep/flat_image.h"
#include "deep/image.h"

namespace deepref::deep::exr {

enum class PixelType { kUint, kHalf, kFloat };
/// kZip (deflate in blocks of 16 scanlines) is for flat files only: OpenEXR's deep files allow
/// none, rle and zips (one scanline per block), and the deep writers refuse kZip.
enum class Compression { kNone, kRle, kZips, kZip };

struct ChannelInfo {
  std::string name;
  PixelType type = PixelType::kFloat;
};

/// What a file's header says, for `deepref info` and for tests.
struct DeepFileInfo {
  std::string path;
  int partCount = 1;
  int partIndex = 0;
  std::vector<std::string> partNames;   ///< name of every part ("" when unnamed)
  std::string partType;                 ///< "deepscanline" or "deeptile"
  Box2i dataWindow, displayWindow;
  std::vector<ChannelInfo> channels;    ///< as stored, in file order
  std::string compression;              ///< e.g. "zips"
  std::string lineOrder;                ///< "increasing_y", "decreasing_y", "random_y"
  int tileWidth = 0, tileHeight = 0;    ///< deep tiled files only
  std::string deepImageState;           ///< "" when absent, else "messy", "sorted", "non_overlapping", "tidy"
  std::string maskChannels;             ///< "deepabuf.sp1/sp2", "spmask.1/2" or "" (legacy)
  std::string flagsChannel;             ///< "deepmeta.flags", "spmask.flags", "spmask.3" or ""
  std::map<std::string, std::string> attributes;  ///< every header attribute, printed as text
};

struct ReadOptions {
  /// Part to read from a multi-part file: its name or its index as text. Empty:
  /// the only deep part; an error naming the parts when there are several.
  std::string part;
  /// Refuse files whose total sample count exceeds this (hostile headers).
  size_t maxTotalSamples = size_t{1} << 31;
};

struct WriteOptions {
  Compression compression = Compression::kZips;
  bool halfColor = false;        ///< R G B as HALF (A, Z, ZBack and the mask words stay FLOAT)
  bool writeMaskAndFlags = true; ///< false writes a plain OpenEXR 2.0 file (the legacy export)
  bool writeZBack = true;
  /// Extra string attributes for the header (version and render settings).
  std::map<std::string, std::string> attributes;
};

/// MurmurHash3_x86_32 with seed 0 of `name`'s bytes: the id of an object named
/// `name` (the Cryptomatte convention; the manifest's hash scheme "MurmurHash3_32").
/// OpenEXR's own implementation (Imf::IDManifest::MurmurHash32), so every module
/// that needs an object id asks deep/exr rather than keeping a copy of the hash.
uint32_t objectIdHash(const std::string& name);

/// Reads the header of the chosen deep part. Throws deepref::Error naming the file.
DeepFileInfo readDeepInfo(const std::string& path, const ReadOptions& options = {});
/// The same on a file opened and checked already (ExrInput): the header read is
/// the one checked when `input` was made, whatever became of the file since.
DeepFileInfo readDeepInfo(const ExrInput& input, const ReadOptions& options = {});

/// Reads the whole chosen deep part. Missing channels read as 0 (mask, flags,
/// colour) or as Z (ZBack). Throws deepref::Error naming the file and problem
/// for any unreadable, truncated, hostile or non-deep input: among others a data
/// window over 2^28 pixels, more than options.maxTotalSamples samples, or counts
/// claiming more sample bytes than the file could hold compressed.
/// Deep tiled files: the full-resolution level. String header attributes (but
/// "type" and "name") go to image.attributes(); the idManifest attribute to
/// image.idManifest() (multi-component entries as "model=a, material=b"; in an
/// "id2" group the first channel maps the low 32-bit words, the second the high).
/// deepImageState TIDY sets image.tidy().
DeepImage readDeep(const std::string& path, const ReadOptions& options = {}, DeepFileInfo* info = nullptr);
/// The same on a file opened and checked already (ExrInput); the path version is readDeep(ExrInput(path), ...).
DeepImage readDeep(const ExrInput& input, const ReadOptions& options = {}, DeepFileInfo* info = nullptr);

/// Writes a deep scanline file atomically. Header gets deepImageState TIDY when
/// image.tidy(), image.attributes() and options.attributes (options win on a
/// clash; OpenEXR's own attribute names are refused) and "deepref/version".
void writeDeep(const std::string& path, const DeepImage& image, const WriteOptions& options = {});

/// Streams a deep scanline file band by band (increasing Y), so a renderer's
/// memory stays proportional to a band. The file appears at `path` only after
/// finish(); destroying the writer before that leaves nothing behind.
class DeepScanlineWriter {
 public:
  DeepScanlineWriter(const std::string& path, const Box2i& dataWindow, const Box2i& displayWindow,
                     const ChannelLayout& layout, const WriteOptions& options = {}, bool tidy = false,
                     const DeepImage::IdManifest& manifest = {});
  ~DeepScanlineWriter();
  DeepScanlineWriter(const DeepScanlineWriter&) = delete;
  DeepScanlineWriter& operator=(const DeepScanlineWriter&) = delete;

  /// Writes the rows of `band`, whose data window must span the full width and
  /// start at the next unwritten row.
  void writeRows(const DeepImage& band);
  /// Closes the file and renames it into place; every row must have been written.
  void finish();

 private:
  struct Impl;
  Impl* impl_;
};

/// Reads a deep scanline file (single part) a range of rows at a time, so a
/// reader's memory stays proportional to the rows asked for. The constructor
/// refuses a file that is not complete (truncated: its chunk offsets point
/// past the end) or not one deep scanline part, naming the file.
class DeepRowReader {
 public:
  explicit DeepRowReader(const std::string& path);
  /// The same on a file opened and checked already (ExrInput): no second open by name.
  explicit DeepRowReader(const ExrInput& input);
  ~DeepRowReader();
  DeepRowReader(const DeepRowReader&) = delete;
  DeepRowReader& operator=(const DeepRowReader&) = delete;

  const DeepFileInfo& info() const;
  /// String attributes of the header (but "type" and "name"), as readDeep puts in image.attributes().
  const std::map<std::string, std::string>& stringAttributes() const;
  const DeepImage::IdManifest& idManifest() const;
  const ChannelLayout& layout() const;
  /// Rows y0..y1 (absolute, inside the data window) as an image over the data window's columns.
  DeepImage readRows(int y0, int y1);

 private:
  struct Impl;
  Impl* impl_;
};

/// Reads a flat scanline file a range of rows at a time (every channel as FLOAT);
/// the constructor refuses incomplete files.
class FlatRowReader {
 public:
  explicit FlatRowReader(const std::string& path);
  /// The same on a file opened and checked already (ExrInput): no second open by name.
  explicit FlatRowReader(const ExrInput& input);
  ~FlatRowReader();
  FlatRowReader(const FlatRowReader&) = delete;
  FlatRowReader& operator=(const FlatRowReader&) = delete;

  Box2i dataWindow() const;
  Box2i displayWindow() const;
  const std::vector<std::string>& channels() const;
  std::string compression() const;  ///< e.g. "zips"
  /// Channel types as stored, in the order of channels().
  const std::vector<PixelType>& channelTypes() const;
  const std::map<std::string, std::string>& stringAttributes() const;
  /// Rows y0..y1 of the data window as a FLOAT image.
  FlatImage readRows(int y0, int y1);

 private:
  struct Impl;
  Impl* impl_;
};

/// Writes a flat scanline file band by band (increasing Y), every channel
/// FLOAT, byte for byte what writeFlat writes for the same image; appears at
/// `path` only after finish().
class FlatRowWriter {
 public:
  FlatRowWriter(const std::string& path, const Box2i& dataWindow, const Box2i& displayWindow,
                const std::vector<std::string>& channels, Compression compression = Compression::kZips,
                const std::map<std::string, std::string>& attributes = {});
  ~FlatRowWriter();
  FlatRowWriter(const FlatRowWriter&) = delete;
  FlatRowWriter& operator=(const FlatRowWriter&) = delete;

  /// The next rows: `band` spans the data window's columns and starts at the next unwritten row.
  void writeRows(const FlatImage& band);
  void finish();

 private:
  struct Impl;
  Impl* impl_;
};

/// Our compression for its name ("none", "rle", "zips", "zip"); false for any other.
bool compressionFromName(const std::string& name, Compression& out);

/// Reads a flat (non-deep) scanline or tiled EXR: every channel as FLOAT.
FlatImage readFlat(const std::string& path);
/// The same on a file opened and checked already (ExrInput).
FlatImage readFlat(const ExrInput& input);
/// Writes a flat scanline EXR atomically, every channel FLOAT, with `attributes` as string attributes.
void writeFlat(const std::string& path, const FlatImage& image, Compression compression = Compression::kZips,
               const std::map<std::string, std::string>& attributes = {});

}  // namespace deepref::deep::exr
