# `deepref explore` in a real browser: headless Chromium driven over the
# DevTools protocol (tests/explore_browser_test.py), checked against
# `deepref inspect`; screenshots in build/explore-screenshots/. Label: browser.
add_executable(explore_hostile_file explore_hostile_file.cpp)
target_link_libraries(explore_hostile_file PRIVATE deepref_exr deepref_deep)
# Debian's python3, which sees python3-websocket (a pyenv or venv python first on PATH would not).
find_program(DEEPREF_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(DEEPREF_PYTHON3 python3)
if(DEEPREF_PYTHON3)
  add_test(NAME ExploreBrowser
    COMMAND ${DEEPREF_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/explore_browser_test.py
      --deepref $<TARGET_FILE:deepref> --hostile-generator $<TARGET_FILE:explore_hostile_file>
      --source ${PROJECT_SOURCE_DIR} --work ${DEEPREF_TEST_SCRATCH}/explore_browser
      --screenshots ${CMAKE_BINARY_DIR}/explore-screenshots --testdata ${DEEPREF_TESTDATA_DIR})
  set_tests_properties(ExploreBrowser PROPERTIES LABELS browser TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()

# The same data without a browser: every pixel and subpixel of the pages' data.js
# against deepref inspect and flatten --subpixels (tests/explore_data_test.py).
if(DEEPREF_PYTHON3)
  add_test(NAME ExploreData
    COMMAND ${DEEPREF_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/explore_data_test.py
      --deepref $<TARGET_FILE:deepref> --source ${PROJECT_SOURCE_DIR} --work ${DEEPREF_TEST_SCRATCH}/explore_data)
  set_tests_properties(ExploreData PROPERTIES LABELS tool TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()
