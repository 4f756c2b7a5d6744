# The ctest suite. Every test runs on the default OpenCL device (PoCL in CI) with a PoCL kernel
# cache inside the build tree. Each area registers its tests in its own tests/<area>.cmake.
set(WL_POCL_CACHE ${PROJECT_BINARY_DIR}/pocl-cache)
file(MAKE_DIRECTORY ${WL_POCL_CACHE})
set(WL_TEST_ENV "POCL_CACHE_DIR=${WL_POCL_CACHE}" "WL_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "WL_BINARY_DIR=${PROJECT_BINARY_DIR}"
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0")

# wl_add_test(name SOURCES a.c ... [LABELS l ...] [ARGS ...])
# Builds tests/<sources> into an executable linked with the library and the test helpers.
function(wl_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LABELS;ARGS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE wavelight::wavelight m)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  wl_target_warnings(${name})
  add_test(NAME ${name} COMMAND ${name} ${T_ARGS})
  set(labels unit ${T_LABELS})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "${labels}")
  if(T_TIMEOUT)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

# wl_link_formats(target): builds target with the I/O layer and the format parsers alone
# (wavelight_formats: no OpenCL, no device), for tests and harnesses of file formats.
function(wl_link_formats target)
  target_sources(${target} PRIVATE $<TARGET_OBJECTS:wavelight_formats>)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support
    ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/kernels ${PROJECT_SOURCE_DIR}/include)
  target_compile_definitions(${target} PRIVATE CL_TARGET_OPENCL_VERSION=120)
  target_link_libraries(${target} PRIVATE OpenCL::OpenCL Threads::Threads m)
endfunction()

# wl_link_internals(target): builds target with the library's objects instead of linking the
# shared library, so that it reaches internal entry points (lib/*.h) the library does not export.
function(wl_link_internals target)
  target_sources(${target} PRIVATE $<TARGET_OBJECTS:wavelight> $<TARGET_OBJECTS:wavelight_formats>)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support
    ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/kernels ${PROJECT_SOURCE_DIR}/include)
  target_compile_definitions(${target} PRIVATE CL_TARGET_OPENCL_VERSION=120)
  target_link_libraries(${target} PRIVATE OpenCL::OpenCL PkgConfig::OIIO Threads::Threads m)
  wl_target_warnings(${target})
endfunction()

# wl_add_internal_test(name SOURCES a.c ... [LABELS l ...] [TIMEOUT s]): a test of internals.
function(wl_add_internal_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  wl_link_internals(${name})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "unit;${T_LABELS}")
  if(T_TIMEOUT)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

# wl_add_cli_test(name [LABELS ...] COMMAND args...): runs the relight driver through
# tests/run_cli.cmake, which also checks its exit code, output and files (see that script).
function(wl_add_cli_test name)
  cmake_parse_arguments(T "" "EXPECT_RC;EXPECT_OUT;EXPECT_ERR" "LABELS;COMMAND;EXPECT_FILES" ${ARGN})
  if(NOT DEFINED T_EXPECT_RC)
    set(T_EXPECT_RC 0)
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
    "-DARGS=${T_COMMAND}" -DEXPECT_RC=${T_EXPECT_RC} "-DEXPECT_OUT=${T_EXPECT_OUT}"
    "-DEXPECT_ERR=${T_EXPECT_ERR}" "-DEXPECT_FILES=${T_EXPECT_FILES}" -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR}/cli-${name}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli.cmake)
  set(labels cli ${T_LABELS})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "${labels}")
endfunction()

include(api.cmake)
include(cubemap.cmake)
include(haar.cmake)
include(select.cmake)
include(real.cmake)
include(install.cmake)
include(scene.cmake)
include(formats.cmake)
include(wlt.cmake)
include(baselines.cmake)
include(precompute.cmake)
include(e2e.cmake)
include(color.cmake) # after e2e.cmake: it needs _wl_mitsuba and wl_add_e2e_test
include(vertex.cmake)
include(report.cmake)
include(stability.cmake)
include(hostile.cmake)
include(triple.cmake)
