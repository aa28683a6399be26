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
