# tools: the only code that prints to the terminal or exits.
#   common/   PNG output and shared command-line plumbing
#   deepref/  the `deepref` command and its subcommands
#   bench/    benchmark programs, one executable per .cpp
deepref_module_library(deepref_toolcommon ${CMAKE_CURRENT_SOURCE_DIR}/common
  DEPS deepref_deep deepref_exr PNG::PNG nlohmann_json::nlohmann_json)

file(GLOB deepref_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/deepref/*.cpp)
add_executable(deepref ${deepref_cli_sources})
target_link_libraries(deepref PRIVATE deepref_toolcommon deepref_renderer deepref_exr deepref_deep CLI11::CLI11)
target_compile_definitions(deepref PRIVATE DEEPREF_VERSION="${PROJECT_VERSION}")

file(GLOB deepref_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
foreach(src ${deepref_bench_sources})
  get_filename_component(bench ${src} NAME_WE)
  add_executable(${bench} ${src})
  target_link_libraries(${bench} PRIVATE deepref_toolcommon deepref_renderer deepref_exr deepref_deep embree)
  target_compile_definitions(${bench} PRIVATE DEEPREF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
include(${CMAKE_CURRENT_SOURCE_DIR}/explore/explore.cmake)   # deepref explore: page data and embedded web files
