# docs/tutorial.md's pictures: tools/tutorial.sh reruns into a scratch folder and
# the committed docs/images/tutorial/ must be byte-identical (tests/tutorial_test.py).
find_program(DEEPREF_TUTORIAL_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(DEEPREF_TUTORIAL_PYTHON3 python3)
if(DEEPREF_TUTORIAL_PYTHON3)
  add_test(NAME TutorialPictures
    COMMAND ${DEEPREF_TUTORIAL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/tutorial_test.py
      --deepref $<TARGET_FILE:deepref> --source ${PROJECT_SOURCE_DIR} --work ${DEEPREF_TEST_SCRATCH}/tutorial)
  set_tests_properties(TutorialPictures PROPERTIES LABELS tool TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()
