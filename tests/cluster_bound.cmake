# The clustering error bound (docs/clustering.md "The error bound").
# cluster_bound_test: pixels built to defeat plain clustering, and random ones,
# against the independent per-ray beauty. ClusterBoundFiles.*: real renders at
# the default bound and at 1e-4, `deepref flatten` of the deep file against the
# written beauty by `oiiotool --diff` (tests/cluster_bound_files.sh).
deepref_test(cluster_bound_test SOURCES cluster_bound_test.cpp
  LIBS deepref_deep LABEL unit)

file(GLOB deepref_bound_shipped CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.json)
file(GLOB deepref_bound_proofs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/proofs/*.json)
file(GLOB deepref_bound_gltf CONFIGURE_DEPENDS ${DEEPREF_TESTDATA_DIR}/gltf/*.gltf ${DEEPREF_TESTDATA_DIR}/gltf/*/*.gltf)
set(deepref_bound_gltf_fail "")
foreach(f ${deepref_bound_gltf})
  if(f MATCHES "Duck-Draco")
    list(REMOVE_ITEM deepref_bound_gltf ${f})
    list(APPEND deepref_bound_gltf_fail ${f})
  endif()
endforeach()
foreach(set shipped proofs gltf)
  add_test(NAME ClusterBoundFiles.${set}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_bound_files.sh $<TARGET_FILE:deepref>
      ${DEEPREF_TEST_SCRATCH}/cluster_bound/${set} 1e-3 ${deepref_bound_${set}}
      --must-fail ${deepref_bound_${set}_fail})
  set_tests_properties(ClusterBoundFiles.${set} PROPERTIES LABELS tool TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()
# ClusterBoundCli: --max-error, --depth-band and their settings keys refused out of range, and reaching the report.
add_test(NAME ClusterBoundCli
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_bound_cli.sh $<TARGET_FILE:deepref> ${PROJECT_SOURCE_DIR}/scenes
    ${DEEPREF_TEST_SCRATCH}/cluster_bound_cli)
set_tests_properties(ClusterBoundCli PROPERTIES LABELS tool TIMEOUT 120)
