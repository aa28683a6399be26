# deep: masked deep samples. No renderer types, no Embree, no GLM; a compositor
# can link it alone. deep/exr is the only part that sees OpenEXR.
deepref_module_library(deepref_deep ${CMAKE_CURRENT_SOURCE_DIR} DEPS deepref_common TBB::tbb Threads::Threads)
add_subdirectory(exr)
