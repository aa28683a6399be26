# The compositing toolset: merge, holdout, edit, defocus, compare (deep/) and
# their `deepref` subcommands.
deepref_test(merge_test SOURCES merge_test.cpp LIBS deepref_exr deepref_deep LABEL unit)
deepref_test(holdout_test SOURCES holdout_test.cpp LIBS deepref_deep LABEL unit)
deepref_test(edit_test SOURCES edit_test.cpp LIBS deepref_deep LABEL unit)
deepref_test(compare_test SOURCES compare_test.cpp LIBS deepref_deep LABEL unit)
deepref_test(defocus_test SOURCES defocus_test.cpp LIBS deepref_deep LABEL unit)
deepref_test(cli_toolset_test SOURCES cli_toolset_test.cpp cli_status_test.cpp
  LIBS deepref_exr deepref_deep PNG::PNG LABEL tool NEEDS_CLI)
deepref_test(cli_opendcx_test SOURCES cli_opendcx_test.cpp LIBS deepref_exr deepref_deep LABEL tool NEEDS_CLI)
deepref_test(raster_test SOURCES raster_test.cpp ${PROJECT_SOURCE_DIR}/tools/deepref/raster.cpp
  LIBS deepref_toolcommon LABEL unit)
# Stable object ids: hashed names in renders, unique object names, merge/holdout id clashes.
deepref_test(object_ids_test SOURCES object_ids_test.cpp
  LIBS deepref_renderer deepref_exr deepref_deep nlohmann_json::nlohmann_json OpenEXR::OpenEXR LABEL tool NEEDS_CLI)
# The independent MurmurHash3 the ids test takes its expected values from, against published vectors.
find_program(DEEPREF_MURMUR_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(DEEPREF_MURMUR_PYTHON3 python3)
if(DEEPREF_MURMUR_PYTHON3)
  add_test(NAME murmur3_reference COMMAND ${DEEPREF_MURMUR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/murmur3_reference.py)
  set_tests_properties(murmur3_reference PROPERTIES LABELS unit)
endif()
