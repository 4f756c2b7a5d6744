# Agreement with Mitsuba 3 (label mitsuba): tests/mitsuba/render.py renders the same XML with
# a direct integrator (scalar_rgb), tests/mitsuba/compare.py compares ours against it.
#  CASE const: sphere_cube_const.xml (constant environment, radiance 1), 32x32, relight
#    reference at cube 16, S 2, against Mitsuba at 512 spp in 8 passes (standard error per
#    pixel). A constant environment is exact in the cubemap, so: image means within 0.5%, and
#    per pixel within 4 sigma of Mitsuba's noise except at silhouettes and contact edges, where
#    our 2x2 pixel samples estimate the footprint coarsely (at most 12% of the pixels).
#  CASE hdri: sphere_cube.xml (data/hdri/sunset.exr, rotated, scale 0.7), 32x32, precompute at
#    cube 64, S 2, render --terms all, against Mitsuba at 256 spp: means within 1%, relative L2
#    after a 3x3 box blur within 4%.
#  CASE adaptive: the same scene and film, precompute with the default (adaptive) pixel pattern
#    at cube 16, render --terms all, against Mitsuba at 2048 spp (4 passes; its own noise is
#    1.7% relative L2): relative L2 without any blur within 3.5% (measured 2.7%; --samples 1
#    gives 12.2% and fails by 3.5x, --samples 2 3.9%, --samples 4 2.2%), means within 1%
#    (measured 0.33%).
# PYTHON, SRC, RELIGHT, WORK, CASE; INJECT as in e2e_common.cmake.
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(M ${SRC}/tests/mitsuba)
e2e_inject_args(inj)
if(CASE STREQUAL "const")
  set(scene ${SRC}/tests/e2e/sphere_cube_const.xml)
  e2e_run(o ${PYTHON} ${M}/render.py ${scene} mitsuba.exr --spp 512 --passes 8 -D res=32)
  e2e_relight(reference ${scene} -D res=32 --cube 16 --samples 2 -o ours.exr)
  e2e_run(o ${PYTHON} ${M}/compare.py ours.exr mitsuba.exr ${inj} --sigma mitsuba-stderr.exr
    --max-mean-rel 0.005 --max-z 4 --max-z-frac 0.12 --blur 1 --max-rel-l2 0.02)
elseif(CASE STREQUAL "hdri")
  set(scene ${SRC}/tests/e2e/sphere_cube.xml)
  e2e_run(o ${PYTHON} ${M}/render.py ${scene} mitsuba.exr --spp 256 --passes 4 -D res=32)
  e2e_relight(precompute ${scene} -D res=32 --cube 64 --samples 2 -o T.wlt)
  e2e_relight(render T.wlt --terms all -o ours.exr)
  e2e_run(o ${PYTHON} ${M}/compare.py ours.exr mitsuba.exr ${inj} --blur 1
    --max-mean-rel 0.01 --max-rel-l2 0.04)
elseif(CASE STREQUAL "adaptive")
  set(scene ${SRC}/tests/e2e/sphere_cube.xml)
  e2e_run(o ${PYTHON} ${M}/render.py ${scene} mitsuba.exr --spp 2048 --passes 4 -D res=32)
  e2e_relight(precompute ${scene} -D res=32 --cube 16 -o T.wlt)
  e2e_relight(render T.wlt --terms all -o ours.exr)
  e2e_run(o ${PYTHON} ${M}/compare.py ours.exr mitsuba.exr ${inj}
    --max-mean-rel 0.01 --max-rel-l2 0.035)
else()
  message(FATAL_ERROR "CASE must be const, hdri or adaptive")
endif()
