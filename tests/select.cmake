# Non-linear lighting selection (lib/select.c, kernels/select.cl) against a scalar reference.
wl_add_test(test_select SOURCES test_select.c LABELS select TIMEOUT 600)
