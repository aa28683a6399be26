// A deep image held the way OpenEXR's two-phase deep read delivers it: first a
// sample count per pixel of the data window, then every sample of every pixel
// in one contiguous array (row-major, pixel by pixel). Optional AOV (FLOAT) and
// ID (UINT) channels are stored in parallel arrays, one value per sample each.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "deep/sample.h"

namespace deepref::deep {

/// An inclusive integer box, as OpenEXR's data and display windows.
struct Box2i {
  int minX = 0, minY = 0, maxX = -1, maxY = -1;

  static Box2i fromSize(int width, int height) { return {0, 0, width - 1, height - 1}; }
  int width() const { return maxX >= minX ? maxX - minX + 1 : 0; }
  int height() const { return maxY >= minY ? maxY - minY + 1 : 0; }
  bool isEmpty() const { return width() == 0 || height() == 0; }
  bool contains(int x, int y) const { return x >= minX && x <= maxX && y >= minY && y <= maxY; }
  /// The smallest box holding both (an empty box adds nothing).
  Box2i united(const Box2i& o) const {
    if (isEmpty()) return o;
    if (o.isEmpty()) return *this;
    return {minX < o.minX ? minX : o.minX, minY < o.minY ? minY : o.minY, maxX > o.maxX ? maxX : o.maxX,
            maxY > o.maxY ? maxY : o.maxY};
  }
  bool operator==(const Box2i& o) const {
    return minX == o.minX && minY == o.minY && maxX == o.maxX && maxY == o.maxY;
  }
  bool operator!=(const Box2i& o) const { return !(*this == o); }
};

/// Channels beyond the fixed ones (R G B A Z ZBack, mask words, flags).
struct ChannelLayout {
  std::vector<std::string> extraChannels;  ///< FLOAT AOVs by full name, e.g. "N.X"
  std::vector<std::string> idChannels;     ///< UINT ids by full name, e.g. "objectid"

  bool operator==(const ChannelLayout& o) const {
    return extraChannels == o.extraChannels && idChannels == o.idChannels;
  }
};

/// A mutable view of one pixel's samples and their AOV and ID values.
struct PixelRef {
  DeepSample* samples = nullptr;
  float* extras = nullptr;   ///< count * extraCount values, sample-major
  uint32_t* ids = nullptr;   ///< count * idCount values, sample-major
  size_t count = 0;
  size_t extraCount = 0;
  size_t idCount = 0;
};

/// A read-only view of one pixel.
struct ConstPixelRef {
  const DeepSample* samples = nullptr;
  const float* extras = nullptr;
  const uint32_t* ids = nullptr;
  size_t count = 0;
  size_t extraCount = 0;
  size_t idCount = 0;
};

class DeepImage {
 public:
  DeepImage() = default;
  /// An image with no samples yet; call setSampleCounts() before filling pixels.
  DeepImage(Box2i dataWindow, Box2i displayWindow, ChannelLayout layout = {});

  /// Builds an image from per-pixel sample lists, row-major over `dataWindow`
  /// (pixels.size() must equal its pixel count). Extra and ID channels are zero.
  static DeepImage fromPixels(Box2i dataWindow, const std::vector<std::vector<DeepSample>>& pixels,
                              ChannelLayout layout = {});
  /// As above with an explicit display window.
  static DeepImage fromPixels(Box2i dataWindow, Box2i displayWindow,
                              const std::vector<std::vector<DeepSample>>& pixels,
                              ChannelLayout layout = {});

  const Box2i& dataWindow() const { return dataWindow_; }
  const Box2i& displayWindow() const { return displayWindow_; }
  void setDisplayWindow(const Box2i& w) { displayWindow_ = w; }
  const ChannelLayout& layout() const { return layout_; }
  int width() const { return dataWindow_.width(); }
  int height() const { return dataWindow_.height(); }
  size_t pixelCount() const { return static_cast<size_t>(width()) * static_cast<size_t>(height()); }
  size_t totalSamples() const { return samples_.size(); }

  /// Phase one: one count per pixel, row-major over the data window. Allocates
  /// zeroed samples (and AOV/ID values). Throws deepref::Error on a size mismatch.
  void setSampleCounts(const std::vector<uint32_t>& counts);

  /// Row-major index of absolute pixel (x, y) inside the data window (no bounds check).
  size_t pixelIndex(int x, int y) const {
    return static_cast<size_t>(y - dataWindow_.minY) * static_cast<size_t>(width()) +
           static_cast<size_t>(x - dataWindow_.minX);
  }
  uint32_t sampleCount(size_t pixel) const { return counts_[pixel]; }
  uint32_t sampleCount(int x, int y) const { return counts_[pixelIndex(x, y)]; }
  /// Index of the first sample of `pixel` in allSamples().
  size_t firstSample(size_t pixel) const { return offsets_[pixel]; }

  PixelRef pixel(size_t pixel);
  ConstPixelRef pixel(size_t pixel) const;
  PixelRef pixel(int x, int y) { return pixel(pixelIndex(x, y)); }
  ConstPixelRef pixel(int x, int y) const { return pixel(pixelIndex(x, y)); }

  const std::vector<uint32_t>& sampleCounts() const { return counts_; }
  std::vector<DeepSample>& allSamples() { return samples_; }
  const std::vector<DeepSample>& allSamples() const { return samples_; }
  std::vector<float>& allExtras() { return extras_; }
  const std::vector<float>& allExtras() const { return extras_; }
  std::vector<uint32_t>& allIds() { return ids_; }
  const std::vector<uint32_t>& allIds() const { return ids_; }

  /// Free-form string header attributes carried through read and write
  /// (e.g. "deepref/version", "idmanifest"-derived names).
  std::map<std::string, std::string>& attributes() { return attributes_; }
  const std::map<std::string, std::string>& attributes() const { return attributes_; }

  /// OpenEXR ID manifest: for each UINT ID channel, the name of each id value,
  /// and (hashSchemes) how a channel's ids relate to their names: kHashMurmur3_32
  /// when every id is the MurmurHash3_x86_32 (seed 0) of its name (the Cryptomatte
  /// convention, deepref's renders), absent or kHashNone when they are just
  /// numbers (files of deepref before stable ids, most other tools). Equality
  /// compares the names only.
  struct IdManifest : std::map<std::string, std::map<uint32_t, std::string>> {
    using std::map<std::string, std::map<uint32_t, std::string>>::map;
    std::map<std::string, std::string> hashSchemes;
    /// The hash scheme of `channel` (kHashNone when none is recorded).
    std::string hashScheme(const std::string& channel) const;
  };
  /// OpenEXR's names for the hash schemes (Imf::IDManifest::MURMURHASH3_32, NOTHASHED).
  static constexpr const char* kHashMurmur3_32 = "MurmurHash3_32";
  static constexpr const char* kHashNone = "none";
  IdManifest& idManifest() { return idManifest_; }
  const IdManifest& idManifest() const { return idManifest_; }

  /// True when every pixel is sorted by (z, zBack) and no two samples overlap in
  /// depth (OpenEXR's deepImageState TIDY). Set by whoever establishes it.
  bool tidy() const { return tidy_; }
  void setTidy(bool t) { tidy_ = t; }

 private:
  Box2i dataWindow_;
  Box2i displayWindow_;
  ChannelLayout layout_;
  std::vector<uint32_t> counts_;
  std::vector<size_t> offsets_;
  std::vector<DeepSample> samples_;
  std::vector<float> extras_;
  std::vector<uint32_t> ids_;
  std::map<std::string, std::string> attributes_;
  IdManifest idManifest_;
  bool tidy_ = false;
};

}  // namespace deepref::deep
