// Flat (non-deep) EXR files: read any scanline or tiled part 0 with any channel
// set into FLOAT, and write FLOAT scanline files atomically.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStringAttribute.h>

#include <map>
#include <memory>

#include "common/atomic_file.h"
#include "deep/exr/deep_exr.h"
#include "common/memory_budget.h"
#include "deep/exr/exr_support.h"

namespace deepref::deep::exr {

namespace {

void insertInterleaved(Imf::FrameBuffer& fb, FlatImage& image) {
  const size_t nc = image.channelCount();
  const size_t xs = nc * sizeof(float), ys = xs * static_cast<size_t>(image.width());
  for (size_t c = 0; c < nc; ++c) {
    char* base = detail::sliceBase(image.data.data() + c, image.dataWindow.minX, image.dataWindow.minY, xs, ys);
    fb.insert(image.channels[c], Imf::Slice(Imf::FLOAT, base, xs, ys));
  }
}

/// The zlib level of Compression::kZip in flat files: the fastest deflate, for a file a few percent
/// larger than at OpenEXR's default level 4 (measured in docs/flattening.md section 10).
constexpr int kFlatZipLevel = 1;

/// The header's compression; kZip deflates at zlib level kFlatZipLevel.
void setFlatCompression(Imf::Header& header, Compression compression) {
  header.compression() = detail::toImfCompression(compression);
  if (compression == Compression::kZip) header.zipCompressionLevel() = kFlatZipLevel;
}

}  // namespace

FlatImage readFlat(const std::string& path) {
  return detail::guarded(path, [&] { return readFlat(ExrInput(path)); });
}

FlatImage readFlat(const ExrInput& input) {
  const std::string& path = input.path();
  return detail::guarded(path, [&] {
    detail::InputStream stream(input);
    Imf::InputFile file(stream, detail::kExrThreads);
    const Imf::Header& h = file.header();
    if (h.hasType() && Imf::isDeepData(h.type())) {
      throw Error(path + ": is a deep image (" + escapeText(h.type()) + "), not a flat one");
    }
    const size_t pixels = detail::checkedPixelCount(path, h.dataWindow());
    std::vector<std::string> names;
    for (auto it = h.channels().begin(); it != h.channels().end(); ++it) {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1) {
        throw Error(path + ": channel " + quotedName(it.name()) + " is subsampled (" +
                    std::to_string(it.channel().xSampling) + "x" + std::to_string(it.channel().ySampling) +
                    "), which deepref does not read");
      }
      names.push_back(it.name());
    }
    if (names.size() > 1024) throw Error(path + ": " + std::to_string(names.size()) + " channels, more than 1024");
    if (pixels * names.size() > detail::kMaxFlatValues) {
      throw Error(path + ": " + std::to_string(pixels) + " pixels x " + std::to_string(names.size()) +
                  " channels is more than the limit of " + std::to_string(detail::kMaxFlatValues) + " values");
    }
    checkMemoryBudget(path + ": reading its " + std::to_string(pixels) + " pixels x " + std::to_string(names.size()) +
                          " channels",
                      uint64_t(pixels) * names.size() * sizeof(float));
    FlatImage image(detail::fromImath(h.dataWindow()), detail::fromImath(h.displayWindow()), names);
    if (pixels == 0 || names.empty()) return image;
    Imf::FrameBuffer fb;
    insertInterleaved(fb, image);
    file.setFrameBuffer(fb);
    file.readPixels(image.dataWindow.minY, image.dataWindow.maxY);
    return image;
  });
}

void writeFlat(const std::string& path, const FlatImage& image, Compression compression,
               const std::map<std::string, std::string>& attributes) {
  if (image.dataWindow.isEmpty()) throw Error(path + ": cannot write a flat image with an empty data window");
  if (image.data.size() != static_cast<size_t>(image.width()) * image.height() * image.channelCount()) {
    throw Error(path + ": flat image holds " + std::to_string(image.data.size()) + " values, expected " +
                std::to_string(static_cast<size_t>(image.width()) * image.height() * image.channelCount()));
  }
  for (size_t i = 0; i < image.channels.size(); ++i) {
    if (image.channels[i].empty()) throw Error(path + ": flat image channel " + std::to_string(i) + " has no name");
    for (size_t j = 0; j < i; ++j)
      if (image.channels[j] == image.channels[i]) throw Error(path + ": channel " + image.channels[i] + " appears twice");
  }
  AtomicOutputFile out(path);
  detail::guarded(path, [&] {
    Imf::Header header(detail::toImath(image.displayWindow.isEmpty() ? image.dataWindow : image.displayWindow),
                       detail::toImath(image.dataWindow));
    setFlatCompression(header, compression);
    for (const std::string& name : image.channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    detail::insertStringAttributes(path, header, attributes);
    FlatImage& source = const_cast<FlatImage&>(image);  // OpenEXR slices take char*; writing only reads
    {
      Imf::OutputFile file(out.tempPath().c_str(), header, detail::codecThreads());
      Imf::FrameBuffer fb;
      insertInterleaved(fb, source);
      file.setFrameBuffer(fb);
      file.writePixels(image.height());
    }
    out.commit();
  });
}

bool compressionFromName(const std::string& name, Compression& out) {
  if (name == "none") out = Compression::kNone;
  else if (name == "rle") out = Compression::kRle;
  else if (name == "zips") out = Compression::kZips;
  else if (name == "zip") out = Compression::kZip;
  else return false;
  return true;
}

struct FlatRowReader::Impl {
  std::string path;
  std::unique_ptr<detail::InputStream> stream;  ///< file's stream: the file opened once, its header pinned
  std::unique_ptr<Imf::InputFile> file;
  std::vector<std::string> channels;
  std::vector<PixelType> types;
  std::map<std::string, std::string> attributes;
};

FlatRowReader::FlatRowReader(const std::string& path)
    : FlatRowReader(detail::guarded(path, [&] { return ExrInput(path); })) {}

FlatRowReader::FlatRowReader(const ExrInput& input) : impl_(nullptr) {
  const std::string& path = input.path();
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  detail::guarded(path, [&] {
    impl->stream = std::make_unique<detail::InputStream>(input);
    impl->file = std::make_unique<Imf::InputFile>(*impl->stream, detail::kExrThreads);
    const Imf::Header& h = impl->file->header();
    if ((h.hasType() && h.type() != Imf::SCANLINEIMAGE) || h.hasTileDescription())
      throw Error(path + ": not a flat scanline file");
    if (!impl->file->isComplete()) throw Error(path + ": the file is incomplete (truncated or damaged chunk table)");
    detail::checkedPixelCount(path, h.dataWindow());
    for (auto it = h.channels().begin(); it != h.channels().end(); ++it) {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1) throw Error(path + ": a channel is subsampled");
      impl->channels.push_back(it.name());
      impl->types.push_back(detail::fromImfPixelType(it.channel().type));
    }
    for (auto it = h.begin(); it != h.end(); ++it)
      if (auto* a = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) impl->attributes[it.name()] = a->value();
  });
  impl_ = impl.release();
}

FlatRowReader::~FlatRowReader() { delete impl_; }
Box2i FlatRowReader::dataWindow() const { return detail::fromImath(impl_->file->header().dataWindow()); }
Box2i FlatRowReader::displayWindow() const { return detail::fromImath(impl_->file->header().displayWindow()); }
const std::vector<std::string>& FlatRowReader::channels() const { return impl_->channels; }
const std::vector<PixelType>& FlatRowReader::channelTypes() const { return impl_->types; }
std::string FlatRowReader::compression() const { return detail::compressionName(impl_->file->header().compression()); }
const std::map<std::string, std::string>& FlatRowReader::stringAttributes() const { return impl_->attributes; }

FlatImage FlatRowReader::readRows(int y0, int y1) {
  return detail::guarded(impl_->path, [&] {
    const Box2i dw = dataWindow();
    if (y0 < dw.minY || y1 > dw.maxY || y1 < y0)
      throw Error(impl_->path + ": rows " + std::to_string(y0) + ".." + std::to_string(y1) + " are not in the data window");
    FlatImage band(Box2i{dw.minX, y0, dw.maxX, y1}, displayWindow(), impl_->channels);
    Imf::FrameBuffer fb;
    insertInterleaved(fb, band);
    impl_->file->setFrameBuffer(fb);
    impl_->file->readPixels(y0, y1);
    return band;
  });
}

struct FlatRowWriter::Impl {
  std::string path;
  Box2i dataWindow;
  std::vector<std::string> channels;
  AtomicOutputFile out;
  std::unique_ptr<Imf::OutputFile> file;
  int nextRow = 0;
  bool finished = false;
  Impl(const std::string& p) : path(p), out(p) {}
};

FlatRowWriter::FlatRowWriter(const std::string& path, const Box2i& dataWindow, const Box2i& displayWindow,
                             const std::vector<std::string>& channels, Compression compression,
                             const std::map<std::string, std::string>& attributes)
    : impl_(nullptr) {
  if (dataWindow.isEmpty()) throw Error(path + ": cannot write a flat image with an empty data window");
  auto impl = std::make_unique<Impl>(path);
  impl->dataWindow = dataWindow;
  impl->channels = channels;
  impl->nextRow = dataWindow.minY;
  detail::guarded(path, [&] {
    Imf::Header header(detail::toImath(displayWindow.isEmpty() ? dataWindow : displayWindow),
                       detail::toImath(dataWindow));
    setFlatCompression(header, compression);
    for (const std::string& name : channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    detail::insertStringAttributes(path, header, attributes);
    // OpenEXR's pool encodes the chunks (a scanline file's chunks are written in row order,
    // so the bytes do not depend on it), as writeFlat's does.
    impl->file = std::make_unique<Imf::OutputFile>(impl->out.tempPath().c_str(), header, detail::codecThreads());
  });
  impl_ = impl.release();
}

FlatRowWriter::~FlatRowWriter() {
  if (!impl_) return;
  try {
    impl_->file.reset();
  } catch (...) {
    // Abandoned output: the temporary file is removed either way.
  }
  delete impl_;
}

void FlatRowWriter::writeRows(const FlatImage& band) {
  Impl& w = *impl_;
  detail::guarded(w.path, [&] {
    const Box2i& b = band.dataWindow;
    if (w.finished) throw Error(w.path + ": rows written after finish()");
    if (b.minX != w.dataWindow.minX || b.maxX != w.dataWindow.maxX || b.minY != w.nextRow || b.maxY > w.dataWindow.maxY ||
        band.channels != w.channels)
      throw Error(w.path + ": band rows " + std::to_string(b.minY) + ".." + std::to_string(b.maxY) +
                  " do not continue the file (next row " + std::to_string(w.nextRow) + ")");
    Imf::FrameBuffer fb;
    insertInterleaved(fb, const_cast<FlatImage&>(band));  // OpenEXR slices take char*; writing only reads
    w.file->setFrameBuffer(fb);
    w.file->writePixels(band.height());
    w.nextRow = b.maxY + 1;
  });
}

void FlatRowWriter::finish() {
  Impl& w = *impl_;
  detail::guarded(w.path, [&] {
    if (w.finished || w.nextRow <= w.dataWindow.maxY)
      throw Error(w.path + ": rows " + std::to_string(w.nextRow) + ".." + std::to_string(w.dataWindow.maxY) +
                  " were never written");
    w.file.reset();
    if (!Imf::InputFile(w.out.tempPath().c_str(), detail::kExrThreads).isComplete())
      throw Error(w.path + ": the file was not written completely (disk full?)");
    w.out.commit();
    w.finished = true;
  });
}

}  // namespace deepref::deep::exr
