# relight: the command-line driver, one file per subcommand.
add_executable(relight relight.c cli_util.c cmd_devices.c cmd_env.c cmd_approx.c cmd_demo.c
  cmd_bench_lighting.c)
target_link_libraries(relight PRIVATE wavelight::wavelight m)
wl_target_warnings(relight)
