# libFuzzer targets (DEEPREF_FUZZ=ON, clang only; included by cmake/Fuzz.cmake
# once the libraries exist): one per parser of untrusted input. Run them with
# tools/fuzz.sh TARGET SECONDS.
set(deepref_fuzz_dir ${PROJECT_SOURCE_DIR}/fuzz)
add_executable(fuzz_deep_exr ${deepref_fuzz_dir}/fuzz_deep_exr.cpp)
target_link_libraries(fuzz_deep_exr PRIVATE deepref_exr deepref_deep)
add_executable(fuzz_gltf ${deepref_fuzz_dir}/fuzz_gltf.cpp)
target_link_libraries(fuzz_gltf PRIVATE deepref_scene)
add_executable(fuzz_settings ${deepref_fuzz_dir}/fuzz_settings.cpp)
target_link_libraries(fuzz_settings PRIVATE deepref_scene)
add_executable(fuzz_vdb ${deepref_fuzz_dir}/fuzz_vdb.cpp)
target_link_libraries(fuzz_vdb PRIVATE deepref_volume)
add_dependencies(fuzz_vdb deepref_openvdb_plugin)  # loaded at run time (renderer/volume/vdb_plugin.h)
foreach(target fuzz_deep_exr fuzz_gltf fuzz_settings fuzz_vdb)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
