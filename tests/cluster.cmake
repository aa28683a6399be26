# Sample collapsing (deep/cluster.h) and the legacy export (deep/legacy.h).
deepref_test(cluster_test SOURCES cluster_unclustered_test.cpp cluster_invariants_test.cpp cluster_fastpath_test.cpp
  LIBS deepref_deep LABEL unit)
deepref_test(legacy_test SOURCES legacy_test.cpp
  LIBS deepref_deep deepref_exr LABEL tool NEEDS_CLI)
deepref_test(prove_test SOURCES prove_quick_test.cpp
  LIBS deepref_deep deepref_exr LABEL tool NEEDS_CLI)
