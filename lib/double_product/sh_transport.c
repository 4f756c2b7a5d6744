/* The spherical-harmonic baseline of a precomputed transport (Sloan, Kautz, Snyder 2002): the
 * precompute's rows projected onto K real SH on the device, journaled chunk by chunk beside the
 * .wlt's journal and written as out_path + ".sh" (docs/TRANSPORT.md); its validating loader; and
 * wl_relight_sh, the dense K-term product per row, resolved into pixels as wl_relight does. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "sphere/sh.h"
#include "double_product/sh_transport.h"
#include "io/bytes.h"
#include "formats/wlt.h"

/* ---- Writer ----------------------------------------------------------------------------- */

struct wl_sht_writer_t {
    wl_context ctx; /* retained */
    wl_sht_meta meta;
    char *path;
    wl_sht_journal *journal;
    size_t N, blocks, rows_pad;
    cl_mem table;    /* blocks x N float16: Y_i(d_t), zero past K */
    cl_mem texels;   /* rows_pad x N */
    cl_mem out;      /* chunk_rows x K */
    float *payload;  /* chunk_rows x (3 + K): a record's albedo, then coefficients */
};

/* The io layer's error as the context's, prefixed by nothing: its messages name the files. */
static wl_result io_error(wl_context ctx, const wl_io_error *e)
{
    return wl_fail(ctx, e->code, "%s", e->message);
}

void wl_sht_writer_abort(wl_sht_writer w)
{
    if (!w) return;
    wl_sht_journal_abort(w->journal);
    wl_mem_free(w->table);
    wl_mem_free(w->texels);
    wl_mem_free(w->out);
    free(w->payload);
    free(w->path);
    wl_context_release(w->ctx);
    free(w);
}

/* Y_i(d_t) at every texel centre (the directions wl_sh_basis_project uses), in double on the host,
 * rounded once to float, laid out [i / 16][t][i % 16] for the projection kernel. */
static wl_result upload_table(wl_sht_writer w)
{
    wl_context ctx = w->ctx;
    unsigned n = w->meta.n, L = 1;
    while (L * L < w->meta.K) L++;
    size_t floats = w->blocks * w->N * WL_SHT_TERM_BLOCK;
    float *tab = calloc(floats, sizeof *tab);
    double *y = malloc((size_t)L * L * sizeof *y);
    if (!tab || !y) {
        free(tab);
        free(y);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory for the SH table", w->path);
    }
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                size_t t = ((size_t)f * n + j) * n + i;
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                wl_sh_eval_unit(L, d, y);
                for (size_t k = 0; k < w->meta.K; k++)
                    tab[((k / WL_SHT_TERM_BLOCK) * w->N + t) * WL_SHT_TERM_BLOCK + k % WL_SHT_TERM_BLOCK] = (float)y[k];
            }
    free(y);
    wl_result r = wl_mem_write(ctx, w->table, 0, floats * sizeof *tab, tab);
    free(tab);
    return r;
}

wl_result wl_sht_writer_open(wl_context ctx, const char *path, const wl_sht_meta *meta, int resume,
                             uint64_t keep_rows, wl_sht_writer *out, uint64_t *rows_done)
{
    static const char fn[] = "wl_sht_writer_open";
    *out = NULL;
    *rows_done = 0;
    const char *bad = wl_sht_meta_problem(meta);
    if (bad) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %s: %s", fn, path, bad);
    wl_sht_writer w = calloc(1, sizeof *w);
    if (!w) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_context_retain(ctx);
    w->ctx = ctx;
    w->meta = *meta;
    w->N = (size_t)6 * meta->n * meta->n;
    w->blocks = (meta->K + WL_SHT_TERM_BLOCK - 1) / WL_SHT_TERM_BLOCK;
    w->rows_pad = (meta->chunk_rows + WL_SHT_ROWS - 1) / WL_SHT_ROWS * WL_SHT_ROWS;
    w->path = wl_path_join(path, "");
    w->payload = malloc((size_t)meta->chunk_rows * (3 + meta->K) * sizeof(float));
    if (!w->path || !w->payload) {
        wl_sht_writer_abort(w);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    size_t table_bytes = w->blocks * w->N * WL_SHT_TERM_BLOCK * sizeof(float);
    cl_ulong max_alloc = 0;
    clGetDeviceInfo(ctx->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof max_alloc, &max_alloc, NULL);
    if (max_alloc && table_bytes > max_alloc) {
        wl_sht_writer_abort(w);
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "%s: the table of %u SH terms at cube %u takes %.1f MiB; the device allocates "
                       "at most %.1f MiB per buffer", path, meta->K, meta->n,
                       (double)table_bytes / 1048576.0, (double)max_alloc / 1048576.0);
    }
    wl_result r = wl_mem_alloc(ctx, table_bytes, &w->table);
    if (r == WL_OK) r = wl_mem_alloc(ctx, w->rows_pad * w->N * sizeof(float), &w->texels);
    if (r == WL_OK) r = wl_mem_alloc(ctx, (size_t)meta->chunk_rows * meta->K * sizeof(float), &w->out);
    if (r == WL_OK) {
        /* Padding rows of the last row block are read, never written: keep them finite. */
        float zero = 0.0f;
        cl_int err = clEnqueueFillBuffer(ctx->queue, w->texels, &zero, sizeof zero, 0,
                                         w->rows_pad * w->N * sizeof(float), 0, NULL, NULL);
        if (err != CL_SUCCESS) r = wl_cl_fail(ctx, err, "clEnqueueFillBuffer");
    }
    if (r == WL_OK) r = upload_table(w);
    if (r != WL_OK) {
        wl_sht_writer_abort(w);
        return r;
    }

    wl_io_error e;
    if (wl_sht_journal_open(path, meta, resume, keep_rows, &w->journal, rows_done, &e) != WL_OK) {
        r = io_error(ctx, &e);
        wl_sht_writer_abort(w);
        return r;
    }
    *out = w;
    return WL_OK;
}

/* A CPU runs a group in one thread: one work-item per group, unless a test forces the size. */
static size_t launch_local(wl_context ctx, cl_kernel k)
{
    if (ctx->desc.is_cpu && !getenv("WAVELIGHT_LOCAL_SIZE")) return 1;
    return wl_kernel_group_size(ctx, k);
}

wl_result wl_sht_writer_add(wl_sht_writer w, uint64_t first_row, size_t rows, const float *texels,
                            const wl_precompute_row *info)
{
    static const char fn[] = "wl_sht_writer_add";
    wl_context ctx = w->ctx;
    if (rows == 0) return WL_OK;
    if (!texels || !info) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    uint64_t have = wl_sht_journal_rows(w->journal);
    if (first_row != have || rows > w->meta.chunk_rows || first_row + rows > w->meta.rows)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: rows %llu..%llu do not follow the %llu rows of %s.partial (chunks of %u, "
                       "%llu in all)", fn, (unsigned long long)first_row,
                       (unsigned long long)(first_row + rows), (unsigned long long)have, w->path,
                       w->meta.chunk_rows, (unsigned long long)w->meta.rows);
    const size_t N = w->N, K = w->meta.K;
    for (size_t i = 0; i < rows * N; i++)
        if (!isfinite(texels[i]))
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: row %llu, texel %zu is not finite", fn,
                           (unsigned long long)(first_row + i / N), i % N);
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "sh", "wl_sh_project_rows", &k));
    WL_CHECK(wl_mem_write(ctx, w->texels, 0, rows * N * sizeof(float), texels));
    cl_uint cn = (cl_uint)N, cr = (cl_uint)rows, ck = (cl_uint)K;
    WL_CHECK(wl_set_args(ctx, k, "wl_sh_project_rows", 6, sizeof(cl_mem), &w->texels, sizeof cn, &cn,
                         sizeof cr, &cr, sizeof(cl_mem), &w->table, sizeof ck, &ck, sizeof(cl_mem),
                         &w->out));
    size_t items = (rows + WL_SHT_ROWS - 1) / WL_SHT_ROWS * w->blocks;
    WL_CHECK(wl_launch_1d(ctx, k, items, launch_local(ctx, k)));
    float *alb = w->payload, *coef = w->payload + 3 * rows;
    for (size_t r = 0; r < rows; r++)
        for (int c = 0; c < 3; c++) alb[3 * r + c] = info[r].albedo[c];
    WL_CHECK(wl_mem_read(ctx, w->out, 0, rows * K * sizeof(float), coef));
    for (size_t i = 0; i < rows * K; i++)
        if (!isfinite(coef[i]))
            return wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: the projection of row %llu is not finite", fn,
                           (unsigned long long)(first_row + i / K));
    wl_io_error e;
    if (wl_sht_journal_append(w->journal, first_row, rows, alb, coef, &e) != WL_OK)
        return io_error(ctx, &e);
    return WL_OK;
}

wl_result wl_sht_writer_finish(wl_sht_writer w)
{
    wl_io_error e;
    wl_result r = wl_sht_journal_finish(w->journal, &e);
    w->journal = NULL; /* finish freed it (and kept the file for a resume if it failed) */
    if (r != WL_OK) r = io_error(w->ctx, &e);
    wl_sht_writer_abort(w);
    return r;
}

/* ---- Loader ------------------------------------------------------------------------------ */

struct wl_sh_transport_t {
    wl_context ctx; /* retained */
    char *path;
    wl_sht_meta meta;
    size_t lblocks;  /* ceil(K / 16): planar lighting blocks */
    cl_mem coef;     /* rows x K floats, plus 16 (the product reads whole blocks of 16) */
    cl_mem albedo;   /* rows float4 */
    cl_mem light;    /* 3 x 16 lblocks floats, planar */
    cl_mem row_out;  /* rows float4 */
    float *light_host;
};

void wl_sh_transport_release(wl_sh_transport s)
{
    if (!s) return;
    wl_mem_free(s->coef);
    wl_mem_free(s->albedo);
    wl_mem_free(s->light);
    wl_mem_free(s->row_out);
    free(s->light_host);
    free(s->path);
    wl_context_release(s->ctx);
    free(s);
}

size_t wl_sh_transport_terms(wl_sh_transport s) { return s ? s->meta.K : 0; }

/* The .wlt a ".sh" was written beside: if it is there and its header is a valid one, it must be
 * the job the .sh was projected from (a later precompute without --sh leaves an old .sh behind). */
static wl_result check_sibling(wl_context ctx, const char *path, const wl_sht_meta *m)
{
    size_t len = strlen(path);
    if (len < 4 || strcmp(path + len - 3, ".sh")) return WL_OK;
    char *wlt = wl_path_join(path, "");
    if (!wlt) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    wlt[len - 3] = 0;
    const uint8_t *d;
    size_t size;
    wl_wlt_view v;
    wl_io_error e;
    wl_result r = WL_OK;
    if (wl_file_map(ctx, wlt, &d, &size) != WL_OK) {
        wl_clear_error(ctx); /* no .wlt beside it (or none readable): nothing to compare */
    } else {
        int ok = wl_wlt_peek(d, size, &v, &e) == WL_OK;
        wl_file_unmap(d, size);
        if (ok && !(v.rows == m->rows && v.meta.job_hash == m->job_hash && v.meta.n == m->n))
            r = wl_fail(ctx, WL_ERROR_BAD_DATA,
                        "%s does not belong to %s: it was projected from job %016llx (%llu rows, "
                        "cube %u), %s is job %016llx (%llu rows, cube %u); precompute again with "
                        "--sh", path, wlt, (unsigned long long)m->job_hash,
                        (unsigned long long)m->rows, m->n, wlt, (unsigned long long)v.meta.job_hash,
                        (unsigned long long)v.rows, v.meta.n);
    }
    free(wlt);
    return r;
}

static wl_result upload(wl_sh_transport s, const wl_sht_view *v)
{
    wl_context ctx = s->ctx;
    const wl_sht_meta *m = &s->meta;
    size_t rows = (size_t)m->rows, cbytes = rows * m->K * sizeof(float);
    cl_ulong max_alloc = 0;
    clGetDeviceInfo(ctx->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof max_alloc, &max_alloc, NULL);
    if (max_alloc && cbytes + 64 > max_alloc)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "%s: its coefficients take %.1f MiB but the device allocates at most %.1f MiB "
                       "per buffer", s->path, (double)cbytes / 1048576.0, (double)max_alloc / 1048576.0);
    WL_CHECK(wl_mem_alloc(ctx, cbytes + WL_SHT_TERM_BLOCK * sizeof(float), &s->coef));
    WL_CHECK(wl_mem_alloc(ctx, (rows ? rows : 1) * 4 * sizeof(float), &s->albedo));
    WL_CHECK(wl_mem_alloc(ctx, (rows ? rows : 1) * 4 * sizeof(float), &s->row_out));
    WL_CHECK(wl_mem_alloc(ctx, 3 * WL_SHT_TERM_BLOCK * s->lblocks * sizeof(float), &s->light));
    float zero[WL_SHT_TERM_BLOCK] = {0};
    if (cbytes) WL_CHECK(wl_mem_write(ctx, s->coef, 0, cbytes, v->coef));
    WL_CHECK(wl_mem_write(ctx, s->coef, cbytes, sizeof zero, zero));
    float *a4 = malloc((rows ? rows : 1) * 4 * sizeof *a4);
    if (!a4) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", s->path);
    for (size_t r = 0; r < rows; r++) {
        memcpy(a4 + 4 * r, v->albedo + 3 * r, 12);
        a4[4 * r + 3] = 0.0f;
    }
    wl_result res = rows ? wl_mem_write(ctx, s->albedo, 0, rows * 4 * sizeof *a4, a4) : WL_OK;
    free(a4);
    WL_CHECK(res);
    return wl_finish(ctx);
}

wl_result wl_sh_transport_load(wl_context ctx, const char *path, wl_sh_transport *out)
{
    static const char fn[] = "wl_sh_transport_load";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!path) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: path is NULL", fn);
    const uint8_t *d;
    size_t size;
    WL_CHECK(wl_file_map(ctx, path, &d, &size));
    wl_sht_view v;
    wl_sh_transport s = NULL;
    wl_io_error e;
    wl_result r = wl_sht_parse(d, size, &v, &e);
    const wl_sht_meta m = v.meta;
    if (r != WL_OK) r = wl_fail(ctx, r, "%s: %s", path, e.message);
    if (r == WL_OK) r = check_sibling(ctx, path, &m);
    if (r == WL_OK && !(s = calloc(1, sizeof *s)))
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    if (r == WL_OK) {
        wl_context_retain(ctx);
        s->ctx = ctx;
        s->meta = m;
        s->lblocks = (m.K + WL_SHT_TERM_BLOCK - 1) / WL_SHT_TERM_BLOCK;
        s->path = wl_path_join(path, "");
        s->light_host = malloc(3 * WL_SHT_TERM_BLOCK * s->lblocks * sizeof *s->light_host);
        if (!s->path || !s->light_host) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    }
    if (r == WL_OK) r = upload(s, &v);
    wl_file_unmap(d, size);
    if (r != WL_OK) {
        wl_sh_transport_release(s);
        return r;
    }
    *out = s;
    return WL_OK;
}

/* ---- The product ------------------------------------------------------------------------ */

wl_result wl_relight_sh(wl_transport t, wl_sh_transport s, const float *coeffs_rgb, size_t K,
                        const float *background_rgb, float *out_rgb, wl_relight_stats *stats)
{
    static const char fn[] = "wl_relight_sh";
    if (!t) return wl_fail(s ? s->ctx : NULL, WL_ERROR_INVALID_ARGUMENT, "%s: transport is NULL", fn);
    wl_context ctx = wl_transport_context(t);
    if (!s) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: SH transport is NULL", fn);
    if (s->ctx != ctx)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: %s was loaded on another context than the transport", fn, s->path);
    if (!coeffs_rgb || !out_rgb)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: coeffs_rgb or out_rgb is NULL", fn);
    if (K < 1 || K > s->meta.K)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: K = %zu terms, but %s holds %u (use 1 to %u)", fn, K, s->path, s->meta.K,
                       s->meta.K);
    if (stats && wl_options_check(ctx, "wl_relight_sh: stats", "wl_relight_stats", stats, sizeof *stats,
                                  offsetof(wl_relight_stats, bytes_streamed)) != WL_OK)
        return WL_ERROR_INVALID_ARGUMENT;
    wl_transport_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    WL_CHECK(wl_transport_get_info(t, &info));
    const wl_sht_meta *m = &s->meta;
    if (info.job_hash != m->job_hash || info.rows != m->rows || info.n != m->n ||
        info.width != m->width || info.height != m->height)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: %s is not the SH companion of this transport: it was projected from job "
                       "%016llx (%llu rows, cube %u, %ux%u), the transport is job %016llx (%zu rows, "
                       "cube %u, %ux%u)", fn, s->path, (unsigned long long)m->job_hash,
                       (unsigned long long)m->rows, m->n, m->width, m->height,
                       (unsigned long long)info.job_hash, info.rows, info.n, info.width, info.height);
    for (size_t i = 0; i < 3 * K; i++)
        if (!isfinite(coeffs_rgb[i]))
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: coeffs_rgb[%zu] = %g is not finite", fn,
                           i, (double)coeffs_rgb[i]);
    double t0 = wl_now(), tp0 = 0, tp1 = 0, resolve_ms = 0;
    /* Planar lighting, zero past K: the product reads whole blocks of 16 terms. */
    size_t blocks = (K + WL_SHT_TERM_BLOCK - 1) / WL_SHT_TERM_BLOCK, P = WL_SHT_TERM_BLOCK * blocks;
    memset(s->light_host, 0, 3 * P * sizeof *s->light_host);
    for (size_t i = 0; i < K; i++)
        for (int c = 0; c < 3; c++) s->light_host[c * P + i] = coeffs_rgb[3 * i + c];
    WL_CHECK(wl_mem_write(ctx, s->light, 0, 3 * P * sizeof(float), s->light_host));
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "sh", "wl_sh_relight_rows", &k));
    /* A CPU work-item walks a run of rows (a group per row would cost more than the row); a GPU's
     * work-items take one row each. Results do not depend on it. */
    size_t rows = (size_t)m->rows, local = launch_local(ctx, k);
    cl_uint per = ctx->desc.is_cpu ? 32u : 1u;
    cl_uint stride = m->K, cb = (cl_uint)blocks, cr = (cl_uint)rows;
    WL_CHECK(wl_set_args(ctx, k, "wl_sh_relight_rows", 8, sizeof(cl_mem), &s->coef, sizeof stride,
                         &stride, sizeof cb, &cb, sizeof cr, &cr, sizeof per, &per, sizeof(cl_mem),
                         &s->light, sizeof(cl_mem), &s->albedo, sizeof(cl_mem), &s->row_out));
    if (stats) {
        WL_CHECK(wl_finish(ctx));
        tp0 = wl_now();
    }
    WL_CHECK(wl_launch_1d(ctx, k, (rows + per - 1) / per, local));
    if (stats) {
        WL_CHECK(wl_finish(ctx));
        tp1 = wl_now();
    }
    WL_CHECK(wl_transport_resolve_rows(t, s->row_out, background_rgb, out_rgb,
                                       stats ? &resolve_ms : NULL));
    if (stats) {
        wl_relight_stats full; /* what the caller's struct holds, then this frame's fields */
        memset(&full, 0, sizeof full);
        memcpy(&full, stats, stats->size);
        full.terms = K;
        full.nnz_touched = (uint64_t)rows * K;
        full.product_ms = 1e3 * (tp1 - tp0);
        full.resolve_ms = resolve_ms;
        full.total_ms = 1e3 * (wl_now() - t0);
        /* coefficients and the row's albedo read, its RGB sum written */
        full.bytes_streamed = (uint64_t)rows * (4 * (uint64_t)K + 32);
        wl_options_store(stats, &full);
    }
    return WL_OK;
}
