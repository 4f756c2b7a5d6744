/* Diagnostics that benchmarks report beside their timings: device memory bandwidth. */
#include <stdlib.h>

#include "core/wl_internal.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

wl_result wl_measure_bandwidth(wl_context ctx, size_t bytes, unsigned reps, double *gbps)
{
    if (!ctx || !gbps) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_measure_bandwidth: NULL argument");
    if (reps == 0 || bytes < 16)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_measure_bandwidth: need reps >= 1 and bytes >= 16");
    size_t n4 = bytes / 16;
    if (n4 > 0xffffffffu) n4 = 0xffffffffu;
    bytes = n4 * 16;
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "diag", "wl_triad", &k));
    cl_mem a = NULL, b = NULL, c = NULL;
    double *times = calloc(reps, sizeof *times);
    wl_result r = times ? WL_OK : wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    if (r == WL_OK) r = wl_mem_alloc(ctx, bytes, &a);
    if (r == WL_OK) r = wl_mem_alloc(ctx, bytes, &b);
    if (r == WL_OK) r = wl_mem_alloc(ctx, bytes, &c);
    float zero = 0.0f, s = 3.0f;
    if (r == WL_OK) {
        cl_int e1 = clEnqueueFillBuffer(ctx->queue, b, &zero, sizeof zero, 0, bytes, 0, NULL, NULL);
        cl_int e2 = clEnqueueFillBuffer(ctx->queue, c, &zero, sizeof zero, 0, bytes, 0, NULL, NULL);
        if (e1 != CL_SUCCESS || e2 != CL_SUCCESS) r = wl_cl_fail(ctx, e1 ? e1 : e2, "clEnqueueFillBuffer");
    }
    cl_uint n = (cl_uint)n4;
    if (r == WL_OK)
        r = wl_set_args(ctx, k, "wl_triad", 5, sizeof(cl_mem), &a, sizeof(cl_mem), &b,
                        sizeof(cl_mem), &c, sizeof(float), &s, sizeof(cl_uint), &n);
    /* One untimed run pages the buffers in and compiles the work-group function. */
    for (unsigned i = 0; r == WL_OK && i <= reps; i++) {
        double t0 = wl_now();
        r = wl_launch_1d(ctx, k, n4, 0);
        if (r == WL_OK) r = wl_finish(ctx);
        if (i > 0) times[i - 1] = wl_now() - t0;
    }
    if (r == WL_OK) {
        qsort(times, reps, sizeof *times, cmp_double);
        double med = reps % 2 ? times[reps / 2] : 0.5 * (times[reps / 2 - 1] + times[reps / 2]);
        *gbps = 3.0 * (double)bytes / med * 1e-9;
    }
    wl_mem_free(a);
    wl_mem_free(b);
    wl_mem_free(c);
    free(times);
    return r;
}
