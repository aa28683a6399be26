# deep/exr: reading real deep files, OpenDCX files, round trips, broken inputs.
deepref_test(exr_test
  SOURCES exr_read_test.cpp exr_opendcx_test.cpp exr_write_test.cpp exr_broken_test.cpp exr_fuzz_test.cpp exr_flat_test.cpp exr_onepass_test.cpp
  LIBS deepref_exr LABEL unit)
