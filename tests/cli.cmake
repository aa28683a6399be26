# The day-one tools: synthetic cases, PNG output, and the deepref subcommands
# flatten, info, inspect, check and testcase (run as a real process).
deepref_test(testcases_test SOURCES testcases_test.cpp LIBS deepref_deep LABEL unit)
deepref_test(cli_png_test SOURCES cli_png_test.cpp LIBS deepref_toolcommon PNG::PNG LABEL unit)
deepref_test(cli_commands_test
  SOURCES cli_flatten_test.cpp cli_info_test.cpp cli_errors_test.cpp cli_parser_test.cpp
  LIBS deepref_exr deepref_deep PNG::PNG nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
deepref_test(cli_stats_test SOURCES cli_stats_test.cpp ${PROJECT_SOURCE_DIR}/tools/deepref/image_stats.cpp
  LIBS deepref_deep LABEL unit)
