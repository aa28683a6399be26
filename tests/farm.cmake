# Tiles, stitching and frames (docs/farm.md): shell tests on the built CLI.
# StitchScene.<scene>: every shipped scene, 1/2/3/7 row bands and crops, stitched
# and compared with cmp against the whole render. FarmSlurm (label farm): a
# one-node Slurm cluster on this machine runs tools/slurm.sh (tests/farm_slurm_test.sh).
file(GLOB deepref_stitch_scenes CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.json)
foreach(scene ${deepref_stitch_scenes})
  get_filename_component(name ${scene} NAME_WE)
  add_test(NAME StitchScene.${name}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stitch_test.sh $<TARGET_FILE:deepref> ${scene}
      ${DEEPREF_TEST_SCRATCH}/stitch/${name})
  set_tests_properties(StitchScene.${name} PROPERTIES LABELS tool TIMEOUT 600)
endforeach()
add_test(NAME StitchRefusals
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stitch_refusal_test.sh $<TARGET_FILE:deepref> ${PROJECT_SOURCE_DIR}/scenes
    ${DEEPREF_TEST_SCRATCH}/stitch-refusals)
add_test(NAME RenderFrames
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/frames_test.sh $<TARGET_FILE:deepref> ${PROJECT_SOURCE_DIR}/scenes
    ${DEEPREF_TEST_SCRATCH}/frames)
set_tests_properties(StitchRefusals RenderFrames PROPERTIES LABELS tool TIMEOUT 300)
add_test(NAME FarmSlurm
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm_slurm_test.sh $<TARGET_FILE:deepref> ${PROJECT_SOURCE_DIR}
    ${DEEPREF_TEST_SCRATCH}/farm-slurm)
set_tests_properties(FarmSlurm PROPERTIES LABELS farm TIMEOUT 300 RUN_SERIAL TRUE)
