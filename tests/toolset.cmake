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
