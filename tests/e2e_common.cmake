# Helpers for the tests/e2e_*.cmake scripts (run with cmake -P from tests/e2e.cmake).
# Inputs every script gets: RELIGHT (the driver), COMPARE (exr_compare), SRC (source tree),
# WORK (a scratch folder, or the shared one of the e2e_data fixture), DATA (that fixture's
# folder). INJECT (optional, for checking that a test can fail): "scale" multiplies every
# image under test by 1.05, "rotate" turns it by 90 degrees before each comparison.

# e2e_run(<output var> cmd args...): runs a command in WORK, echoes it and its output, fails the
# test on a nonzero exit code; the output var gets stdout.
function(e2e_run var)
  execute_process(COMMAND ${ARGN} WORKING_DIRECTORY ${WORK}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(REPLACE ";" " " cmd "${ARGN}")
  message("$ ${cmd}\n${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "exit code ${rc}: ${cmd}")
  endif()
  set(${var} "${out}" PARENT_SCOPE)
endfunction()

# e2e_relight(args...): relight ARGS in WORK.
function(e2e_relight)
  e2e_run(out ${RELIGHT} ${ARGN})
endfunction()

# e2e_inject_args(<var>): the options that make a comparison apply INJECT to its first image
# (exr_compare diff and tests/mitsuba/compare.py spell them alike); empty without INJECT.
function(e2e_inject_args var)
  set(inj)
  if(INJECT STREQUAL "scale")
    set(inj --scale-a 1.05)
  elseif(INJECT STREQUAL "rotate")
    set(inj --rotate-a)
  endif()
  set(${var} ${inj} PARENT_SCOPE)
endfunction()

# e2e_diff(<prefix> A B [exr_compare diff options]): compares A against B; sets <prefix>_rel_l2,
# <prefix>_max_abs and <prefix>_mean_rel. Fails the test when a bound given in the options fails.
function(e2e_diff prefix a b)
  e2e_inject_args(inj)
  e2e_run(out ${COMPARE} diff ${a} ${b} ${inj} ${ARGN})
  foreach(m rel_l2 max_abs mean_rel)
    if(NOT out MATCHES "${m}=([^ ]+)")
      message(FATAL_ERROR "no ${m} in the output of exr_compare")
    endif()
    set(${prefix}_${m} ${CMAKE_MATCH_1} PARENT_SCOPE)
  endforeach()
endfunction()
