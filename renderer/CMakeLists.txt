# renderer: each third-party library behind one module.
#   volume/     OpenVDB (VDB grids: loading, marching, writing test grids)
#   scene/      tinygltf + nlohmann_json (glTF loader, render settings)
#   tessellate/ OpenSubdiv
#   accel/      Embree
#   (top)       camera, sampler, shading, film, render loop (TBB)
deepref_module_library(deepref_volume ${CMAKE_CURRENT_SOURCE_DIR}/volume
  DEPS deepref_common deepref_glm deepref_openvdb)
if(DEEPREF_FUZZ)
  # OpenVDB's trees keep their registered accessors in TBB's concurrent_hash_map, whose
  # iterator casts a tagged pointer (0x3) to a node type when a tree is destroyed. UBSan's
  # alignment check reports that cast (a third-party header's, not undefined in practice),
  # and a report cannot be suppressed at run time while every check halts (tools/sanitize.sh),
  # so the two files that include OpenVDB go without that one check.
  set_source_files_properties(volume/vdb_grid.cpp volume/vdb_make.cpp
                              PROPERTIES COMPILE_OPTIONS -fno-sanitize=alignment)
endif()
deepref_module_library(deepref_scene ${CMAKE_CURRENT_SOURCE_DIR}/scene
  DEPS deepref_deep deepref_volume deepref_glm TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
deepref_module_library(deepref_tessellate ${CMAKE_CURRENT_SOURCE_DIR}/tessellate
  DEPS deepref_scene deepref_opensubdiv)
deepref_module_library(deepref_accel ${CMAKE_CURRENT_SOURCE_DIR}/accel
  DEPS deepref_scene embree)
deepref_module_library(deepref_renderer ${CMAKE_CURRENT_SOURCE_DIR}
  DEPS deepref_deep deepref_exr deepref_scene deepref_tessellate deepref_accel TBB::tbb)
