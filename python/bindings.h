// Shared pieces of the Python module `deepref` (pybind11): the exception
// classes, the translation of deepref::Error into them, and the binding
// functions of each area (image.cpp, operations.cpp, render.cpp). Every entry
// point runs library code through translate(), so a library error becomes a
// Python exception carrying the library's message and never reaches the
// interpreter as a C++ exception or an abort.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>

#include "common/error.h"
#include "deep/image.h"

namespace deepref::python {

namespace py = pybind11;

/// The module's exception classes, created once when the module is imported.
struct ErrorClasses {
  py::handle error;         ///< deepref.Error: base of every library error
  py::handle readError;     ///< deepref.ReadError: a file could not be read (damaged, not deep, bad part)
  py::handle missingFile;   ///< deepref.MissingFileError: ReadError and FileNotFoundError
  py::handle writeError;    ///< deepref.WriteError: a file could not be written
  py::handle imageError;    ///< deepref.ImageError: an image operation refused its input (NaN depths, size)
  py::handle renderError;   ///< deepref.RenderError: a scene, settings or render failed
};
ErrorClasses& errorClasses();

/// Raises Python exception `kind` with `message` (the GIL must be held).
[[noreturn]] void raise(py::handle kind, const std::string& message);

/// Runs `fn`, turning deepref::Error into Python exception `kind` with the
/// library's message. Release the GIL inside `fn`, never around this call.
template <class F>
auto translate(py::handle kind, F&& fn) -> decltype(fn()) {
  try {
    return std::forward<F>(fn)();
  } catch (const deepref::Error& e) {
    raise(kind, e.what());
  }
}

/// The structured dtype of deep::DeepSample (z zback r g b a mask flags), for zero-copy views.
py::dtype sampleDtype();

/// Reads the core sample fields (z, r, g, b, a; optional zback, mask, flags) of a
/// 1-D structured array into DeepSamples, checking dtypes and ranges (TypeError,
/// ValueError naming the field). Used by from_arrays and flatten_pixel.
std::vector<deep::DeepSample> samplesFromArray(const py::array& samples);

void bindImage(py::module_& m);
void bindOperations(py::module_& m);
void bindRender(py::module_& m);

}  // namespace deepref::python
