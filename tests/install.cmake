# Installing the package and consuming it from outside, both through CMake and pkg-config.
add_test(NAME install_consumer COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
  -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install-test
  -DCC=${CMAKE_C_COMPILER} -DSANITIZE=${WL_SANITIZE} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
set_tests_properties(install_consumer PROPERTIES LABELS "install" ENVIRONMENT "${WL_TEST_ENV}")
