deepref_module_library(deepref_exr ${CMAKE_CURRENT_SOURCE_DIR} DEPS deepref_deep OpenEXR::OpenEXR ZLIB::ZLIB)
target_compile_definitions(deepref_exr PRIVATE DEEPREF_VERSION="${PROJECT_VERSION}")
