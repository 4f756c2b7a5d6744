# Fixture e2e_data: the inputs the render tests share, made once per ctest run in DATA:
#   sun.exr, forest.exr  data/hdri/{sunset,forest}.exr filtered to a 6x32x32 cubemap and written
#                        back as 128x64 lat-long (relight env): small HDRIs, so the env filter
#                        of every render and reference costs little; sunset keeps a sun.
#   T1.wlt, T2.wlt       tests/e2e/sphere_cube.xml lit by sun.exr, cube 16, S = 1 and S = 2,
#                        the default threshold (0.0015).
#   TA.wlt               the same with the default (adaptive) pixel pattern.
set(WORK ${DATA})
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${DATA})
file(MAKE_DIRECTORY ${DATA})
e2e_relight(env ${SRC}/data/hdri/sunset.exr --cube 32 -o sun.exr)
e2e_relight(env ${SRC}/data/hdri/forest.exr --cube 32 -o forest.exr)
foreach(s 1 2)
  e2e_relight(precompute ${SRC}/tests/e2e/sphere_cube.xml -D envfile=${DATA}/sun.exr
    --cube 16 --samples ${s} -o T${s}.wlt)
endforeach()
e2e_relight(precompute ${SRC}/tests/e2e/sphere_cube.xml -D envfile=${DATA}/sun.exr
  --cube 16 -o TA.wlt)
