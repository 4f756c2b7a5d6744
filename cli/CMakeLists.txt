# relight: the command-line driver, one file per subcommand.
add_executable(relight relight.c cli_util.c cmd_devices.c cmd_env.c cmd_approx.c cmd_demo.c
  cmd_bench_lighting.c cmd_bench_sh.c cmd_precompute.c cmd_reference.c cmd_info.c
  cmd_render.c cmd_bench.c bench_sweep.c cmd_report.c)
# OpenBLAS times the dense pixel-basis product that relight bench compares against.
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
target_link_libraries(relight PRIVATE wavelight::wavelight PkgConfig::OPENBLAS m)
wl_target_warnings(relight)
# relight report runs tools/report.py (installed under share/wavelight) with $WAVELIGHT_PYTHON,
# else the Python configured here, else python3.
target_compile_definitions(relight PRIVATE "WL_PYTHON_DEFAULT=\"${WL_PYTHON}\""
  "WL_REPORT_SCRIPT_SOURCE=\"${PROJECT_SOURCE_DIR}/tools/report.py\"")
