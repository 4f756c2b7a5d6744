# Real-data cases (label "real") on the Blender HDRIs that data/fetch.sh extracts.
set(WL_HDRIS city courtyard forest interior night studio sunrise sunset)
foreach(h IN LISTS WL_HDRIS)
  add_test(NAME real_lighting_${h} COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
    -DHDRI=${PROJECT_SOURCE_DIR}/data/hdri/${h}.exr -DCUBE=64
    -P ${CMAKE_CURRENT_SOURCE_DIR}/real_lighting.cmake)
  set_tests_properties(real_lighting_${h} PROPERTIES LABELS "real" ENVIRONMENT "${WL_TEST_ENV}")
endforeach()
# Lossy EXR codecs leave negative values in real HDRIs; they are clamped and counted.
wl_add_cli_test(real_interior_negatives LABELS real
  COMMAND approx @SRC@/data/hdri/interior.exr --cube 16 --terms 10
  EXPECT_ERR "warning: .*interior.exr: clamped [0-9]+ negative values to 0")
