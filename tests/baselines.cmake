# Linear lighting baselines (lib/sphere/sh.c, lib/wavelet/linear.c, kernels/sphere/sh.cl): the unit test against double
# references, `relight approx --basis` on the procedural-sky fixture of cubemap.cmake, and the
# error ladder of every basis on that fixture and on the real HDRIs.
wl_add_test(test_sh SOURCES sphere/test_sh.c LABELS sh baselines TIMEOUT 600)
# The SH and linear-wavelet baselines on a transport (lib/double_product/sh_transport.c, WL_SELECT_LINEAR): the
# projection, the ".sh" journal and loader, wl_relight_sh and linear selection, on synthetic rows.
wl_add_internal_test(test_sh_transport SOURCES double_product/test_sh_transport.c LABELS sh baselines TIMEOUT 600)

set(_env ${WL_ENV_FIXTURE_DIR}/env-neg.exr)
set(_sh_tests "")
macro(wl_baseline_cli name)
  wl_add_cli_test(${name} LABELS sh baselines ${ARGN})
  list(APPEND _sh_tests ${name})
endmacro()
wl_baseline_cli(cli_approx_sh COMMAND approx ${_env} --cube 16 --terms 25 --basis sh
  EXPECT_OUT "basis=sh terms=25.lighting_rel_l2=[0-9.e+-]+.?$")
wl_baseline_cli(cli_approx_linear COMMAND approx ${_env} --cube 16 --terms 24 --basis linear-wavelet
  EXPECT_OUT "basis=linear-wavelet terms=24.lighting_rel_l2=[0-9.e+-]+.?$")
# All 6 n^2 linear-wavelet terms are the whole Haar basis: the cubemap comes back (float rounding).
wl_baseline_cli(cli_approx_linear_all COMMAND approx ${_env} --cube 8 --terms 100% --basis linear-wavelet
  EXPECT_OUT "terms=384.lighting_rel_l2=[0-9.]+e-0[6-9].?$")
wl_baseline_cli(cli_approx_wavelet_default COMMAND approx ${_env} --cube 16 --terms 25
  EXPECT_OUT "select=magnitude terms=25 of 1536")
wl_baseline_cli(cli_approx_sh_not_square COMMAND approx ${_env} --cube 16 --terms 10 --basis sh
  EXPECT_RC 2 EXPECT_ERR "--basis sh needs --terms K = L.2, a perfect square from 1 to 1024 .got 10.")
wl_baseline_cli(cli_approx_sh_too_many COMMAND approx ${_env} --cube 16 --terms 1089 --basis sh
  EXPECT_RC 2 EXPECT_ERR "perfect square from 1 to 1024 .got 1089.")
wl_baseline_cli(cli_approx_bad_basis COMMAND approx ${_env} --cube 16 --terms 9 --basis fourier
  EXPECT_RC 2 EXPECT_ERR "--basis must be wavelet, sh or linear-wavelet, not .fourier.")
wl_baseline_cli(cli_approx_sh_select COMMAND approx ${_env} --cube 16 --terms 9 --basis sh --select area
  EXPECT_RC 2 EXPECT_ERR "--select chooses among wavelet terms; it does not apply to --basis sh")
set_tests_properties(${_sh_tests} PROPERTIES FIXTURES_REQUIRED env_inputs)

add_test(NAME baselines_ladder_sky COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
  -DENV=${_env} -DCUBE=16 -DWAVELET_WINS=1 -P ${CMAKE_CURRENT_SOURCE_DIR}/baselines_ladder.cmake)
set_tests_properties(baselines_ladder_sky PROPERTIES LABELS "sh;baselines" ENVIRONMENT "${WL_TEST_ENV}"
  FIXTURES_REQUIRED env_inputs)

# Measured at cube 64 (docs/CONVENTIONS.md): on every one of these HDRIs, sun-lit or lamp-lit,
# 100 non-linear wavelet terms beat 100 SH or linear-wavelet terms by 25% or more.
foreach(h IN LISTS WL_HDRIS)
  add_test(NAME real_baselines_${h} COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
    -DENV=${PROJECT_SOURCE_DIR}/data/hdri/${h}.exr -DCUBE=64 -DWAVELET_WINS=1
    -P ${CMAKE_CURRENT_SOURCE_DIR}/baselines_ladder.cmake)
  set_tests_properties(real_baselines_${h} PROPERTIES LABELS "real" ENVIRONMENT "${WL_TEST_ENV}"
    TIMEOUT 600)
endforeach()
