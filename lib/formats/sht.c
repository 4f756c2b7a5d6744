/* The ".sh" companion file (lib/formats/sht.h, docs/FORMATS.md): META, the rows' albedo and their
 * SH coefficients in the library's container; the journal the precompute appends to; the parser.
 * No OpenCL and no context: it is fuzzed alone (tests/fuzz/fuzz_sh.c). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "formats/sht.h"
#include "formats/wlt.h"
#include "io/bytes.h"

enum { S_META, S_ALBEDO, S_COEF, S_COUNT };
static const char JOURNAL_TAG[4] = {'W', 'L', 'S', 'H'};
static const wl_container_spec SPEC = {
    .magic = WL_SHT_MAGIC, .version = WL_SHT_VERSION, .align = WL_SHT_ALIGN,
    .what = "an SH transport file", .old_magic = NULL,
    .hint = "precompute the scene again with --sh", .sections = S_COUNT};

/* META: u32 K, n, mode, width, height, chunk_rows, u64 rows, job hash, zeros to 64 bytes. */
static void meta_encode(uint8_t *b, const wl_sht_meta *m)
{
    memset(b, 0, WL_SHT_META_BYTES);
    wl_put32(b, 0, m->K);
    wl_put32(b, 4, m->n);
    wl_put32(b, 8, m->mode);
    wl_put32(b, 12, m->width);
    wl_put32(b, 16, m->height);
    wl_put32(b, 20, m->chunk_rows);
    wl_put64(b, 24, m->rows);
    wl_put64(b, 32, m->job_hash);
}

static void meta_decode(const uint8_t *b, wl_sht_meta *m)
{
    m->K = wl_get32(b, 0);
    m->n = wl_get32(b, 4);
    m->mode = wl_get32(b, 8);
    m->width = wl_get32(b, 12);
    m->height = wl_get32(b, 16);
    m->chunk_rows = wl_get32(b, 20);
    m->rows = wl_get64(b, 24);
    m->job_hash = wl_get64(b, 32);
}
#define META_USED 40u

static int is_square_terms(uint32_t K)
{
    if (K < 1 || K > WL_SHT_MAX_TERMS) return 0; /* first: L * L below must not wrap */
    uint32_t L = 1;
    while (L * L < K) L++;
    return L * L == K;
}

const char *wl_sht_meta_problem(const wl_sht_meta *m)
{
    if (!is_square_terms(m->K)) return "K is not a square L^2 in [1, 1024]";
    if (m->n < 1 || m->n > WL_CUBE_MAX || (m->n & (m->n - 1))) return "cube size is not a power of two in [1, 512]";
    if (m->mode != WL_TRANSPORT_IMAGE && m->mode != WL_TRANSPORT_VERTEX) return "unknown mode";
    if (m->width < 1 || m->height < 1 || (m->mode == WL_TRANSPORT_VERTEX && m->height != 1))
        return "width or height out of range";
    if (m->chunk_rows < 1 || m->chunk_rows > WL_WLT_MAX_TILE_ROWS) return "chunk rows out of range";
    if (m->rows > UINT32_MAX) return "more than 2^32 - 1 rows";
    return NULL;
}

/* ---- Parser ------------------------------------------------------------------------------- */

wl_result wl_sht_parse(const uint8_t *d, size_t size, wl_sht_view *v, wl_io_error *err)
{
    memset(v, 0, sizeof *v);
    wl_container_view cv;
    wl_result r = wl_container_parse(d, size, &SPEC, WL_CONTAINER_CHECK_CRC, &cv, err);
    if (r != WL_OK) return r;
    const uint8_t *mb, *ab, *cb;
    if ((r = wl_container_get(&cv, "META", WL_SHT_META_BYTES, &mb, NULL, err)) != WL_OK) return r;
    wl_sht_meta *m = &v->meta;
    meta_decode(mb, m);
    const char *bad = wl_sht_meta_problem(m);
    if (bad) return wl_io_fail(err, WL_ERROR_BAD_DATA, "META: %s", bad);
    for (size_t i = META_USED; i < WL_SHT_META_BYTES; i++)
        if (mb[i]) return wl_io_fail(err, WL_ERROR_BAD_DATA, "META: reserved byte %zu is not zero", i);
    if ((r = wl_container_get(&cv, "ALBD", 12 * m->rows, &ab, NULL, err)) != WL_OK ||
        (r = wl_container_get(&cv, "COEF", 4 * m->rows * m->K, &cb, NULL, err)) != WL_OK)
        return r;
    for (uint64_t i = 0; i < 3 * m->rows; i++) {
        float a = wl_getf(ab, 4 * i);
        if (!(a >= 0.0f) || isinf(a))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "row %llu: albedo %g is negative or not finite",
                              (unsigned long long)(i / 3), (double)a);
    }
    for (uint64_t i = 0; i < m->rows * m->K; i++)
        if (!isfinite(wl_getf(cb, 4 * i)))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "row %llu, term %llu: value is not finite",
                              (unsigned long long)(i / m->K), (unsigned long long)(i % m->K));
    /* 64-aligned sections of the caller's (mapped) bytes: float loads are aligned */
    v->albedo = (const float *)(const void *)ab;
    v->coef = (const float *)(const void *)cb;
    return WL_OK;
}

/* ---- Journal ------------------------------------------------------------------------------ */

struct wl_sht_journal {
    wl_sht_meta meta;
    wl_journal *jr;
    uint64_t rows, keep_rows;
    float *payload; /* chunk_rows x (3 + K): a record's albedo, then coefficients */
};

uint64_t wl_sht_journal_rows(const wl_sht_journal *j) { return j ? j->rows : 0; }

static size_t record_bytes(const wl_sht_meta *m, uint64_t rows)
{
    return (size_t)rows * (3 + m->K) * sizeof(float);
}

static void journal_free(wl_sht_journal *j, int remove_file)
{
    if (!j) return;
    wl_journal_close(j->jr, remove_file);
    free(j->payload);
    free(j);
}

void wl_sht_journal_abort(wl_sht_journal *j) { journal_free(j, 0); }

/* Whole records in order, up to the rows the .wlt journal kept: a record past keep_rows, or of a
 * size its rows do not give, is cut off with what follows and computed again. */
static wl_journal_verdict check_record(void *user, uint32_t rows, const uint8_t *payload,
                                       size_t bytes, wl_io_error *err)
{
    (void)payload;
    (void)err;
    wl_sht_journal *j = user;
    const wl_sht_meta *m = &j->meta;
    if (rows == 0 || rows > m->chunk_rows || j->rows + rows > j->keep_rows ||
        !(rows == m->chunk_rows || j->rows + rows == m->rows) || bytes != record_bytes(m, rows))
        return WL_JOURNAL_STOP;
    j->rows += rows;
    return WL_JOURNAL_KEEP;
}

wl_result wl_sht_journal_open(const char *path, const wl_sht_meta *meta, int resume,
                              uint64_t keep_rows, wl_sht_journal **out, uint64_t *rows_done,
                              wl_io_error *err)
{
    *out = NULL;
    *rows_done = 0;
    const char *bad = wl_sht_meta_problem(meta);
    if (bad) return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "%s: %s", path, bad);
    wl_sht_journal *j = calloc(1, sizeof *j);
    if (j) {
        j->meta = *meta;
        j->keep_rows = keep_rows;
        j->payload = malloc(record_bytes(meta, meta->chunk_rows));
    }
    if (!j || !j->payload) {
        journal_free(j, 0);
        return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    uint8_t job[WL_SHT_META_BYTES];
    meta_encode(job, meta);
    wl_journal_spec spec = {JOURNAL_TAG, WL_SHT_VERSION, job, sizeof job,
                            record_bytes(meta, meta->chunk_rows), check_record, j};
    wl_result r = wl_journal_open(path, &spec, resume, &j->jr, NULL, NULL, err);
    if (r != WL_OK) {
        journal_free(j, 0);
        return r;
    }
    *rows_done = j->rows;
    *out = j;
    return WL_OK;
}

wl_result wl_sht_journal_append(wl_sht_journal *j, uint64_t first_row, size_t rows,
                                const float *albedo, const float *coef, wl_io_error *err)
{
    const wl_sht_meta *m = &j->meta;
    if (rows == 0) return WL_OK;
    if (first_row != j->rows || rows > m->chunk_rows || first_row + rows > m->rows)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                          "rows %llu..%llu do not follow the %llu rows of %s (chunks of %u, %llu in all)",
                          (unsigned long long)first_row, (unsigned long long)(first_row + rows),
                          (unsigned long long)j->rows, wl_journal_path(j->jr), m->chunk_rows,
                          (unsigned long long)m->rows);
    memcpy(j->payload, albedo, rows * 3 * sizeof(float));
    memcpy(j->payload + 3 * rows, coef, rows * m->K * sizeof(float));
    wl_result r = wl_journal_append(j->jr, (uint32_t)rows, j->payload, record_bytes(m, rows), err);
    if (r == WL_OK) j->rows += rows;
    return r;
}

wl_result wl_sht_journal_finish(wl_sht_journal *j, wl_io_error *err)
{
    const wl_sht_meta *m = &j->meta;
    wl_result r = WL_OK;
    wl_container_writer *w = NULL;
    if (j->rows != m->rows) {
        r = wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "%s holds %llu rows, the job has %llu",
                       wl_journal_path(j->jr), (unsigned long long)j->rows,
                       (unsigned long long)m->rows);
        goto done;
    }
    const wl_container_decl decl[S_COUNT] = {
        {"META", WL_SHT_META_BYTES}, {"ALBD", 12 * m->rows}, {"COEF", 4 * m->rows * m->K}};
    if ((r = wl_journal_rewind(j->jr, err)) != WL_OK ||
        (r = wl_container_create(wl_journal_target(j->jr), WL_SHT_MAGIC, WL_SHT_VERSION, WL_SHT_ALIGN, decl, S_COUNT,
                                 &w, err)) != WL_OK)
        goto done;
    uint8_t meta[WL_SHT_META_BYTES];
    meta_encode(meta, m);
    wl_container_put(w, S_META, meta, sizeof meta);
    /* One pass over the journal fills both sections, each in row order. */
    for (uint64_t rows = 0; rows < m->rows;) {
        uint32_t n = 0;
        const uint8_t *p = NULL;
        size_t bytes = 0;
        if (wl_journal_next(j->jr, &n, &p, &bytes, err) != 1 || n == 0 || bytes != record_bytes(m, n)) {
            r = wl_io_fail(err, WL_ERROR_BAD_DATA, "journal %s changed or is corrupt at row %llu",
                           wl_journal_path(j->jr), (unsigned long long)rows);
            goto done;
        }
        wl_container_put(w, S_ALBEDO, p, (size_t)n * 12);
        wl_container_put(w, S_COEF, p + (size_t)n * 12, (size_t)n * m->K * 4);
        rows += n;
    }
    r = wl_container_commit(w, err);
    w = NULL;
done:
    wl_container_abort(w);
    journal_free(j, r == WL_OK);
    return r;
}
