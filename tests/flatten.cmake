# The exact and legacy flatteners (deep/flatten.h) and validate() (deep/validate.h).
deepref_test(flatten_vectors_test SOURCES flatten_vectors_test.cpp flatten_properties_test.cpp
  LIBS deepref_deep LABEL unit)
deepref_test(validate_test SOURCES validate_test.cpp LIBS deepref_exr deepref_deep LABEL unit)
deepref_test(flatten_files_test SOURCES flatten_files_test.cpp LIBS deepref_exr deepref_deep LABEL unit)
# The references read the real files through OpenEXR itself (not deepref's reader).
deepref_test(flatten_reference_test SOURCES flatten_reference_test.cpp
  LIBS deepref_exr deepref_deep OpenEXR::OpenEXR LABEL unit)
