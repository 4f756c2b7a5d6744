# Numerical stability on hard cases (docs/STABILITY.md), label "stability". Every test runs twice,
# under PoCL's loopvec and cbs work-group methods (names suffixed _loopvec, _cbs), each with its
# own kernel cache folder, so neither can run binaries the other compiled. (PoCL 3.1 also puts
# the method into its program hash, and the two folders hold different kernel .so files; the
# separate folders do not rely on that.)
set(_stab_env ${WL_TEST_ENV})
list(FILTER _stab_env EXCLUDE REGEX "^POCL_CACHE_DIR=")

# wl_stability_test(name TARGET exe [ARGS ...] [LABELS ...] [TIMEOUT s]): exit code 77 = skipped
# (the real HDRIs are missing: data/fetch.sh).
function(wl_stability_test name)
  cmake_parse_arguments(T "" "TARGET;TIMEOUT" "ARGS;LABELS" ${ARGN})
  foreach(method loopvec cbs)
    set(cache ${PROJECT_BINARY_DIR}/pocl-cache-${method})
    file(MAKE_DIRECTORY ${cache})
    add_test(NAME ${name}_${method} COMMAND ${T_TARGET} ${T_ARGS})
    set_tests_properties(${name}_${method} PROPERTIES
      ENVIRONMENT "${_stab_env};POCL_CACHE_DIR=${cache};POCL_WORK_GROUP_METHOD=${method}"
      LABELS "stability;${T_LABELS}" SKIP_RETURN_CODE 77)
    if(T_TIMEOUT)
      set_tests_properties(${name}_${method} PROPERTIES TIMEOUT ${T_TIMEOUT})
    endif()
  endforeach()
endfunction()

# Lighting: lat-long filter, Haar, selection, reconstruction, importance (cube sizes 1 to 512).
add_executable(test_stability_lighting stability/test_stability_lighting.c)
wl_link_internals(test_stability_lighting)
wl_stability_test(stability_lighting TARGET test_stability_lighting TIMEOUT 900)
wl_stability_test(stability_lighting_real TARGET test_stability_lighting
  ARGS ${PROJECT_SOURCE_DIR}/data/hdri LABELS real TIMEOUT 900)

# Spherical harmonics: projection and reconstruction against the same float table in double.
add_executable(test_stability_sh stability/test_stability_sh.c)
wl_link_internals(test_stability_sh)
wl_stability_test(stability_sh TARGET test_stability_sh TIMEOUT 900)
wl_stability_test(stability_sh_real TARGET test_stability_sh
  ARGS ${PROJECT_SOURCE_DIR}/data/hdri LABELS real TIMEOUT 900)

# Transport: the encoder (threshold, half quantization) and the sparse product, cube sizes 1-16.
add_executable(test_stability_relight stability/test_stability_relight.c)
wl_link_internals(test_stability_relight)
wl_stability_test(stability_relight TARGET test_stability_relight TIMEOUT 900)
wl_stability_test(stability_relight_real TARGET test_stability_relight
  ARGS ${PROJECT_SOURCE_DIR}/data/hdri LABELS real TIMEOUT 900)
