# The triple product (lib/triple_product/, kernels/triple_product/triple.cl; docs/TRIPLE.md).
# Both link the library's objects: the triple product's API is internal (triple.h).
wl_add_internal_test(test_tripling SOURCES triple_product/test_tripling.c LABELS triple)
wl_add_internal_test(test_triple_product SOURCES triple_product/test_triple_product.c
  LABELS triple)
