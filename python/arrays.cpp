// Conversions between numpy arrays and deep::DeepImage for the Python module:
// the structured dtype of a DeepSample (zero-copy views), reading samples out
// of any structured array with dtype and range checks (TypeError, ValueError
// naming the field), DeepImage.from_arrays and DeepImage.table.
#include "python/arrays.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <cstddef>
#include <cstring>
#include <set>
#include <string>
#include <vector>

namespace deepref::python {

using deep::Box2i;
using deep::ChannelLayout;
using deep::DeepImage;
using deep::DeepSample;

namespace {

const char* const kCoreFields[] = {"z", "zback", "r", "g", "b", "a", "mask", "flags"};

/// A field of a structured array as a contiguous array of T; `kinds` lists the
/// numpy dtype kinds accepted ('f' float, 'u' unsigned, 'i' signed).
template <class T>
py::array_t<T, py::array::c_style | py::array::forcecast> column(const py::array& a, const std::string& name,
                                                                 const char* kinds, const char* want) {
  py::array col = a[py::str(name)];
  const char kind = col.dtype().kind();
  if (!std::strchr(kinds, kind))
    throw py::type_error("samples field '" + name + "' must hold " + want + ", not " +
                         py::str(col.dtype()).cast<std::string>());
  return py::array_t<T, py::array::c_style | py::array::forcecast>(col);
}

std::vector<std::string> fieldNames(const py::array& a) {
  py::object names = a.dtype().attr("names");
  if (names.is_none()) return {};
  return names.cast<std::vector<std::string>>();
}

void requireStructured(const py::array& a, const char* what) {
  if (a.ndim() != 1 || fieldNames(a).empty())
    throw py::type_error(std::string(what) +
                         " must be a 1-D structured numpy array with float fields z, r, g, b, a (optional zback, "
                         "uint64 mask, integer flags), got " + py::str(a.attr("dtype")).cast<std::string>() +
                         " with " + std::to_string(a.ndim()) + " dimension(s)");
}

/// Integer field values in [lo, hi), as int64.
std::vector<int64_t> integerColumn(const py::array& a, const std::string& name, int64_t lo, int64_t hi,
                                   const char* meaning) {
  py::array col = a[py::str(name)];
  const char kind = col.dtype().kind();
  if (kind != 'u' && kind != 'i')
    throw py::type_error("samples field '" + name + "' must hold integers (" + meaning + "), not " +
                         py::str(col.dtype()).cast<std::string>());
  const bool unsignedWide = kind == 'u' && col.dtype().itemsize() == 8;
  std::vector<int64_t> out(static_cast<size_t>(col.size()));
  if (unsignedWide) {
    auto u = py::array_t<uint64_t, py::array::c_style | py::array::forcecast>(col);
    for (size_t i = 0; i < out.size(); ++i) {
      if (u.data()[i] >= static_cast<uint64_t>(hi))
        throw py::value_error("samples field '" + name + "' value " + std::to_string(u.data()[i]) + " at sample " +
                              std::to_string(i) + " is out of range (" + meaning + ")");
      out[i] = static_cast<int64_t>(u.data()[i]);
    }
    return out;
  }
  auto s = py::array_t<int64_t, py::array::c_style | py::array::forcecast>(col);
  for (size_t i = 0; i < out.size(); ++i) {
    if (s.data()[i] < lo || s.data()[i] >= hi)
      throw py::value_error("samples field '" + name + "' value " + std::to_string(s.data()[i]) + " at sample " +
                            std::to_string(i) + " is out of range (" + meaning + ")");
    out[i] = s.data()[i];
  }
  return out;
}

}  // namespace

py::tuple boxTuple(const Box2i& b) { return py::make_tuple(b.minX, b.minY, b.maxX, b.maxY); }

Box2i boxFromObject(const py::handle& o, const char* what) {
  std::vector<long long> v;
  try {
    v = o.cast<std::vector<long long>>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(what) + " must be a sequence of four integers (min_x, min_y, max_x, max_y)");
  }
  if (v.size() != 4) throw py::value_error(std::string(what) + " must hold four integers (min_x, min_y, max_x, max_y)");
  for (long long x : v)
    if (x < -(1LL << 30) || x > (1LL << 30)) throw py::value_error(std::string(what) + " has a coordinate beyond 2**30");
  Box2i b{static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]), static_cast<int>(v[3])};
  if (b.maxX < b.minX - 1 || b.maxY < b.minY - 1)
    throw py::value_error(std::string(what) + " has max < min - 1");
  return b;
}

py::array sampleTable(const DeepImage& img) {
  const ChannelLayout& layout = img.layout();
  std::set<std::string> seen;
  py::list names, formats, offsets;
  size_t offset = 0;
  auto add = [&](const std::string& name, const char* format, size_t bytes) {
    if (!seen.insert(name).second)
      throw py::value_error("channel '" + name + "' clashes with another field of the sample table");
    names.append(name);
    formats.append(format);
    offsets.append(offset);
    offset += bytes;
  };
  add("x", "<i4", 4);
  add("y", "<i4", 4);
  for (const char* c : {"z", "zback", "r", "g", "b", "a"}) add(c, "<f4", 4);
  add("mask", "<u8", 8);
  add("flags", "<u4", 4);
  for (const std::string& n : layout.idChannels) add(n, "<u4", 4);
  for (const std::string& n : layout.extraChannels) add(n, "<f4", 4);
  const size_t item = offset;
  py::array table(py::dtype(names, formats, offsets, static_cast<py::ssize_t>(item)),
                  std::vector<py::ssize_t>{static_cast<py::ssize_t>(img.totalSamples())});
  char* out = static_cast<char*>(table.mutable_data());
  const size_t nIds = layout.idChannels.size(), nExtra = layout.extraChannels.size();
  const Box2i& w = img.dataWindow();
  size_t k = 0;
  for (int y = w.minY; y <= w.maxY; ++y)
    for (int x = w.minX; x <= w.maxX; ++x) {
      const deep::ConstPixelRef p = img.pixel(x, y);
      for (size_t i = 0; i < p.count; ++i, ++k) {
        char* rec = out + k * item;
        const DeepSample& s = p.samples[i];
        const float f[6] = {s.z, s.zBack, s.r, s.g, s.b, s.a};
        const uint64_t mask = s.mask.bits();
        const uint32_t flags = s.flags.bits();
        std::memcpy(rec, &x, 4);
        std::memcpy(rec + 4, &y, 4);
        std::memcpy(rec + 8, f, sizeof f);
        std::memcpy(rec + 32, &mask, 8);
        std::memcpy(rec + 40, &flags, 4);
        std::memcpy(rec + 44, p.ids + i * nIds, 4 * nIds);
        std::memcpy(rec + 44 + 4 * nIds, p.extras + i * nExtra, 4 * nExtra);
      }
    }
  return table;
}

DeepImage fromArrays(const py::array& counts, const py::array& samples, const py::object& dataWindow,
                     const py::object& displayWindow, bool tidy, const py::object& attributes) {
  if (counts.ndim() != 2)
    throw py::value_error("counts must be a 2-D (height, width) array of sample counts, got " +
                          std::to_string(counts.ndim()) + " dimension(s)");
  const char kind = counts.dtype().kind();
  if (kind != 'u' && kind != 'i')
    throw py::type_error("counts must hold integers, not " + py::str(counts.dtype()).cast<std::string>());
  requireStructured(samples, "samples");
  const py::ssize_t height = counts.shape(0), width = counts.shape(1);
  Box2i dw = Box2i::fromSize(static_cast<int>(width), static_cast<int>(height));
  if (!dataWindow.is_none()) {
    dw = boxFromObject(dataWindow, "data_window");
    if (dw.width() != width || dw.height() != height)
      throw py::value_error("data_window is " + std::to_string(dw.width()) + "x" + std::to_string(dw.height()) +
                            " pixels but counts has shape (" + std::to_string(height) + ", " + std::to_string(width) +
                            ")");
  }
  const Box2i display = displayWindow.is_none() ? dw : boxFromObject(displayWindow, "display_window");

  py::array_t<int64_t, py::array::c_style | py::array::forcecast> c(counts);
  std::vector<uint32_t> countValues(static_cast<size_t>(c.size()));
  uint64_t total = 0;
  for (size_t i = 0; i < countValues.size(); ++i) {
    const int64_t v = c.data()[i];  // a uint64 count past 2**63 wraps negative here: refused too
    if (v < 0 || v > 0xFFFFFFFFLL)
      throw py::value_error("counts[" + std::to_string(i / static_cast<size_t>(width)) + ", " +
                            std::to_string(i % static_cast<size_t>(width)) + "] = " + std::to_string(v) +
                            " is not a sample count in 0..2**32-1");
    countValues[i] = static_cast<uint32_t>(v);
    total += static_cast<uint64_t>(v);
  }
  if (total != static_cast<uint64_t>(samples.shape(0)))
    throw py::value_error("counts add up to " + std::to_string(total) + " samples but samples holds " +
                          std::to_string(samples.shape(0)));

  std::set<std::string> core(std::begin(kCoreFields), std::end(kCoreFields));
  ChannelLayout layout;
  std::vector<std::string> names = fieldNames(samples);
  for (const std::string& n : names) {
    if (core.count(n) || n == "x" || n == "y") continue;
    py::array col = samples[py::str(n)];
    const char k = col.dtype().kind();
    if (k == 'f') {
      layout.extraChannels.push_back(n);
    } else if (k == 'u' || k == 'i') {
      layout.idChannels.push_back(n);
    } else {
      throw py::type_error("samples field '" + n + "' must be float (an AOV channel) or unsigned integer (an ID " +
                           "channel), not " + py::str(col.dtype()).cast<std::string>());
    }
  }
  std::vector<DeepSample> values = samplesFromArray(samples);

  DeepImage img(dw, display, layout);
  deepref::python::translate(errorClasses().imageError, [&] { img.setSampleCounts(countValues); });
  // Optional x, y fields must name each sample's own pixel.
  for (const char* axis : {"x", "y"}) {
    if (std::find(names.begin(), names.end(), axis) == names.end()) continue;
    const std::vector<int64_t> coord = integerColumn(samples, axis, -(1LL << 31), 1LL << 31, "pixel coordinates");
    size_t k = 0;
    for (int y = dw.minY; y <= dw.maxY; ++y)
      for (int x = dw.minX; x <= dw.maxX; ++x)
        for (uint32_t i = 0; i < img.sampleCount(x, y); ++i, ++k) {
          const int expect = axis[0] == 'x' ? x : y;
          if (coord[k] != expect)
            throw py::value_error("samples field '" + std::string(axis) + "' of sample " + std::to_string(k) + " is " +
                                  std::to_string(coord[k]) + " but counts place it in pixel (" + std::to_string(x) +
                                  ", " + std::to_string(y) + ")");
        }
  }
  std::copy(values.begin(), values.end(), img.allSamples().begin());
  const size_t n = values.size();
  for (size_t e = 0; e < layout.extraChannels.size(); ++e) {
    auto col = column<float>(samples, layout.extraChannels[e], "f", "floats");
    for (size_t i = 0; i < n; ++i) img.allExtras()[i * layout.extraChannels.size() + e] = col.data()[i];
  }
  for (size_t d = 0; d < layout.idChannels.size(); ++d) {
    const std::vector<int64_t> col = integerColumn(samples, layout.idChannels[d], 0, 1LL << 32, "UINT ids");
    for (size_t i = 0; i < n; ++i) img.allIds()[i * layout.idChannels.size() + d] = static_cast<uint32_t>(col[i]);
  }
  img.setTidy(tidy);
  if (!attributes.is_none()) img.attributes() = attributes.cast<std::map<std::string, std::string>>();
  return img;
}

py::dtype sampleDtype() {
  static_assert(sizeof(DeepSample) == 40, "DeepSample layout changed: update sampleDtype()");
  static_assert(offsetof(DeepSample, mask) == 24 && offsetof(DeepSample, flags) == 32,
                "DeepSample layout changed: update sampleDtype()");
  py::list names, formats, offsets;
  const size_t floatOffsets[6] = {offsetof(DeepSample, z), offsetof(DeepSample, zBack), offsetof(DeepSample, r),
                                  offsetof(DeepSample, g), offsetof(DeepSample, b),     offsetof(DeepSample, a)};
  for (int i = 0; i < 6; ++i) {
    names.append(kCoreFields[i]);
    formats.append("<f4");
    offsets.append(floatOffsets[i]);
  }
  names.append("mask");
  formats.append("<u8");
  offsets.append(offsetof(DeepSample, mask));
  names.append("flags");
  formats.append("<u4");
  offsets.append(offsetof(DeepSample, flags));
  return py::dtype(names, formats, offsets, sizeof(DeepSample));
}

std::vector<DeepSample> samplesFromArray(const py::array& samples) {
  requireStructured(samples, "samples");
  const std::vector<std::string> names = fieldNames(samples);
  auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  for (const char* required : {"z", "r", "g", "b", "a"})
    if (!has(required))
      throw py::value_error(std::string("samples has no field '") + required +
                            "' (needed: z, r, g, b, a; optional: zback, mask, flags)");
  const size_t n = static_cast<size_t>(samples.shape(0));
  std::vector<DeepSample> out(n);
  const char* floats[6] = {"z", "zback", "r", "g", "b", "a"};
  for (int f = 0; f < 6; ++f) {
    const char* name = f == 1 && !has("zback") ? "z" : floats[f];  // no zback: points at z
    auto col = column<float>(samples, name, "f", "floats");
    for (size_t i = 0; i < n; ++i) {
      DeepSample& s = out[i];
      float* dst[6] = {&s.z, &s.zBack, &s.r, &s.g, &s.b, &s.a};
      *dst[f] = col.data()[i];
    }
  }
  if (has("mask")) {
    py::array col = samples[py::str("mask")];
    const char kind = col.dtype().kind();
    if (kind == 'u') {
      auto m = py::array_t<uint64_t, py::array::c_style | py::array::forcecast>(col);
      for (size_t i = 0; i < n; ++i) out[i].mask = deep::SubpixelMask(m.data()[i]);
    } else if (kind == 'i') {
      auto m = py::array_t<int64_t, py::array::c_style | py::array::forcecast>(col);
      for (size_t i = 0; i < n; ++i) {
        if (m.data()[i] < 0)
          throw py::value_error("samples field 'mask' value " + std::to_string(m.data()[i]) + " at sample " +
                                std::to_string(i) + " is out of range (mask bits are 0..2**64-1)");
        out[i].mask = deep::SubpixelMask(static_cast<uint64_t>(m.data()[i]));
      }
    } else {
      throw py::type_error("samples field 'mask' must hold uint64 mask bits (bit sy*8+sx, sy from the bottom), not " +
                           py::str(col.dtype()).cast<std::string>());
    }
  }
  if (has("flags")) {
    const std::vector<int64_t> flags = integerColumn(samples, "flags", 0, 1LL << 24, "flag values are 0..2**24-1");
    for (size_t i = 0; i < n; ++i) out[i].flags = deep::SampleFlags(static_cast<uint32_t>(flags[i]));
  }
  return out;
}

}  // namespace deepref::python
