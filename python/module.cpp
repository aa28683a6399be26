// The native part of the Python package `deepref` (python/deepref/__init__.py
// re-exports it): exception classes and the bindings of each area.
#include <Python.h>

#include "python/bindings.h"

namespace deepref::python {

ErrorClasses& errorClasses() {
  static ErrorClasses classes;
  return classes;
}

namespace {

/// Sets the Python error; messages can quote bytes of a damaged file, so they never fail to decode.
void setError(py::handle kind, const std::string& message) {
  PyObject* text = PyUnicode_DecodeUTF8(message.data(), static_cast<Py_ssize_t>(message.size()), "backslashreplace");
  if (!text) return;  // the decoder's own error stays set
  PyErr_SetObject(kind.ptr(), text);
  Py_DECREF(text);
}

}  // namespace

void raise(py::handle kind, const std::string& message) {
  setError(kind, message);
  throw py::error_already_set();
}

namespace {

py::handle newException(py::module_& m, const char* name, py::handle bases, const char* doc) {
  const std::string qualified = std::string("deepref.") + name;
  PyObject* cls = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
  if (!cls) throw py::error_already_set();
  m.add_object(name, py::handle(cls));  // the module keeps the reference
  return py::handle(cls);
}

}  // namespace

}  // namespace deepref::python

PYBIND11_MODULE(_deepref, m) {
  using namespace deepref::python;
  m.doc() = "deepref: deep OpenEXR images with 8x8 subpixel masks (native part; use `import deepref`)";
  ErrorClasses& e = errorClasses();
  e.error = newException(m, "Error", PyExc_Exception, "Base class of every error the deepref library reports.");
  e.readError = newException(m, "ReadError", e.error, "A file could not be read: damaged, not deep, unknown part.");
  const py::tuple missingBases = py::make_tuple(e.readError, py::handle(PyExc_FileNotFoundError));
  e.missingFile = newException(m, "MissingFileError", missingBases,
                               "The file to read does not exist (also a FileNotFoundError).");
  e.writeError = newException(m, "WriteError", e.error, "A file could not be written (nothing is left behind).");
  e.imageError = newException(m, "ImageError", e.error,
                              "An image operation refused its input (NaN depths, an image too large for it).");
  e.renderError = newException(m, "RenderError", e.error, "A scene or settings file is bad, or the render failed.");
  // Anything that escapes an entry point's own translation still arrives as deepref.Error.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const deepref::Error& err) {
      setError(errorClasses().error, err.what());
    }
  });
  m.attr("__version__") = DEEPREF_VERSION;
  bindImage(m);
  bindOperations(m);
  bindRender(m);
}
