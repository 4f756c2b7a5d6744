# Haar wavelet transform (lib/wavelet/haar.c, kernels/wavelet/haar.cl).
wl_add_test(test_haar SOURCES wavelet/test_haar.c LABELS haar)

# The internal strided entry points are not exported, so this test links the library's objects.
wl_add_internal_test(test_haar_strided SOURCES wavelet/test_haar_strided.c LABELS haar)
