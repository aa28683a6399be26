# The Python package `deepref` (pybind11): deepref/__init__.py over the native
# module _deepref built from this folder's *.cpp. On by default when pybind11
# and a Python with its development files are found (-DDEEPREF_PYTHON=OFF to
# skip). Debian's pybind11, numpy and pytest belong to /usr/bin/python3, so that
# is the Python looked for first (-DPython3_EXECUTABLE=... for another one).
#
# Build tree: build/python/deepref/ (PYTHONPATH=build/python).
# Install:    <prefix>/lib/pythonX.Y/dist-packages/deepref/ (Debian's layout:
#             /usr/local is on Debian's sys.path; another prefix needs PYTHONPATH).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module is built for (Debian's by default)")
endif()
find_package(Python3 3.7 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)   # pybind11-dev
endif()
set(deepref_python_default OFF)
if(Python3_FOUND AND pybind11_FOUND)
  set(deepref_python_default ON)
endif()
option(DEEPREF_PYTHON "Build the Python module deepref (needs pybind11-dev, python3-dev)" ${deepref_python_default})
if(NOT DEEPREF_PYTHON)
  message(STATUS "deepref: Python module off (pybind11 found: ${pybind11_FOUND}, Python3 found: ${Python3_FOUND})")
  return()
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR "DEEPREF_PYTHON=ON needs pybind11 (pybind11-dev) and Python 3 development files")
endif()

set(DEEPREF_PYTHON_BUILD_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "PYTHONPATH of the built module")
set(DEEPREF_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "Python the module is built for (tests run it)")
set(DEEPREF_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
    CACHE STRING "Where `cmake --install` puts the package, relative to the prefix")

file(GLOB deepref_python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(deepref_python MODULE ${deepref_python_sources})
set_target_properties(deepref_python PROPERTIES
  OUTPUT_NAME _deepref
  LIBRARY_OUTPUT_DIRECTORY ${DEEPREF_PYTHON_BUILD_DIR}/deepref)
target_link_libraries(deepref_python PRIVATE deepref_renderer deepref_exr deepref_deep
  nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(deepref_python PRIVATE DEEPREF_VERSION="${PROJECT_VERSION}")

# The pure-Python part, copied beside the native module (re-copied whenever it changes).
file(GLOB deepref_python_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/deepref/*.py)
foreach(f ${deepref_python_files})
  get_filename_component(n ${f} NAME)
  configure_file(${f} ${DEEPREF_PYTHON_BUILD_DIR}/deepref/${n} COPYONLY)
endforeach()

install(TARGETS deepref_python LIBRARY DESTINATION ${DEEPREF_PYTHON_INSTALL_DIR}/deepref)
# The installed module finds the OpenVDB plugin (renderer/volume/vdb_plugin.h) from its own folder.
file(RELATIVE_PATH vdb_from_python ${CMAKE_INSTALL_PREFIX}/${DEEPREF_PYTHON_INSTALL_DIR}/deepref
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/deepref)
set_property(TARGET deepref_volume APPEND PROPERTY DEEPREF_VDB_PLUGIN_RELATIVE ${vdb_from_python})
install(FILES ${deepref_python_files} DESTINATION ${DEEPREF_PYTHON_INSTALL_DIR}/deepref)
