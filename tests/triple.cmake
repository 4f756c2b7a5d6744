# The triple product (lib/triple_product/, kernels/triple_product/triple.cl; docs/TRIPLE.md).
# Both link the library's objects: the triple product's API is internal (triple.h).
wl_add_internal_test(test_tripling SOURCES triple_product/test_tripling.c LABELS triple)
wl_add_internal_test(test_triple_product SOURCES triple_product/test_triple_product.c
  LABELS triple)

# The kernel again under each of PoCL's work-group methods, each with its own kernel cache folder,
# as tests/stability.cmake runs its tests (the plain run above takes PoCL's default).
set(_triple_env ${WL_TEST_ENV})
list(FILTER _triple_env EXCLUDE REGEX "^POCL_CACHE_DIR=")
foreach(method loopvec cbs)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/pocl-cache-${method})
  add_test(NAME test_triple_product_${method} COMMAND test_triple_product)
  set_tests_properties(test_triple_product_${method} PROPERTIES
    ENVIRONMENT "${_triple_env};POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl-cache-${method};POCL_WORK_GROUP_METHOD=${method}"
    LABELS "unit;triple")
endforeach()

# Private timing of the kernel on synthetic lists (not a test: no timed tests).
add_executable(bench_triple_synthetic triple_product/bench_triple_synthetic.c)
wl_link_internals(bench_triple_synthetic)
