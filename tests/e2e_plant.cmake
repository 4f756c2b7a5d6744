# The plant scene of the report's headline (data/scenes/plant.xml, label mitsuba, real):
# data/make_plant.py writes the same mesh twice (deterministic, 3690 triangles); then the scene
# with that mesh under data/hdri/sunrise.exr, 32x32, precompute at cube 64, S 2, render --terms
# all, against Mitsuba's direct integrator at 256 spp: image means within 1% (0.44% measured),
# relative L2 after a 3x3 box blur within 5% (3.3% measured; the leaves and the shadow edges
# alias at 2x2 samples per pixel).
# PYTHON, SRC, RELIGHT, WORK; INJECT as in e2e_common.cmake.
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
e2e_run(o ${PYTHON} ${SRC}/data/make_plant.py ${WORK}/plant.ply)
e2e_run(o ${PYTHON} ${SRC}/data/make_plant.py ${WORK}/again.ply)
file(SHA256 ${WORK}/plant.ply a)
file(SHA256 ${WORK}/again.ply b)
if(NOT a STREQUAL b)
  message(FATAL_ERROR "make_plant.py wrote two different meshes")
endif()
file(STRINGS ${WORK}/plant.ply faces LIMIT_COUNT 8 REGEX "^element face ")
if(NOT faces STREQUAL "element face 3690")
  message(FATAL_ERROR "plant.ply: \"${faces}\", expected 3690 triangles")
endif()
e2e_inject_args(inj)
set(scene ${SRC}/data/scenes/plant.xml -D res=32 -D plant=${WORK}/plant.ply
  -D env=${SRC}/data/hdri/sunrise.exr)
e2e_run(o ${PYTHON} ${SRC}/tests/mitsuba/render.py ${scene} mitsuba.exr --spp 256 --passes 4)
e2e_relight(precompute ${scene} --cube 64 --samples 2 -o T.wlt)
e2e_relight(render T.wlt --terms all -o ours.exr)
e2e_run(o ${PYTHON} ${SRC}/tests/mitsuba/compare.py ours.exr mitsuba.exr ${inj} --blur 1
  --max-mean-rel 0.01 --max-rel-l2 0.05)
