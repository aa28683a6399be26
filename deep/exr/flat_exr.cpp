// Flat (non-deep) EXR files: read any scanline or tiled part 0 with any channel
// set into FLOAT, and write FLOAT scanline files atomically.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>

#include <memory>

#include "common/atomic_file.h"
#include "deep/exr/deep_exr.h"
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

}  // namespace

FlatImage readFlat(const std::string& path) {
  return detail::guarded(path, [&] {
    Imf::InputFile file(path.c_str(), detail::kExrThreads);
    const Imf::Header& h = file.header();
    if (h.hasType() && Imf::isDeepData(h.type())) {
      throw Error(path + ": is a deep image (" + h.type() + "), not a flat one");
    }
    const size_t pixels = detail::checkedPixelCount(path, h.dataWindow());
    std::vector<std::string> names;
    for (auto it = h.channels().begin(); it != h.channels().end(); ++it) {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1) {
        throw Error(path + ": channel " + std::string(it.name()) + " is subsampled (" +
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
    FlatImage image(detail::fromImath(h.dataWindow()), detail::fromImath(h.displayWindow()), names);
    if (pixels == 0 || names.empty()) return image;
    Imf::FrameBuffer fb;
    insertInterleaved(fb, image);
    file.setFrameBuffer(fb);
    file.readPixels(image.dataWindow.minY, image.dataWindow.maxY);
    return image;
  });
}

void writeFlat(const std::string& path, const FlatImage& image, Compression compression) {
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
    header.compression() = detail::toImfCompression(compression);
    for (const std::string& name : image.channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    FlatImage& source = const_cast<FlatImage&>(image);  // OpenEXR slices take char*; writing only reads
    {
      Imf::OutputFile file(out.tempPath().c_str(), header, detail::kExrThreads);
      Imf::FrameBuffer fb;
      insertInterleaved(fb, source);
      file.setFrameBuffer(fb);
      file.writePixels(image.height());
    }
    out.commit();
  });
}

}  // namespace deepref::deep::exr
