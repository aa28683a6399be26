# The sample model (deep/sample_model.h): cumulative alpha, transmission, optical
# depth, volume pieces, OpenEXR's coincident merge and the Gauss-Legendre rule.
deepref_test(sample_model_test SOURCES sample_model_test.cpp LIBS deepref_deep LABEL unit)
# clusterPixel's per-thread scratch (film.h: no allocation once warm); its own
# executable because it replaces the global operator new.
deepref_test(cluster_allocation_test SOURCES cluster_allocation_test.cpp LIBS deepref_deep LABEL unit)
