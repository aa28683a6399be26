# The day-one tools: synthetic cases, PNG output, and the deepref subcommands
# flatten, info, inspect, check and testcase (run as a real process).
deepref_test(testcases_test SOURCES testcases_test.cpp LIBS deepref_deep LABEL unit)
deepref_test(cli_png_test SOURCES cli_png_test.cpp LIBS deepref_toolcommon PNG::PNG LABEL unit)
