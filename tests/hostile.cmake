# Hostile inputs (docs/RELIABILITY.md, label hostile): each small file that once crashed, hung or
# computed garbage must now be refused by the CLI with exit 1 and a message naming the file and
# the problem, within the test's timeout. The inputs are made by tests/hostile/make_hostile.py in
# a fixture; the fuzz corpora (tests/fuzz) hold them too, replayed through the loaders alone.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(_h ${CMAKE_CURRENT_BINARY_DIR}/hostile)
add_test(NAME hostile_inputs COMMAND ${CMAKE_COMMAND} -DRELIGHT=$<TARGET_FILE:relight>
  -DPYTHON=${Python3_EXECUTABLE} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${_h}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/hostile/make_inputs.cmake)
set_tests_properties(hostile_inputs PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "hostile"
  FIXTURES_SETUP hostile)

# wl_hostile(name "stderr regex" relight args...)
function(wl_hostile name err)
  wl_add_cli_test(hostile_${name} LABELS hostile COMMAND ${ARGN} EXPECT_RC 1 EXPECT_ERR "${err}")
  set_tests_properties(hostile_${name} PROPERTIES FIXTURES_REQUIRED hostile TIMEOUT 120)
endfunction()

set(_pre precompute)
set(_o -o x.wlt --cube 4)
wl_hostile(bomb_memory "bomb_memory.xml:1: .parameter substitution makes an attribute value longer"
  ${_pre} ${_h}/bomb_memory.xml ${_o})
wl_hostile(bomb_time "bomb_time.xml:1: .parameter substitution makes an attribute value longer"
  ${_pre} ${_h}/bomb_time.xml ${_o})
wl_hostile(deep "deep.xml:1: elements are nested more than 64 deep" ${_pre} ${_h}/deep.xml ${_o})
wl_hostile(int_overflow "int_overflow.xml:1: integer \"width\" = 9.22337e.18 .* is out of range"
  ${_pre} ${_h}/int_overflow.xml ${_o})
wl_hostile(camera_offset "camera_offset.xml:1: <sensor>: principal point offset x = 1e.100 is not in"
  ${_pre} ${_h}/camera_offset.xml ${_o})
wl_hostile(camera_far "camera_far.xml:1: <sensor>: camera position 0, 0, 1e.39 is outside"
  ${_pre} ${_h}/camera_far.xml ${_o})
wl_hostile(camera_near "camera_near.xml:1: <sensor>: near_clip 1e.300 is not in"
  ${_pre} ${_h}/camera_near.xml ${_o})
wl_hostile(camera_lookat "camera_lookat.xml:1: invalid <lookat>: origin equals target"
  ${_pre} ${_h}/camera_lookat.xml ${_o})
wl_hostile(sh_terms "k.wlt.sh: META: K is not a square" bench ${_h}/k.wlt --select sh --terms 4)
wl_hostile(miss_nan "nan.wlt.miss: camera: camera-to-world entry 0 is not finite"
  render ${_h}/nan.wlt --terms all -o x.png)
wl_hostile(vertex_quad "quad_v.wlt.ply\" is not one mesh of triangles .1 meshes, 1 faces"
  render ${_h}/quad_v.wlt --terms all -o x.png)
wl_hostile(ply_index "bad_index.ply\": Validation failed: .* is out of range"
  ${_pre} ${_h}/bad_index.xml ${_o})
wl_hostile(ply_empty_faces "empty_faces.ply\": face 0 of mesh 0 has no vertices"
  ${_pre} ${_h}/empty_faces.xml ${_o})
wl_hostile(ply_mangled "mangled.ply\": PLY header: unknown line \"elemeXt vertex 3\""
  ${_pre} ${_h}/mangled.xml ${_o})
wl_hostile(ply_count "huge_count.ply\": its PLY header declares elements needing at least"
  ${_pre} ${_h}/huge_count.xml ${_o})
wl_hostile(exr_size "huge.exr: its header claims 65536x46000 pixels, more than this library reads"
  render ${_h}/plane.wlt --env ${_h}/huge.exr --terms all -o x.png)
