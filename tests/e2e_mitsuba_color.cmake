# Agreement with Mitsuba 3 under an environment with chromaticities (label mitsuba, color):
# tests/e2e/sphere_cube.xml lit by data/hdri/city.exr (tagged: Rec. 709-like primaries, a D50
# white; rotated, scale 0.7), 32x32, precompute at cube 32, S 2, render --terms all, against
# Mitsuba's direct integrator at 256 spp (tests/mitsuba/render.py): means within 1%, relative L2
# after a 3x3 box blur within 4%. Measured 0.43% and 2.1%; with the tag ignored (the same pixels
# untagged, render --env) 39% and 16%, so the bounds see the conversion.
# PYTHON, SRC, RELIGHT, WORK; INJECT as in e2e_common.cmake.
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(M ${SRC}/tests/mitsuba)
set(city ${SRC}/data/hdri/city.exr)
if(NOT EXISTS "${city}")
  message(FATAL_ERROR "${city} is missing: run data/fetch.sh (tools/setup.sh does)")
endif()
e2e_inject_args(inj)
set(scene ${SRC}/tests/e2e/sphere_cube.xml -D res=32 -D envfile=${city})
e2e_run(o ${PYTHON} ${M}/render.py ${scene} mitsuba.exr --spp 256 --passes 4)
e2e_relight(precompute ${scene} --cube 32 --samples 2 -o T.wlt)
e2e_relight(render T.wlt --terms all -o ours.exr)
e2e_run(o ${PYTHON} ${M}/compare.py ours.exr mitsuba.exr ${inj} --blur 1
  --max-mean-rel 0.01 --max-rel-l2 0.04)
