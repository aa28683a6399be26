// Internal helpers shared by the deep and flat EXR readers and writers: turning
// OpenEXR's exceptions into deepref::Error, naming enums as text, printing
// header attributes, converting the ID manifest, and the one place that picks
// OpenEXR's thread count. Private to deep/exr (not installed, not included
// from outside this folder), so OpenEXR types may appear here.
#pragma once

#include <OpenEXR/ImfCompression.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>
#include <OpenEXR/ImfPixelType.h>

#include <cstdint>
#include <exception>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/exr/exr_input.h"

namespace deepref::deep::exr::detail {

/// OpenEXR's own worker threads for every file we open. Zero: each file is
/// decoded and encoded on the calling thread, so results never depend on a
/// global pool shared with other users (callers parallelise across files or tiles).
inline constexpr int kExrThreads = 0;

/// OpenEXR worker threads for decoding a whole deep file read by readDeep() and for encoding a
/// flat file written by writeFlat(): one per hardware thread (OpenEXR's global pool is sized on
/// the first call). The bytes never depend on them: every chunk is decoded or encoded alone and
/// a scanline file's chunks are written in their order.
int codecThreads();

/// Largest data window (in pixels) any reader accepts before allocating.
inline constexpr size_t kMaxPixels = size_t{1} << 28;
/// Largest flat image (pixels x channels) readFlat accepts before allocating.
inline constexpr size_t kMaxFlatValues = size_t{1} << 30;

/// Runs `body`; deepref::Error passes through, any other exception (Iex,
/// std::bad_alloc, ...) becomes deepref::Error("<path>: <what>").
template <class Body>
auto guarded(const std::string& path, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw Error(path + ": out of memory while reading or writing the file");
  } catch (const std::exception& e) {
    throw Error(path + ": " + e.what());
  }
}

/// Our pixel type for an OpenEXR one.
PixelType fromImfPixelType(Imf::PixelType type);
/// "uint", "half" or "float".
const char* pixelTypeName(PixelType type);
/// OpenEXR compression for ours.
Imf::Compression toImfCompression(Compression c);
/// Lower-case name of any OpenEXR compression, e.g. "zips", "piz".
std::string compressionName(Imf::Compression c);
/// "increasing_y", "decreasing_y" or "random_y".
std::string lineOrderName(int lineOrder);
/// Text of one header attribute, e.g. "(0 0) - (3 3)" for a box2i; unknown
/// types print as "<typeName>".
std::string attributeText(const Imf::Attribute& attribute);
/// A file's first bytes as the header pre-check reads them: loaded from the
/// descriptor `fd` (pread) in blocks of kHeaderBlock when first needed and kept,
/// never past `fileSize` (the size when the file was opened). What
/// checkHeaderSizes examined is in bytes(), and ExrInput serves exactly those
/// bytes to OpenEXR (docs/robustness.md, "Inputs checked, then read").
class HeaderBytes {
 public:
  static constexpr size_t kHeaderBlock = size_t{1} << 16;
  /// `path` names the file in the memory-budget refusal of a huge header.
  HeaderBytes(int fd, uint64_t fileSize, std::string path)
      : fd_(fd), size_(fileSize), path_(std::move(path)) {}
  uint64_t fileSize() const { return size_; }
  /// Loads bytes [0, end) (end at most fileSize()); false when they cannot be
  /// read (the file shrank since it was opened, or a read error, which the
  /// reader then meets and reports as OpenEXR does). A header over the memory
  /// budget is refused (deepref::Error) before it is loaded.
  bool reach(uint64_t end);
  /// The bytes loaded so far.
  const std::vector<char>& bytes() const { return bytes_; }
  std::vector<char> release() { return std::move(bytes_); }

 private:
  int fd_;
  uint64_t size_;
  std::string path_;
  std::vector<char> bytes_;
  bool failed_ = false;
};

/// Reads the header attribute list from `header` (magic, version, then per
/// part: name\0 type\0 int32 size, value...) and throws Error naming `path`,
/// the attribute and the sizes when an attribute declares a negative size or
/// more bytes than the file has after it, or whose name or type name is longer
/// than the file's names may be. Run before OpenEXR opens a file: OpenEXR 3.1
/// allocates a declared size before reading it (a 1 KB file declaring 2 GB). A
/// file that is not OpenEXR, or ends inside its header, is left to OpenEXR's own
/// message. Every byte it examines (skipped attribute values included) is loaded
/// into `header` and stays there.
void checkHeaderSizes(const std::string& path, HeaderBytes& header);
/// The Imf::IStream every reader hands OpenEXR: an ExrInput::Cursor (the
/// file's checked header from memory, the rest by pread from its one
/// descriptor) under the file's own name, so OpenEXR's messages name the file
/// as they did when it opened the file itself. Not memory-mapped.
class InputStream final : public Imf::IStream {
 public:
  explicit InputStream(const ExrInput& input) : Imf::IStream(input.path().c_str()), cursor_(input) {}
  bool isMemoryMapped() const override { return false; }
  bool read(char c[], int n) override { return cursor_.read(c, n); }
  uint64_t tellg() override { return cursor_.tellg(); }
  void seekg(uint64_t pos) override { cursor_.seekg(pos); }
  void clear() override { cursor_.clear(); }

 private:
  ExrInput::Cursor cursor_;
};

/// Pixel count of a box, 64-bit; throws Error naming `path` when it exceeds kMaxPixels.
size_t checkedPixelCount(const std::string& path, const Imath::Box2i& box);
/// The slice base pointer OpenEXR wants: base + y*yStride + x*xStride equals
/// `origin` at pixel (x0, y0). Computed on integers, as OpenEXR itself does.
inline char* sliceBase(const void* origin, int x0, int y0, size_t xStride, size_t yStride) {
  const intptr_t offset = intptr_t{y0} * static_cast<intptr_t>(yStride) + intptr_t{x0} * static_cast<intptr_t>(xStride);
  return reinterpret_cast<char*>(reinterpret_cast<intptr_t>(origin) - offset);
}
/// Adds each of `attributes` as a string attribute; throws Error naming `path`
/// for an empty name or one of OpenEXR's own (channels, dataWindow, ...).
void insertStringAttributes(const std::string& path, Imf::Header& header,
                            const std::map<std::string, std::string>& attributes);
/// Our box for an Imath one.
Box2i fromImath(const Imath::Box2i& box);
/// An Imath box for ours.
Imath::Box2i toImath(const Box2i& box);

/// Reads the header's idManifest attribute (if any) into our per-channel map
/// (exr_manifest.cpp). Entries with several components read as "model=a, material=b". In an "id2"
/// group (64-bit ids over two channels) the first channel maps the low words, the second the high.
/// The manifest is inflated and walked before OpenEXR builds it: one line naming `path` and the
/// item for a manifest cut short or out of step, or one whose tables would exceed the memory budget.
DeepImage::IdManifest readIdManifest(const std::string& path, const Imf::Header& header);
/// Adds an idManifest attribute describing `manifest` (one group per channel,
/// "id" encoding; hash scheme MurmurHash3_32 with lifetime "stable" where
/// manifest.hashScheme(channel) says so, else "none" with lifetime "frame").
/// Does nothing for an empty manifest (exr_manifest.cpp).
void writeIdManifest(Imf::Header& header, const DeepImage::IdManifest& manifest);

}  // namespace deepref::deep::exr::detail
