# Architecture kept true by tests (labels arch and lint; no GoogleTest here).
#
# architecture_test: docs/architecture.md's checked tables (targets, what links
#   what, the headers of each folder, which folder may include what) against
#   the build's target graph and the sources' #include lines.
# architecture_selftest: the same checker fed a doc with an edge removed, a
#   header that does not exist, and a scratch tree that breaks every include
#   rule; it passes only if each break is reported.
# function_size_test: clang-tidy's readability-function-size (80 lines) over
#   every .cpp of common/, deep/ and renderer/, via compile_commands.json.
# function_size_selftest: a scratch function of 80 lines must pass, one of 81
#   and a file clang rejects must be reported.
#
# The target graph is written when CMake has read every CMakeLists (a deferred
# call at the end of the top-level directory), to
# ${CMAKE_BINARY_DIR}/architecture/targets.tsv: one line per target defined
# outside tests/: name, type, sources (project-relative), direct links.

find_package(Python3 REQUIRED COMPONENTS Interpreter)

function(deepref_arch_collect_targets dir out)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    if(NOT sub STREQUAL "${PROJECT_SOURCE_DIR}/tests")
      deepref_arch_collect_targets(${sub} sub_targets)
      list(APPEND targets ${sub_targets})
    endif()
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()

function(deepref_arch_write_target_graph)
  deepref_arch_collect_targets(${PROJECT_SOURCE_DIR} targets)
  set(lines "# name\ttype\tsources\tlinks (written by tests/architecture.cmake)\n")
  foreach(t ${targets})
    get_target_property(type ${t} TYPE)
    get_target_property(dir ${t} SOURCE_DIR)
    if(type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(links ${t} INTERFACE_LINK_LIBRARIES)
    else()
      get_target_property(links ${t} LINK_LIBRARIES)
    endif()
    get_target_property(sources ${t} SOURCES)
    if(NOT links)
      set(links "")
    endif()
    set(rel_sources "")
    if(sources)
      foreach(s ${sources})
        get_filename_component(abs ${s} ABSOLUTE BASE_DIR ${dir})
        # Generated sources (in the build tree, e.g. embedded web files) say
        # nothing about where a target's code lives.
        string(FIND "${abs}" "${CMAKE_BINARY_DIR}/" in_build)
        if(NOT in_build EQUAL 0)
          file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${abs})
          list(APPEND rel_sources ${rel})
        endif()
      endforeach()
    endif()
    string(APPEND lines "${t}\t${type}\t${rel_sources}\t${links}\n")
  endforeach()
  file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/architecture/targets.tsv CONTENT "${lines}")
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL deepref_arch_write_target_graph)

set(deepref_arch_args
  --source-dir ${PROJECT_SOURCE_DIR}
  --doc ${PROJECT_SOURCE_DIR}/docs/architecture.md
  --targets ${CMAKE_BINARY_DIR}/architecture/targets.tsv)
add_test(NAME architecture_test
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check-architecture.py ${deepref_arch_args})
add_test(NAME architecture_selftest
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check-architecture.py ${deepref_arch_args}
          --self-test ${DEEPREF_TEST_SCRATCH}/architecture_selftest)
set_tests_properties(architecture_test architecture_selftest PROPERTIES LABELS arch TIMEOUT 60)

# clang-tidy parses every file in full (about 80 CPU seconds for the 45 files),
# one process per core; PROCESSORS tells ctest -j how many cores it takes.
find_program(DEEPREF_CLANG_TIDY NAMES clang-tidy-14 clang-tidy)
include(ProcessorCount)
ProcessorCount(deepref_cores)
if(deepref_cores LESS 1)
  set(deepref_cores 1)
endif()
add_test(NAME function_size_test
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check-function-size.py
          --source-dir ${PROJECT_SOURCE_DIR} --build-dir ${CMAKE_BINARY_DIR}
          --clang-tidy ${DEEPREF_CLANG_TIDY} --max-lines 80 --jobs ${deepref_cores}
          common deep renderer)
set_tests_properties(function_size_test PROPERTIES LABELS lint TIMEOUT 1800
  PROCESSORS ${deepref_cores})
add_test(NAME function_size_selftest
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check-function-size.py
          --clang-tidy ${DEEPREF_CLANG_TIDY} --max-lines 80
          --self-test ${DEEPREF_TEST_SCRATCH}/function_size_selftest)
set_tests_properties(function_size_selftest PROPERTIES LABELS lint TIMEOUT 120)
