# The C API contract and header compliance.
wl_add_test(test_api SOURCES core/test_api.c LABELS api)

# A C file that only includes the header must build as strict C11; a build failure is the test.
add_library(wl_c_compliance OBJECT core/c_compliance.c)
target_include_directories(wl_c_compliance PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_compile_options(wl_c_compliance PRIVATE -std=c11 -pedantic -Wall -Wextra -Werror)
add_executable(test_cxx_compliance core/cxx_compliance.cpp)
target_link_libraries(test_cxx_compliance PRIVATE wavelight::wavelight)
target_compile_options(test_cxx_compliance PRIVATE -Wall -Wextra -pedantic -Werror)
add_test(NAME test_cxx_compliance COMMAND test_cxx_compliance)
set_tests_properties(test_cxx_compliance PROPERTIES LABELS "unit;api")

wl_add_cli_test(cli_devices COMMAND devices EXPECT_OUT "platform: .*\\[0\\]")
wl_add_cli_test(cli_bad_command COMMAND frobnicate EXPECT_RC 2 EXPECT_ERR "unknown command")
wl_add_cli_test(cli_bad_device COMMAND approx x.exr --cube 4 --terms 1 --device nosuchdev EXPECT_RC 1 EXPECT_ERR "nosuchdev")

# The internal program builder is not exported, so this test links the library's objects.
wl_add_internal_test(test_build_log SOURCES core/test_build_log.c LABELS api)

# The built-in default, small: precompute, relight under each scheme, write the comparison.
wl_add_cli_test(cli_demo LABELS e2e COMMAND demo --size 24 --cube 8 -o demo.png
  EXPECT_OUT "magnitude +1 .*area +4 .*wrote demo.png" EXPECT_FILES demo.png)
