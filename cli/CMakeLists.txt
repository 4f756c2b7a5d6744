# relight: the command-line driver, one file per subcommand.
# main.c dispatches to commands/cmd_*.c; cli_util.c is the shared argument, device and progress
# code; bench_sweep.c is the speed-against-error sweep that bench and report share.
add_executable(relight main.c cli_util.c bench_sweep.c
  commands/cmd_devices.c commands/cmd_env.c commands/cmd_approx.c commands/cmd_demo.c
  commands/cmd_bench_lighting.c commands/cmd_bench_sh.c commands/cmd_precompute.c
  commands/cmd_reference.c commands/cmd_info.c commands/cmd_render.c commands/cmd_bench.c
  commands/cmd_report.c)
target_include_directories(relight PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# OpenBLAS times the dense pixel-basis product that relight bench compares against.
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
target_link_libraries(relight PRIVATE wavelight::wavelight PkgConfig::OPENBLAS m)
wl_target_warnings(relight)
# relight report runs tools/report.py (installed under share/wavelight) with $WAVELIGHT_PYTHON,
# else the Python configured here, else python3.
target_compile_definitions(relight PRIVATE "WL_PYTHON_DEFAULT=\"${WL_PYTHON}\""
  "WL_REPORT_SCRIPT_SOURCE=\"${PROJECT_SOURCE_DIR}/tools/report.py\"")
