# Non-linear lighting selection (lib/wavelet/select.c, kernels/wavelet/select.cl) against a scalar reference.
wl_add_test(test_select SOURCES wavelet/test_select.c LABELS select TIMEOUT 600)
