/* Private timing of the triple product kernel (kernels/triple_product/triple.cl) on synthetic
 * sparse lists at random positions: one lighting, SLICES BRDF slices each shared by a consecutive
 * group of vertices, VIS terms per vertex. Prints the median frame over REPS, vertex evaluations
 * per second, the bytes of the lists a frame reads and the triad bandwidth in the same run; then
 * the dot form (W per slice on the host, B = V . W on the device) on the same lists.
 * usage: bench_triple_synthetic [N] [VERTICES] [LIGHT] [BRDF] [VIS] [SLICES] [REPS]
 *        (defaults 32 20000 100 100 300 64 9) */
#include <stdio.h>
#include <stdlib.h>

#include "triple_product/triple.h"

static uint64_t rng = 0x9e3779b97f4a7c15ull;
static uint32_t next_u32(void)
{
    rng ^= rng >> 12;
    rng ^= rng << 25;
    rng ^= rng >> 27;
    return (uint32_t)((rng * 2685821657736338717ull) >> 32);
}

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return x < y ? -1 : x > y;
}

/* count distinct random keys of cube n, ascending, into key; returns how many (<= count). */
static size_t random_list(unsigned n, size_t count, uint32_t *key, float *value)
{
    uint32_t len = 6u * n * n;
    for (size_t a = 0; a < count; a++) key[a] = wl_triple_key(n, next_u32() % len);
    qsort(key, count, sizeof *key, cmp_u32);
    size_t m = 0;
    for (size_t a = 0; a < count; a++)
        if (m == 0 || key[a] != key[m - 1]) key[m++] = key[a];
    for (size_t a = 0; a < m; a++) value[a] = (float)(next_u32() * (1.0 / 4294967296.0) - 0.5);
    return m;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

#define FAIL(ctx, call)                                                                     \
    do {                                                                                    \
        if ((call) != WL_OK) {                                                              \
            fprintf(stderr, "%s: %s\n", #call, wl_last_error_message(ctx));                 \
            return 1;                                                                       \
        }                                                                                   \
    } while (0)

/* One frame: the walk (weights NULL) or the dot form over the weights. */
static wl_result launch(wl_context ctx, const wl_triple_device_args *a, cl_mem weights)
{
    return weights ? wl_triple_dot_mem(ctx, a, weights) : wl_triple_product_mem(ctx, a);
}

/* reps timed frames into ms, ascending, after one that builds the kernel. */
static int time_frames(wl_context ctx, const wl_triple_device_args *a, cl_mem weights,
                       unsigned reps, double *ms)
{
    FAIL(ctx, launch(ctx, a, weights));
    FAIL(ctx, wl_finish(ctx));
    for (unsigned r = 0; r < reps; r++) {
        double t0 = wl_now();
        FAIL(ctx, launch(ctx, a, weights));
        FAIL(ctx, wl_finish(ctx));
        ms[r] = (wl_now() - t0) * 1e3;
    }
    qsort(ms, reps, sizeof *ms, cmp_double);
    return 0;
}

int main(int argc, char **argv)
{
    unsigned n = argc > 1 ? (unsigned)atoi(argv[1]) : 32;
    size_t vertices = argc > 2 ? (size_t)atol(argv[2]) : 20000;
    size_t lt = argc > 3 ? (size_t)atol(argv[3]) : 100, bt = argc > 4 ? (size_t)atol(argv[4]) : 100,
           vt = argc > 5 ? (size_t)atol(argv[5]) : 300, slices = argc > 6 ? (size_t)atol(argv[6]) : 64;
    unsigned reps = argc > 7 ? (unsigned)atoi(argv[7]) : 9;
    if (slices < 1 || slices > vertices || reps < 1) return 2;
    wl_context ctx = NULL;
    FAIL(NULL, wl_context_create(NULL, &ctx));

    uint32_t *lk = malloc(lt * sizeof *lk), *sk = malloc(slices * bt * sizeof *sk),
             *vk = malloc(vertices * vt * sizeof *vk);
    float *lv = malloc(lt * sizeof *lv), *sv = malloc(slices * bt * sizeof *sv),
          *vv = malloc(vertices * vt * sizeof *vv);
    cl_uint *so = malloc((slices + 1) * sizeof *so), *vo = malloc((vertices + 1) * sizeof *vo),
            *vs = malloc(vertices * sizeof *vs);
    if (!lk || !sk || !vk || !lv || !sv || !vv || !so || !vo || !vs) return 3;
    size_t lc = random_list(n, lt, lk, lv), st = 0, vtot = 0;
    for (size_t s = 0; s < slices; s++) {
        so[s] = (cl_uint)st;
        st += random_list(n, bt, sk + st, sv + st);
    }
    so[slices] = (cl_uint)st;
    for (size_t v = 0; v < vertices; v++) {
        vo[v] = (cl_uint)vtot;
        vtot += random_list(n, vt, vk + vtot, vv + vtot);
        vs[v] = (cl_uint)(v * slices / vertices);
    }
    vo[vertices] = (cl_uint)vtot;

    wl_triple_device_args a = {0};
    a.n = n;
    a.vertices = vertices;
    a.slices = slices;
    a.light_count = lc;
    struct { cl_mem *m; const void *src; size_t bytes; } up[] = {
        {&a.light_key, lk, lc * 4}, {&a.light_value, lv, lc * 4},
        {&a.slice_offset, so, (slices + 1) * 4}, {&a.slice_key, sk, st * 4},
        {&a.slice_value, sv, st * 4}, {&a.vis_offset, vo, (vertices + 1) * 4},
        {&a.vis_key, vk, vtot * 4}, {&a.vis_value, vv, vtot * 4}, {&a.vertex_slice, vs, vertices * 4}};
    for (size_t u = 0; u < sizeof up / sizeof up[0]; u++) {
        FAIL(ctx, wl_mem_alloc(ctx, up[u].bytes, up[u].m));
        FAIL(ctx, wl_mem_write(ctx, *up[u].m, 0, up[u].bytes, up[u].src));
    }
    FAIL(ctx, wl_mem_alloc(ctx, vertices * sizeof(float), &a.out));
    double *ms = malloc(reps * sizeof *ms);
    if (time_frames(ctx, &a, NULL, reps, ms)) return 1;
    double med = ms[reps / 2];
    /* The dot form: W per slice on the host (double, then float), B = V . W on the device. */
    size_t per = (size_t)6 * n * n;
    float *wf = malloc(slices * per * sizeof *wf);
    double *wd = malloc(per * sizeof *wd), *kv = malloc((lc > bt ? lc : bt) * sizeof *kv);
    double tw0 = wl_now();
    for (size_t s = 0; s < slices; s++) {
        for (size_t q = 0; q < lc; q++) kv[q] = lv[q];
        wl_triple_sparse wl = {lc, lk, kv};
        double *rv = malloc((so[s + 1] - so[s] + 1) * sizeof *rv);
        for (size_t q = so[s]; q < so[s + 1]; q++) rv[q - so[s]] = sv[q];
        wl_triple_sparse wr = {so[s + 1] - so[s], sk + so[s], rv};
        wl_triple_weights_ref(n, &wl, &wr, wd, NULL);
        for (size_t j = 0; j < per; j++) wf[s * per + j] = (float)wd[j];
        free(rv);
    }
    double weights_ms = (wl_now() - tw0) * 1e3;
    cl_mem wmem;
    FAIL(ctx, wl_mem_alloc(ctx, slices * per * sizeof *wf, &wmem));
    FAIL(ctx, wl_mem_write(ctx, wmem, 0, slices * per * sizeof *wf, wf));
    double *dms = malloc(reps * sizeof *dms);
    if (time_frames(ctx, &a, wmem, reps, dms)) return 1;
    double dmed = dms[reps / 2];
    /* The same with coefficient indices instead of keys (no decode). */
    uint32_t *vi = malloc(vtot * sizeof *vi);
    for (size_t t = 0; t < vtot; t++) vi[t] = wl_triple_key_index(n, vk[t]);
    cl_mem imem;
    FAIL(ctx, wl_mem_alloc(ctx, vtot * sizeof *vi, &imem));
    FAIL(ctx, wl_mem_write(ctx, imem, 0, vtot * sizeof *vi, vi));
    wl_triple_device_args ai = a;
    ai.vis_key = imem;
    ai.vis_indexed = 1;
    double *ims = malloc(reps * sizeof *ims);
    if (time_frames(ctx, &ai, wmem, reps, ims)) return 1;
    double imed = ims[reps / 2];
    double gbps = 0.0;
    FAIL(ctx, wl_measure_bandwidth(ctx, (size_t)64 << 20, 5, &gbps));
    double bytes = 8.0 * (double)vtot + 8.0 * (double)vertices; /* visibility + offsets, slices */
    printf("bench_triple_synthetic %u %zu %zu %zu %zu %zu %u\n", n, vertices, lt, bt, vt, slices,
           reps);
    printf("cube 6x%ux%u, %zu vertices, %zu lighting terms, %.1f BRDF terms per slice (%zu "
           "slices), %.1f visibility terms per vertex\n", n, n, vertices, lc,
           (double)st / slices, slices, (double)vtot / vertices);
    printf("frame %.3f ms (median of %u, min %.3f), %.3g vertex evaluations/s, %.3g terms "
           "merged/s\n", med, reps, ms[0], vertices / (med * 1e-3),
           (double)(vertices * lc + vtot + (double)st / slices * vertices) / (med * 1e-3));
    printf("visibility streamed %.1f MB/frame, %.2f GB/s; triad bandwidth %.2f GB/s\n",
           bytes / 1e6, bytes / (med * 1e-3) / 1e9, gbps);
    printf("dot form: W of %zu slices on the host %.1f ms (one thread, double); B = V . W %.3f ms "
           "(median, min %.3f), %.3g vertex evaluations/s, %.2f GB/s of visibility\n", slices,
           weights_ms, dmed, dms[0], vertices / (dmed * 1e-3), bytes / (dmed * 1e-3) / 1e9);
    printf("dot form with indices: %.3f ms (median, min %.3f), %.3g vertex evaluations/s, %.2f "
           "GB/s of visibility\n", imed, ims[0], vertices / (imed * 1e-3),
           bytes / (imed * 1e-3) / 1e9);
    wl_mem_free(imem);
    free(vi);
    free(ims);
    wl_mem_free(wmem);
    free(wf);
    free(wd);
    free(kv);
    free(dms);
    free(ms);
    for (size_t u = 0; u < sizeof up / sizeof up[0]; u++) wl_mem_free(*up[u].m);
    wl_mem_free(a.out);
    wl_context_release(ctx);
    return 0;
}
