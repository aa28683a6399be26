# renderer: each third-party library behind one module.
#   volume/     OpenVDB (VDB grids: loading, marching, writing test grids)
#   scene/      tinygltf + nlohmann_json (glTF loader, render settings)
#   tessellate/ OpenSubdiv
#   accel/      Embree
#   (top)       camera, sampler, shading, film, render loop (TBB)
# renderer/volume has no OpenVDB in it: the OpenVDB code (renderer/volume/openvdb/) is the
# loadable module libdeepref_openvdb.so, opened on the first VDB grid read or written
# (renderer/volume/vdb_plugin.h), because linking libopenvdb costs every process ~48 ms of
# relocation at start. deepref_volume_openvdb is that code as a static library, for the
# module and for tests that call it directly; it is not installed.
deepref_module_library(deepref_volume ${CMAKE_CURRENT_SOURCE_DIR}/volume
  DEPS deepref_common deepref_glm ${CMAKE_DL_LIBS})
set(vdb_dir ${CMAKE_CURRENT_SOURCE_DIR}/volume/openvdb)
add_library(deepref_volume_openvdb STATIC ${vdb_dir}/openvdb_grid.cpp ${vdb_dir}/openvdb_make.cpp
            ${vdb_dir}/vdb_precheck.cpp)
target_link_libraries(deepref_volume_openvdb PUBLIC deepref_volume deepref_openvdb)  # deepref_volume: vdb_plugin.h
target_include_directories(deepref_volume_openvdb PUBLIC ${PROJECT_SOURCE_DIR})
set_target_properties(deepref_volume_openvdb PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(deepref_openvdb_plugin MODULE ${vdb_dir}/plugin.cpp)
target_link_libraries(deepref_openvdb_plugin PRIVATE deepref_volume_openvdb)
target_compile_definitions(deepref_openvdb_plugin PRIVATE DEEPREF_VERSION="${PROJECT_VERSION}")
# Only the entry point is exported (its own copy of deepref_common stays inside).
target_link_options(deepref_openvdb_plugin PRIVATE -Wl,--exclude-libs,ALL)
set(DEEPREF_VDB_PLUGIN_FILE libdeepref_openvdb.so)
set_target_properties(deepref_openvdb_plugin PROPERTIES OUTPUT_NAME deepref_openvdb PREFIX lib
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/deepref CXX_VISIBILITY_PRESET hidden)
install(TARGETS deepref_openvdb_plugin LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/deepref)
# Where the loader looks (vdb_plugin.h): beside an installed executable, the build tree, the prefix.
file(RELATIVE_PATH vdb_from_bin ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/deepref)
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/volume/vdb_plugin.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  DEEPREF_VERSION="${PROJECT_VERSION}" DEEPREF_VDB_PLUGIN_FILE="${DEEPREF_VDB_PLUGIN_FILE}"
  DEEPREF_VDB_PLUGIN_BUILD_PATH="${CMAKE_BINARY_DIR}/lib/deepref/${DEEPREF_VDB_PLUGIN_FILE}"
  DEEPREF_VDB_PLUGIN_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/deepref/${DEEPREF_VDB_PLUGIN_FILE}"
  DEEPREF_VDB_PLUGIN_RELATIVE="$<JOIN:$<TARGET_PROPERTY:deepref_volume,DEEPREF_VDB_PLUGIN_RELATIVE>,:>")
# Folders relative to the binary holding the loader; python/CMakeLists.txt adds the Python module's.
set_property(TARGET deepref_volume APPEND PROPERTY DEEPREF_VDB_PLUGIN_RELATIVE ${vdb_from_bin})
if(DEEPREF_FUZZ)
  # OpenVDB's trees keep their registered accessors in TBB's concurrent_hash_map, whose
  # iterator casts a tagged pointer (0x3) to a node type when a tree is destroyed. UBSan's
  # alignment check reports that cast (a third-party header's, not undefined in practice),
  # and a report cannot be suppressed at run time while every check halts (tools/sanitize.sh),
  # so the two files that hold trees go without that one check.
  set_source_files_properties(${vdb_dir}/openvdb_grid.cpp ${vdb_dir}/openvdb_make.cpp
                              PROPERTIES COMPILE_OPTIONS -fno-sanitize=alignment)
endif()
deepref_module_library(deepref_scene ${CMAKE_CURRENT_SOURCE_DIR}/scene
  DEPS deepref_deep deepref_volume deepref_glm TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
add_dependencies(deepref_scene deepref_openvdb_plugin)  # whatever can load a grid has the module built
deepref_module_library(deepref_tessellate ${CMAKE_CURRENT_SOURCE_DIR}/tessellate
  DEPS deepref_scene deepref_opensubdiv)
deepref_module_library(deepref_accel ${CMAKE_CURRENT_SOURCE_DIR}/accel
  DEPS deepref_scene embree)
deepref_module_library(deepref_renderer ${CMAKE_CURRENT_SOURCE_DIR}
  DEPS deepref_deep deepref_exr deepref_scene deepref_tessellate deepref_accel TBB::tbb)
