// numpy arrays <-> deep::DeepImage for the Python module (arrays.cpp).
#pragma once

#include <vector>

#include "deep/image.h"
#include "python/bindings.h"

namespace deepref::python {

/// (min_x, min_y, max_x, max_y) of a window.
py::tuple boxTuple(const deep::Box2i& b);
/// A window from a sequence of four integers; TypeError / ValueError naming `what` otherwise.
deep::Box2i boxFromObject(const py::handle& o, const char* what);

/// Every sample as one structured record (a copy): x, y, the core fields, then ID
/// and AOV channels by name. ValueError when a channel name clashes with a field.
py::array sampleTable(const deep::DeepImage& img);

/// DeepImage.from_arrays (see its docstring in image.cpp).
deep::DeepImage fromArrays(const py::array& counts, const py::array& samples, const py::object& dataWindow,
                           const py::object& displayWindow, bool tidy, const py::object& attributes);

}  // namespace deepref::python
