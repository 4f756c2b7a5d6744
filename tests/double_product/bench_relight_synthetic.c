/* Private timing of the relight product on a synthetic transport shaped like a real one (dense
 * coarse wavelet levels, sparse fine levels shared by neighbouring rows): writes it through the
 * journal, loads it, and times frames of a procedural sky against the triad bandwidth.
 * usage: bench_relight_synthetic SIZE [NNZ_PER_ROW] [TERMS] [DIR]   (cube 64, tiles of 256)
 * WL_DENSE_DIVISOR=D writes the file with that slab rule (default WL_WLT_DEFAULT_DENSE_DIVISOR). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/wl_internal.h"
#include "formats/wlt.h"

static uint64_t mix(uint64_t x)
{
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    return x ^ (x >> 33);
}

static double unit(uint64_t h) { return (double)(h >> 11) * (1.0 / 9007199254740992.0); }

/* Level of a coefficient (band size h), from its position in the face's pyramid. */
static unsigned level_h(unsigned n, uint32_t i)
{
    uint32_t f = i % (n * n), y = f / n, x = f % n, m = x > y ? x : y;
    unsigned h = 1;
    while (h <= m) h <<= 1;
    return h >> 1;
}

int main(int argc, char **argv)
{
    unsigned size = argc > 1 ? (unsigned)atoi(argv[1]) : 256;
    unsigned want = argc > 2 ? (unsigned)atoi(argv[2]) : 1200;
    size_t terms = argc > 3 ? (size_t)atoi(argv[3]) : 200;
    const char *dir = argc > 4 ? argv[4] : ".";
    const unsigned n = 64, chunk = 256;
    const size_t N = 6ull * n * n, rows = (size_t)size * size;
    wl_context ctx;
    if (wl_context_create(NULL, &ctx) != WL_OK) {
        fprintf(stderr, "%s\n", wl_last_error_message(NULL));
        return 1;
    }
    const char *dd = getenv("WL_DENSE_DIVISOR");
    unsigned divisor = dd ? (unsigned)atoi(dd) : WL_WLT_DEFAULT_DENSE_DIVISOR;
    char path[1024];
    snprintf(path, sizeof path, "%s/bench_v%d_%u_%u_d%u.wlt", dir, WL_WLT_VERSION, size, want,
             divisor);
    /* coarse levels (h <= 4) in every row; fine ones with probability p, 80% shared by the 64
     * rows of a screen block, so a tile sees a few thousand distinct columns. */
    size_t coarse = 0;
    for (uint32_t i = 0; i < N; i++) coarse += level_h(n, i) <= 4;
    double p = want > coarse ? (double)(want - coarse) / (double)(N - coarse) : 0.0;
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = WL_TRANSPORT_IMAGE;
    m.n = n;
    m.width = m.height = size;
    m.tile_rows = 256;
    m.chunk_rows = chunk;
    m.dense_divisor = divisor;
    m.threshold = WL_WLT_DEFAULT_THRESHOLD;
    FILE *probe = fopen(path, "rb");
    if (!probe) {
        double t0 = wl_now();
        wl_wlt_writer w;
        if (wl_wlt_writer_open(ctx, path, &m, 0, &w, NULL) != WL_OK) goto fail;
        wl_wlt_row_info *info = malloc(chunk * sizeof *info);
        float *scale = malloc(chunk * sizeof *scale);
        uint32_t *nnz = malloc(chunk * sizeof *nnz), *idx = malloc(chunk * N * sizeof *idx);
        uint16_t *val = malloc(chunk * N * sizeof *val);
        double *imp = calloc(N, sizeof *imp);
        for (size_t r0 = 0; r0 < rows; r0 += chunk) {
            size_t at = 0;
            for (size_t r = 0; r < chunk && r0 + r < rows; r++) {
                size_t row = r0 + r;
                info[r].pixel = (uint32_t)row;
                info[r].albedo[0] = info[r].albedo[1] = info[r].albedo[2] = 0.7f;
                info[r].coverage = 1.0f;
                scale[r] = 0.01f;
                uint32_t k = 0;
                for (uint32_t i = 0; i < N; i++) {
                    int keep = level_h(n, i) <= 4 || unit(mix(i * 977u + row / 64 * 131071u)) < 0.8 * p ||
                               unit(mix(i * 31u + row * 7919u)) < 0.2 * p;
                    if (!keep) continue;
                    idx[at + k] = i;
                    val[at + k] = wl_half_from_float((float)(2 * unit(mix(row * N + i)) - 1));
                    k++;
                }
                nnz[r] = k;
                at += k;
            }
            size_t cr = rows - r0 < chunk ? rows - r0 : chunk;
            wl_wlt_chunk c = {cr, info, scale, nnz, idx, val, imp};
            if (wl_wlt_writer_add_encoded(w, &c) != WL_OK) goto fail;
        }
        if (wl_wlt_writer_finish(w) != WL_OK) goto fail;
        printf("wrote %s in %.1f s\n", path, wl_now() - t0);
        free(info);
        free(scale);
        free(nnz);
        free(idx);
        free(val);
        free(imp);
    } else {
        fclose(probe);
    }
    double t0 = wl_now();
    wl_transport t;
    if (wl_transport_load(ctx, path, &t) != WL_OK) goto fail;
    wl_transport_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    wl_transport_get_info(t, &info);
    printf("loaded in %.2f s: %zu rows, %.0f nnz per row, %.1f MB\n", wl_now() - t0, info.rows,
           (double)info.nnz / (double)info.rows, (double)info.bytes / 1e6);
    unsigned w = 512;
    float *ll = malloc((size_t)w * w / 2 * 3 * sizeof *ll);
    wl_procedural_sky(w, ll);
    wl_cubemap env;
    if (wl_cubemap_from_latlong(ctx, ll, w, w / 2, n, &env) != WL_OK) goto fail;
    wl_lighting l;
    if (wl_lighting_create(ctx, n, &l) != WL_OK || wl_lighting_set_env(l, env) != WL_OK) goto fail;
    wl_buffer outb, bgb;
    wl_buffer_create(ctx, rows * 3 * sizeof(float), &outb);
    wl_buffer_create(ctx, rows * 3 * sizeof(float), &bgb);
    float *bg_host = calloc(rows * 3, sizeof *bg_host), *out_host = malloc(rows * 3 * sizeof *out_host);
    double triad = 0;
    if (wl_measure_bandwidth(ctx, 64u << 20, 5, &triad) != WL_OK) goto fail;
    double best_p = 1e30, best_f = 1e30, best_sel = 1e30, best_r = 1e30, best_h = 1e30;
    wl_relight_stats st;
    const int reps = 9;
    for (int rep = 0; rep < reps; rep++) {
        double f0 = wl_now();
        if (wl_lighting_set_env(l, env) != WL_OK || wl_lighting_select(l, terms, WL_SELECT_MAGNITUDE, NULL) != WL_OK ||
            wl_finish(ctx) != WL_OK)
            goto fail;
        double f1 = wl_now();
        memset(&st, 0, sizeof st);
        st.size = sizeof st;
        if (wl_relight_buffer(t, l, bgb, outb, &st) != WL_OK) goto fail;
        double f2 = wl_now();
        if (st.product_ms < best_p) best_p = st.product_ms;
        if (st.resolve_ms < best_r) best_r = st.resolve_ms;
        if (f1 - f0 < best_sel) best_sel = f1 - f0;
        if (f2 - f0 < best_f) best_f = f2 - f0;
        /* the whole frame as an application sees it: background up, image down */
        double h0 = wl_now();
        if (wl_lighting_set_env(l, env) != WL_OK ||
            wl_lighting_select(l, terms, WL_SELECT_MAGNITUDE, NULL) != WL_OK ||
            wl_relight(t, l, bg_host, out_host, NULL) != WL_OK)
            goto fail;
        if (wl_now() - h0 < best_h) best_h = wl_now() - h0;
    }
    /* the triad again after the frames: the machine is shared, quote the better */
    double triad2 = 0;
    if (wl_measure_bandwidth(ctx, 64u << 20, 5, &triad2) != WL_OK) goto fail;
    if (triad2 > triad) triad = triad2;
    uint64_t payload = 0, lists = 0, rowio = 0;
    wl_transport_streamed(t, &payload, &lists, &rowio);
    double bytes = (double)(payload + rowio), gbs = bytes / (best_p * 1e-3) / 1e9;
    wl_device_desc d;
    wl_context_device(ctx, &d);
    printf("command: WL_DENSE_DIVISOR=%u bench_relight_synthetic %u %u %zu\ndevice: %s / %s\n",
           divisor, size, want, terms, d.platform, d.name);
    printf("product_ms=%.3f (best of %d) resolve_ms=%.3f nnz_touched=%llu (%.1f%% of nnz)\n",
           best_p, reps, best_r, (unsigned long long)st.nnz_touched,
           100.0 * (double)st.nnz_touched / (double)info.nnz);
    printf("streamed per frame: payload %.1f MB (slabs, entries, descriptors) + rows %.1f MB "
           "(factors in, sums out) = %.1f MB; column lists %.1f MB (upper bound, not counted)\n",
           (double)payload / 1e6, (double)rowio / 1e6, bytes / 1e6, (double)lists / 1e6);
    printf("product %.2f GB/s; triad %.2f GB/s -> %.0f%% of bandwidth (with the lists: %.0f%%)\n",
           gbs, triad, 100.0 * gbs / triad,
           100.0 * (bytes + (double)lists) / (best_p * 1e-3) / 1e9 / triad);
    printf("frame_ms=%.3f (set_env + select %.3f ms + product + resolve, device buffers); "
           "host frame_ms=%.3f (+ background upload, image download)\n",
           best_f * 1e3, best_sel * 1e3, best_h * 1e3);
    printf("local size %s, kernel %s\n",
           getenv("WAVELIGHT_LOCAL_SIZE") ? getenv("WAVELIGHT_LOCAL_SIZE") : "default",
           getenv("WAVELIGHT_RELIGHT_KERNEL") ? getenv("WAVELIGHT_RELIGHT_KERNEL") : "default");
    free(bg_host);
    free(out_host);
    return 0;
fail:
    fprintf(stderr, "bench: %s\n", wl_last_error_message(ctx));
    return 1;
}
