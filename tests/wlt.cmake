# The .wlt transport file, its encoder and the relighting kernels (lib/formats/wlt.c, lib/wavelet/encode.c,
# lib/double_product/transport.c, kernels/double_product/sparse_product.cl). The writer is internal, so these tests link the library's
# objects; the loader's fuzz corpus is replayed by a plain driver built with sanitizers.
wl_add_internal_test(test_wlt SOURCES formats/test_wlt.c LABELS wlt)
wl_add_internal_test(test_relight SOURCES double_product/test_relight.c LABELS wlt TIMEOUT 900)

# Relight timing on a synthetic transport (not a test: run it by hand, see docs/TRANSPORT.md).
add_executable(bench_relight_synthetic double_product/bench_relight_synthetic.c)
wl_link_internals(bench_relight_synthetic)
# The same coefficients in another slab rule or tile size (a layout measurement, run by hand).
add_executable(wlt_retile formats/wlt_retile.c)
wl_link_internals(wlt_retile)

include(fuzz/fuzz.cmake)
