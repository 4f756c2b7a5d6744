# Colour-managed images (lib/formats/image_io.cpp; docs/CONVENTIONS.md, "Colour"), label color:
#  test_color          synthetic EXRs with chromaticities (AP0 / D60, Rec. 2020 / D50 in half,
#                      CIE XYZ, Rec. 709 within and beyond Mitsuba's tolerance, degenerate)
#                      against published matrices; leaves them and our readings in color-inputs/
#  real_color_city     data/hdri/city.exr: its tag, and its mean as Mitsuba 3 reads it
#  mitsuba_color_read  (label mitsuba) Mitsuba 3 reads test_color's files as we do, to float
#                      precision, both as a Bitmap and as an envmap's texture
#  e2e_mitsuba_color   (label mitsuba) a scene under city.exr, precompute + render --terms all,
#                      against Mitsuba (tests/e2e_mitsuba_color.cmake)
set(_wl_color_dir ${CMAKE_CURRENT_BINARY_DIR}/color-inputs)
wl_add_test(test_color SOURCES formats/test_color.cpp LABELS cubemap color ARGS ${_wl_color_dir})
target_link_libraries(test_color PRIVATE PkgConfig::OIIO)
set_tests_properties(test_color PROPERTIES FIXTURES_SETUP color_inputs)
add_test(NAME real_color_city COMMAND test_color --city ${PROJECT_SOURCE_DIR}/data/hdri/city.exr)
set_tests_properties(real_color_city PROPERTIES LABELS "real;color" ENVIRONMENT "${WL_TEST_ENV}")
# relight env says what it did: the AP0 file's tag and matrix, and an untagged file as stored.
wl_add_cli_test(cli_env_color LABELS cubemap color
  COMMAND env ${_wl_color_dir}/ap0.exr --cube 4 -o out.exr
  EXPECT_OUT "colour: linear, chromaticities red 0.7347 0.2653, green 0.0000 1.0000, blue 0.0001 -0.0770, white 0.3217 0.3377 -> Rec. 709 / D65 by XYZ, no white-point adaptation \\(as Mitsuba 3\\), matrix \\[2.558386 -1.119470 -0.391812; -0.277986 1.366016 -0.093487; -0.017171 -0.148529 1.081018\\]")
wl_add_cli_test(cli_env_color_none LABELS cubemap color
  COMMAND env ${_wl_color_dir}/untagged.exr --cube 4 -o out.exr
  EXPECT_OUT "colour: linear, no chromaticities -> working space \\(Rec. 709 / D65\\) as stored")
set_tests_properties(cli_env_color cli_env_color_none PROPERTIES FIXTURES_REQUIRED color_inputs)
if(_wl_mitsuba)
  add_test(NAME mitsuba_color_read
    COMMAND ${WL_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mitsuba/color.py ${_wl_color_dir})
  set_tests_properties(mitsuba_color_read PROPERTIES LABELS "mitsuba;color"
    FIXTURES_REQUIRED color_inputs ENVIRONMENT "${WL_TEST_ENV}")
  wl_add_e2e_test(e2e_mitsuba_color SCRIPT e2e_mitsuba_color.cmake LABELS mitsuba color NODATA
    DEFS -DPYTHON=${WL_PYTHON})
endif()
