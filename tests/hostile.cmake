# Hostile input and faults (issue 18): atomic outputs under signals and
# SIGKILL, outputs that are not regular files, stale temporaries.
deepref_test(hostile_atomic_test SOURCES hostile_atomic_test.cpp LIBS deepref_common LABEL unit)
deepref_test(hostile_cli_test SOURCES hostile_cli_test.cpp
  LIBS deepref_exr PNG::PNG nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
