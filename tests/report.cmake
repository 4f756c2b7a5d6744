# relight report and the sweep it shares with relight bench (cli/bench_sweep.c, tools/report.py):
# the report end to end on the e2e scene (tests/report_e2e.cmake, CASE=report), its refusals
# (CASE=refusals), bench --select linear at k = 6 n^2 against --terms all (CASE=bench_linear), and
# the Python decisions (Pareto front, time to reach an error, the headline) on synthetic numbers.
set(_report_python OFF)
if(WL_PYTHON)
  execute_process(COMMAND ${WL_PYTHON} ${PROJECT_SOURCE_DIR}/tools/report.py --check
    RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
  if(_rc EQUAL 0)
    set(_report_python ON)
  else()
    message(STATUS "WL_PYTHON=${WL_PYTHON} lacks numpy or matplotlib: the report tests that plot are off")
  endif()
endif()

set(_cases refusals bench_linear)
if(_report_python)
  list(APPEND _cases report)
  add_test(NAME report_logic COMMAND ${WL_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_report.py
    ${PROJECT_SOURCE_DIR}/tools ${CMAKE_CURRENT_BINARY_DIR}/report-logic)
  set_tests_properties(report_logic PROPERTIES LABELS "unit;cli;baselines" ENVIRONMENT "${WL_TEST_ENV}")
endif()
foreach(c IN LISTS _cases)
  add_test(NAME cli_report_${c} COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
    -DSRC=${PROJECT_SOURCE_DIR} -DDATA=${_e2e_data} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/report-${c}
    -DCASE=${c} -DPYTHON=${WL_PYTHON} -P ${CMAKE_CURRENT_SOURCE_DIR}/report_e2e.cmake)
  set_tests_properties(cli_report_${c} PROPERTIES LABELS "cli;baselines;e2e" ENVIRONMENT "${WL_TEST_ENV}"
    FIXTURES_REQUIRED e2e_data TIMEOUT 600)
endforeach()
