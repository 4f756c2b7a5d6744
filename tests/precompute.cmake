# Transport precompute and brute-force reference (labels precompute, e2e). test_precompute reads
# the .wlt back through lib/formats/wlt.c (wl_link_formats), since the library does not export its parser.
wl_add_test(test_precompute SOURCES precompute/test_precompute.c
  LABELS precompute e2e TIMEOUT 600)
wl_link_formats(test_precompute)
# The SH baseline through the precompute: the ".sh" companion, its resume, and wl_relight_sh end
# to end against closed forms and the wavelet product (lib/double_product/sh_transport.c).
wl_add_test(test_sh_precompute SOURCES precompute/test_sh_precompute.c LABELS precompute baselines e2e
  TIMEOUT 600)
wl_link_formats(test_sh_precompute) # reads the .sh through its parser

set(_e2e @SRC@/tests/e2e)
wl_add_cli_test(cli_precompute_plane LABELS precompute e2e
  COMMAND precompute ${_e2e}/plane.xml -o p.wlt --cube 8 --samples 2 -D res=4
  EXPECT_OUT "16 rows \\(0 resumed\\).*occlusion rays/s")
wl_add_cli_test(cli_precompute_sh LABELS precompute baselines e2e
  COMMAND precompute ${_e2e}/plane.xml -o p.wlt --cube 8 -D res=4 --sh 9
  EXPECT_OUT "16 rows \\(0 resumed\\).* \\+ p.wlt.sh \\(9 SH terms per row\\)" EXPECT_FILES p.wlt p.wlt.sh)
wl_add_cli_test(cli_precompute_sh_not_square LABELS precompute baselines e2e
  COMMAND precompute ${_e2e}/plane.xml -o x.wlt --sh 10 EXPECT_RC 2
  EXPECT_ERR "--sh wants K = L.2, a perfect square from 1 to 1024 .got .10..")
wl_add_cli_test(cli_precompute_sh_too_many LABELS precompute baselines e2e
  COMMAND precompute ${_e2e}/plane.xml -o x.wlt --sh 1089 EXPECT_RC 2 EXPECT_ERR "perfect square from 1 to 1024")
wl_add_cli_test(cli_precompute_vertex LABELS precompute e2e
  COMMAND precompute ${_e2e}/plane.xml -o v.wlt --cube 4 --mode vertex EXPECT_OUT "4 rows")
wl_add_cli_test(cli_precompute_bench_rays LABELS precompute e2e
  COMMAND precompute ${_e2e}/plane.xml -o b.wlt --cube 8 -D size=1 --bench-rays
  EXPECT_OUT "bench-rays: precompute [0-9.e+]+ rays/s .*raw rtcOccluded1 loop [0-9.e+]+ rays/s")
wl_add_cli_test(cli_reference_plane LABELS precompute e2e
  COMMAND reference ${_e2e}/plane.xml --cube 8 --samples 2 -o r.exr -D res=4 EXPECT_OUT "4x4.*r.exr")
wl_add_cli_test(cli_precompute_no_shapes LABELS precompute e2e
  COMMAND precompute ${_e2e}/no_shapes.xml -o x.wlt EXPECT_RC 1 EXPECT_ERR "no <shape>")
wl_add_cli_test(cli_precompute_rgb_fresnel LABELS precompute e2e
  COMMAND precompute ${_e2e}/gold_rgb.xml -o x.wlt EXPECT_RC 1
  EXPECT_ERR "material \"gold\".*does not factor")
wl_add_cli_test(cli_precompute_bad_cube LABELS precompute e2e
  COMMAND precompute ${_e2e}/plane.xml -o x.wlt --cube 3 EXPECT_RC 2 EXPECT_ERR "--cube wants")
wl_add_cli_test(cli_precompute_bad_bits LABELS precompute e2e
  COMMAND precompute ${_e2e}/plane.xml -o x.wlt --bits 4 EXPECT_RC 2 EXPECT_ERR "--bits wants 8 or 16")
wl_add_cli_test(cli_precompute_adaptive LABELS precompute e2e
  COMMAND precompute ${_e2e}/aa_shadow.xml -o a.wlt --cube 4 --aa-tolerance 0.05 -D res=8
  EXPECT_OUT "adaptive samples -> .*adaptive \\(tolerance 0.05\\): [0-9]+ pixels from 2 of 4x4 samples, [0-9]+ refined to all 16; [1-9][0-9]* edge pixels")
wl_add_cli_test(cli_precompute_samples_and_aa LABELS precompute e2e
  COMMAND precompute ${_e2e}/plane.xml -o x.wlt --samples 2 --aa-max 3 EXPECT_RC 2
  EXPECT_ERR "give one or the other")
wl_add_cli_test(cli_reference_bad_aa LABELS precompute e2e
  COMMAND reference ${_e2e}/plane.xml -o x.exr --cube 4 --aa-max 1 EXPECT_RC 2 EXPECT_ERR "--aa-max wants 2 to 8")
wl_add_cli_test(cli_reference_bad_cube LABELS precompute e2e
  COMMAND reference ${_e2e}/plane.xml -o x.exr --cube 0 EXPECT_RC 2 EXPECT_ERR "--cube wants")
