# The .wlt transport file, its encoder and the relighting kernels (lib/wlt.c, lib/encode.c,
# lib/relight.c, kernels/relight.cl). The writer is internal, so these tests link the library's
# objects; the loader's fuzz corpus is replayed by a plain driver built with sanitizers.
function(wl_add_wlt_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:wavelight>)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/include)
  target_compile_definitions(${name} PRIVATE CL_TARGET_OPENCL_VERSION=120)
  target_link_libraries(${name} PRIVATE OpenCL::OpenCL PkgConfig::OIIO Threads::Threads m)
  wl_target_warnings(${name})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "unit;wlt")
  if(T_TIMEOUT)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

wl_add_wlt_test(test_wlt SOURCES test_wlt.c)
wl_add_wlt_test(test_relight SOURCES test_relight.c TIMEOUT 900)

# Relight timing on a synthetic transport (not a test: run it by hand, see docs/TRANSPORT.md).
add_executable(bench_relight_synthetic bench_relight_synthetic.c $<TARGET_OBJECTS:wavelight>)
target_include_directories(bench_relight_synthetic PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/include)
target_compile_definitions(bench_relight_synthetic PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(bench_relight_synthetic PRIVATE OpenCL::OpenCL PkgConfig::OIIO
  Threads::Threads m)
wl_target_warnings(bench_relight_synthetic)

include(fuzz/fuzz.cmake)
