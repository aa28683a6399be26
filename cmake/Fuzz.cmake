# DEEPREF_FUZZ: the libFuzzer targets of fuzz/ (tools/fuzz.sh). Needs clang
# (configure a build folder of its own with CC=clang CXX=clang++): everything is
# compiled with coverage instrumentation and ASan+UBSan, so the libraries the
# targets exercise are instrumented too.
option(DEEPREF_FUZZ "Build the libFuzzer targets in fuzz/ (clang; its own build folder)" OFF)
if(DEEPREF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DEEPREF_FUZZ needs clang: configure a separate build folder with CC=clang CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  cmake_language(DEFER CALL include ${PROJECT_SOURCE_DIR}/fuzz/targets.cmake)
endif()
