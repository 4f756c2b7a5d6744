# relight report / bench end to end on tests/e2e/sphere_cube.xml at 16x16 pixels, cube 8 (384
# wavelet terms), with an SH transport of 25 terms, lit by the e2e_data fixture's sun.exr and
# forest.exr. CASE:
#   report        the whole report: every file there (headline.csv too), no DIR.partial or .npy
#                 left, each CSV with the header, every (method, terms) row and a reference error,
#                 report.md naming every method, the Pareto front, the headline (with the terms
#                 to reach 5% and 1%) and the machine.
#   refusals      a scene whose film is not the transport's; Python that cannot run (no report, the
#                 CSVs kept in DIR.partial); --select sh without T.wlt.sh; -o on a foreign folder.
#   bench_linear  bench --select linear at k = 6 n^2 gives the image of --terms all (error 0), and
#                 fewer linear terms do not; bench --reference adds the error against a reference
#                 of the right size and refuses one of another size.
# Inputs: RELIGHT, SRC, DATA (the fixture), WORK, CASE, PYTHON.
cmake_policy(SET CMP0057 NEW) # if(IN_LIST)
include(${CMAKE_CURRENT_LIST_DIR}/e2e_common.cmake)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(scene ${SRC}/tests/e2e/sphere_cube.xml -D envfile=${DATA}/sun.exr -D res=16)
e2e_relight(precompute ${scene} --cube 8 --samples 1 --sh 25 -o T.wlt) # the fixed pattern: fast

# report_csv_rows(<var> file): the CSV's lines after the header; fails unless the header is the
# sweep's.
function(report_csv_rows var file)
  file(STRINGS ${file} lines)
  list(GET lines 0 header)
  set(want "select,terms,frame_ms,transform_ms,select_ms,relight_ms,image_rel_l2,lighting_rel_l2,nnz_touched,relight_gbps,dense_ratio,env,image_rel_l2_ref")
  if(NOT header STREQUAL want)
    message(FATAL_ERROR "${file}: header\n  ${header}\nis not\n  ${want}")
  endif()
  list(REMOVE_AT lines 0)
  set(${var} "${lines}" PARENT_SCOPE)
endfunction()

# expect_fail(<stderr regex> args...): relight ARGS must exit 1 with stderr matching.
function(expect_fail regex)
  execute_process(COMMAND ${RELIGHT} ${ARGN} WORKING_DIRECTORY ${WORK}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(REPLACE ";" " " cmd "${ARGN}")
  message("$ relight ${cmd}\n${out}${err}")
  if(NOT rc EQUAL 1)
    message(FATAL_ERROR "exit code ${rc}, expected 1")
  endif()
  if(NOT err MATCHES "${regex}")
    message(FATAL_ERROR "stderr does not match: ${regex}")
  endif()
endfunction()

if(CASE STREQUAL "report")
  e2e_relight(report T.wlt --env ${DATA}/sun.exr ${DATA}/forest.exr -o rep --scene ${scene}
    --terms 6,24,96,all --sh-terms 4,9,25 --k 24 --reps 2)
  foreach(f report.md meta.json headline.csv sun.csv forest.csv sun-plots.png forest-plots.png sun-errors.png
      forest-errors.png sun-reference.png sun-magnitude-24.png sun-transport-24.png sun-sh-16.png
      sun-linear-24.png forest-reference.png forest-sh-16.png)
    if(NOT EXISTS ${WORK}/rep/${f})
      message(FATAL_ERROR "the report has no ${f}")
    endif()
  endforeach()
  file(GLOB left ${WORK}/rep.partial ${WORK}/rep/*.npy ${WORK}/rep/*.tmp)
  if(left)
    message(FATAL_ERROR "left behind: ${left}")
  endif()
  foreach(env sun forest)
    report_csv_rows(rows ${WORK}/rep/${env}.csv)
    list(LENGTH rows n)
    if(NOT n EQUAL 19) # 4 wavelet and linear methods x 4 terms + 3 SH
      message(FATAL_ERROR "${env}.csv has ${n} rows, expected 19")
    endif()
    set(seen "")
    foreach(row IN LISTS rows)
      string(REPLACE "," ";" f "${row}")
      list(LENGTH f nf)
      if(NOT nf EQUAL 13)
        message(FATAL_ERROR "${env}.csv: ${nf} fields in \"${row}\"")
      endif()
      list(GET f 0 method)
      list(GET f 1 terms)
      list(GET f 11 name)
      list(GET f 12 err_ref)
      if(NOT name STREQUAL "${env}.exr" OR NOT err_ref MATCHES "^[0-9.e+-]+$")
        message(FATAL_ERROR "${env}.csv: env \"${name}\" or image_rel_l2_ref \"${err_ref}\" in \"${row}\"")
      endif()
      list(APPEND seen "${method}:${terms}")
    endforeach()
    foreach(want magnitude:6 transport:24 area:96 linear:384 sh:4 sh:9 sh:25)
      if(NOT want IN_LIST seen)
        message(FATAL_ERROR "${env}.csv has no row ${want}")
      endif()
    endforeach()
  endforeach()
  file(READ ${WORK}/rep/report.md md)
  foreach(want "wavelets, magnitude" "wavelets, transport-weighted" "wavelets, area-weighted"
      "linear wavelets" "spherical harmonics" "Pareto front" "Headline" "## sun.exr" "## forest.exr"
      "Machine and device" "GB/s" "relight report T.wlt" "sun-errors.png" "sun-sh-16.png"
      "1%: terms, SH / magnitude / transport" "(headline.csv)")
    string(FIND "${md}" "${want}" at)
    if(at LESS 0)
      message(FATAL_ERROR "report.md does not mention \"${want}\"")
    endif()
  endforeach()
elseif(CASE STREQUAL "refusals")
  expect_fail("has a 24x24 film, T.wlt was precomputed at 16x16"
    report T.wlt --env ${DATA}/sun.exr -o r1 --scene ${SRC}/tests/e2e/sphere_cube.xml -D res=24)
  expect_fail("the camera of .* is not the one T.wlt was precomputed with"
    report T.wlt --env ${DATA}/sun.exr -o r1 --scene ${SRC}/tests/e2e/plane.xml -D res=16)
  if(EXISTS ${WORK}/r1 OR EXISTS ${WORK}/r1.partial)
    message(FATAL_ERROR "a refused report left a folder")
  endif()
  # Python that cannot start: the sweep runs, no report, the CSVs stay in r2.partial.
  set(ENV{WAVELIGHT_PYTHON} ${WORK}/no-such-python)
  expect_fail("cannot run Python .*no-such-python.*WAVELIGHT_PYTHON"
    report T.wlt --env ${DATA}/sun.exr -o r2 --terms 6,all --sh-terms 4 --reps 1)
  unset(ENV{WAVELIGHT_PYTHON})
  if(EXISTS ${WORK}/r2 OR NOT EXISTS ${WORK}/r2.partial/sun.csv OR EXISTS ${WORK}/r2.partial/report.md)
    message(FATAL_ERROR "without Python: r2 must be absent and r2.partial hold sun.csv but no report.md")
  endif()
  # A Python without matplotlib (the import made to fail): the same, with the reason named.
  if(PYTHON)
    file(WRITE ${WORK}/bin/python-no-mpl "#!/bin/sh\nexec ${PYTHON} -c \"import sys; sys.modules['matplotlib'] = None; sys.argv = sys.argv[1:]; exec(compile(open(sys.argv[0]).read(), sys.argv[0], 'exec'), {'__name__': '__main__'})\" \"$@\"\n")
    file(CHMOD ${WORK}/bin/python-no-mpl PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
    set(ENV{WAVELIGHT_PYTHON} ${WORK}/bin/python-no-mpl)
    expect_fail("lacks numpy or matplotlib"
      report T.wlt --env ${DATA}/sun.exr -o r3 --terms 6,all --sh-terms 4 --reps 1)
    unset(ENV{WAVELIGHT_PYTHON})
    if(EXISTS ${WORK}/r3 OR NOT EXISTS ${WORK}/r3.partial/sun.csv)
      message(FATAL_ERROR "without matplotlib: r3 must be absent and r3.partial hold sun.csv")
    endif()
  endif()
  # No T.wlt.sh beside U.wlt: sh asked for is an error; by default it is left out.
  file(COPY_FILE ${WORK}/T.wlt ${WORK}/U.wlt)
  file(COPY_FILE ${WORK}/T.wlt.miss ${WORK}/U.wlt.miss)
  expect_fail("--select sh needs the SH transport U.wlt.sh, which is missing"
    bench U.wlt --env ${DATA}/sun.exr --select magnitude,sh --terms 6 --reps 1)
  e2e_relight(bench U.wlt --env ${DATA}/sun.exr --terms 6 --reps 1 --csv u.csv)
  report_csv_rows(rows ${WORK}/u.csv)
  list(LENGTH rows n)
  if(NOT n EQUAL 4) # magnitude, transport, area, linear; no sh
    message(FATAL_ERROR "bench without T.wlt.sh: ${n} rows, expected 4")
  endif()
  expect_fail("stores only 25 SH terms"
    bench T.wlt --env ${DATA}/sun.exr --select sh --sh-terms 36 --reps 1)
  # A folder that is not a report is never replaced.
  file(WRITE ${WORK}/mine/notes.txt "keep")
  expect_fail("holds no report.md"
    report T.wlt --env ${DATA}/sun.exr -o mine --terms 6 --reps 1)
  if(NOT EXISTS ${WORK}/mine/notes.txt)
    message(FATAL_ERROR "report touched a foreign folder")
  endif()
elseif(CASE STREQUAL "bench_linear")
  e2e_relight(bench T.wlt --env ${DATA}/sun.exr --select linear,magnitude --terms 6,96,all
    --reps 1 --csv b.csv)
  report_csv_rows(rows ${WORK}/b.csv)
  set(found 0)
  foreach(row IN LISTS rows)
    string(REPLACE "," ";" f "${row}")
    list(GET f 0 method)
    list(GET f 1 terms)
    list(GET f 6 err)
    if(method STREQUAL "linear" AND terms EQUAL 384)
      if(NOT err EQUAL 0)
        message(FATAL_ERROR "linear at 6 n^2 = 384 terms: image_rel_l2 ${err}, expected exactly 0")
      endif()
      math(EXPR found "${found} + 1")
    elseif(method STREQUAL "linear")
      if(NOT err GREATER 1e-3)
        message(FATAL_ERROR "linear at ${terms} terms: image_rel_l2 ${err}; too small to be an approximation")
      endif()
      math(EXPR found "${found} + 1")
    endif()
  endforeach()
  if(NOT found EQUAL 3)
    message(FATAL_ERROR "expected 3 linear rows, found ${found}")
  endif()
  # --reference: the error against the brute-force image; all terms are within the threshold and
  # half precision of it (e2e_reference measures 8.8e-5 at S = 1), fewer terms are not.
  e2e_relight(reference ${scene} --cube 8 --samples 1 -o ref.exr)
  e2e_relight(bench T.wlt --env ${DATA}/sun.exr --select magnitude --terms 6,all --reps 1
    --reference ref.exr --csv r.csv)
  report_csv_rows(rows ${WORK}/r.csv)
  foreach(row IN LISTS rows)
    string(REPLACE "," ";" f "${row}")
    list(GET f 1 terms)
    list(GET f 12 err_ref)
    if(terms EQUAL 384 AND NOT err_ref LESS 1e-3)
      message(FATAL_ERROR "all terms against the reference: ${err_ref}, expected < 1e-3")
    elseif(terms EQUAL 6 AND NOT err_ref GREATER 1e-2)
      message(FATAL_ERROR "6 terms against the reference: ${err_ref}, expected > 1e-2")
    endif()
  endforeach()
  e2e_relight(reference ${SRC}/tests/e2e/sphere_cube.xml -D envfile=${DATA}/sun.exr -D res=8 --cube 8
    -o small.exr)
  expect_fail("the reference small.exr is 8x8, the transport's image 16x16"
    bench T.wlt --env ${DATA}/sun.exr --terms 6 --reps 1 --reference small.exr)
else()
  message(FATAL_ERROR "unknown CASE ${CASE}")
endif()
