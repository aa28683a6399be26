// deepref's image operations for Python: flatten (whole images, one pixel,
// per subpixel), merge, holdout, diff, validate, the legacy export and the
// contract's test cases. Each releases the GIL while the library works (the
// library runs under TBB and touches no Python object).
#include <Python.h>

#include <memory>
#include <string>
#include <vector>

#include "deep/compare.h"
#include "deep/flatten.h"
#include "deep/holdout.h"
#include "deep/legacy.h"
#include "deep/merge.h"
#include "deep/testcases.h"
#include "deep/validate.h"
#include "python/bindings.h"

namespace deepref::python {

using deep::DeepImage;
using deep::FlatImage;

namespace {

deep::FlattenMode parseMode(const std::string& mode) {
  if (mode == "exact") return deep::FlattenMode::kExact;
  if (mode == "legacy") return deep::FlattenMode::kLegacy;
  if (mode == "opendcx") return deep::FlattenMode::kOpenDcx;
  throw py::value_error("flatten mode must be 'exact', 'legacy' or 'opendcx', not '" + mode + "'");
}

/// The R G B A (and Z) planes of a flat image as a zero-copy (height, width, 4|5) view that owns it.
py::array flatView(std::unique_ptr<FlatImage> flat, bool depth) {
  FlatImage* raw = flat.release();
  py::capsule owner(raw, [](void* p) { delete static_cast<FlatImage*>(p); });
  static const float kEmpty[5] = {};
  const py::ssize_t c = static_cast<py::ssize_t>(raw->channelCount());
  const std::vector<py::ssize_t> shape{raw->height(), raw->width(), depth ? 5 : 4};
  const std::vector<py::ssize_t> strides{4 * c * raw->width(), 4 * c, 4};
  return py::array(py::dtype::of<float>(), shape, strides, raw->data.empty() ? kEmpty : raw->data.data(), owner);
}

py::dict summaryDict(const deep::CompareSummary& s, const deep::CompareThresholds& t) {
  static const char* kVerdicts[] = {"same", "warn", "fail"};
  py::dict d;
  d["verdict"] = kVerdicts[static_cast<int>(s.verdict(t))];
  d["pixels"] = s.pixels;
  d["differing_pixels"] = s.differingPixels;
  d["pixels_over_warn"] = s.pixelsOverWarn;
  d["pixels_over_fail"] = s.pixelsOverFail;
  d["max_abs"] = s.maxAbs;
  d["mean_abs"] = s.meanAbs;
  d["worst"] = py::make_tuple(s.worstX, s.worstY, s.worstChannel);
  d["structural"] = s.structural();
  d["count_mismatch_pixels"] = s.countMismatchPixels;
  d["mask_mismatches"] = s.maskMismatches;
  d["flag_mismatches"] = s.flagMismatches;
  d["id_mismatches"] = s.idMismatches;
  d["only_in_a"] = s.onlyInA;
  d["only_in_b"] = s.onlyInB;
  const FlatImage& diff = s.difference;
  const int channel = diff.channelIndex("diff");
  py::array_t<float> plane({diff.height(), diff.width()});
  for (int y = 0; y < diff.height(); ++y)
    for (int x = 0; x < diff.width(); ++x)
      plane.mutable_at(y, x) = channel < 0 ? 0.0f
                                           : diff.at(diff.dataWindow.minX + x, diff.dataWindow.minY + y,
                                                     static_cast<size_t>(channel));
  d["difference"] = plane;
  d["difference_window"] = py::make_tuple(diff.dataWindow.minX, diff.dataWindow.minY, diff.dataWindow.maxX,
                                          diff.dataWindow.maxY);
  return d;
}

}  // namespace

void bindOperations(py::module_& m) {
  m.def(
      "flatten",
      [](const DeepImage& image, const std::string& mode, bool subpixels, bool depth) {
        const deep::FlattenMode fm = parseMode(mode);
        if (subpixels && fm == deep::FlattenMode::kLegacy)
          throw py::value_error("subpixels=True shows the masks and mode='legacy' ignores them: use one or the other");
        if (subpixels && fm == deep::FlattenMode::kOpenDcx)
          throw py::value_error("subpixels=True uses the exact flattener; it does not combine with mode='opendcx'");
        auto flat = std::make_unique<FlatImage>(translate(errorClasses().imageError, [&] {
          py::gil_scoped_release release;
          return subpixels ? deep::flattenSubpixels(image) : deep::flattenImage(image, fm);
        }));
        return flatView(std::move(flat), depth);
      },
      py::arg("image"), py::arg("mode") = "exact", py::arg("subpixels") = false, py::arg("depth") = false,
      "Flattens every pixel: float32 (height, width, 4) premultiplied R, G, B, A over the data window's\n"
      "rows (y down); depth=True adds Z (nearest visible depth, inf when none) as a fifth channel.\n"
      "mode 'exact' is the contract's masked flattener, 'legacy' the plain in-order \"over\" of\n"
      "mask-unaware readers, 'opendcx' what OpenDCX 2.2.2 shows (as `deepref flatten --opendcx`; Z is\n"
      "its ZFront).\n"
      "subpixels=True flattens each of the 64 subpixels alone: (8*height, 8*width, 4), as\n"
      "`deepref flatten --subpixels` (exact mode only).");

  m.def(
      "flatten_pixel",
      [](const py::array& samples, const std::string& mode, bool depth) {
        const deep::FlattenMode fm = parseMode(mode);
        const std::vector<deep::DeepSample> s = samplesFromArray(samples);
        deep::FlatPixel f;
        if (fm == deep::FlattenMode::kOpenDcx) {
          const deep::OpenDcxPixel d = deep::flattenPixelOpenDcx(s.data(), s.size());
          f = {d.r, d.g, d.b, d.a, d.z};
        } else {
          f = fm == deep::FlattenMode::kExact ? deep::flattenPixel(s.data(), s.size())
                                              : deep::flattenPixelLegacy(s.data(), s.size());
        }
        py::array_t<float> out(depth ? 5 : 4);
        const float v[5] = {f.r, f.g, f.b, f.a, f.z};
        for (int c = 0; c < (depth ? 5 : 4); ++c) out.mutable_at(c) = v[c];
        return out;
      },
      py::arg("samples"), py::arg("mode") = "exact", py::arg("depth") = false,
      "Flattens one pixel's samples (a structured array such as image.pixel(x, y), any order):\n"
      "float32 [R, G, B, A] (and Z with depth=True).");

  m.def(
      "merge",
      [](const std::vector<const DeepImage*>& images, bool tidy, bool remapIds) {
        for (const DeepImage* i : images)
          if (!i) throw py::type_error("merge() takes DeepImage objects, not None");
        if (images.empty()) throw py::value_error("merge() needs at least one image");
        deep::MergeOptions o;
        o.tidy = tidy;
        o.remapIds = remapIds;
        return translate(errorClasses().imageError, [&] {
          py::gil_scoped_release release;
          return deep::mergeImages(images, o);
        });
      },
      py::arg("images"), py::arg("tidy") = false, py::arg("remap_ids") = false,
      "Merges images (a sequence of DeepImage) as `deepref merge`: union of windows and channels,\n"
      "every sample kept and sorted by depth; tidy=True splits overlapping volumes. An id two images'\n"
      "manifests name differently is an error unless remap_ids=True (the later image's is renumbered).");

  m.def(
      "holdout",
      [](const DeepImage& image, const DeepImage& by, bool destructive, bool remapIds) {
        return translate(errorClasses().imageError, [&] {
          py::gil_scoped_release release;
          return deep::holdoutImage(image, by,
                                    destructive ? deep::HoldoutMode::kDestructive : deep::HoldoutMode::kMatte,
                                    nullptr, remapIds);
        });
      },
      py::arg("image"), py::arg("by"), py::arg("destructive") = false, py::arg("remap_ids") = false,
      "Holds image out by `by` as `deepref holdout`: by default by's samples become mattes merged in\n"
      "(cut per subpixel at flattening); destructive=True attenuates image's samples instead.");

  m.def(
      "diff",
      [](const DeepImage& a, const DeepImage& b, bool flat, double warn, double fail) {
        deep::CompareThresholds t{warn, fail};
        deep::CompareSummary s = translate(errorClasses().imageError, [&] {
          py::gil_scoped_release release;
          return flat ? deep::compareFlat(deep::flattenImage(a), deep::flattenImage(b), t, {"R", "G", "B", "A"})
                      : deep::compareDeep(a, b, t);
        });
        return summaryDict(s, t);
      },
      py::arg("a"), py::arg("b"), py::kw_only(), py::arg("flat") = false, py::arg("warn") = 1e-6,
      py::arg("fail") = 1e-6,
      "Compares two images as `deepref diff` (flat=True: their exact flattenings' R, G, B, A): a dict\n"
      "with verdict ('same', 'warn', 'fail'), max_abs, mean_abs, worst (x, y, channel), counts of\n"
      "differing pixels and structural mismatches, and the per-pixel difference plane.");

  m.def(
      "validate",
      [](const DeepImage& image, size_t maxIssues) {
        const deep::ValidationReport r = [&] {
          py::gil_scoped_release release;
          return deep::validate(image, maxIssues);
        }();
        py::list issues;
        for (const deep::ValidationIssue& i : r.issues) {
          py::dict d;
          d["x"] = i.x;
          d["y"] = i.y;
          d["sample"] = i.sample;
          d["message"] = i.message;
          issues.append(d);
        }
        py::dict d;
        d["ok"] = r.ok();
        d["issue_count"] = r.issueCount;
        d["issues"] = issues;
        return d;
      },
      py::arg("image"), py::arg("max_issues") = 100,
      "Checks the image's invariants as `deepref check`: {'ok', 'issue_count', 'issues': [{'x', 'y',\n"
      "'sample', 'message'}]} (at most max_issues issue texts).");

  m.def(
      "to_legacy",
      [](const DeepImage& image) {
        return translate(errorClasses().imageError, [&] {
          py::gil_scoped_release release;
          return deep::toLegacy(image);
        });
      },
      py::arg("image"),
      "The plain OpenEXR 2.0 form of an image (coverage folded into alpha, as `deepref legacy`);\n"
      "write it with write(path, masks=False).");

  m.def("testcase_names", &deep::testCaseNames, "Names of the contract's synthetic cases, in its order.");
  m.def(
      "testcase",
      [](const std::string& name) {
        return translate(py::handle(PyExc_ValueError), [&] { return deep::makeTestCase(name).image; });
      },
      py::arg("name"),
      "The contract's synthetic case `name` (docs/deep-format.md section 6) as a DeepImage, as\n"
      "`deepref testcase NAME` writes it. ValueError listing the names for an unknown one.");
}

}  // namespace deepref::python
