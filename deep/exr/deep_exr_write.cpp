// Writing deep scanline files in the deepref contract (docs/deep-format.md
// section 1): R G B (FLOAT, or HALF on request) A Z ZBack, the two mask words
// and the flags as FLOAT raw bits, then FLOAT AOVs and UINT ids. Rows go out in
// chunks so that pointer tables stay small; the file is written to a temporary
// path, checked complete after closing, and only then renamed into place.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepImageStateAttribute.h>
#include <OpenEXR/ImfDeepScanLineInputFile.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <Imath/half.h>

#include <algorithm>
#include <cstddef>
#include <memory>
#include <set>

#include "common/atomic_file.h"
#include "deep/exr/deep_exr.h"
#include "deep/exr/exr_support.h"

#ifndef DEEPREF_VERSION
#error "DEEPREF_VERSION must be defined by the build (deep/exr/CMakeLists.txt)"
#endif

namespace deepref::deep::exr {

namespace {

using detail::sliceBase;

constexpr int kChunkRows = 32;
static_assert(offsetof(DeepSample, g) == offsetof(DeepSample, r) + sizeof(float) &&
                  offsetof(DeepSample, b) == offsetof(DeepSample, g) + sizeof(float),
              "the HALF colour path below indexes r, g, b as consecutive floats");

const char* const kFixedNames[] = {"R", "G", "B", "A", "Z", "ZBack", "deepabuf.sp1", "deepabuf.sp2", "deepmeta.flags",
                                   "spmask.1", "spmask.2", "spmask.flags", "spmask.3"};

void checkLayout(const std::string& path, const ChannelLayout& layout) {
  std::set<std::string> seen(std::begin(kFixedNames), std::end(kFixedNames));
  auto check = [&](const std::string& name) {
    if (name.empty()) throw Error(path + ": an extra or id channel has an empty name");
    if (!seen.insert(name).second) {
      throw Error(path + ": channel name '" + name + "' is used twice or clashes with a fixed channel");
    }
  };
  for (const std::string& n : layout.extraChannels) check(n);
  for (const std::string& n : layout.idChannels) check(n);
}

Imf::Header makeHeader(const std::string& path, const Box2i& dataWindow, const Box2i& displayWindow,
                       const ChannelLayout& layout, const WriteOptions& options, bool tidy,
                       const DeepImage::IdManifest& manifest) {
  if (dataWindow.isEmpty()) throw Error(path + ": cannot write a deep image with an empty data window");
  if (options.compression == Compression::kZip)
    throw Error(path + ": deep files cannot use zip compression (OpenEXR allows none, rle and zips for deep data)");
  detail::checkedPixelCount(path, detail::toImath(dataWindow));
  checkLayout(path, layout);
  Imf::Header header(detail::toImath(displayWindow.isEmpty() ? dataWindow : displayWindow),
                     detail::toImath(dataWindow));
  header.setType(Imf::DEEPSCANLINE);
  header.lineOrder() = Imf::INCREASING_Y;
  header.compression() = detail::toImfCompression(options.compression);
  Imf::ChannelList& channels = header.channels();
  const Imf::PixelType colour = options.halfColor ? Imf::HALF : Imf::FLOAT;
  for (const char* n : {"R", "G", "B"}) channels.insert(n, Imf::Channel(colour));
  channels.insert("A", Imf::Channel(Imf::FLOAT));
  channels.insert("Z", Imf::Channel(Imf::FLOAT));
  if (options.writeZBack) channels.insert("ZBack", Imf::Channel(Imf::FLOAT));
  if (options.writeMaskAndFlags) {
    for (const char* n : {"deepabuf.sp1", "deepabuf.sp2", "deepmeta.flags"}) channels.insert(n, Imf::Channel(Imf::FLOAT));
  }
  for (const std::string& n : layout.extraChannels) channels.insert(n, Imf::Channel(Imf::FLOAT));
  for (const std::string& n : layout.idChannels) channels.insert(n, Imf::Channel(Imf::UINT));
  if (tidy) Imf::addDeepImageState(header, Imf::DIS_TIDY);
  detail::insertStringAttributes(path, header, options.attributes);
  header.insert("deepref/version", Imf::StringAttribute(DEEPREF_VERSION));
  for (const auto& [channel, table] : manifest) {
    if (std::find(layout.idChannels.begin(), layout.idChannels.end(), channel) == layout.idChannels.end()) {
      throw Error(path + ": id manifest names channel '" + channel + "', which is not an id channel of the image");
    }
  }
  detail::writeIdManifest(header, manifest);
  return header;
}

}  // namespace

struct DeepScanlineWriter::Impl {
  std::string path;
  Box2i dataWindow;
  ChannelLayout layout;
  WriteOptions options;
  AtomicOutputFile out;
  std::unique_ptr<Imf::DeepScanLineOutputFile> file;
  int nextRow = 0;
  bool finished = false;

  Impl(const std::string& p, const Box2i& dw, const ChannelLayout& l, const WriteOptions& o)
      : path(p), dataWindow(dw), layout(l), options(o), out(p), nextRow(dw.minY) {}

  /// Writes rows [y0, y1] of `band` (absolute rows inside the band's data window).
  void writeChunk(const DeepImage& band, int y0, int y1);
};

DeepScanlineWriter::DeepScanlineWriter(const std::string& path, const Box2i& dataWindow, const Box2i& displayWindow,
                                       const ChannelLayout& layout, const WriteOptions& options, bool tidy,
                                       const DeepImage::IdManifest& manifest)
    : impl_(nullptr) {
  const Imf::Header header = detail::guarded(
      path, [&] { return makeHeader(path, dataWindow, displayWindow, layout, options, tidy, manifest); });
  auto impl = std::make_unique<Impl>(path, dataWindow, layout, options);
  detail::guarded(path, [&] {
    impl->file = std::make_unique<Imf::DeepScanLineOutputFile>(impl->out.tempPath().c_str(), header, detail::kExrThreads);
  });
  impl_ = impl.release();
}

DeepScanlineWriter::~DeepScanlineWriter() {
  if (!impl_) return;
  try {
    impl_->file.reset();
  } catch (...) {
    // Abandoned output: the temporary file is removed below either way.
  }
  delete impl_;
}

namespace {

/// The colours of samples [s0, s1) as interleaved HALF r, g, b.
std::vector<half> halfColours(const DeepSample* samples, size_t s0, size_t s1) {
  std::vector<half> halves(3 * (s1 - s0));
  for (size_t i = s0; i < s1; ++i) {
    halves[3 * (i - s0)] = half(samples[i].r);
    halves[3 * (i - s0) + 1] = half(samples[i].g);
    halves[3 * (i - s0) + 2] = half(samples[i].b);
  }
  return halves;
}

}  // namespace

void DeepScanlineWriter::Impl::writeChunk(const DeepImage& band, int y0, int y1) {
  const int width = dataWindow.width();
  const size_t p0 = band.pixelIndex(dataWindow.minX, y0);
  const size_t pixels = static_cast<size_t>(y1 - y0 + 1) * width;
  const size_t s0 = band.firstSample(p0);
  const size_t s1 = p0 + pixels < band.pixelCount() ? band.firstSample(p0 + pixels) : band.totalSamples();
  const size_t ne = layout.extraChannels.size(), ni = layout.idChannels.size();
  const DeepSample* samples = band.allSamples().data();

  // Mask words and flags as floats holding the exact bit patterns.
  const bool words = options.writeMaskAndFlags;
  std::vector<float> sp1, sp2, flags;
  if (words) {
    sp1.resize(s1 - s0);
    sp2.resize(s1 - s0);
    flags.resize(s1 - s0);
    for (size_t i = s0; i < s1; ++i) {
      sp1[i - s0] = samples[i].mask.sp1();
      sp2[i - s0] = samples[i].mask.sp2();
      flags[i - s0] = samples[i].flags.toFloat();
    }
  }

  Imf::DeepFrameBuffer fb;
  const size_t cxs = sizeof(uint32_t), cys = cxs * static_cast<size_t>(width);
  fb.insertSampleCountSlice(
      Imf::Slice(Imf::UINT, sliceBase(band.sampleCounts().data() + p0, dataWindow.minX, y0, cxs, cys), cxs, cys));
  const size_t xs = sizeof(char*), ys = xs * static_cast<size_t>(width);
  std::vector<std::vector<char*>> tables;
  auto addSlice = [&](const std::string& name, Imf::PixelType type, size_t sampleStride, auto&& firstValue) {
    tables.emplace_back(pixels);
    std::vector<char*>& t = tables.back();
    for (size_t i = 0; i < pixels; ++i) t[i] = const_cast<char*>(reinterpret_cast<const char*>(firstValue(p0 + i)));
    fb.insert(name, Imf::DeepSlice(type, sliceBase(t.data(), dataWindow.minX, y0, xs, ys), xs, ys, sampleStride));
  };
  tables.reserve(9 + ne + ni);
  const std::pair<const char*, size_t> fixed[] = {{"R", offsetof(DeepSample, r)}, {"G", offsetof(DeepSample, g)},
                                                  {"B", offsetof(DeepSample, b)}, {"A", offsetof(DeepSample, a)},
                                                  {"Z", offsetof(DeepSample, z)}, {"ZBack", offsetof(DeepSample, zBack)}};
  // OpenEXR's deep writer converts no types: HALF colour goes through half buffers.
  const std::vector<half> halves = options.halfColor ? halfColours(samples, s0, s1) : std::vector<half>();
  for (const auto& [name, offset] : fixed) {
    if (!options.writeZBack && std::string(name) == "ZBack") continue;
    const size_t off = offset;
    if (options.halfColor && off <= offsetof(DeepSample, b) && off >= offsetof(DeepSample, r)) {
      const half* base = halves.empty() ? nullptr : halves.data() + (off - offsetof(DeepSample, r)) / sizeof(float);
      addSlice(name, Imf::HALF, 3 * sizeof(half),
               [&](size_t px) { return base ? base + 3 * (band.firstSample(px) - s0) : nullptr; });
      continue;
    }
    // Rows without samples have no storage (samples may be null): their pointers, never read, stay null.
    addSlice(name, Imf::FLOAT, sizeof(DeepSample), [&](size_t px) {
      return samples ? reinterpret_cast<const char*>(samples + band.firstSample(px)) + off : nullptr;
    });
  }
  if (words) {
    const std::pair<const char*, const std::vector<float>*> wordSlices[] = {
        {"deepabuf.sp1", &sp1}, {"deepabuf.sp2", &sp2}, {"deepmeta.flags", &flags}};
    for (const auto& [name, values] : wordSlices) {
      const float* base = values->data();
      addSlice(name, Imf::FLOAT, sizeof(float), [&](size_t px) { return base + (band.firstSample(px) - s0); });
    }
  }
  for (size_t e = 0; e < ne; ++e) {
    const float* extras = band.allExtras().data();
    addSlice(layout.extraChannels[e], Imf::FLOAT, ne * sizeof(float),
             [&](size_t px) { return extras ? extras + band.firstSample(px) * ne + e : nullptr; });
  }
  for (size_t k = 0; k < ni; ++k) {
    const uint32_t* ids = band.allIds().data();
    addSlice(layout.idChannels[k], Imf::UINT, ni * sizeof(uint32_t),
             [&](size_t px) { return ids ? ids + band.firstSample(px) * ni + k : nullptr; });
  }
  file->setFrameBuffer(fb);
  file->writePixels(y1 - y0 + 1);
}

void DeepScanlineWriter::writeRows(const DeepImage& band) {
  Impl& w = *impl_;
  detail::guarded(w.path, [&] {
    if (w.finished) throw Error(w.path + ": rows written after finish()");
    const Box2i& b = band.dataWindow();
    if (b.isEmpty()) return;
    if (b.minX != w.dataWindow.minX || b.maxX != w.dataWindow.maxX) {
      throw Error(w.path + ": band spans x " + std::to_string(b.minX) + ".." + std::to_string(b.maxX) +
                  ", the file spans " + std::to_string(w.dataWindow.minX) + ".." + std::to_string(w.dataWindow.maxX));
    }
    if (b.minY != w.nextRow || b.maxY > w.dataWindow.maxY) {
      throw Error(w.path + ": band holds rows " + std::to_string(b.minY) + ".." + std::to_string(b.maxY) +
                  " but the next row to write is " + std::to_string(w.nextRow) + " (last " +
                  std::to_string(w.dataWindow.maxY) + ")");
    }
    if (!(band.layout() == w.layout)) throw Error(w.path + ": band's extra or id channels differ from the file's");
    for (int y0 = b.minY; y0 <= b.maxY; y0 += kChunkRows) {
      const int y1 = std::min(b.maxY, y0 + kChunkRows - 1);
      w.writeChunk(band, y0, y1);
      w.nextRow = y1 + 1;
    }
  });
}

void DeepScanlineWriter::finish() {
  Impl& w = *impl_;
  detail::guarded(w.path, [&] {
    if (w.finished) throw Error(w.path + ": finish() called twice");
    if (w.nextRow <= w.dataWindow.maxY) {
      throw Error(w.path + ": rows " + std::to_string(w.nextRow) + ".." + std::to_string(w.dataWindow.maxY) +
                  " were never written");
    }
    w.file.reset();  // writes the offset table and closes the temporary file
    // OpenEXR's destructor cannot report a failed final write: check the offsets.
    if (!Imf::DeepScanLineInputFile(w.out.tempPath().c_str(), detail::kExrThreads).isComplete()) {
      throw Error(w.path + ": the file was not written completely (disk full?)");
    }
    w.out.commit();
    w.finished = true;
  });
}

void writeDeep(const std::string& path, const DeepImage& image, const WriteOptions& options) {
  WriteOptions merged = options;
  for (const auto& [name, value] : image.attributes()) merged.attributes.emplace(name, value);
  DeepScanlineWriter writer(path, image.dataWindow(), image.displayWindow(), image.layout(), merged, image.tidy(),
                            image.idManifest());
  writer.writeRows(image);
  writer.finish();
}

}  // namespace deepref::deep::exr
