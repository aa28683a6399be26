cmake_minimum_required(VERSION 3.20)
project(deepref VERSION 0.1.0 LANGUAGES CXX)

# deepref: a reference renderer and toolset for deep images with subpixel masks.
# Layers (a target links only what lies below it; docs/architecture.md has the
# whole graph, checked against the build by `ctest -L arch`):
#   tools/ -> renderer/ -> deep/exr (the only OpenEXR user) -> deep/ -> common/

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# No -ffast-math anywhere: mask words are NaN/denormal bit patterns and the
# flattener relies on IEEE behaviour (log1p/expm1, infinities).
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

option(DEEPREF_BUILD_TESTS "Build the GoogleTest suite" ON)

include(cmake/Dependencies.cmake)
include(cmake/DeeprefTargets.cmake)
include(cmake/Fuzz.cmake)

add_subdirectory(common)
add_subdirectory(deep)
add_subdirectory(renderer)
add_subdirectory(tools)
add_subdirectory(python)          # the Python module (DEEPREF_PYTHON)
include(cmake/DeeprefInstall.cmake)

if(DEEPREF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
