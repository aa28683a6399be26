# Helpers that keep the per-folder CMakeLists short. Sources are found by glob
# (CONFIGURE_DEPENDS re-globs on every build), one library per folder, so that
# adding a file to a module needs no edit of a shared list.

# deepref_module_library(NAME DIR [DEPS ...]): a static library of DIR/*.cpp.
function(deepref_module_library name dir)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(sources)
    add_library(${name} STATIC ${sources})
    target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARG_DEPS})
    set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARG_DEPS})
  endif()
endfunction()
