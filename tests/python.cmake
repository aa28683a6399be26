# The pytest suite of the Python module (tests/python/): one CTest test, label
# python, run with the Python the module was built for. Its full output goes to
# the log (conftest.py prints CTEST_FULL_OUTPUT, so ctest keeps it untruncated).
if(DEEPREF_PYTHON)
  set(deepref_pytest_scratch ${DEEPREF_TEST_SCRATCH}/python)
  file(MAKE_DIRECTORY ${deepref_pytest_scratch})
  add_test(NAME python_pytest
    COMMAND ${DEEPREF_PYTHON_EXECUTABLE} -m pytest -v -rs -p no:cacheprovider --basetemp=${deepref_pytest_scratch}/tmp
            ${PROJECT_SOURCE_DIR}/tests/python
    WORKING_DIRECTORY ${deepref_pytest_scratch})
  set_tests_properties(python_pytest PROPERTIES LABELS python TIMEOUT 900
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${DEEPREF_PYTHON_BUILD_DIR};DEEPREF_CLI=$<TARGET_FILE:deepref>;DEEPREF_SOURCE_DIR=${PROJECT_SOURCE_DIR};DEEPREF_TESTDATA_DIR=${DEEPREF_TESTDATA_DIR};MPLBACKEND=Agg")
endif()
