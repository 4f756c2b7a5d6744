# Haar wavelet transform (lib/haar.c, kernels/haar.cl).
wl_add_test(test_haar SOURCES test_haar.c LABELS haar)

# The internal strided entry points are not exported, so this test links the library's objects.
add_executable(test_haar_strided test_haar_strided.c $<TARGET_OBJECTS:wavelight>)
target_include_directories(test_haar_strided PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/include)
target_compile_definitions(test_haar_strided PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(test_haar_strided PRIVATE OpenCL::OpenCL PkgConfig::OIIO Threads::Threads m)
wl_target_warnings(test_haar_strided)
add_test(NAME test_haar_strided COMMAND test_haar_strided)
set_tests_properties(test_haar_strided PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "unit;haar")
