// Stitching rendered parts into one file (stitch.h): the parts' headers are
// checked against the first part's, their data windows against each other
// (row by row at every row where the set of parts changes), then the output is
// written band by band through the same writers a render uses.
#include "deep/exr/stitch.h"

#include <sys/resource.h>

#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfPartType.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "deep/exr/deep_exr.h"
#include "deep/exr/exr_support.h"

namespace deepref::deep::exr {

namespace {

std::string boxText(const Box2i& b) {
  return "x " + std::to_string(b.minX) + ".." + std::to_string(b.maxX) + ", y " + std::to_string(b.minY) + ".." +
         std::to_string(b.maxY);
}

[[noreturn]] void refuse(const std::string& part, const std::string& why) { throw Error("stitch: " + part + ": " + why); }

/// Every part is held open from its check to the end: refused before any is opened,
/// naming the limit, when the process may not open that many files at once.
void checkOpenFileLimit(size_t parts) {
  struct rlimit limit {};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return;
  const uint64_t cur = limit.rlim_cur;
  if (uint64_t(parts) + kStitchSpareFiles <= cur) return;
  throw Error("stitch: " + std::to_string(parts) + " parts are held open together, but this process may open only " +
              std::to_string(cur) + " files at once (ulimit -n; " + std::to_string(kStitchSpareFiles) +
              " kept for the output and the process): at most " +
              std::to_string(cur > kStitchSpareFiles ? cur - kStitchSpareFiles : 0) + " parts");
}

/// The parts, each opened once (ExrInput) when first needed, in order, and the observer told.
class PartInputs {
 public:
  PartInputs(const std::vector<std::string>& paths, const StitchObserver& observer)
      : paths_(paths), observer_(observer) {}
  /// Part i's input, opened now if it is the next one; the same input on every later call.
  const ExrInput& operator[](size_t i) {
    while (inputs_.size() <= i) {
      const std::string& path = paths_[inputs_.size()];
      if (!std::filesystem::is_regular_file(path)) refuse(path, "no such file");
      inputs_.push_back(detail::guarded(path, [&] { return ExrInput(path); }));
      notify(StitchStep::kPartOpened, inputs_.size() - 1);
    }
    return inputs_[i];
  }
  void notify(StitchStep step, size_t index) const {
    if (observer_) observer_(step, index);
  }

 private:
  const std::vector<std::string>& paths_;
  const StitchObserver& observer_;
  std::vector<ExrInput> inputs_;
};

/// True for a deep file, false for a flat one (of the first part of the file).
bool isDeepFile(const ExrInput& input) {
  return detail::guarded(input.path(), [&] {
    detail::InputStream stream{input};
    Imf::MultiPartInputFile file(stream, detail::kExrThreads, true);
    const Imf::Header& h = file.header(0);
    return h.hasType() && Imf::isDeepData(h.type());
  });
}

/// The first attribute on which two parts' string attributes differ ("" if none), the fingerprint first.
std::string differingAttribute(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b) {
  const char* const kFingerprint = "deepref/fingerprint";
  const auto value = [](const std::map<std::string, std::string>& m, const std::string& k) {
    const auto it = m.find(k);
    return it == m.end() ? std::string("(none)") : it->second;
  };
  if (value(a, kFingerprint) != value(b, kFingerprint)) return kFingerprint;
  std::set<std::string> keys;
  for (const auto& kv : a) keys.insert(kv.first);
  for (const auto& kv : b) keys.insert(kv.first);
  for (const std::string& k : keys)
    if (value(a, k) != value(b, k)) return k;
  return "";
}

void checkSameHeader(const std::string& part, const std::string& first, const std::map<std::string, std::string>& a,
                     const std::map<std::string, std::string>& b) {
  const std::string name = differingAttribute(a, b);
  if (name.empty()) return;
  const auto text = [&](const std::map<std::string, std::string>& m) {
    const auto it = m.find(name);
    return it == m.end() ? std::string("none") : "'" + it->second + "'";
  };
  if (name == "deepref/fingerprint")
    refuse(part, "fingerprint " + text(a) + " differs from " + first + "'s " + text(b) +
                     " (another scene or other settings)");
  refuse(part, "header attribute '" + name + "' is " + text(a) + ", " + first + "'s is " + text(b));
}

/// Every part inside the display window; no pixel in two parts or in none.
void checkTiling(const std::vector<std::string>& paths, const std::vector<Box2i>& windows, const Box2i& display) {
  std::set<int> rows{display.minY};
  for (size_t i = 0; i < windows.size(); ++i) {
    const Box2i& w = windows[i];
    if (w.isEmpty() || !display.contains(w.minX, w.minY) || !display.contains(w.maxX, w.maxY))
      refuse(paths[i], "data window " + boxText(w) + " is not inside the display window " + boxText(display));
    rows.insert(w.minY);
    if (w.maxY < display.maxY) rows.insert(w.maxY + 1);
  }
  for (int y : rows) {
    std::vector<std::pair<int, size_t>> spans;  // (minX, part) of the parts crossing row y
    for (size_t i = 0; i < windows.size(); ++i)
      if (windows[i].minY <= y && y <= windows[i].maxY) spans.push_back({windows[i].minX, i});
    std::sort(spans.begin(), spans.end());
    int next = display.minX;
    size_t previous = 0;
    for (const auto& [x0, i] : spans) {
      if (x0 > next)
        throw Error("stitch: no part covers pixel (" + std::to_string(next) + ", " + std::to_string(y) + ") (" +
                    "the parts leave a gap)");
      if (x0 < next)
        refuse(paths[i], "overlaps " + paths[previous] + " at pixel (" + std::to_string(x0) + ", " +
                             std::to_string(y) + ")");
      next = windows[i].maxX + 1;
      previous = i;
    }
    if (next <= display.maxX)
      throw Error("stitch: no part covers pixel (" + std::to_string(next) + ", " + std::to_string(y) +
                  ") (the parts leave a gap)");
  }
}

void refuseOutputAmongParts(const std::vector<std::string>& parts, const std::string& out) {
  std::error_code ec;
  const std::filesystem::path target = std::filesystem::weakly_canonical(out, ec);
  for (const std::string& p : parts)
    if (std::filesystem::weakly_canonical(p, ec) == target) refuse(p, "is also the output");
}

/// Opens the parts crossing each band when first needed and closes them after their last row.
template <class Reader>
class PartStreams {
 public:
  PartStreams(PartInputs& inputs, const std::vector<Box2i>& windows)
      : inputs_(inputs), windows_(windows), open_(windows.size()) {}

  /// Calls visit(reader, window, rowsFrom, rowsTo) for every part crossing rows y0..y1.
  template <class Visit>
  void forBand(int y0, int y1, Visit&& visit) {
    for (size_t i = 0; i < windows_.size(); ++i) {
      const Box2i& w = windows_[i];
      if (w.maxY < y0 || w.minY > y1) continue;
      if (!open_[i]) open_[i] = std::make_unique<Reader>(inputs_[i]);
      visit(*open_[i], w, std::max(y0, w.minY), std::min(y1, w.maxY));
      if (w.maxY <= y1) open_[i].reset();
    }
  }

 private:
  PartInputs& inputs_;  ///< the parts as opened and checked
  const std::vector<Box2i>& windows_;
  std::vector<std::unique_ptr<Reader>> open_;
};

/// What the stitched deep file's writer needs to reproduce the first part's header.
WriteOptions deepWriteOptions(const std::string& path, const DeepFileInfo& info,
                              const std::map<std::string, std::string>& attributes) {
  WriteOptions wo;
  if (!compressionFromName(info.compression, wo.compression))
    refuse(path, "compression " + info.compression + " is not one deepref writes (none, rle, zips)");
  if (info.maskChannels == "spmask.1/2" || info.flagsChannel == "spmask.flags")
    refuse(path, "has OpenDCX channel names, which deepref does not write");
  if (!info.deepImageState.empty() && info.deepImageState != "tidy")
    refuse(path, "deepImageState " + info.deepImageState + " is not one deepref writes");
  for (const ChannelInfo& c : info.channels)
    if (c.name == "R") wo.halfColor = c.type == PixelType::kHalf;
  wo.writeZBack = std::any_of(info.channels.begin(), info.channels.end(), [](const ChannelInfo& c) { return c.name == "ZBack"; });
  wo.writeMaskAndFlags = !info.maskChannels.empty();
  wo.attributes = attributes;
  return wo;
}

/// Copies the pixels of `piece` (rows of one part) into `band` at the same positions.
void copyDeepPiece(const DeepImage& piece, DeepImage& band) {
  const Box2i& w = piece.dataWindow();
  for (int y = w.minY; y <= w.maxY; ++y)
    for (int x = w.minX; x <= w.maxX; ++x) {
      const ConstPixelRef from = piece.pixel(x, y);
      const PixelRef to = band.pixel(x, y);
      std::copy(from.samples, from.samples + from.count, to.samples);
      std::copy(from.extras, from.extras + from.count * from.extraCount, to.extras);
      std::copy(from.ids, from.ids + from.count * from.idCount, to.ids);
    }
}

void checkDeepParts(const std::vector<std::string>& parts, PartInputs& inputs, std::vector<Box2i>& windows,
                    DeepRowReader& first) {
  const DeepFileInfo& f = first.info();
  for (size_t i = 0; i < parts.size(); ++i) {
    if (!isDeepFile(inputs[i])) refuse(parts[i], "is a flat image, " + parts[0] + " is deep");
    DeepRowReader r(inputs[i]);
    const DeepFileInfo& info = r.info();
    if (info.displayWindow != f.displayWindow)
      refuse(parts[i], "display window " + boxText(info.displayWindow) + " differs from " + parts[0] + "'s " +
                           boxText(f.displayWindow) + " (another image size)");
    checkSameHeader(parts[i], parts[0], r.stringAttributes(), first.stringAttributes());
    bool sameChannels = info.channels.size() == f.channels.size();
    for (size_t c = 0; sameChannels && c < f.channels.size(); ++c)
      sameChannels = info.channels[c].name == f.channels[c].name && info.channels[c].type == f.channels[c].type;
    if (!sameChannels) refuse(parts[i], "its channels differ from " + parts[0] + "'s");
    if (info.compression != f.compression || info.deepImageState != f.deepImageState)
      refuse(parts[i], "compression or deepImageState differs from " + parts[0] + "'s");
    if (!(r.idManifest() == first.idManifest())) refuse(parts[i], "its id manifest differs from " + parts[0] + "'s");
    windows.push_back(info.dataWindow);
  }
}

StitchSummary stitchDeep(const std::vector<std::string>& parts, PartInputs& inputs, const std::string& out,
                         int bandRows) {
  std::vector<Box2i> windows;
  std::unique_ptr<DeepRowReader> first = std::make_unique<DeepRowReader>(inputs[0]);
  checkDeepParts(parts, inputs, windows, *first);
  const Box2i display = first->info().displayWindow;
  checkTiling(parts, windows, display);
  inputs.notify(StitchStep::kPartsChecked, parts.size());
  const WriteOptions wo = deepWriteOptions(parts[0], first->info(), first->stringAttributes());
  const ChannelLayout layout = first->layout();
  DeepScanlineWriter writer(out, display, display, layout, wo, !first->info().deepImageState.empty(), first->idManifest());
  first.reset();
  StitchSummary summary;
  summary.parts = parts.size();
  summary.displayWindow = display;
  PartStreams<DeepRowReader> streams(inputs, windows);
  for (int y0 = display.minY; y0 <= display.maxY; y0 += bandRows) {
    const int y1 = std::min(display.maxY, y0 + bandRows - 1);
    std::vector<DeepImage> pieces;
    streams.forBand(y0, y1, [&](DeepRowReader& r, const Box2i&, int from, int to) { pieces.push_back(r.readRows(from, to)); });
    DeepImage band(Box2i{display.minX, y0, display.maxX, y1}, display, layout);
    std::vector<uint32_t> counts(static_cast<size_t>(display.width()) * (y1 - y0 + 1), 0);
    for (const DeepImage& piece : pieces) {
      const Box2i& w = piece.dataWindow();
      for (int y = w.minY; y <= w.maxY; ++y)
        for (int x = w.minX; x <= w.maxX; ++x) counts[band.pixelIndex(x, y)] = piece.sampleCounts()[piece.pixelIndex(x, y)];
    }
    band.setSampleCounts(counts);
    for (const DeepImage& piece : pieces) copyDeepPiece(piece, band);
    summary.samples += band.totalSamples();
    writer.writeRows(band);
  }
  writer.finish();
  return summary;
}

StitchSummary stitchFlat(const std::vector<std::string>& parts, PartInputs& inputs, const std::string& out,
                         int bandRows) {
  std::vector<Box2i> windows;
  FlatRowReader first(inputs[0]);
  Compression compression = Compression::kZips;
  if (!compressionFromName(first.compression(), compression))
    refuse(parts[0], "compression " + first.compression() + " is not one deepref writes (none, rle, zips, zip)");
  for (size_t i = 0; i < parts.size(); ++i) {
    if (isDeepFile(inputs[i])) refuse(parts[i], "is a deep image, " + parts[0] + " is flat");
    FlatRowReader r(inputs[i]);
    if (r.displayWindow() != first.displayWindow())
      refuse(parts[i], "display window " + boxText(r.displayWindow()) + " differs from " + parts[0] + "'s " +
                           boxText(first.displayWindow()) + " (another image size)");
    checkSameHeader(parts[i], parts[0], r.stringAttributes(), first.stringAttributes());
    if (r.channels() != first.channels() || r.compression() != first.compression())
      refuse(parts[i], "its channels or compression differ from " + parts[0] + "'s");
    for (PixelType t : r.channelTypes())
      if (t != PixelType::kFloat) refuse(parts[i], "has a channel that is not FLOAT, which deepref does not write");
    windows.push_back(r.dataWindow());
  }
  const Box2i display = first.displayWindow();
  checkTiling(parts, windows, display);
  inputs.notify(StitchStep::kPartsChecked, parts.size());
  FlatRowWriter writer(out, display, display, first.channels(), compression, first.stringAttributes());
  const size_t nc = first.channels().size();
  PartStreams<FlatRowReader> streams(inputs, windows);
  for (int y0 = display.minY; y0 <= display.maxY; y0 += bandRows) {
    const int y1 = std::min(display.maxY, y0 + bandRows - 1);
    FlatImage band(Box2i{display.minX, y0, display.maxX, y1}, display, first.channels());
    streams.forBand(y0, y1, [&](FlatRowReader& r, const Box2i& w, int from, int to) {
      const FlatImage piece = r.readRows(from, to);
      for (int y = from; y <= to; ++y)
        for (int x = w.minX; x <= w.maxX; ++x)
          for (size_t c = 0; c < nc; ++c) band.at(x, y, c) = piece.at(x, y, c);
    });
    writer.writeRows(band);
  }
  writer.finish();
  StitchSummary summary;
  summary.deep = false;
  summary.parts = parts.size();
  summary.displayWindow = display;
  return summary;
}

}  // namespace

StitchSummary stitchParts(const std::vector<std::string>& parts, const std::string& outPath, int bandRows,
                          const StitchObserver& observer) {
  if (parts.empty()) throw Error("stitch: no parts given");
  if (bandRows < 1) throw Error("stitch: band of " + std::to_string(bandRows) + " rows");
  checkOpenFileLimit(parts.size());
  refuseOutputAmongParts(parts, outPath);
  PartInputs inputs(parts, observer);
  return isDeepFile(inputs[0]) ? stitchDeep(parts, inputs, outPath, bandRows)
                               : stitchFlat(parts, inputs, outPath, bandRows);
}

}  // namespace deepref::deep::exr
