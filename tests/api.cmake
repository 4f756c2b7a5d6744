# The C API contract and header compliance.
wl_add_test(test_api SOURCES test_api.c LABELS api)

# A C file that only includes the header must build as strict C11; a build failure is the test.
add_library(wl_c_compliance OBJECT c_compliance.c)
target_include_directories(wl_c_compliance PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_compile_options(wl_c_compliance PRIVATE -std=c11 -pedantic -Wall -Wextra -Werror)
add_executable(test_cxx_compliance cxx_compliance.cpp)
target_link_libraries(test_cxx_compliance PRIVATE wavelight::wavelight)
target_compile_options(test_cxx_compliance PRIVATE -Wall -Wextra -pedantic -Werror)
add_test(NAME test_cxx_compliance COMMAND test_cxx_compliance)
set_tests_properties(test_cxx_compliance PROPERTIES LABELS "unit;api")

wl_add_cli_test(cli_devices COMMAND devices EXPECT_OUT "platform: .*\\[0\\]")
wl_add_cli_test(cli_bad_command COMMAND frobnicate EXPECT_RC 2 EXPECT_ERR "unknown command")
wl_add_cli_test(cli_bad_device COMMAND approx x.exr --cube 4 --terms 1 --device nosuchdev EXPECT_RC 1 EXPECT_ERR "nosuchdev")

# The internal program builder is not exported, so this test links the library's objects.
add_executable(test_build_log test_build_log.c $<TARGET_OBJECTS:wavelight>)
target_include_directories(test_build_log PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/include)
target_compile_definitions(test_build_log PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(test_build_log PRIVATE OpenCL::OpenCL PkgConfig::OIIO Threads::Threads m)
wl_target_warnings(test_build_log)
add_test(NAME test_build_log COMMAND test_build_log)
set_tests_properties(test_build_log PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "unit;api")

# The built-in default, small: precompute, relight under each scheme, write the comparison.
wl_add_cli_test(cli_demo LABELS e2e COMMAND demo --size 24 --cube 8 -o demo.png
  EXPECT_OUT "magnitude +1 .*area +4 .*wrote demo.png" EXPECT_FILES demo.png)
