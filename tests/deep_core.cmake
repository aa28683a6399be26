deepref_test(deep_core_test SOURCES mask_test.cpp flags_test.cpp image_test.cpp
  LIBS deepref_deep LABEL unit)
