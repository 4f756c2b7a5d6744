/* The row encoder: dense transport rows (texel basis) go through the device Haar transform, then
 * each row is thresholded by its relative L2 budget and quantized to half with a per-row scale,
 * and the chunk is appended to the .wlt journal with its transport importance (lib/formats/wlt.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/wl_internal.h"
#include "formats/wlt.h"

#define ENC_BUCKET_SHIFT 19 /* |c| bit pattern >> 19: 4096 buckets, 16 per octave */
#define ENC_BUCKETS (1u << (31 - ENC_BUCKET_SHIFT))

struct wl_wlt_writer_t {
    wl_context ctx; /* retained */
    wl_wlt_journal *j;
    unsigned n;
    size_t N, chunk_rows;
    float threshold;
    cl_mem in, out;
    float *coef;
    float *scale;
    uint32_t *nnz, *index;
    uint16_t *value;
    double *importance;
    uint64_t *scratch;
};

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static uint32_t mag_bits(float c)
{
    uint32_t x;
    memcpy(&x, &c, 4);
    return x & 0x7fffffffu;
}

size_t wl_wlt_encode_row(const float *coef, size_t N, float threshold, uint32_t *index,
                         uint16_t *value, float *scale, uint64_t *scratch)
{
    double energy = 0;
    float maxabs = 0;
    for (size_t i = 0; i < N; i++) {
        double c = coef[i];
        energy += c * c;
        float a = fabsf(coef[i]);
        if (a > maxabs) maxabs = a;
    }
    *scale = maxabs;
    if (maxabs == 0) return 0;
    double budget = (double)threshold * (double)threshold * energy;
    /* Keys order the coefficients by magnitude, then by descending index, so the ones dropped
     * first are the smallest and, among equals, the later ones. Everything with a key at most
     * `cut` is dropped. */
    uint64_t cut = 0;
    if (budget > 0) {
        static const size_t B = ENC_BUCKETS;
        double *be = calloc(B, sizeof *be);
        if (be) {
            for (size_t i = 0; i < N; i++) {
                double c = coef[i];
                be[mag_bits(coef[i]) >> ENC_BUCKET_SHIFT] += c * c;
            }
            double dropped = 0;
            size_t b = 0;
            while (b < B && dropped + be[b] <= budget) dropped += be[b++];
            free(be);
            if (b == B) return 0; /* unreachable: the whole energy exceeds its budget */
            /* Whole buckets below b are dropped; within bucket b, coefficient by coefficient. */
            cut = b ? ((uint64_t)(b << ENC_BUCKET_SHIFT) << 32) - 1 : 0;
            size_t m = 0;
            for (size_t i = 0; i < N; i++)
                if (mag_bits(coef[i]) >> ENC_BUCKET_SHIFT == b)
                    scratch[m++] = (uint64_t)mag_bits(coef[i]) << 32 | (0xffffffffu - (uint32_t)i);
            qsort(scratch, m, sizeof *scratch, cmp_u64);
            for (size_t e = 0; e < m; e++) {
                double c = coef[0xffffffffu - (uint32_t)scratch[e]];
                if (dropped + c * c > budget) break;
                dropped += c * c;
                cut = scratch[e];
            }
        } else {
            budget = 0; /* keep everything rather than fail: exact, only larger */
        }
    }
    size_t k = 0;
    for (size_t i = 0; i < N; i++) {
        uint32_t bits = mag_bits(coef[i]);
        if (bits == 0) continue;
        uint64_t key = (uint64_t)bits << 32 | (0xffffffffu - (uint32_t)i);
        if (budget > 0 && key <= cut) continue;
        uint16_t h = wl_half_from_float(coef[i] / maxabs);
        if ((h & 0x7fffu) == 0) continue; /* rounds to zero: contributes nothing */
        index[k] = (uint32_t)i;
        value[k] = h;
        k++;
    }
    return k;
}

void wl_wlt_writer_abort(wl_wlt_writer w)
{
    if (!w) return;
    wl_wlt_journal_abort(w->j);
    wl_mem_free(w->in);
    wl_mem_free(w->out);
    free(w->coef);
    free(w->scale);
    free(w->nnz);
    free(w->index);
    free(w->value);
    free(w->importance);
    free(w->scratch);
    wl_context_release(w->ctx);
    free(w);
}

static wl_result forward(wl_context ctx, const wl_io_error *e)
{
    return wl_fail(ctx, e->code, "%s", e->message);
}

wl_result wl_wlt_writer_open(wl_context ctx, const char *path, const wl_wlt_meta *meta,
                             int resume, wl_wlt_writer *out, size_t *rows_done)
{
    static const char fn[] = "wl_wlt_writer_open";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (rows_done) *rows_done = 0;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!path || !meta) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    wl_wlt_writer w = calloc(1, sizeof *w);
    if (!w) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_context_retain(ctx);
    w->ctx = ctx;
    wl_io_error e = {0, ""};
    if (wl_wlt_journal_open(path, meta, resume, &w->j, rows_done, &e) != WL_OK) {
        wl_wlt_writer_abort(w);
        return wl_fail(ctx, e.code, "%s: %s", path, e.message);
    }
    w->n = meta->n;
    w->N = (size_t)6 * meta->n * meta->n;
    w->chunk_rows = meta->chunk_rows;
    w->threshold = meta->threshold;
    size_t cells = w->chunk_rows * w->N;
    w->coef = malloc(cells * sizeof *w->coef);
    w->scale = malloc(w->chunk_rows * sizeof *w->scale);
    w->nnz = malloc(w->chunk_rows * sizeof *w->nnz);
    w->index = malloc(cells * sizeof *w->index);
    w->value = malloc(cells * sizeof *w->value);
    w->importance = malloc(w->N * sizeof *w->importance);
    w->scratch = malloc(w->N * sizeof *w->scratch);
    if (!w->coef || !w->scale || !w->nnz || !w->index || !w->value || !w->importance ||
        !w->scratch) {
        wl_wlt_writer_abort(w);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory for chunks of %u rows",
                       fn, meta->chunk_rows);
    }
    wl_result r = wl_mem_alloc(ctx, cells * sizeof(float), &w->in);
    if (r == WL_OK) r = wl_mem_alloc(ctx, cells * sizeof(float), &w->out);
    if (r != WL_OK) {
        wl_wlt_writer_abort(w);
        return r;
    }
    *out = w;
    return WL_OK;
}

size_t wl_wlt_writer_rows(wl_wlt_writer w) { return w ? wl_wlt_journal_rows(w->j) : 0; }

wl_result wl_wlt_writer_add(wl_wlt_writer w, size_t rows, const float *texels,
                            const wl_wlt_row_info *info)
{
    static const char fn[] = "wl_wlt_writer_add";
    if (!w) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: writer is NULL", fn);
    wl_context ctx = w->ctx;
    if (rows == 0) return WL_OK;
    if (!texels || !info) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    if (rows > w->chunk_rows)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %zu rows exceed chunk_rows %zu", fn,
                       rows, w->chunk_rows);
    const size_t N = w->N;
    for (size_t i = 0; i < rows * N; i++)
        if (!isfinite(texels[i]))
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: row %zu, texel %zu is not finite",
                           fn, wl_wlt_writer_rows(w) + i / N, i % N);
    WL_CHECK(wl_mem_write(ctx, w->in, 0, rows * N * sizeof(float), texels));
    WL_CHECK(wl_haar_forward_mem(ctx, w->n, rows, w->in, N, 1, w->out));
    WL_CHECK(wl_mem_read(ctx, w->out, 0, rows * N * sizeof(float), w->coef));
    memset(w->importance, 0, N * sizeof *w->importance);
    size_t at = 0;
    for (size_t r = 0; r < rows; r++) {
        const float *c = w->coef + r * N;
        const float *a = info[r].albedo;
        /* Rec. 709 luminance: the weight of a row in a grey-level sense. */
        double lum = 0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2];
        if (lum > 0)
            for (size_t i = 0; i < N; i++) w->importance[i] += fabs((double)c[i]) * lum;
        w->nnz[r] = (uint32_t)wl_wlt_encode_row(c, N, w->threshold, w->index + at, w->value + at,
                                                &w->scale[r], w->scratch);
        at += w->nnz[r];
    }
    wl_wlt_chunk chunk = {rows, info, w->scale, w->nnz, w->index, w->value, w->importance};
    return wl_wlt_writer_add_encoded(w, &chunk);
}

wl_result wl_wlt_writer_add_encoded(wl_wlt_writer w, const wl_wlt_chunk *chunk)
{
    static const char fn[] = "wl_wlt_writer_add_encoded";
    if (!w) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: writer is NULL", fn);
    if (!chunk || (chunk->rows && (!chunk->info || !chunk->scale || !chunk->nnz ||
                                   !chunk->importance)))
        return wl_fail(w->ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    wl_io_error e = {0, ""};
    if (wl_wlt_journal_append(w->j, chunk, &e) != WL_OK) return forward(w->ctx, &e);
    return WL_OK;
}

wl_result wl_wlt_writer_finish(wl_wlt_writer w)
{
    if (!w) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_wlt_writer_finish: writer is NULL");
    wl_context ctx = w->ctx;
    wl_context_retain(ctx);
    wl_io_error e = {0, ""};
    wl_result r = wl_wlt_journal_finish(w->j, &e);
    w->j = NULL;
    wl_wlt_writer_abort(w);
    if (r != WL_OK) forward(ctx, &e);
    wl_context_release(ctx);
    return r;
}
