/* The internal cl_mem entry points of lib/wavelet/haar.c that other modules use: strided (interleaved
 * RGB) input and output against the planar public path, and their argument checks. Linked with
 * the library's object files, since these symbols are not exported. */
#include <string.h>

#include "core/wl_internal.h"
#include "wl_test.h"

static void test_interleaved(wl_context ctx, unsigned n)
{
    const size_t texels = 6 * (size_t)n * n, len = 3 * texels, bytes = len * sizeof(float);
    float *rgb = malloc(bytes), *planar = malloc(bytes), *got = malloc(bytes);
    unsigned long long st = 42 + n;
    for (size_t i = 0; i < len; i++) rgb[i] = (float)(wl_test_rand(&st) * 8.0 - 2.0);
    for (size_t t = 0; t < texels; t++)
        for (int c = 0; c < 3; c++) planar[c * texels + t] = rgb[t * 3 + c];
    CHECK_OK(ctx, wl_haar_forward(ctx, n, 3, planar)); /* now planar coefficients */

    wl_buffer in, out, back;
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &in));
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &out));
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &back));
    CHECK_OK(ctx, wl_buffer_write(in, 0, bytes, rgb));
    CHECK_OK(ctx, wl_haar_forward_mem(ctx, n, 3, in->mem, 1, 3, out->mem));
    CHECK_OK(ctx, wl_buffer_read(out, 0, bytes, got));
    CHECK(memcmp(got, planar, bytes) == 0); /* same arithmetic, only the loads differ */

    /* Inverse straight back to interleaved RGB. */
    CHECK_OK(ctx, wl_haar_inverse_mem(ctx, n, 3, out->mem, back->mem, 1, 3));
    CHECK_OK(ctx, wl_buffer_read(back, 0, bytes, got));
    double e = 0, r = 0;
    for (size_t i = 0; i < len; i++) {
        e += ((double)got[i] - rgb[i]) * ((double)got[i] - rgb[i]);
        r += (double)rgb[i] * rgb[i];
    }
    CHECK(sqrt(e / r) <= 1e-6);

    /* One channel of the interleaved map (offset via the signal stride is not possible with a
     * cl_mem, so read channel 0 with count 1). */
    CHECK_OK(ctx, wl_haar_forward_mem(ctx, n, 1, in->mem, 0, 3, out->mem));
    CHECK_OK(ctx, wl_buffer_read(out, 0, texels * sizeof(float), got));
    CHECK(memcmp(got, planar, texels * sizeof(float)) == 0);

    wl_buffer_release(in);
    wl_buffer_release(out);
    wl_buffer_release(back);
    free(rgb);
    free(planar);
    free(got);
}

static void test_errors(wl_context ctx)
{
    const unsigned n = 8;
    const size_t texels = 6 * n * n, bytes = 3 * texels * sizeof(float);
    wl_buffer a, b;
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &a));
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &b));
    /* Interleaved reads one float past the end with a signal stride of 2. */
    CHECK_ERR(ctx, wl_haar_forward_mem(ctx, n, 3, a->mem, 2, 3, b->mem), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_mem(ctx, n, 3, a->mem, 1, 0, b->mem), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_mem(ctx, n, 3, a->mem, 1, 3, a->mem), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_mem(ctx, n, 4, a->mem, 1, 3, b->mem), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_mem(ctx, 5, 3, a->mem, 1, 3, b->mem), WL_ERROR_INVALID_ARGUMENT);
    /* Output strides under which two signals would write the same float. */
    CHECK_ERR(ctx, wl_haar_inverse_mem(ctx, n, 3, a->mem, b->mem, 1, 2), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "overlap") != NULL);
    CHECK_ERR(ctx, wl_haar_inverse_mem(ctx, n, 2, a->mem, b->mem, 10, 1), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_haar_inverse_mem(ctx, n, 3, a->mem, b->mem, texels, 1));
    CHECK_OK(ctx, wl_haar_forward_mem(ctx, n, 0, NULL, 0, 0, NULL));
    CHECK_OK(ctx, wl_finish(ctx));
    wl_buffer_release(a);
    wl_buffer_release(b);
}

int main(void)
{
    wl_context ctx = wl_test_context();
    for (unsigned n = 1; n <= 128; n *= 2) test_interleaved(ctx, n);
    test_interleaved(ctx, 512);
    test_errors(ctx);
    wl_context_release(ctx);
    return wl_test_finish("test_haar_strided");
}
