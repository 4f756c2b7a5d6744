# The hostile-input fixture (tests/hostile.cmake): a small valid transport of tests/e2e/plane.xml
# (with its .miss and .sh), then tests/hostile/make_hostile.py beside it, then a vertex-mode
# transport of quad_obj.xml whose mesh is swapped for a quad. Variables: RELIGHT, PYTHON, SRC, OUT.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
function(run)
  execute_process(COMMAND ${ARGN} WORKING_DIRECTORY ${OUT} RESULT_VARIABLE rc OUTPUT_VARIABLE out
    ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${ARGN}\nexit ${rc}\n${out}${err}")
  endif()
endfunction()
run(${RELIGHT} precompute ${SRC}/tests/e2e/plane.xml -o plane.wlt --cube 4 --samples 2 -D res=4 --sh 9)
run(${PYTHON} ${SRC}/tests/hostile/make_hostile.py ${OUT} ${OUT}/plane.wlt)
run(${RELIGHT} precompute ${OUT}/quad_obj.xml -o quad_v.wlt --cube 4 --mode vertex)
configure_file(${OUT}/quad.ply ${OUT}/quad_v.wlt.ply COPYONLY)
