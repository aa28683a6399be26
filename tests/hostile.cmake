# Hostile input and faults (issue 18): atomic outputs under signals and
# SIGKILL, outputs that are not regular files, stale temporaries.
deepref_test(hostile_atomic_test SOURCES hostile_atomic_test.cpp LIBS deepref_common LABEL unit)
# FileSnapshot: the sealed private copy a pre-check and a library both read.
deepref_test(hostile_snapshot_test SOURCES hostile_snapshot_test.cpp LIBS deepref_common LABEL unit)
# ExrInput: the EXR readers' header read once, checked and pinned; files swapped or rewritten after the check.
deepref_test(hostile_exr_input_test SOURCES hostile_exr_input_test.cpp LIBS deepref_exr LABEL unit)
deepref_test(hostile_cli_test SOURCES hostile_cli_test.cpp
  LIBS deepref_exr PNG::PNG nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
# The fuzz targets' findings (fuzz/, tools/fuzz.sh), each as a test that makes its reproducer.
deepref_test(hostile_fuzz_regress_test SOURCES hostile_fuzz_regress_test.cpp LIBS deepref_scene deepref_exr LABEL unit)
# The reproducers of issue 18, each made by the test: damaged and hostile scenes
# and deep files refused with one escaped line under 256 MB, memory budget, external paths.
deepref_test(hostile_input_test SOURCES hostile_input_test.cpp LIBS deepref_exr LABEL tool NEEDS_CLI)
# The guards before Embree: rays Embree would assert on, lens and camera limits.
deepref_test(hostile_ray_test SOURCES hostile_ray_test.cpp LIBS deepref_renderer deepref_accel LABEL unit)
# Broken VDB volumes (docs/volumes.md): missing file, grid, wrong type, bad step, corrupt or huge grids.
deepref_test(hostile_vdb_test SOURCES hostile_vdb_test.cpp LIBS deepref_common LABEL tool NEEDS_CLI)
# The VDB pre-check on valid files (renderer/volume/openvdb/vdb_precheck.h): every makevdb kind,
# compression, half floats and an instanced grid load, node counts and the memory estimate.
deepref_test(vdb_precheck_test SOURCES vdb_precheck_test.cpp LIBS deepref_volume deepref_volume_openvdb deepref_common LABEL unit)
# Attribute values with lengths inside (stringvector, idManifest): hand-built hostile headers, valid ones by OpenEXR's API.
deepref_test(hostile_exr_attributes_test SOURCES hostile_exr_attributes_test.cpp LIBS deepref_exr LABEL unit)
