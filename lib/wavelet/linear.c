/* Linear wavelet approximation of lighting, the baseline non-linear selection is measured
 * against: a fixed coarse-to-fine order of the Haar coefficients (docs/CONVENTIONS.md) and the
 * selection of its first k terms, independent of the lighting. */
#include <stdlib.h>
#include <string.h>

#include "core/wl_internal.h"

wl_result wl_haar_linear_index(unsigned n, uint32_t rank, uint32_t *index)
{
    if (!index) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_haar_linear_index: index is NULL");
    WL_CHECK(wl_check_cube_size(NULL, n));
    uint64_t nn = (uint64_t)n * n;
    if (rank >= 6 * nn)
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_haar_linear_index: rank %u is outside the %llu coefficients of a %u^2 cube",
                       (unsigned)rank, (unsigned long long)(6 * nn), n);
    if (rank < 6) {
        *index = (uint32_t)(rank * nn);
        return WL_OK;
    }
    uint64_t r = rank - 6, h = 1;
    while (r >= 18 * h * h) { /* a level holds 6 faces x 3 bands x h^2 positions */
        r -= 18 * h * h;
        h *= 2;
    }
    uint64_t face = r / (3 * h * h), band = r / (h * h) % 3, p = r % (h * h);
    uint64_t y = p / h, x = p % h;
    if (band != 1) x += h; /* bands: (y, x + h), (y + h, x), (y + h, x + h) */
    if (band != 0) y += h;
    *index = (uint32_t)(face * nn + y * n + x);
    return WL_OK;
}

wl_result wl_light_select_linear(wl_context ctx, wl_cubemap env, size_t k, wl_sparse_light *out)
{
    static const char fn[] = "wl_light_select_linear";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    memset(out, 0, sizeof *out);
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!env || !wl_cubemap_data(env)) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: env is NULL", fn);
    unsigned n = wl_cubemap_size(env);
    size_t total = (size_t)6 * n * n, count = k < total ? k : total;
    const float *d = wl_cubemap_data(env);
    float *planar = malloc(3 * total * sizeof *planar);
    unsigned char *kept = calloc(total, 1);
    wl_sparse_light s = {count, NULL, NULL};
    if (count) {
        s.index = malloc(count * sizeof *s.index);
        s.rgb = malloc(3 * count * sizeof *s.rgb);
    }
    wl_result r = WL_OK;
    if (!planar || !kept || (count && (!s.index || !s.rgb)))
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", fn);
    if (r == WL_OK) {
        for (size_t e = 0; e < total; e++)
            for (int c = 0; c < 3; c++) planar[c * total + e] = d[3 * e + c];
        r = wl_haar_forward(ctx, n, 3, planar);
    }
    for (size_t q = 0; r == WL_OK && q < count; q++) {
        uint32_t i;
        r = wl_haar_linear_index(n, (uint32_t)q, &i);
        if (r == WL_OK) kept[i] = 1;
        else r = wl_fail(ctx, r, "%s: %s", fn, wl_last_error_message(NULL));
    }
    if (r == WL_OK) {
        /* The sparse vector ascends by index, whatever order chose its terms. */
        size_t j = 0;
        for (size_t i = 0; i < total; i++)
            if (kept[i]) {
                s.index[j] = (uint32_t)i;
                for (int c = 0; c < 3; c++) s.rgb[3 * j + c] = planar[c * total + i];
                j++;
            }
    }
    free(planar);
    free(kept);
    if (r != WL_OK) {
        wl_sparse_light_free(&s);
        return r;
    }
    *out = s;
    return WL_OK;
}
