# End-to-end relighting (label e2e): the relight CLI from a Mitsuba XML scene to an image,
# checked against the brute-force reference, closed forms and (label mitsuba, when WL_PYTHON
# can import mitsuba) Mitsuba 3 itself. Images are compared by exr_compare (OpenImageIO, no
# Python). The scripts are tests/e2e_*.cmake; each one's header states its bounds. Setting
# INJECT=scale|rotate on a script's command line (cmake -DINJECT=... -P) injects a deliberate
# error, to check that a comparison can fail.
add_executable(exr_compare support/exr_compare.cpp)
target_link_libraries(exr_compare PRIVATE PkgConfig::OIIO)
wl_target_warnings(exr_compare)

set(_e2e_data ${CMAKE_CURRENT_BINARY_DIR}/e2e-data)
# wl_add_e2e_test(name SCRIPT s [LABELS ...] [SETUP | NODATA] [DEFS -Dx=y ...]): SETUP makes the
# e2e_data fixture, NODATA needs none, the others require it.
function(wl_add_e2e_test name)
  cmake_parse_arguments(T "SETUP;NODATA" "SCRIPT" "LABELS;DEFS" ${ARGN})
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
    -DCOMPARE=$<TARGET_FILE:exr_compare> -DSRC=${PROJECT_SOURCE_DIR} -DDATA=${_e2e_data}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/e2e-${name} ${T_DEFS}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/${T_SCRIPT})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "e2e;${T_LABELS}"
    TIMEOUT 300)
  if(T_SETUP)
    set_tests_properties(${name} PROPERTIES FIXTURES_SETUP e2e_data)
  elseif(NOT T_NODATA)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED e2e_data)
  endif()
endfunction()

wl_add_e2e_test(e2e_data SETUP SCRIPT e2e_data.cmake)
wl_add_e2e_test(e2e_render_vs_reference_s1 SCRIPT e2e_reference.cmake DEFS -DS=1)
wl_add_e2e_test(e2e_render_vs_reference_s2 SCRIPT e2e_reference.cmake DEFS -DS=2)
wl_add_e2e_test(e2e_render_vs_reference_adaptive SCRIPT e2e_reference.cmake DEFS -DS=A)
wl_add_e2e_test(e2e_render_env_keeps_transform SCRIPT e2e_reference.cmake
  DEFS -DS=1 -DENV=forest.exr)
wl_add_e2e_test(e2e_terms_ladder SCRIPT e2e_ladder.cmake DEFS -DLAST_MAX=5e-4)
wl_add_e2e_test(e2e_closed_form SCRIPT e2e_closed_form.cmake)

# Mitsuba 3 agreement: only with a Python that imports mitsuba (tools/setup.sh's .venv).
set(_wl_mitsuba OFF)
if(WL_PYTHON)
  execute_process(COMMAND ${WL_PYTHON} -c "import mitsuba, numpy; mitsuba.set_variant('scalar_rgb')"
    RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
  if(_rc EQUAL 0)
    set(_wl_mitsuba ON)
  else()
    message(STATUS "WL_PYTHON=${WL_PYTHON} cannot import mitsuba: the e2e mitsuba tests are off")
  endif()
endif()
if(_wl_mitsuba)
  foreach(c const hdri adaptive)
    wl_add_e2e_test(e2e_mitsuba_${c} SCRIPT e2e_mitsuba.cmake LABELS mitsuba NODATA
      DEFS -DCASE=${c} -DPYTHON=${WL_PYTHON})
  endforeach()
endif()
# The report's headline scene against Mitsuba (its mesh made by data/make_plant.py).
if(_wl_mitsuba)
  wl_add_e2e_test(e2e_mitsuba_plant SCRIPT e2e_plant.cmake LABELS "mitsuba;real" NODATA
    DEFS -DPYTHON=${WL_PYTHON})
endif()

# relight info names the pixel pattern from the .miss beside the .wlt (the e2e_data files).
wl_add_cli_test(cli_info_pattern_adaptive LABELS precompute e2e
  COMMAND info ${_e2e_data}/TA.wlt
  EXPECT_OUT "pixel samples: adaptive, 2 or all of a 4 x 4 grid \\(tolerance 0.05\\)")
wl_add_cli_test(cli_info_pattern_fixed LABELS precompute e2e
  COMMAND info ${_e2e_data}/T2.wlt EXPECT_OUT "pixel samples: 2 x 2 \\(fixed\\)")
set_tests_properties(cli_info_pattern_adaptive cli_info_pattern_fixed PROPERTIES
  FIXTURES_REQUIRED e2e_data)
