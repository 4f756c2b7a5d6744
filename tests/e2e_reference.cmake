# render --terms all against the brute-force reference (same scene, cube, S, envmap with its
# to_world rotation and scale 0.7): the stored transport times the full lighting must give the
# reference image up to the thresholding (0.0015 per row), half quantization (~2^-11 per entry)
# and, for S > 1, the precompute's one-sub-cell-per-sample estimate at fully covered pixels
# (PRECOMPUTE.md: where V or f change across the footprint, at shadow edges and highlights, it
# differs from the reference's every-sub-cell-per-sample sum; edge pixels take every sub-cell).
# S (1, 2, or A: the default adaptive pattern, where every pixel takes the texel centres, so render
# and reference agree at every pixel up to the thresholding and half quantization), ENV
# (optional: --env image, to check that it keeps the scene's transform).
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(scene ${SRC}/tests/e2e/sphere_cube.xml -D envfile=${DATA}/sun.exr)
set(envarg)
if(ENV)
  set(envarg --env ${DATA}/${ENV})
endif()
e2e_relight(render ${DATA}/T${S}.wlt ${envarg} --terms all -o all.exr)
set(samplearg --samples ${S})
if(S STREQUAL "A")
  set(samplearg) # the default: adaptive, the precompute's rule
endif()
e2e_relight(reference ${scene} ${envarg} --cube 16 ${samplearg} -o ref.exr)
if(S STREQUAL "A")
  # measured 3.8e-4 with the default 8-bit slabs (9.0e-5 at --bits 16): the S = 1 bound;
  # refined pixels, edges included, use one sub-cell (the texel centre) per sample as the
  # reference does
  e2e_diff(d all.exr ref.exr --max-rel-l2 1e-3 --max-mean-rel 2e-4)
elseif(S EQUAL 1)
  # measured 3.4e-4 with the default 8-bit slabs (1.4e-5 for the means); at --bits 16 8.8e-5
  # (1.3e-5), 7.0e-5 of it the half quantization (threshold 0)
  e2e_diff(d all.exr ref.exr --max-rel-l2 1e-3 --max-mean-rel 2e-4)
else()
  # measured 2.3e-3 (1.8e-4 for the means), the same with threshold 0: all of it is the
  # sub-cell sampling at shadow edges and highlights of fully covered pixels
  e2e_diff(d all.exr ref.exr --max-rel-l2 8e-3 --max-mean-rel 1e-3)
endif()
if(ENV)
  # The same lighting without the scene's to_world and scale (rotation 0, scale 1) must not
  # match: --env really keeps the transform, and the bound above can tell the two apart.
  e2e_relight(reference ${scene} -D envangle=0 -D envscale=1 ${envarg} --cube 16
    ${samplearg} -o ref_untransformed.exr)
  e2e_diff(u all.exr ref_untransformed.exr)
  if(NOT u_rel_l2 GREATER 0.05)
    message(FATAL_ERROR "render --env matches the reference without the scene's transform "
      "(rel_l2 ${u_rel_l2}): the transform is not applied")
  endif()
endif()
