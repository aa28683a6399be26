// deepref.DeepImage and reading/writing files: the image's windows, channels
// and attributes, and numpy views of its storage. deep::DeepImage keeps every
// sample of every pixel in one contiguous std::vector<DeepSample> (and AOV and
// ID values in parallel arrays), so `samples`, `aovs`, `ids` and
// `sample_counts` are zero-copy views whose base object is the Python
// DeepImage, which therefore lives as long as any view of it. The image's
// structure (windows, counts, channels) never changes once built, so the
// views stay valid; their values can be edited in place.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "python/arrays.h"
#include "python/bindings.h"

namespace deepref::python {

using deep::Box2i;
using deep::DeepImage;
using deep::DeepSample;

namespace {

void setReadOnly(py::array& a) { a.attr("flags").attr("writeable") = false; }

/// A view of `count` records of `itemBytes` each at `data`, kept alive by `owner`.
py::array view(const py::dtype& dt, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides, const void* data,
               py::handle owner) {
  static const uint64_t kEmpty[8] = {};
  return py::array(dt, std::move(shape), std::move(strides), data ? data : kEmpty, owner);
}

void checkPixel(const DeepImage& img, int x, int y) {
  if (!img.dataWindow().contains(x, y))
    throw py::index_error("pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside the data window (" +
                          std::to_string(img.dataWindow().minX) + ", " + std::to_string(img.dataWindow().minY) +
                          ") - (" + std::to_string(img.dataWindow().maxX) + ", " +
                          std::to_string(img.dataWindow().maxY) + ")");
}

std::vector<std::string> allChannels(const DeepImage& img) {
  std::vector<std::string> names = {"R", "G", "B", "A", "Z", "ZBack", "deepabuf.sp1", "deepabuf.sp2", "deepmeta.flags"};
  for (const std::string& n : img.layout().extraChannels) names.push_back(n);
  for (const std::string& n : img.layout().idChannels) names.push_back(n);
  return names;
}

/// Every sample as one structured record: x, y, the core fields, then ID and AOV channels by name (a copy).
deep::exr::Compression parseCompression(const std::string& name) {
  if (name == "zips") return deep::exr::Compression::kZips;
  if (name == "rle") return deep::exr::Compression::kRle;
  if (name == "none") return deep::exr::Compression::kNone;
  throw py::value_error("compression must be 'zips', 'rle' or 'none', not '" + name + "'");
}

}  // namespace

void bindImage(py::module_& m) {
  m.attr("SAMPLE_DTYPE") = sampleDtype();

  py::class_<DeepImage>(m, "DeepImage",
                        "A deep image: per-pixel lists of masked samples over a data window (absolute pixel\n"
                        "coordinates, y down), as deep::DeepImage holds it. Build one with deepref.read(),\n"
                        "DeepImage.from_arrays() or deepref.testcase().")
      .def_property_readonly("data_window", [](const DeepImage& i) { return boxTuple(i.dataWindow()); },
                             "(min_x, min_y, max_x, max_y), inclusive")
      .def_property("display_window", [](const DeepImage& i) { return boxTuple(i.displayWindow()); },
                    [](DeepImage& i, const py::object& o) { i.setDisplayWindow(boxFromObject(o, "display_window")); },
                    "(min_x, min_y, max_x, max_y), inclusive")
      .def_property_readonly("width", &DeepImage::width)
      .def_property_readonly("height", &DeepImage::height)
      .def_property_readonly("shape", [](const DeepImage& i) { return py::make_tuple(i.height(), i.width()); },
                             "(height, width) of the data window")
      .def_property_readonly("total_samples", &DeepImage::totalSamples)
      .def_property_readonly("channels", &allChannels, "every channel name as a file of this image holds them")
      .def_property_readonly("aov_channels", [](const DeepImage& i) { return i.layout().extraChannels; },
                             "FLOAT AOV channels beyond the fixed ones, by full name")
      .def_property_readonly("id_channels", [](const DeepImage& i) { return i.layout().idChannels; },
                             "UINT ID channels, by full name")
      .def_property("attributes", [](const DeepImage& i) { return i.attributes(); },
                    [](DeepImage& i, const std::map<std::string, std::string>& a) { i.attributes() = a; },
                    "string header attributes (a copy; assign a dict to change them)")
      .def_property_readonly(
          "id_manifest",
          [](const DeepImage& i) {
            return static_cast<const std::map<std::string, std::map<uint32_t, std::string>>&>(i.idManifest());
          },
          "{id channel: {id: name}} from the file's idManifest")
      .def_property_readonly("id_hash_schemes", [](const DeepImage& i) { return i.idManifest().hashSchemes; },
                             "{id channel: hash scheme} from the idManifest ('MurmurHash3_32': id = hash of name)")
      .def_property("tidy", &DeepImage::tidy, &DeepImage::setTidy,
                    "True when every pixel is sorted and non-overlapping (deepImageState TIDY)")
      .def_property_readonly(
          "sample_counts",
          [](py::object self) {
            const DeepImage& i = self.cast<const DeepImage&>();
            py::array a = view(py::dtype::of<uint32_t>(), {i.height(), i.width()},
                               {static_cast<py::ssize_t>(4 * static_cast<size_t>(i.width())), 4},
                               i.sampleCounts().data(), self);
            setReadOnly(a);
            return a;
          },
          "uint32 (height, width) samples per pixel: a read-only view of the image")
      .def_property_readonly(
          "first_sample",
          [](const DeepImage& i) {
            py::array_t<uint64_t> a({i.height(), i.width()});
            for (size_t p = 0; p < i.pixelCount(); ++p) a.mutable_data()[p] = i.firstSample(p);
            return a;
          },
          "uint64 (height, width): index of each pixel's first sample in `samples` (a copy)")
      .def_property_readonly(
          "samples",
          [](py::object self) {
            DeepImage& i = self.cast<DeepImage&>();
            return view(sampleDtype(), {static_cast<py::ssize_t>(i.totalSamples())}, {sizeof(DeepSample)},
                        i.allSamples().data(), self);
          },
          "every sample, pixel by pixel in row order, as a writable zero-copy structured view\n"
          "(SAMPLE_DTYPE: z, zback, r, g, b, a float32, mask uint64, flags uint32)")
      .def_property_readonly(
          "aovs",
          [](py::object self) {
            DeepImage& i = self.cast<DeepImage&>();
            const size_t k = i.layout().extraChannels.size();
            return view(py::dtype::of<float>(), {static_cast<py::ssize_t>(i.totalSamples()), static_cast<py::ssize_t>(k)},
                        {static_cast<py::ssize_t>(4 * k), 4}, i.allExtras().data(), self);
          },
          "float32 (total_samples, len(aov_channels)): a writable zero-copy view")
      .def_property_readonly(
          "ids",
          [](py::object self) {
            DeepImage& i = self.cast<DeepImage&>();
            const size_t k = i.layout().idChannels.size();
            return view(py::dtype::of<uint32_t>(), {static_cast<py::ssize_t>(i.totalSamples()), static_cast<py::ssize_t>(k)},
                        {static_cast<py::ssize_t>(4 * k), 4}, i.allIds().data(), self);
          },
          "uint32 (total_samples, len(id_channels)): a writable zero-copy view")
      .def("table", &sampleTable,
           "Every sample as one structured record (a copy): x, y (absolute pixel), z, zback, r, g, b, a,\n"
           "mask (uint64), flags (uint32), then each ID channel (uint32) and AOV (float32) by name.\n"
           "DeepImage.from_arrays(image.sample_counts, image.table(), ...) rebuilds the image.")
      .def(
          "pixel",
          [](py::object self, int x, int y) {
            DeepImage& i = self.cast<DeepImage&>();
            checkPixel(i, x, y);
            const size_t p = i.pixelIndex(x, y);
            return view(sampleDtype(), {static_cast<py::ssize_t>(i.sampleCount(p))}, {sizeof(DeepSample)},
                        i.allSamples().data() + i.firstSample(p), self);
          },
          py::arg("x"), py::arg("y"),
          "The samples of absolute pixel (x, y): a writable zero-copy view like `samples`. IndexError outside.")
      .def(
          "sample_range",
          [](const DeepImage& i, int x, int y) {
            checkPixel(i, x, y);
            const size_t p = i.pixelIndex(x, y);
            return py::make_tuple(i.firstSample(p), i.firstSample(p) + i.sampleCount(p));
          },
          py::arg("x"), py::arg("y"), "(start, stop) of pixel (x, y)'s rows in samples, aovs and ids")
      .def("copy", [](const DeepImage& i) { return DeepImage(i); }, "A deep copy.")
      .def(
          "write",
          [](const DeepImage& i, const std::string& path, const std::string& compression, bool halfColor, bool masks,
             const std::map<std::string, std::string>& attributes) {
            deep::exr::WriteOptions o;
            o.compression = parseCompression(compression);
            o.halfColor = halfColor;
            o.writeMaskAndFlags = masks;
            o.attributes = attributes;
            translate(errorClasses().writeError, [&] {
              py::gil_scoped_release release;
              deep::exr::writeDeep(path, i, o);
            });
          },
          py::arg("path"), py::kw_only(), py::arg("compression") = "zips", py::arg("half_color") = false,
          py::arg("masks") = true, py::arg("attributes") = std::map<std::string, std::string>{},
          "Writes a deep scanline OpenEXR file atomically (WriteError on failure, nothing left behind).\n"
          "masks=False writes plain OpenEXR 2.0 (no mask or flag channels; see to_legacy()).")
      .def_static("from_arrays", &fromArrays, py::arg("counts"), py::arg("samples"), py::kw_only(),
                  py::arg("data_window") = py::none(), py::arg("display_window") = py::none(),
                  py::arg("tidy") = false, py::arg("attributes") = py::none(),
                  "Builds an image from counts (integer (height, width)) and samples (a 1-D structured array,\n"
                  "pixel by pixel in row order): float fields z, r, g, b, a required; zback (default z),\n"
                  "mask (uint64, default 0 = covers all), flags (integers 0..2**24-1, default 0) optional;\n"
                  "x and y, when present, must name each sample's pixel; every other float field is an AOV\n"
                  "channel and every other integer field an ID channel. data_window defaults to\n"
                  "(0, 0, width-1, height-1), display_window to the data window. TypeError for wrong dtypes,\n"
                  "ValueError for wrong shapes or values out of range.")
      .def("__repr__", [](const DeepImage& i) {
        const Box2i& w = i.dataWindow();
        return "<deepref.DeepImage " + std::to_string(i.width()) + "x" + std::to_string(i.height()) + " at (" +
               std::to_string(w.minX) + ", " + std::to_string(w.minY) + "), " + std::to_string(i.totalSamples()) +
               " samples, " + std::to_string(i.layout().extraChannels.size()) + " AOVs, " +
               std::to_string(i.layout().idChannels.size()) + " ids>";
      });

  m.def(
      "read",
      [](const std::string& path, const py::object& part) {
        if (!std::filesystem::exists(path)) raise(errorClasses().missingFile, path + ": no such file");
        deep::exr::ReadOptions o;
        if (!part.is_none()) o.part = py::str(part).cast<std::string>();
        return translate(errorClasses().readError, [&] {
          py::gil_scoped_release release;
          return deep::exr::readDeep(path, o);
        });
      },
      py::arg("path"), py::arg("part") = py::none(),
      "Reads a deep OpenEXR file (scanline or tiled, any part: a name or an index). MissingFileError\n"
      "when it does not exist, ReadError with the reader's message when it cannot be read.");

  m.def(
      "read_flat",
      [](const std::string& path) {
        if (!std::filesystem::exists(path)) raise(errorClasses().missingFile, path + ": no such file");
        auto flat = std::make_unique<deep::FlatImage>(translate(errorClasses().readError, [&] {
          py::gil_scoped_release release;
          return deep::exr::readFlat(path);
        }));
        const size_t c = flat->channelCount();
        py::list channels = py::cast(flat->channels);
        py::tuple window = boxTuple(flat->dataWindow);
        deep::FlatImage* raw = flat.release();
        py::capsule owner(raw, [](void* p) { delete static_cast<deep::FlatImage*>(p); });
        py::array pixels = view(py::dtype::of<float>(), {raw->height(), raw->width(), static_cast<py::ssize_t>(c)},
                                {static_cast<py::ssize_t>(4 * c * static_cast<size_t>(raw->width())),
                                 static_cast<py::ssize_t>(4 * c), 4},
                                raw->data.empty() ? nullptr : raw->data.data(), owner);
        return py::make_tuple(pixels, channels, window);
      },
      py::arg("path"),
      "Reads a flat (non-deep) EXR with deepref's flat reader: (pixels float32 (height, width, channels),\n"
      "channel names, data window).");
}

}  // namespace deepref::python
