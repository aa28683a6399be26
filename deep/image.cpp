#include "deep/image.h"

#include <string>

#include "common/error.h"

namespace deepref::deep {

DeepImage::DeepImage(Box2i dataWindow, Box2i displayWindow, ChannelLayout layout)
    : dataWindow_(dataWindow), displayWindow_(displayWindow), layout_(std::move(layout)) {
  counts_.assign(pixelCount(), 0);
  offsets_.assign(pixelCount() + 1, 0);
}

DeepImage DeepImage::fromPixels(Box2i dataWindow, const std::vector<std::vector<DeepSample>>& pixels,
                                ChannelLayout layout) {
  return fromPixels(dataWindow, dataWindow, pixels, std::move(layout));
}

DeepImage DeepImage::fromPixels(Box2i dataWindow, Box2i displayWindow,
                                const std::vector<std::vector<DeepSample>>& pixels, ChannelLayout layout) {
  DeepImage image(dataWindow, displayWindow, std::move(layout));
  if (pixels.size() != image.pixelCount()) {
    throw Error("DeepImage::fromPixels: " + std::to_string(pixels.size()) + " pixel lists for a " +
                std::to_string(image.width()) + "x" + std::to_string(image.height()) + " data window");
  }
  std::vector<uint32_t> counts(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) counts[i] = static_cast<uint32_t>(pixels[i].size());
  image.setSampleCounts(counts);
  for (size_t i = 0; i < pixels.size(); ++i) {
    PixelRef p = image.pixel(i);
    for (size_t s = 0; s < p.count; ++s) p.samples[s] = pixels[i][s];
  }
  return image;
}

void DeepImage::setSampleCounts(const std::vector<uint32_t>& counts) {
  if (counts.size() != pixelCount()) {
    throw Error("DeepImage: " + std::to_string(counts.size()) + " sample counts for " +
                std::to_string(pixelCount()) + " pixels");
  }
  counts_ = counts;
  offsets_.assign(counts_.size() + 1, 0);
  size_t total = 0;
  for (size_t i = 0; i < counts_.size(); ++i) {
    offsets_[i] = total;
    total += counts_[i];
  }
  offsets_[counts_.size()] = total;
  samples_.assign(total, DeepSample{});
  extras_.assign(total * layout_.extraChannels.size(), 0.0f);
  ids_.assign(total * layout_.idChannels.size(), 0u);
}

PixelRef DeepImage::pixel(size_t p) {
  const size_t first = offsets_[p];
  const size_t ne = layout_.extraChannels.size(), ni = layout_.idChannels.size();
  return PixelRef{samples_.data() + first, extras_.data() + first * ne, ids_.data() + first * ni,
                  counts_[p], ne, ni};
}

ConstPixelRef DeepImage::pixel(size_t p) const {
  const size_t first = offsets_[p];
  const size_t ne = layout_.extraChannels.size(), ni = layout_.idChannels.size();
  return ConstPixelRef{samples_.data() + first, extras_.data() + first * ne, ids_.data() + first * ni,
                       counts_[p], ne, ni};
}


std::string DeepImage::IdManifest::hashScheme(const std::string& channel) const {
  const auto it = hashSchemes.find(channel);
  return it == hashSchemes.end() ? std::string(kHashNone) : it->second;
}

}  // namespace deepref::deep
