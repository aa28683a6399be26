# `cmake --install` into a temporary prefix, then examples/cpp configured and
# built against that prefix alone (find_package(deepref CONFIG) and pkg-config),
# run on a contract case, and `import deepref` from the installed package
# (tests/install_consumer.sh). Label install.
add_test(NAME install_consumer
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/install_consumer.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          ${DEEPREF_TEST_SCRATCH}/install "${DEEPREF_PYTHON_EXECUTABLE}")
set_tests_properties(install_consumer PROPERTIES LABELS install TIMEOUT 600)
