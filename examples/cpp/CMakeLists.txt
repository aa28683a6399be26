# A small consumer of an installed deepref: configure it with the install prefix,
#   cmake -S examples/cpp -B /tmp/example -DCMAKE_PREFIX_PATH=/path/to/prefix
#   cmake --build /tmp/example && /tmp/example/deep_pixel FILE.exr X Y
# tests/install_consumer.sh builds it against a fresh `cmake --install` (CTest install_consumer).
cmake_minimum_required(VERSION 3.20)
project(deepref_example_cpp LANGUAGES CXX)

find_package(deepref 0.1 CONFIG REQUIRED)   # its targets carry C++17 and every dependency

# Reads a deep file, flattens one pixel, prints its samples (the compositing libraries only).
add_executable(deep_pixel deep_pixel.cpp)
target_link_libraries(deep_pixel PRIVATE deepref::deep_exr deepref::deep)

# Loads a glTF scene and prints what the renderer would trace (the renderer's libraries).
add_executable(scene_summary scene_summary.cpp)
target_link_libraries(scene_summary PRIVATE deepref::renderer)
