# Cubemaps, lat-long import/export and the procedural sky (lib/sphere/cubemap.c, envmap.c, image_io.cpp,
# sky.c) and the relight env command.
wl_add_test(test_cubemap SOURCES sphere/test_cubemap.c LABELS cubemap)
wl_add_test(test_envmap SOURCES sphere/test_envmap.c LABELS cubemap TIMEOUT 300)
wl_add_test(test_image_io SOURCES formats/test_image_io.cpp LABELS cubemap)
# The test writes its own inputs with OpenImageIO (1, 2, 4 and 5 channels).
target_link_libraries(test_image_io PRIVATE PkgConfig::OIIO)

# relight env: inputs made by a setup test, shared through a fixture.
set(WL_ENV_FIXTURE_DIR ${CMAKE_CURRENT_BINARY_DIR}/env-fixture)
file(MAKE_DIRECTORY ${WL_ENV_FIXTURE_DIR})
wl_add_test(make_env_fixture SOURCES sphere/make_env_fixture.c LABELS cubemap ARGS ${WL_ENV_FIXTURE_DIR})
set_tests_properties(make_env_fixture PROPERTIES FIXTURES_SETUP env_inputs)

wl_add_cli_test(cli_env LABELS cubemap
  COMMAND env ${WL_ENV_FIXTURE_DIR}/env-neg.exr --cube 8 -o out.exr
  EXPECT_OUT "env-neg.exr: 64x32, 3 channels, max [0-9.e+]+ -> cube 6x8x8 -> out.exr \\(32x16\\)"
  EXPECT_ERR "relight: warning: .*env-neg.exr: clamped 5 negative values to 0")
set_tests_properties(cli_env PROPERTIES FIXTURES_REQUIRED env_inputs FIXTURES_SETUP env_output)
# Reads what cli_env wrote: the file exists and is a valid 2:1 image.
wl_add_cli_test(cli_env_reads_output LABELS cubemap
  COMMAND env ${CMAKE_CURRENT_BINARY_DIR}/cli-cli_env/out.exr --cube 4 -o again.hdr --width 16
  EXPECT_OUT "out.exr: 32x16, 3 channels.* -> again.hdr \\(16x8\\)")
set_tests_properties(cli_env_reads_output PROPERTIES FIXTURES_REQUIRED env_output)
wl_add_cli_test(cli_env_missing LABELS cubemap
  COMMAND env no-such-env.exr --cube 8 -o out.exr EXPECT_RC 1
  EXPECT_ERR "relight: env: cannot open no-such-env.exr: No such file")
wl_add_cli_test(cli_env_nan LABELS cubemap
  COMMAND env ${WL_ENV_FIXTURE_DIR}/env-nan.exr --cube 4 -o out.exr EXPECT_RC 1
  EXPECT_ERR "env-nan.exr: 2 pixel values are NaN or infinite, the first at pixel \\(x 5, y 3\\)")
wl_add_cli_test(cli_env_nan_clamp LABELS cubemap
  COMMAND env ${WL_ENV_FIXTURE_DIR}/env-nan.exr --cube 4 -o out.exr --clamp
  EXPECT_ERR "replaced 2 NaN/Inf values")
set_tests_properties(cli_env_nan cli_env_nan_clamp PROPERTIES FIXTURES_REQUIRED env_inputs)
wl_add_cli_test(cli_env_bad_cube LABELS cubemap
  COMMAND env x.exr --cube 12 -o out.exr EXPECT_RC 2 EXPECT_ERR "--cube wants a power of two")
wl_add_cli_test(cli_env_no_output LABELS cubemap
  COMMAND env x.exr --cube 8 EXPECT_RC 2 EXPECT_ERR "-o OUT is required")
