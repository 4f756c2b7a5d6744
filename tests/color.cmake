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
if(_wl_mitsuba)
  add_test(NAME mitsuba_color_read
    COMMAND ${WL_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mitsuba/color.py ${_wl_color_dir})
  set_tests_properties(mitsuba_color_read PROPERTIES LABELS "mitsuba;color"
    FIXTURES_REQUIRED color_inputs ENVIRONMENT "${WL_TEST_ENV}")
endif()
if(_wl_mitsuba)
  wl_add_e2e_test(e2e_mitsuba_color SCRIPT e2e_mitsuba_color.cmake LABELS mitsuba color NODATA
    DEFS -DPYTHON=${WL_PYTHON})
endif()
