# The GoogleTest suite. Each area declares its tests in a fragment tests/*.cmake
# with deepref_test(); labels: unit, render, tool.
# Test data lives outside the project in ../shared/testdata (never copied here).

set(DEEPREF_TESTDATA_DIR "${PROJECT_SOURCE_DIR}/../shared/testdata" CACHE PATH "Shared test data")
set(DEEPREF_TEST_SCRATCH "${CMAKE_BINARY_DIR}/test-scratch")
file(MAKE_DIRECTORY ${DEEPREF_TEST_SCRATCH})

add_library(deepref_testsupport INTERFACE)
target_include_directories(deepref_testsupport INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(deepref_testsupport INTERFACE
  DEEPREF_TESTDATA_DIR="${DEEPREF_TESTDATA_DIR}"
  DEEPREF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DEEPREF_TEST_SCRATCH="${DEEPREF_TEST_SCRATCH}"
  DEEPREF_CLI="$<TARGET_FILE:deepref>")
target_link_libraries(deepref_testsupport INTERFACE GTest::gtest GTest::gtest_main)

# deepref_test(NAME SOURCES a.cpp [b.cpp] LIBS lib... LABEL unit|render|tool [NEEDS_CLI])
function(deepref_test name)
  cmake_parse_arguments(ARG "NEEDS_CLI" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE deepref_testsupport ${ARG_LIBS})
  if(ARG_NEEDS_CLI)
    add_dependencies(${name} deepref)
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${DEEPREF_TEST_SCRATCH}
    PROPERTIES LABELS ${ARG_LABEL}
    DISCOVERY_TIMEOUT 60)
endfunction()

file(GLOB deepref_test_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${deepref_test_fragments})
  include(${fragment})
endforeach()
