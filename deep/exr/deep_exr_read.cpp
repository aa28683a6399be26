// Reading deep scanline and deep tiled parts into a DeepImage, following the
// channel contract of docs/deep-format.md section 1. The file is read in bands
// of rows (scanline) or rows of tiles (tiled): first every band's sample counts
// (so a hostile header fails before anything large is allocated), then every
// band's samples, with pointer arrays no larger than one band.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepImageStateAttribute.h>
#include <OpenEXR/ImfDeepScanLineInputPart.h>
#include <OpenEXR/ImfDeepTiledInputPart.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <memory>

#include "deep/exr/deep_exr.h"
#include "common/memory_budget.h"
#include "deep/exr/exr_support.h"

namespace deepref::deep::exr {

namespace {

using detail::sliceBase;

constexpr int kBandRows = 32;

std::string partTypeOf(const Imf::Header& h) {
  if (h.hasType()) return h.type();
  return h.hasTileDescription() ? Imf::TILEDIMAGE : Imf::SCANLINEIMAGE;
}

/// Picks the part to read; throws when the request matches nothing or is ambiguous.
int choosePart(const std::string& path, const Imf::MultiPartInputFile& file, const std::string& request,
               std::vector<std::string>& names) {
  std::vector<int> deepParts;
  names.clear();
  for (int i = 0; i < file.parts(); ++i) {
    const Imf::Header& h = file.header(i);
    names.push_back(h.hasName() ? h.name() : "");
    if (Imf::isDeepData(partTypeOf(h))) deepParts.push_back(i);
  }
  auto listParts = [&] {
    std::string list;
    for (size_t i = 0; i < names.size(); ++i) {
      list += (i ? ", " : "") + std::to_string(i) + ":" + quotedName(names[i]) + " (" + escapeText(partTypeOf(file.header(int(i)))) + ")";
    }
    return list;
  };
  int chosen = -1;
  if (request.empty()) {
    if (deepParts.empty()) throw Error(path + ": not a deep image (parts: " + listParts() + ")");
    if (deepParts.size() > 1) {
      throw Error(path + ": " + std::to_string(deepParts.size()) +
                  " deep parts, choose one by name or index: " + listParts());
    }
    chosen = deepParts.front();
  } else {
    const bool numeric = request.find_first_not_of("0123456789") == std::string::npos && request.size() < 9;
    for (int i = 0; i < file.parts() && chosen < 0; ++i) {
      if (names[i] == request || (numeric && std::stoi(request) == i)) chosen = i;
    }
    if (chosen < 0) throw Error(path + ": no part " + quotedName(request) + " (parts: " + listParts() + ")");
    if (!Imf::isDeepData(partTypeOf(file.header(chosen)))) {
      throw Error(path + ": part " + quotedName(request) + " is " + escapeText(partTypeOf(file.header(chosen))) + ", not a deep image");
    }
  }
  return chosen;
}

/// Which stored channel plays which role.
struct ChannelMap {
  std::string r, g, b, a, z, zBack, sp1, sp2, flags;
  ChannelLayout layout;
};

ChannelMap mapChannels(const std::string& path, const Imf::ChannelList& channels) {
  ChannelMap map;
  auto has = [&](const char* n) { return channels.findChannel(n) != nullptr; };
  if (has("deepabuf.sp1") || has("deepabuf.sp2")) {
    map.sp1 = "deepabuf.sp1";
    map.sp2 = "deepabuf.sp2";
  } else if (has("spmask.1") || has("spmask.2")) {
    map.sp1 = "spmask.1";
    map.sp2 = "spmask.2";
  }
  if (!map.sp1.empty() && (!has(map.sp1.c_str()) || !has(map.sp2.c_str()))) {
    throw Error(path + ": mask channel " + (has(map.sp1.c_str()) ? map.sp2 : map.sp1) +
                " is missing (both words of the subpixel mask are needed)");
  }
  if (has("deepmeta.flags")) map.flags = "deepmeta.flags";
  else if (has("spmask.flags")) map.flags = "spmask.flags";
  else if (has("spmask.3")) map.flags = "spmask.3";  // the oldest OpenDCX name, still read by OpenDCX 2.2.2

  struct Role { const char* name; std::string* slot; };
  const Role roles[] = {{"R", &map.r}, {"G", &map.g}, {"B", &map.b}, {"A", &map.a}, {"Z", &map.z}, {"ZBack", &map.zBack}};
  for (auto it = channels.begin(); it != channels.end(); ++it) {
    const std::string name = it.name();
    const Imf::Channel& c = it.channel();
    if (c.xSampling != 1 || c.ySampling != 1) {
      throw Error(path + ": channel " + quotedName(name) + " is subsampled (" + std::to_string(c.xSampling) + "x" +
                  std::to_string(c.ySampling) + "), which deep images do not allow");
    }
    bool claimed = false;
    for (const Role& role : roles) {
      if (name != role.name) continue;
      if (c.type == Imf::UINT) throw Error(path + ": channel " + quotedName(name) + " is UINT; it must be HALF or FLOAT");
      *role.slot = name;
      claimed = true;
    }
    if (name == map.sp1 || name == map.sp2) {
      if (c.type != Imf::FLOAT) {
        throw Error(path + ": mask channel " + quotedName(name) + " is " + detail::pixelTypeName(detail::fromImfPixelType(c.type)) +
                    "; subpixel mask words must be FLOAT (raw 32-bit patterns)");
      }
      claimed = true;
    }
    if (name == map.flags) claimed = true;
    if (claimed) continue;
    if (c.type == Imf::UINT) map.layout.idChannels.push_back(name);
    else map.layout.extraChannels.push_back(name);
  }
  if (map.z.empty()) throw Error(path + ": deep image has no Z channel (depth is required)");
  return map;
}

/// An open file with its chosen part, its header and the resolved channels.
struct OpenPart {
  std::shared_ptr<const ExrInput> input;  ///< the file, opened once, its header checked and pinned
  std::unique_ptr<detail::InputStream> stream;  ///< file's stream (destroyed after file)
  std::unique_ptr<Imf::MultiPartInputFile> file;
  int index = 0;
  std::vector<std::string> names;
  ChannelMap map;
};

/// `threads`: OpenEXR worker threads decoding the part's chunks (detail::codecThreads() for a whole-file read).
OpenPart openPart(const ExrInput& input, const ReadOptions& options, int threads = detail::kExrThreads) {
  const std::string& path = input.path();
  OpenPart p;
  p.input = std::make_shared<const ExrInput>(input);
  p.stream = std::make_unique<detail::InputStream>(*p.input);
  p.file = std::make_unique<Imf::MultiPartInputFile>(*p.stream, threads, true);
  p.index = choosePart(path, *p.file, options.part, p.names);
  const Imf::Header& h = p.file->header(p.index);
  detail::checkedPixelCount(path, h.dataWindow());
  p.map = mapChannels(path, h.channels());
  return p;
}

DeepFileInfo describe(const std::string& path, const OpenPart& p) {
  const Imf::Header& h = p.file->header(p.index);
  DeepFileInfo info;
  info.path = path;
  info.partCount = p.file->parts();
  info.partIndex = p.index;
  info.partNames = p.names;
  info.partType = partTypeOf(h);
  info.dataWindow = detail::fromImath(h.dataWindow());
  info.displayWindow = detail::fromImath(h.displayWindow());
  for (auto it = h.channels().begin(); it != h.channels().end(); ++it)
    info.channels.push_back({it.name(), detail::fromImfPixelType(it.channel().type)});
  info.compression = detail::compressionName(h.compression());
  info.lineOrder = detail::lineOrderName(h.lineOrder());
  if (h.hasTileDescription()) {
    info.tileWidth = static_cast<int>(h.tileDescription().xSize);
    info.tileHeight = static_cast<int>(h.tileDescription().ySize);
  }
  if (Imf::hasDeepImageState(h)) info.deepImageState = detail::attributeText(Imf::deepImageStateAttribute(h));
  if (!p.map.sp1.empty()) info.maskChannels = p.map.sp1 == "deepabuf.sp1" ? "deepabuf.sp1/sp2" : "spmask.1/2";
  info.flagsChannel = p.map.flags;
  for (auto it = h.begin(); it != h.end(); ++it) info.attributes[it.name()] = detail::attributeText(it.attribute());
  return info;
}

/// Reads counts and samples of one deep part, band by band, hiding scanline vs tiled.
class BandReader {
 public:
  BandReader(const ExrInput& input, Imf::MultiPartInputFile& file, int index, const std::string& type,
             const Imath::Box2i& dw) {
    if (type == Imf::DEEPTILE) {
      tiled_ = std::make_unique<Imf::DeepTiledInputPart>(file, index);
      for (int ty = 0; ty < tiled_->numYTiles(0); ++ty) {
        const Imath::Box2i t = tiled_->dataWindowForTile(0, ty, 0);
        bands_.push_back({t.min.y, t.max.y});
      }
    } else {
      scan_ = std::make_unique<Imf::DeepScanLineInputPart>(file, index);
      // A second reader of the same part for the chunks' stored sizes: rawPixelData
      // moves the file position under OpenEXR's cached one, so not on the reader used.
      // Its own stream on the same descriptor and pinned header: no second open by name.
      sizeStream_ = std::make_unique<detail::InputStream>(input);
      sizeFile_ = std::make_unique<Imf::MultiPartInputFile>(*sizeStream_, detail::kExrThreads, true);
      sizes_ = std::make_unique<Imf::DeepScanLineInputPart>(*sizeFile_, index);
      fileSize_ = input.size();
      for (int y = dw.min.y; y <= dw.max.y; y += kBandRows)
        bands_.push_back({y, std::min(dw.max.y, y + kBandRows - 1)});
    }
  }
  const std::vector<std::pair<int, int>>& bands() const { return bands_; }
  /// Scanline parts: the stored (compressed) bytes of the chunks holding rows
  /// y0..y1, read from the chunks' own headers (no data is read). Tiled parts:
  /// unknown (UINT64_MAX). A chunk declaring more bytes than the whole file
  /// is refused here: OpenEXR would allocate its declared size before reading.
  uint64_t storedBytes(const std::string& path, int y0, int y1) const {
    if (!scan_) return UINT64_MAX;
    uint64_t total = 0;
    for (int y = sizes_->firstScanLineInChunk(y0); y <= y1; y = sizes_->lastScanLineInChunk(y) + 1) {
      uint64_t size = 0;
      sizes_->rawPixelData(y, nullptr, size);  // too small a size: only the chunk's header is read
      if (size > fileSize_)
        throw Error(path + ": the chunk of row " + std::to_string(y) + " declares " + std::to_string(size) +
                    " bytes, more than the " + std::to_string(fileSize_) + "-byte file holds");
      total += size;
    }
    return total;
  }
  /// Scanline parts: the one band rows y0..y1 (for DeepRowReader).
  void setOnlyBand(int y0, int y1) { bands_.assign(1, {y0, y1}); }
  /// storedBytes of the rows of the last readCounts (UINT64_MAX for tiled parts).
  uint64_t countedStoredBytes() const { return countedStored_; }
  void setFrameBuffer(const Imf::DeepFrameBuffer& fb) {
    if (tiled_) tiled_->setFrameBuffer(fb);
    else scan_->setFrameBuffer(fb);
  }
  void readCounts(size_t band) {
    // Every chunk's declared size against the file first: OpenEXR allocates it before reading.
    countedStored_ = scan_ ? storedBytes(scan_->fileName(), bands_[band].first, bands_[band].second) : UINT64_MAX;
    if (tiled_) tiled_->readPixelSampleCounts(0, tiled_->numXTiles(0) - 1, int(band), int(band), 0, 0);
    else scan_->readPixelSampleCounts(bands_[band].first, bands_[band].second);
  }
  void readSamples(size_t band) {
    if (tiled_) tiled_->readTiles(0, tiled_->numXTiles(0) - 1, int(band), int(band), 0, 0);
    else scan_->readPixels(bands_[band].first, bands_[band].second);
  }

 private:
  std::unique_ptr<Imf::DeepScanLineInputPart> scan_;
  std::unique_ptr<detail::InputStream> sizeStream_;  ///< sizeFile_'s stream (destroyed after it)
  std::unique_ptr<Imf::MultiPartInputFile> sizeFile_;
  std::unique_ptr<Imf::DeepScanLineInputPart> sizes_;
  std::unique_ptr<Imf::DeepTiledInputPart> tiled_;
  std::vector<std::pair<int, int>> bands_;
  uint64_t fileSize_ = UINT64_MAX;  ///< scanline parts: the file's size in bytes
  uint64_t countedStored_ = UINT64_MAX;  ///< storedBytes of the band readCounts read last
};

void insertCounts(Imf::DeepFrameBuffer& fb, const uint32_t* rowStart, int minX, int y0, int width) {
  const size_t xs = sizeof(uint32_t), ys = xs * static_cast<size_t>(width);
  fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, sliceBase(rowStart, minX, y0, xs, ys), xs, ys));
}

/// Deflate expands at most 1032:1 and OpenEXR's RLE at most 64:1, so a file of
/// N bytes cannot hold more than about 1100*N bytes of counts and samples (N
/// bytes uncompressed). A header or count table claiming more is hostile:
/// `what` (4-byte counts, or sample bytes) is refused before it is allocated.
/// `fileSize`: the file's size when it was opened (ExrInput::size()).
void checkPlausibleBytes(const std::string& path, uint64_t fileSize, const Imf::Header& h, uint64_t claimed,
                         const std::string& what) {
  const uint64_t ratio = h.compression() == Imf::NO_COMPRESSION ? 1 : 1100;
  if (claimed / ratio > fileSize + 4096) {
    throw Error(path + ": " + what + " (" + std::to_string(claimed) + " bytes), more than a " +
                std::to_string(fileSize) + "-byte file can hold");
  }
}

uint64_t bytesPerSample(const Imf::Header& h) {
  uint64_t bytes = 0;
  for (auto it = h.channels().begin(); it != h.channels().end(); ++it) bytes += it.channel().type == Imf::HALF ? 2 : 4;
  return bytes;
}

/// The most a byte of `compression` can expand to (deep files allow only these).
uint64_t expansionRatio(Imf::Compression compression) {
  switch (compression) {
    case Imf::NO_COMPRESSION: return 1;
    case Imf::RLE_COMPRESSION: return 64;
    default: return 1032;  // ZIPS, ZIP: deflate
  }
}

/// Per chunk (scanline parts): the counts of rows y0..y1 claim `samples`
/// samples; the chunks holding them must be able to hold that many bytes
/// once decompressed. Padding at the end of a file does not help a lie here.
void checkChunkBytes(const std::string& path, const Imf::Header& h, const BandReader& reader, int y0, int y1,
                     uint64_t samples) {
  const uint64_t stored = reader.countedStoredBytes();  // rows y0..y1: what readCounts just read
  if (stored == UINT64_MAX) return;
  const uint64_t claimed = samples * bytesPerSample(h);
  if (claimed / expansionRatio(h.compression()) > stored + 64)
    throw Error(path + ": sample counts of rows " + std::to_string(y0) + ".." + std::to_string(y1) + " claim " +
                std::to_string(samples) + " samples (" + std::to_string(claimed) + " bytes), more than a stored size of " +
                std::to_string(stored) + " bytes can hold as " + detail::compressionName(h.compression()));
}

/// Bytes a DeepImage of the reader holds per pixel: the counts read (4), the
/// image's copy of them (4) and its sample offsets (8).
constexpr uint64_t kBytesPerPixel = 16;

/// Bytes a DeepImage holds per sample: the DeepSample, its extra and id channels.
uint64_t memoryPerSample(const ChannelMap& map) {
  return sizeof(DeepSample) + 4 * (map.layout.extraChannels.size() + map.layout.idChannels.size());
}

/// Refuses, before allocating, a read needing more than the memory budget.
/// `extraBytes`: what the read holds besides the image (readBands: the bands' own arrays).
void checkReadBudget(const std::string& path, const Box2i& window, uint64_t samples, const ChannelMap& map,
                     uint64_t extraBytes = 0) {
  const uint64_t pixels = uint64_t(window.width()) * uint64_t(window.height());
  checkMemoryBudget(path + ": reading its " + std::to_string(window.width()) + "x" + std::to_string(window.height()) +
                        " deep image" + (samples ? " of " + std::to_string(samples) + " samples" : std::string()),
                    pixels * kBytesPerPixel + samples * memoryPerSample(map) + extraBytes);
}

/// A fixed channel read straight into a DeepSample field.
struct DirectSlice {
  std::string name;
  size_t offset;
};

/// The fixed channels the file has, with the DeepSample field each fills.
std::vector<DirectSlice> directSlices(const ChannelMap& map) {
  std::vector<DirectSlice> direct;
  const std::pair<const std::string*, size_t> fixed[] = {
      {&map.r, offsetof(DeepSample, r)}, {&map.g, offsetof(DeepSample, g)}, {&map.b, offsetof(DeepSample, b)},
      {&map.a, offsetof(DeepSample, a)}, {&map.z, offsetof(DeepSample, z)}, {&map.zBack, offsetof(DeepSample, zBack)}};
  for (const auto& [name, offset] : fixed)
    if (!name->empty()) direct.push_back({*name, offset});
  return direct;
}

/// Phase two for one band of rows: fixed channels go straight into DeepSample
/// fields; mask and flag words land in float buffers first and are then bit-copied.
void readBand(const std::string& path, const ChannelMap& map, const std::vector<DirectSlice>& direct,
              BandReader& reader, size_t band, DeepImage& image) {
  const Box2i& window = image.dataWindow();
  const int width = window.width();
  const ChannelLayout& layout = image.layout();
  const size_t ne = layout.extraChannels.size(), ni = layout.idChannels.size();
  const bool hasMask = !map.sp1.empty(), hasFlags = !map.flags.empty();
  const int y0 = reader.bands()[band].first, y1 = reader.bands()[band].second;
  const size_t p0 = image.pixelIndex(window.minX, y0);
  const size_t bandPixels = static_cast<size_t>(y1 - y0 + 1) * width;
  const size_t s0 = image.firstSample(p0);
  const size_t s1 = p0 + bandPixels < image.pixelCount() ? image.firstSample(p0 + bandPixels) : image.totalSamples();
  const size_t bandSamples = s1 - s0;
  // No samples: nothing to read (and an empty image's sample arrays are null,
  // which the slice pointers below must not be offset from).
  if (bandSamples == 0) return;
  const size_t wordSlices = (hasMask ? 2 : 0) + (hasFlags ? 1 : 0);
  std::vector<float> words(bandSamples * wordSlices);
  const size_t sliceCount = direct.size() + wordSlices + ne + ni;
  std::vector<char*> pointers(sliceCount * bandPixels);
  // OpenEXR forgets the counts when the frame buffer changes, so they are read
  // again into a copy and must match the first pass.
  std::vector<uint32_t> bandCounts(bandPixels, 0);
  Imf::DeepFrameBuffer fb;
  insertCounts(fb, bandCounts.data(), window.minX, y0, width);
  const size_t xs = sizeof(char*), ys = xs * static_cast<size_t>(width);
  size_t slot = 0;
  auto addSlice = [&](const std::string& name, Imf::PixelType type, size_t sampleStride, auto&& firstValue) {
    char** ptrs = pointers.data() + slot++ * bandPixels;
    for (size_t i = 0; i < bandPixels; ++i) ptrs[i] = reinterpret_cast<char*>(firstValue(p0 + i));
    fb.insert(name, Imf::DeepSlice(type, sliceBase(ptrs, window.minX, y0, xs, ys), xs, ys, sampleStride));
  };
  DeepSample* samples = image.allSamples().data();
  for (const DirectSlice& d : direct) {
    addSlice(d.name, Imf::FLOAT, sizeof(DeepSample),
             [&](size_t px) { return reinterpret_cast<char*>(samples + image.firstSample(px)) + d.offset; });
  }
  std::vector<std::string> wordNames;
  if (hasMask) wordNames = {map.sp1, map.sp2};
  if (hasFlags) wordNames.push_back(map.flags);
  for (size_t w = 0; w < wordNames.size(); ++w) {
    float* base = words.data() + w * bandSamples;
    addSlice(wordNames[w], Imf::FLOAT, sizeof(float), [&](size_t px) { return base + (image.firstSample(px) - s0); });
  }
  for (size_t e = 0; e < ne; ++e) {
    float* extras = image.allExtras().data();
    addSlice(layout.extraChannels[e], Imf::FLOAT, ne * sizeof(float),
             [&](size_t px) { return extras + image.firstSample(px) * ne + e; });
  }
  for (size_t k = 0; k < ni; ++k) {
    uint32_t* ids = image.allIds().data();
    addSlice(layout.idChannels[k], Imf::UINT, ni * sizeof(uint32_t),
             [&](size_t px) { return ids + image.firstSample(px) * ni + k; });
  }
  reader.setFrameBuffer(fb);
  reader.readCounts(band);
  if (!std::equal(bandCounts.begin(), bandCounts.end(), image.sampleCounts().begin() + p0)) {
    throw Error(path + ": sample counts of rows " + std::to_string(y0) + ".." + std::to_string(y1) +
                " changed between two reads");
  }
  reader.readSamples(band);

  const float* sp1 = hasMask ? words.data() : nullptr;
  const float* sp2 = hasMask ? words.data() + bandSamples : nullptr;
  const float* flags = hasFlags ? words.data() + (hasMask ? 2 : 0) * bandSamples : nullptr;
  for (size_t i = 0; i < bandSamples; ++i) {
    DeepSample& s = samples[s0 + i];
    if (map.zBack.empty()) s.zBack = s.z;
    if (sp1) s.mask = SubpixelMask::fromFloats(sp1[i], sp2[i]);
    if (flags) s.flags = SampleFlags::fromFloat(flags[i]);
  }
}

/// One band of readDeep's single pass, decoded by OpenEXR into arrays of the band's own
/// (left uninitialised until OpenEXR writes them): every channel's values of rows y0..y1,
/// channel by channel, FLOAT (fixed channels, mask and flag words, extras), then the ids.
struct BandData {
  size_t firstPixel = 0, pixels = 0, samples = 0;
  std::unique_ptr<float[]> values;
  std::unique_ptr<uint32_t[]> ids;
};

/// The FLOAT slices of a band in the order of BandData::values: the fixed channels, the words, the extras.
size_t floatSlices(const ChannelMap& map, const std::vector<DirectSlice>& direct) {
  return direct.size() + (map.sp1.empty() ? 0 : 2) + (map.flags.empty() ? 0 : 1) + map.layout.extraChannels.size();
}

/// The slices of every channel into a band's arrays, through pointer tables set now and
/// filled by fillPointers once the band's counts are known (OpenEXR reads a table when it
/// decodes the samples). Setting this frame buffer before the counts are read lets
/// readPixels use the counts readPixelSampleCounts just read: each chunk inflates once.
class BandFrameBuffer {
 public:
  BandFrameBuffer(const ChannelMap& map, const std::vector<DirectSlice>& direct, const Box2i& window, int y0, int y1,
                  uint32_t* counts)
      : floats_(floatSlices(map, direct)), idSlices_(map.layout.idChannels.size()),
        pixels_(static_cast<size_t>(y1 - y0 + 1) * window.width()), counts_(counts) {
    pointers_.assign((floats_ + idSlices_) * pixels_, nullptr);
    insertCounts(fb_, counts, window.minX, y0, window.width());
    const size_t xs = sizeof(char*), ys = xs * static_cast<size_t>(window.width());
    size_t slot = 0;
    auto add = [&](const std::string& name, Imf::PixelType type) {
      char** table = pointers_.data() + slot++ * pixels_;
      fb_.insert(name, Imf::DeepSlice(type, sliceBase(table, window.minX, y0, xs, ys), xs, ys, 4));
    };
    for (const DirectSlice& d : direct) add(d.name, Imf::FLOAT);
    if (!map.sp1.empty()) add(map.sp1, Imf::FLOAT), add(map.sp2, Imf::FLOAT);
    if (!map.flags.empty()) add(map.flags, Imf::FLOAT);
    for (const std::string& e : map.layout.extraChannels) add(e, Imf::FLOAT);
    for (const std::string& k : map.layout.idChannels) add(k, Imf::UINT);
  }
  const Imf::DeepFrameBuffer& frameBuffer() const { return fb_; }

  /// Allocates `band`'s arrays for its counts and points every table at them.
  void fillPointers(BandData& band) {
    const size_t n = band.samples;
    band.values.reset(new float[floats_ * n]);
    band.ids.reset(new uint32_t[idSlices_ * n]);
    for (size_t slot = 0; slot < floats_ + idSlices_; ++slot) {
      char* base = slot < floats_ ? reinterpret_cast<char*>(band.values.get() + slot * n)
                                  : reinterpret_cast<char*>(band.ids.get() + (slot - floats_) * n);
      char** table = pointers_.data() + slot * pixels_;
      size_t first = 0;
      for (size_t k = 0; k < pixels_; ++k) {
        table[k] = base + first * 4;
        first += counts_[k];
      }
    }
  }

 private:
  size_t floats_, idSlices_, pixels_;
  const uint32_t* counts_;
  std::vector<char*> pointers_;
  Imf::DeepFrameBuffer fb_;
};

/// Checks one band's counts (just read) against the limits; returns their sum.
uint64_t checkBandCounts(const std::string& path, const Imf::Header& h, const BandReader& reader, int y0, int y1,
                         const uint32_t* counts, size_t pixels) {
  uint64_t total = 0;
  for (size_t k = 0; k < pixels; ++k) {
    if (counts[k] > (1u << 30))
      throw Error(path + ": absurd sample count " + std::to_string(counts[k]) + " in rows " + std::to_string(y0) +
                  ".." + std::to_string(y1));
    total += counts[k];
  }
  checkChunkBytes(path, h, reader, y0, y1, total);
  return total;
}

/// Copies a band's values into the image (its counts set) and fills in what the
/// file leaves out: ZBack as Z, masks and flags from their float words.
void placeBand(const ChannelMap& map, const std::vector<DirectSlice>& direct, const BandData& band, DeepImage& image) {
  const size_t n = band.samples;
  if (n == 0) return;
  const size_t s0 = image.firstSample(band.firstPixel);
  const size_t ne = image.layout().extraChannels.size(), ni = image.layout().idChannels.size();
  DeepSample* samples = image.allSamples().data() + s0;
  const float* v = band.values.get();
  for (const DirectSlice& d : direct) {
    for (size_t k = 0; k < n; ++k) std::memcpy(reinterpret_cast<char*>(samples + k) + d.offset, v + k, sizeof(float));
    v += n;
  }
  const float* sp1 = map.sp1.empty() ? nullptr : v;
  if (sp1) v += 2 * n;
  const float* flags = map.flags.empty() ? nullptr : v;
  if (flags) v += n;
  float* extras = image.allExtras().data() + s0 * ne;
  for (size_t e = 0; e < ne; ++e, v += n)
    for (size_t k = 0; k < n; ++k) extras[k * ne + e] = v[k];
  uint32_t* ids = image.allIds().data() + s0 * ni;
  for (size_t i = 0; i < ni; ++i)
    for (size_t k = 0; k < n; ++k) ids[k * ni + i] = band.ids[i * n + k];
  for (size_t k = 0; k < n; ++k) {
    DeepSample& s = samples[k];
    if (map.zBack.empty()) s.zBack = s.z;
    if (sp1) s.mask = SubpixelMask::fromFloats(sp1[k], sp1[n + k]);
    if (flags) s.flags = SampleFlags::fromFloat(flags[k]);
  }
}

/// readDeep's single pass: per band, one frame buffer set before the counts are read, the
/// counts checked, the band's arrays sized and its samples decoded (OpenEXR's pool decodes the
/// band's chunks in parallel, each inflated once); then the image is allocated for the counts
/// and the bands are copied in on TBB tasks.
DeepImage readBands(const std::string& path, const ReadOptions& options, OpenPart& p) {
  const Imf::Header& h = p.file->header(p.index);
  const Box2i window = detail::fromImath(h.dataWindow());
  const int width = window.width();
  BandReader reader(*p.input, *p.file, p.index, partTypeOf(h), h.dataWindow());
  const std::vector<DirectSlice> direct = directSlices(p.map);
  std::vector<uint32_t> counts(static_cast<size_t>(width) * window.height(), 0);
  std::vector<BandData> bands(reader.bands().size());
  uint64_t total = 0;
  for (size_t b = 0; b < bands.size(); ++b) {
    const auto [y0, y1] = reader.bands()[b];
    BandData& band = bands[b];
    band.firstPixel = static_cast<size_t>(y0 - window.minY) * width;
    band.pixels = static_cast<size_t>(y1 - y0 + 1) * width;
    BandFrameBuffer fb(p.map, direct, window, y0, y1, counts.data() + band.firstPixel);
    reader.setFrameBuffer(fb.frameBuffer());
    reader.readCounts(b);
    band.samples = checkBandCounts(path, h, reader, y0, y1, counts.data() + band.firstPixel, band.pixels);
    total += band.samples;
    if (total > options.maxTotalSamples)
      throw Error(path + ": more than " + std::to_string(options.maxTotalSamples) + " samples (limit reached by row " +
                  std::to_string(y1) + ")");
    // The rows so far, held twice for a moment (the bands, then the image), already need this much.
    checkReadBudget(path, window, total, p.map, total * 4 * (floatSlices(p.map, direct) + p.map.layout.idChannels.size()));
    if (band.samples == 0) continue;
    fb.fillPointers(band);
    reader.readSamples(b);
  }
  checkPlausibleBytes(path, p.input->size(), h, total * bytesPerSample(h),
                      "sample counts claim " + std::to_string(total) + " samples");
  DeepImage image(window, detail::fromImath(h.displayWindow()), p.map.layout);
  image.setSampleCounts(counts);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, bands.size()), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t b = r.begin(); b != r.end(); ++b) {
      placeBand(p.map, direct, bands[b], image);
      bands[b].values.reset();  // freed as soon as placed
      bands[b].ids.reset();
    }
  });
  return image;
}

DeepImage readPart(const std::string& path, const ReadOptions& options, OpenPart& p) {
  const Imf::Header& h = p.file->header(p.index);
  const Imath::Box2i dw = h.dataWindow();
  const Box2i window = detail::fromImath(dw);
  checkPlausibleBytes(path, p.input->size(), h, uint64_t{4} * window.width() * window.height(),
                     "a " + std::to_string(window.width()) + "x" + std::to_string(window.height()) + " data window");
  checkReadBudget(path, window, 0, p.map);
  DeepImage image = readBands(path, options, p);

  if (Imf::hasDeepImageState(h)) image.setTidy(Imf::deepImageState(h) == Imf::DIS_TIDY);
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string name = it.name();
    if (name == "type" || name == "name") continue;
    if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) image.attributes()[name] = s->value();
  }
  image.idManifest() = detail::readIdManifest(path, h);
  return image;
}

}  // namespace

struct DeepRowReader::Impl {
  std::string path;
  OpenPart part;
  DeepFileInfo info;
  std::map<std::string, std::string> attributes;
  DeepImage::IdManifest manifest;
  std::unique_ptr<BandReader> reader;
  std::vector<DirectSlice> direct;
};

DeepRowReader::DeepRowReader(const std::string& path)
    : DeepRowReader(detail::guarded(path, [&] { return ExrInput(path); })) {}

DeepRowReader::DeepRowReader(const ExrInput& input) : impl_(nullptr) {
  const std::string& path = input.path();
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  detail::guarded(path, [&] {
    impl->part = openPart(input, ReadOptions{});
    impl->info = describe(path, impl->part);
    if (impl->info.partCount != 1 || impl->info.partType != Imf::DEEPSCANLINE)
      throw Error(path + ": not a single-part deep scanline file (" + impl->info.partType + ", " +
                  std::to_string(impl->info.partCount) + " parts)");
    if (!impl->part.file->partComplete(impl->part.index))
      throw Error(path + ": the file is incomplete (truncated or damaged chunk table)");
    const Imf::Header& h = impl->part.file->header(impl->part.index);
    for (auto it = h.begin(); it != h.end(); ++it) {
      const std::string name = it.name();
      if (name == "type" || name == "name") continue;
      if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) impl->attributes[name] = s->value();
    }
    impl->manifest = detail::readIdManifest(path, h);
    impl->reader = std::make_unique<BandReader>(*impl->part.input, *impl->part.file, impl->part.index,
                                                Imf::DEEPSCANLINE, h.dataWindow());
    impl->direct = directSlices(impl->part.map);
  });
  impl_ = impl.release();
}

DeepRowReader::~DeepRowReader() { delete impl_; }
const DeepFileInfo& DeepRowReader::info() const { return impl_->info; }
const std::map<std::string, std::string>& DeepRowReader::stringAttributes() const { return impl_->attributes; }
const DeepImage::IdManifest& DeepRowReader::idManifest() const { return impl_->manifest; }
const ChannelLayout& DeepRowReader::layout() const { return impl_->part.map.layout; }

DeepImage DeepRowReader::readRows(int y0, int y1) {
  Impl& m = *impl_;
  return detail::guarded(m.path, [&] {
    const Box2i& dw = m.info.dataWindow;
    if (y0 < dw.minY || y1 > dw.maxY || y1 < y0)
      throw Error(m.path + ": rows " + std::to_string(y0) + ".." + std::to_string(y1) + " are not in the data window");
    const int width = dw.width();
    checkReadBudget(m.path, Box2i{dw.minX, y0, dw.maxX, y1}, 0, m.part.map);
    m.reader->setOnlyBand(y0, y1);
    std::vector<uint32_t> counts(static_cast<size_t>(y1 - y0 + 1) * width, 0);
    Imf::DeepFrameBuffer fb;
    insertCounts(fb, counts.data(), dw.minX, y0, width);
    m.reader->setFrameBuffer(fb);
    m.reader->readCounts(0);
    uint64_t total = 0;
    for (uint32_t c : counts) total += c;
    if (total > ReadOptions{}.maxTotalSamples || std::any_of(counts.begin(), counts.end(), [](uint32_t c) { return c > (1u << 30); }))
      throw Error(m.path + ": absurd sample counts in rows " + std::to_string(y0) + ".." + std::to_string(y1));
    const Imf::Header& header = m.part.file->header(m.part.index);
    checkPlausibleBytes(m.path, m.part.input->size(), header, total * bytesPerSample(header),
                        "sample counts claim " + std::to_string(total) + " samples");
    checkChunkBytes(m.path, m.part.file->header(m.part.index), *m.reader, y0, y1, total);
    checkReadBudget(m.path, Box2i{dw.minX, y0, dw.maxX, y1}, total, m.part.map);
    DeepImage band(Box2i{dw.minX, y0, dw.maxX, y1}, m.info.displayWindow, m.part.map.layout);
    band.setSampleCounts(counts);
    readBand(m.path, m.part.map, m.direct, *m.reader, 0, band);
    return band;
  });
}

DeepFileInfo readDeepInfo(const std::string& path, const ReadOptions& options) {
  return detail::guarded(path, [&] { return readDeepInfo(ExrInput(path), options); });
}

DeepFileInfo readDeepInfo(const ExrInput& input, const ReadOptions& options) {
  return detail::guarded(input.path(), [&] {
    OpenPart p = openPart(input, options);
    return describe(input.path(), p);
  });
}

DeepImage readDeep(const std::string& path, const ReadOptions& options, DeepFileInfo* info) {
  return detail::guarded(path, [&] { return readDeep(ExrInput(path), options, info); });
}

DeepImage readDeep(const ExrInput& input, const ReadOptions& options, DeepFileInfo* info) {
  return detail::guarded(input.path(), [&] {
    OpenPart p = openPart(input, options, detail::codecThreads());
    if (info) *info = describe(input.path(), p);
    return readPart(input.path(), options, p);
  });
}

}  // namespace deepref::deep::exr
