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
#include <filesystem>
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
  std::unique_ptr<Imf::MultiPartInputFile> file;
  int index = 0;
  std::vector<std::string> names;
  ChannelMap map;
};

/// `threads`: OpenEXR worker threads decoding the part's chunks (detail::codecThreads() for a whole-file read).
OpenPart openPart(const std::string& path, const ReadOptions& options, int threads = detail::kExrThreads) {
  OpenPart p;
  detail::checkHeaderSizes(path);
  p.file = std::make_unique<Imf::MultiPartInputFile>(path.c_str(), threads, true);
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
  BandReader(Imf::MultiPartInputFile& file, int index, const std::string& type, const Imath::Box2i& dw) {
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
      sizeFile_ = std::make_unique<Imf::MultiPartInputFile>(scan_->fileName(), detail::kExrThreads, true);
      sizes_ = std::make_unique<Imf::DeepScanLineInputPart>(*sizeFile_, index);
      std::error_code ec;
      fileSize_ = std::filesystem::file_size(scan_->fileName(), ec);
      if (ec) fileSize_ = UINT64_MAX;  // not a file we can measure: the other limits alone apply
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
void checkPlausibleBytes(const std::string& path, const Imf::Header& h, uint64_t claimed, const std::string& what) {
  std::error_code ec;
  const uint64_t fileSize = std::filesystem::file_size(path, ec);
  if (ec) return;  // not a regular file we can measure: the other limits alone apply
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
/// `extraBytes`: what the read holds besides the image (the chunks as stored, for readChunks).
void checkReadBudget(const std::string& path, const Box2i& window, uint64_t samples, const ChannelMap& map,
                     uint64_t extraBytes = 0) {
  const uint64_t pixels = uint64_t(window.width()) * uint64_t(window.height());
  checkMemoryBudget(path + ": reading its " + std::to_string(window.width()) + "x" + std::to_string(window.height()) +
                        " deep image" + (samples ? " of " + std::to_string(samples) + " samples" : std::string()),
                    pixels * kBytesPerPixel + samples * memoryPerSample(map) + extraBytes);
}

/// Phase one: every band's counts, summed in 64 bits against the limits.
std::vector<uint32_t> readAllCounts(const std::string& path, const ReadOptions& options, const Imf::Header& h,
                                    const ChannelMap& map, BandReader& reader) {
  const Imath::Box2i dw = h.dataWindow();
  const int width = dw.max.x - dw.min.x + 1;
  std::vector<uint32_t> counts;
  uint64_t total = 0;
  for (size_t band = 0; band < reader.bands().size(); ++band) {
    const auto [y0, y1] = reader.bands()[band];
    std::vector<uint32_t> bandCounts(static_cast<size_t>(y1 - y0 + 1) * width, 0);
    Imf::DeepFrameBuffer fb;
    insertCounts(fb, bandCounts.data(), dw.min.x, y0, width);
    reader.setFrameBuffer(fb);
    reader.readCounts(band);
    uint64_t bandTotal = 0;
    for (uint32_t c : bandCounts) {
      if (c > (1u << 30)) {
        throw Error(path + ": absurd sample count " + std::to_string(c) + " in rows " + std::to_string(y0) + ".." +
                    std::to_string(y1));
      }
      bandTotal += c;
    }
    checkChunkBytes(path, h, reader, y0, y1, bandTotal);
    total += bandTotal;
    if (total > options.maxTotalSamples) {
      throw Error(path + ": more than " + std::to_string(options.maxTotalSamples) + " samples (limit reached by row " +
                  std::to_string(y1) + ")");
    }
    checkReadBudget(path, detail::fromImath(dw), total, map);  // the rows so far already need this much
    counts.insert(counts.end(), bandCounts.begin(), bandCounts.end());
  }
  checkPlausibleBytes(path, h, total * bytesPerSample(h), "sample counts claim " + std::to_string(total) + " samples");
  return counts;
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

/// readDeep's path for deep scanline parts stored uncompressed or deflated (ZIPS, ZIP):
/// every chunk read as stored in one pass (rawPixelData), then OpenEXR decodes each
/// chunk's counts and samples from those bytes (its raw-chunk readPixelSampleCounts and
/// readPixels) on our TBB tasks: each chunk inflated once (through frame buffers, OpenEXR
/// 3.1 inflates a chunk's counts again after setFrameBuffer), chunks in parallel, each into
/// its own rows. Other parts (tiled, RLE) go band by band through OpenEXR's frame buffers.
bool chunkPathApplies(const Imf::Header& h) {
  const Imf::Compression c = h.compression();
  return partTypeOf(h) == Imf::DEEPSCANLINE &&
         (c == Imf::NO_COMPRESSION || c == Imf::ZIPS_COMPRESSION || c == Imf::ZIP_COMPRESSION);
}

/// The sizes rawPixelData puts in front of a chunk's bytes (native order): int32 first
/// row, uint64 packed count table, packed sample data and unpacked sample data sizes.
struct StoredChunkSizes {
  uint64_t packedCounts = 0, packedData = 0, unpackedData = 0;
};
constexpr size_t kStoredChunkHeader = 28;

/// A part's chunks as stored (rawPixelData's bytes), in row order.
struct StoredChunks {
  std::vector<char> bytes;
  std::vector<size_t> offsets;            ///< chunk i is bytes[offsets[i] .. offsets[i + 1])
  std::vector<std::pair<int, int>> rows;  ///< first and last row of chunk i
  std::vector<StoredChunkSizes> sizes;
  const char* chunk(size_t i) const { return bytes.data() + offsets[i]; }
  std::string where(size_t i) const {
    return "the chunk of rows " + std::to_string(rows[i].first) + ".." + std::to_string(rows[i].second);
  }
};

/// Reads every chunk's stored bytes. Each chunk's declared size, and their sum, are held to the
/// file's size before anything is allocated (OpenEXR would allocate a declared size).
StoredChunks readStoredChunks(const std::string& path, Imf::DeepScanLineInputPart& part, const Imath::Box2i& dw) {
  std::error_code ec;
  uint64_t fileSize = std::filesystem::file_size(path, ec);
  if (ec) fileSize = UINT64_MAX;  // not a file we can measure: the other limits alone apply
  StoredChunks chunks;
  chunks.offsets.push_back(0);
  for (int y = dw.min.y; y <= dw.max.y; y = part.lastScanLineInChunk(y) + 1) {
    uint64_t size = 0;
    part.rawPixelData(y, nullptr, size);  // too small a size: only the chunk's header is read
    if (size > fileSize)
      throw Error(path + ": the chunk of row " + std::to_string(y) + " declares " + std::to_string(size) +
                  " bytes, more than the " + std::to_string(fileSize) + "-byte file holds");
    const uint64_t total = chunks.offsets.back() + size;
    if (total > fileSize)
      throw Error(path + ": the chunks up to row " + std::to_string(y) + " declare " + std::to_string(total) +
                  " bytes, more than the " + std::to_string(fileSize) + "-byte file holds");
    chunks.offsets.push_back(static_cast<size_t>(total));
    chunks.rows.push_back({y, part.lastScanLineInChunk(y)});
  }
  chunks.bytes.resize(chunks.offsets.back());
  for (size_t i = 0; i < chunks.rows.size(); ++i) {
    const uint64_t declared = chunks.offsets[i + 1] - chunks.offsets[i];
    uint64_t size = declared;
    if (declared < kStoredChunkHeader) throw Error(path + ": " + chunks.where(i) + " has no header");
    part.rawPixelData(chunks.rows[i].first, chunks.bytes.data() + chunks.offsets[i], size);
    if (size != declared) throw Error(path + ": " + chunks.where(i) + " changed its size between two reads");
    StoredChunkSizes s;
    std::memcpy(&s.packedCounts, chunks.chunk(i) + 4, 8);
    std::memcpy(&s.packedData, chunks.chunk(i) + 12, 8);
    std::memcpy(&s.unpackedData, chunks.chunk(i) + 20, 8);
    chunks.sizes.push_back(s);
  }
  return chunks;
}

/// Runs body(i) for every chunk on TBB's threads; the error of the first chunk (in row order)
/// that failed is thrown, so the message never depends on the thread count.
template <class Body>
void forEachChunk(const std::string& path, size_t chunks, const Body& body) {
  std::vector<std::string> errors(chunks);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      try {
        body(i);
      } catch (const std::bad_alloc&) {
        errors[i] = path + ": out of memory while reading the file";
      } catch (const Error& e) {
        errors[i] = e.what();
      } catch (const std::exception& e) {
        errors[i] = path + ": " + e.what();
      }
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) throw Error(e);
}

/// Before OpenEXR reads a part of a chunk of an uncompressed file: it must be stored as it is
/// (OpenEXR would look for a decompressor it does not have).
void checkStoredAsIs(const std::string& path, const Imf::Header& h, const StoredChunks& chunks, size_t i,
                     const char* what, uint64_t stored, uint64_t unpacked) {
  if (h.compression() == Imf::NO_COMPRESSION && stored < unpacked)
    throw Error(path + ": " + chunks.where(i) + " of an uncompressed file stores " + std::to_string(stored) +
                " bytes of " + what + " for " + std::to_string(unpacked));
}

/// Per chunk: counts it cannot hold are refused (the message of checkChunkBytes), as are absurd
/// counts, more than options.maxTotalSamples in all, and an unpacked size the counts do not
/// give exactly (OpenEXR would read the samples past it). Returns the total.
uint64_t checkChunkCounts(const std::string& path, const ReadOptions& options, const Imf::Header& h,
                          const StoredChunks& chunks, const std::vector<uint32_t>& counts, int width) {
  uint64_t total = 0;
  for (size_t i = 0; i < chunks.rows.size(); ++i) {
    const auto [y0, y1] = chunks.rows[i];
    const size_t p0 = static_cast<size_t>(y0 - h.dataWindow().min.y) * width;
    const size_t p1 = p0 + static_cast<size_t>(y1 - y0 + 1) * width;
    uint64_t samples = 0;
    for (size_t p = p0; p < p1; ++p) {
      if (counts[p] > (1u << 30))
        throw Error(path + ": absurd sample count " + std::to_string(counts[p]) + " in rows " + std::to_string(y0) +
                    ".." + std::to_string(y1));
      samples += counts[p];
    }
    const uint64_t stored = chunks.offsets[i + 1] - chunks.offsets[i];
    const uint64_t claimed = samples * bytesPerSample(h);
    if (claimed / expansionRatio(h.compression()) > stored + 64)
      throw Error(path + ": sample counts of rows " + std::to_string(y0) + ".." + std::to_string(y1) + " claim " +
                  std::to_string(samples) + " samples (" + std::to_string(claimed) +
                  " bytes), more than a stored size of " + std::to_string(stored) + " bytes can hold as " +
                  detail::compressionName(h.compression()));
    if (claimed != chunks.sizes[i].unpackedData)
      throw Error(path + ": " + chunks.where(i) + ": its counts make " + std::to_string(claimed) +
                  " bytes of samples, but it declares " + std::to_string(chunks.sizes[i].unpackedData));
    checkStoredAsIs(path, h, chunks, i, "samples", chunks.sizes[i].packedData, claimed);
    total += samples;
    if (total > options.maxTotalSamples)
      throw Error(path + ": more than " + std::to_string(options.maxTotalSamples) + " samples (limit reached by row " +
                  std::to_string(y1) + ")");
  }
  return total;
}

/// One chunk's samples decoded by OpenEXR from its stored bytes into `image` (counts set),
/// through a frame buffer of the chunk's rows alone.
void decodeChunkInto(const StoredChunks& chunks, size_t i, const Imf::DeepScanLineInputPart& part,
                     const ChannelMap& map, const std::vector<DirectSlice>& direct, DeepImage& image) {
  const int y0 = chunks.rows[i].first, y1 = chunks.rows[i].second;  // (named: lambdas capture them)
  const Box2i& window = image.dataWindow();
  const int width = window.width();
  const size_t p0 = image.pixelIndex(window.minX, y0);
  const size_t pixels = static_cast<size_t>(y1 - y0 + 1) * width;
  const size_t s0 = image.firstSample(p0);
  const size_t s1 = p0 + pixels < image.pixelCount() ? image.firstSample(p0 + pixels) : image.totalSamples();
  const size_t n = s1 - s0;
  if (n == 0) return;  // nothing to read (and an empty image's arrays are null)
  const size_t ne = image.layout().extraChannels.size(), ni = image.layout().idChannels.size();
  const size_t wordCount = (map.sp1.empty() ? 0 : 2) + (map.flags.empty() ? 0 : 1);
  std::vector<float> words(n * wordCount);
  std::vector<char*> pointers((direct.size() + wordCount + ne + ni) * pixels);
  Imf::DeepFrameBuffer fb;
  insertCounts(fb, image.sampleCounts().data() + p0, window.minX, y0, width);
  const size_t xs = sizeof(char*), ys = xs * static_cast<size_t>(width);
  size_t slot = 0;
  auto addSlice = [&](const std::string& name, Imf::PixelType type, size_t sampleStride, char* first) {
    char** ptrs = pointers.data() + slot++ * pixels;
    for (size_t k = 0; k < pixels; ++k) ptrs[k] = first + (image.firstSample(p0 + k) - s0) * sampleStride;
    fb.insert(name, Imf::DeepSlice(type, sliceBase(ptrs, window.minX, y0, xs, ys), xs, ys, sampleStride));
  };
  DeepSample* samples = image.allSamples().data() + s0;
  for (const DirectSlice& d : direct)
    addSlice(d.name, Imf::FLOAT, sizeof(DeepSample), reinterpret_cast<char*>(samples) + d.offset);
  std::vector<std::string> wordNames;
  if (!map.sp1.empty()) wordNames = {map.sp1, map.sp2};
  if (!map.flags.empty()) wordNames.push_back(map.flags);
  for (size_t w = 0; w < wordNames.size(); ++w)
    addSlice(wordNames[w], Imf::FLOAT, sizeof(float), reinterpret_cast<char*>(words.data() + w * n));
  for (size_t e = 0; e < ne; ++e)
    addSlice(map.layout.extraChannels[e], Imf::FLOAT, ne * sizeof(float),
             reinterpret_cast<char*>(image.allExtras().data() + s0 * ne + e));
  for (size_t k = 0; k < ni; ++k)
    addSlice(map.layout.idChannels[k], Imf::UINT, ni * sizeof(uint32_t),
             reinterpret_cast<char*>(image.allIds().data() + s0 * ni + k));
  part.readPixels(chunks.chunk(i), fb, y0, y1);
  const float* sp1 = map.sp1.empty() ? nullptr : words.data();
  const float* flags = map.flags.empty() ? nullptr : words.data() + (sp1 ? 2 : 0) * n;
  for (size_t k = 0; k < n; ++k) {
    DeepSample& s = samples[k];
    if (map.zBack.empty()) s.zBack = s.z;
    if (sp1) s.mask = SubpixelMask::fromFloats(sp1[k], sp1[n + k]);
    if (flags) s.flags = SampleFlags::fromFloat(flags[k]);
  }
}

/// The whole part through the chunk path (chunkPathApplies).
DeepImage readChunks(const std::string& path, const ReadOptions& options, OpenPart& p) {
  const Imf::Header& h = p.file->header(p.index);
  const Imath::Box2i dw = h.dataWindow();
  const Box2i window = detail::fromImath(dw);
  const int width = window.width();
  Imf::DeepScanLineInputPart part(*p.file, p.index);
  const StoredChunks chunks = readStoredChunks(path, part, dw);
  std::vector<uint32_t> counts(static_cast<size_t>(width) * window.height(), 0);
  forEachChunk(path, chunks.rows.size(), [&](size_t i) {
    const auto [y0, y1] = chunks.rows[i];
    checkStoredAsIs(path, h, chunks, i, "counts", chunks.sizes[i].packedCounts,
                    uint64_t{4} * width * static_cast<uint64_t>(y1 - y0 + 1));
    Imf::DeepFrameBuffer fb;
    insertCounts(fb, counts.data() + static_cast<size_t>(y0 - dw.min.y) * width, dw.min.x, y0, width);
    part.readPixelSampleCounts(chunks.chunk(i), fb, y0, y1);
  });
  const uint64_t total = checkChunkCounts(path, options, h, chunks, counts, width);
  checkReadBudget(path, window, total, p.map, chunks.bytes.size());
  checkPlausibleBytes(path, h, total * bytesPerSample(h), "sample counts claim " + std::to_string(total) + " samples");
  DeepImage image(window, detail::fromImath(h.displayWindow()), p.map.layout);
  image.setSampleCounts(counts);
  const std::vector<DirectSlice> direct = directSlices(p.map);
  forEachChunk(path, chunks.rows.size(), [&](size_t i) { decodeChunkInto(chunks, i, part, p.map, direct, image); });
  return image;
}

/// The part band by band through OpenEXR's frame buffers (tiled parts, RLE).
DeepImage readBands(const std::string& path, const ReadOptions& options, OpenPart& p) {
  const Imf::Header& h = p.file->header(p.index);
  const Imath::Box2i dw = h.dataWindow();
  const Box2i window = detail::fromImath(dw);
  BandReader reader(*p.file, p.index, partTypeOf(h), dw);
  const std::vector<uint32_t> counts = readAllCounts(path, options, h, p.map, reader);
  DeepImage image(window, detail::fromImath(h.displayWindow()), p.map.layout);
  image.setSampleCounts(counts);
  const std::vector<DirectSlice> direct = directSlices(p.map);
  for (size_t band = 0; band < reader.bands().size(); ++band) readBand(path, p.map, direct, reader, band, image);
  return image;
}

DeepImage readPart(const std::string& path, const ReadOptions& options, OpenPart& p) {
  const Imf::Header& h = p.file->header(p.index);
  const Imath::Box2i dw = h.dataWindow();
  const Box2i window = detail::fromImath(dw);
  checkPlausibleBytes(path, h, uint64_t{4} * window.width() * window.height(),
                     "a " + std::to_string(window.width()) + "x" + std::to_string(window.height()) + " data window");
  checkReadBudget(path, window, 0, p.map);
  DeepImage image = chunkPathApplies(h) ? readChunks(path, options, p) : readBands(path, options, p);

  if (Imf::hasDeepImageState(h)) image.setTidy(Imf::deepImageState(h) == Imf::DIS_TIDY);
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string name = it.name();
    if (name == "type" || name == "name") continue;
    if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) image.attributes()[name] = s->value();
  }
  image.idManifest() = detail::readIdManifest(h);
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

DeepRowReader::DeepRowReader(const std::string& path) : impl_(nullptr) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  detail::guarded(path, [&] {
    impl->part = openPart(path, ReadOptions{});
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
    impl->manifest = detail::readIdManifest(h);
    impl->reader = std::make_unique<BandReader>(*impl->part.file, impl->part.index, Imf::DEEPSCANLINE, h.dataWindow());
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
    checkPlausibleBytes(m.path, m.part.file->header(m.part.index), total * bytesPerSample(m.part.file->header(m.part.index)),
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
  return detail::guarded(path, [&] {
    OpenPart p = openPart(path, options);
    return describe(path, p);
  });
}

DeepImage readDeep(const std::string& path, const ReadOptions& options, DeepFileInfo* info) {
  return detail::guarded(path, [&] {
    OpenPart p = openPart(path, options, detail::codecThreads());
    if (info) *info = describe(path, p);
    return readPart(path, options, p);
  });
}

}  // namespace deepref::deep::exr
