# Every third-party dependency, found once. All come from Debian 12 packages
# installed by tools/install-deps.sh.

find_package(Threads REQUIRED)
find_package(OpenEXR 3.1 REQUIRED CONFIG)      # libopenexr-dev
find_package(ZLIB REQUIRED)                     # zlib1g-dev (deep/exr: the id manifest walked before OpenEXR reads it)
find_package(embree 3.13 REQUIRED CONFIG)       # libembree-dev
find_package(TBB REQUIRED CONFIG)               # libtbb-dev
find_package(TinyGLTF REQUIRED CONFIG)          # libtinygltf-dev (Debian ships it as a shared library)
find_package(nlohmann_json 3 REQUIRED CONFIG)   # nlohmann-json3-dev
find_package(PNG REQUIRED)                      # libpng-dev
find_package(CLI11 2 REQUIRED CONFIG)           # libcli11-dev (header-only; tools/deepref only)

# GLM: header-only; Debian 12's glm ships a CMake config, but the headers are all we need.
find_path(GLM_INCLUDE_DIR glm/glm.hpp REQUIRED)
add_library(deepref_glm INTERFACE)
target_include_directories(deepref_glm SYSTEM INTERFACE ${GLM_INCLUDE_DIR})
target_compile_definitions(deepref_glm INTERFACE GLM_FORCE_CXX17 GLM_ENABLE_EXPERIMENTAL)

# OpenSubdiv 3.5: Debian's CMake config references targets that are not
# installed, so find the CPU library and the headers directly.
find_path(OSD_INCLUDE_DIR opensubdiv/far/topologyRefiner.h REQUIRED)
find_library(OSD_CPU_LIBRARY NAMES osdCPU REQUIRED)
add_library(deepref_opensubdiv INTERFACE)
target_include_directories(deepref_opensubdiv SYSTEM INTERFACE ${OSD_INCLUDE_DIR})
target_link_libraries(deepref_opensubdiv INTERFACE ${OSD_CPU_LIBRARY})

# OpenVDB 10 (libopenvdb-dev): Debian ships only Find modules (with their own
# FindTBB/FindOpenEXR), so the library and headers are found by path. Only
# renderer/volume/ includes it (docs/architecture.md).
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
find_library(OPENVDB_LIBRARY NAMES openvdb REQUIRED)
add_library(deepref_openvdb INTERFACE)
target_include_directories(deepref_openvdb SYSTEM INTERFACE ${OPENVDB_INCLUDE_DIR})
target_link_libraries(deepref_openvdb INTERFACE ${OPENVDB_LIBRARY} Imath::Imath TBB::tbb)  # its headers use Imath::half and TBB

if(DEEPREF_BUILD_TESTS)
  find_package(GTest REQUIRED CONFIG)           # libgtest-dev
  include(GoogleTest)
endif()
