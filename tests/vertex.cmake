# Vertex mode end to end (labels precompute, e2e): test_vertex renders relit meshes through the
# library (tests/double_product/test_vertex.c); the CLI tests precompute tests/e2e/vertex_sphere.xml in vertex
# mode and tests/e2e/sphere_cube_const.xml in image mode once (fixture vertex_wlt), render the
# first to a PLY and to images, the second without --env, and show the errors.
wl_add_test(test_vertex SOURCES double_product/test_vertex.c ${PROJECT_SOURCE_DIR}/lib/formats/wlt.c
  ${PROJECT_SOURCE_DIR}/lib/scene/camera.c
  LABELS precompute e2e TIMEOUT 600)
target_include_directories(test_vertex PRIVATE ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/kernels)
target_link_libraries(test_vertex PRIVATE Threads::Threads)

set(_e2e @SRC@/tests/e2e)
set(_vwlt ${CMAKE_CURRENT_BINARY_DIR}/cli-cli_vertex_precompute/v.wlt)
set(_iwlt ${CMAKE_CURRENT_BINARY_DIR}/cli-cli_vertex_precompute_image/i.wlt)
wl_add_cli_test(cli_vertex_precompute LABELS precompute e2e
  COMMAND precompute ${_e2e}/vertex_sphere.xml --mode vertex --cube 8 -o v.wlt
  EXPECT_OUT "[0-9]+ rows" EXPECT_FILES v.wlt v.wlt.ply)
wl_add_cli_test(cli_vertex_precompute_image LABELS precompute e2e
  COMMAND precompute ${_e2e}/sphere_cube_const.xml --cube 8 -D res=8 -o i.wlt
  EXPECT_FILES i.wlt i.wlt.miss)
set_tests_properties(cli_vertex_precompute cli_vertex_precompute_image PROPERTIES
  FIXTURES_SETUP vertex_wlt)
# Both scenes have a constant emitter: the file records it, so no --env.
wl_add_cli_test(cli_vertex_render_ply LABELS precompute e2e
  COMMAND render ${_vwlt} --terms all -o relit.ply
  EXPECT_OUT "rendered relit.ply: [0-9]+ vertices with float linear RGB colours" EXPECT_FILES relit.ply)
wl_add_cli_test(cli_vertex_render_ply_srgb8 LABELS precompute e2e
  COMMAND render ${_vwlt} --terms 10% --ply-colors srgb8 --exposure 1 -o relit8.ply
  EXPECT_OUT "8-bit sRGB colours" EXPECT_FILES relit8.ply)
wl_add_cli_test(cli_vertex_render_png LABELS precompute e2e
  COMMAND render ${_vwlt} --terms all -o relit.png
  EXPECT_OUT "rendered relit.png: 40x30 from [0-9]+ vertices \\(2x2 samples/pixel\\)"
  EXPECT_FILES relit.png)
wl_add_cli_test(cli_vertex_render_size LABELS precompute e2e
  COMMAND render ${_vwlt} --terms all --size 64x32 --samples 3 -o wide.exr
  EXPECT_OUT "rendered wide.exr: 64x32 .*\\(3x3 samples/pixel\\)" EXPECT_FILES wide.exr)
wl_add_cli_test(cli_vertex_render_image_to_ply LABELS precompute e2e
  COMMAND render ${_iwlt} --terms all -o x.ply EXPECT_RC 2
  EXPECT_ERR "i.wlt is an image-mode transport: -o OUT.ply needs a vertex-mode one")
wl_add_cli_test(cli_vertex_render_bad_size LABELS precompute e2e
  COMMAND render ${_vwlt} --terms all --size 64 -o x.png EXPECT_RC 2 EXPECT_ERR "--size wants WxH")
wl_add_cli_test(cli_render_constant_no_env LABELS precompute e2e
  COMMAND render ${_iwlt} --terms all -o const.exr EXPECT_OUT "rendered const.exr: 8x8"
  EXPECT_FILES const.exr)
wl_add_cli_test(cli_vertex_info LABELS precompute e2e
  COMMAND info ${_vwlt} EXPECT_OUT "film 40 x 30.*fov_x 40 degrees.*constant radiance 1, 1, 1")
set_tests_properties(cli_vertex_render_ply cli_vertex_render_ply_srgb8 cli_vertex_render_png
  cli_vertex_render_size cli_vertex_render_image_to_ply cli_vertex_render_bad_size
  cli_render_constant_no_env cli_vertex_info PROPERTIES FIXTURES_REQUIRED vertex_wlt)
