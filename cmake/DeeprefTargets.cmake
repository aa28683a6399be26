# Helpers that keep the per-folder CMakeLists short. Sources are found by glob
# (CONFIGURE_DEPENDS re-globs on every build), one library per folder, so that
# adding a file to a module needs no edit of a shared list.
#
# Installation lives here too, next to the targets: every module library outside
# tools/ is installed and exported as deepref::<folder path with '_'> (deep ->
# deepref::deep, deep/exr -> deepref::deep_exr, renderer/scene ->
# deepref::renderer_scene), with the public headers of its folder under
# include/deepref/<folder>/. A header is public unless it matches
# DEEPREF_INTERNAL_HEADERS: those are private to their module, never included by
# a public header (tests/install.cmake checks that every installed header's
# includes are installed too). tools/ libraries are the command's own code and
# stay in the build tree.

include(GNUInstallDirs)

set(DEEPREF_INTERNAL_HEADERS
  "_detail\\.h$"                       # implementation details of a module (deep/flatten_detail.h, ...)
  "/gltf_context\\.h$"                 # tinygltf types of the loader (renderer/scene)
  "/exr_support\\.h$"                  # OpenEXR types of the reader and writer (deep/exr)
  "/tessellate/dicers\\.h$"            # the dicers behind scene_dicing.h
  "/tessellate/screen_measure\\.h$"
  "/tessellate/subdivision_topology\\.h$")
set(DEEPREF_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/deepref)
set(DEEPREF_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/deepref)

# deepref_module_library(NAME DIR [DEPS ...]): a static library of DIR/*.cpp.
function(deepref_module_library name dir)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(sources)
    add_library(${name} STATIC ${sources})
    target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${DEEPREF_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${name} PUBLIC ${ARG_DEPS})
    target_compile_features(${name} PUBLIC cxx_std_17)  # the public headers are C++17, for consumers too
    set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                 $<INSTALL_INTERFACE:${DEEPREF_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${name} INTERFACE ${ARG_DEPS})
    target_compile_features(${name} INTERFACE cxx_std_17)
  endif()

  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${dir})
  if(rel MATCHES "^tools(/|$)")
    return()
  endif()
  string(REPLACE "/" "_" export_name "${rel}")
  set_target_properties(${name} PROPERTIES EXPORT_NAME ${export_name})
  add_library(deepref::${export_name} ALIAS ${name})
  install(TARGETS ${name} EXPORT deeprefTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  file(GLOB headers CONFIGURE_DEPENDS ${dir}/*.h)
  set(public)
  foreach(h ${headers})
    set(internal OFF)
    foreach(pattern ${DEEPREF_INTERNAL_HEADERS})
      if(h MATCHES "${pattern}")
        set(internal ON)
      endif()
    endforeach()
    if(NOT internal)
      list(APPEND public ${h})
    endif()
  endforeach()
  if(public)
    install(FILES ${public} DESTINATION ${DEEPREF_INSTALL_INCLUDEDIR}/${rel})
  endif()
endfunction()
