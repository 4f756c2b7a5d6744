# Closed-form scenes through the CLI (precompute + render --terms all, and the reference):
#  1. tests/e2e/plane.xml with albedo 1 under a constant environment of radiance 1: a diffuse
#     plane that sees the whole upper hemisphere unoccluded has radiance albedo x L = 1 at every
#     pixel (the view is covered by the plane), within 1e-3;
#  2. albedo 0.5 under radiance 2, the camera moved over the plane's edge (-D ox=10): the plane
#     half is 0.5 x 2 = 1 and the background half is the environment, 2 (within 1e-3);
#  3. tests/e2e/closed_box.xml (camera inside a closed cube) under the sun HDRI: black.
# render lights with --env images made by exr_compare write-const (a .wlt of a `constant` emitter
# also records its radiance, so render works without --env: tests/vertex.cmake checks that).
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(f 1)
if(INJECT STREQUAL "scale")
  set(f 1.05)  # the expected values off by 5%
endif()
e2e_run(o ${COMPARE} write-const one.exr 64 32 1 1 1)
e2e_run(o ${COMPARE} write-const two.exr 64 32 2 2 2)
set(plane ${SRC}/tests/e2e/plane.xml -D res=16)

# 1. white plane
e2e_relight(precompute ${plane} -D albedo=1 --cube 16 --samples 2 -o white.wlt)
e2e_relight(render white.wlt --env one.exr --terms all -o white.exr)
e2e_relight(reference ${plane} -D albedo=1 -D radiance=1 --cube 16 --samples 2 -o white_ref.exr)
foreach(img white.exr white_ref.exr)
  e2e_run(o ${COMPARE} const ${img} ${f} ${f} ${f} 1e-3)
endforeach()

# 2. the plane edge x = 10 falls between columns 7 and 8: columns 0..7 plane, 8..15 background
e2e_relight(precompute ${plane} -D albedo=0.5 -D ox=10 --cube 16 --samples 2 -o edge.wlt)
e2e_relight(render edge.wlt --env two.exr --terms all -o edge.exr)
e2e_relight(reference ${plane} -D albedo=0.5 -D ox=10 -D radiance=2 --cube 16 --samples 2
  -o edge_ref.exr)
foreach(img edge.exr edge_ref.exr)
  e2e_run(o ${COMPARE} const ${img} ${f} ${f} ${f} 1e-3 --crop 0 0 8 16)
  e2e_run(o ${COMPARE} const ${img} 2 2 2 1e-3 --crop 8 0 16 16)
endforeach()

# 3. closed box: every row is zero, whatever the lighting
e2e_relight(precompute ${SRC}/tests/e2e/closed_box.xml --cube 8 --samples 2 -o box.wlt)
e2e_relight(render box.wlt --env ${DATA}/sun.exr --terms all -o box.exr)
e2e_run(o ${COMPARE} const box.exr 0 0 0 0)
