# The exact and legacy flatteners (deep/flatten.h) and validate() (deep/validate.h).
deepref_test(flatten_vectors_test SOURCES flatten_vectors_test.cpp flatten_properties_test.cpp
  LIBS deepref_deep LABEL unit)
deepref_test(validate_test SOURCES validate_test.cpp LIBS deepref_deep LABEL unit)
