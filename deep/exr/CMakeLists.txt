deepref_module_library(deepref_exr ${CMAKE_CURRENT_SOURCE_DIR} DEPS deepref_deep OpenEXR::OpenEXR)
