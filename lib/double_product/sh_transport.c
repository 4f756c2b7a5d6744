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

#define JREC_MAGIC "WSHC"
#define JREC_BYTES 24u /* magic, u32 rows, u64 first row, u32 payload CRC, u32 CRC of bytes 0..19 */
#define PATH_CAP 4096

/* ---- Layout ------------------------------------------------------------------------------ */


static uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

uint64_t wl_sht_albedo_at(void) { return WL_SHT_HEADER_BYTES; }
uint64_t wl_sht_coef_at(uint64_t rows) { return align_up(WL_SHT_HEADER_BYTES + 12 * rows, WL_SHT_ALIGN); }
uint64_t wl_sht_file_bytes(uint64_t rows, uint32_t K) { return wl_sht_coef_at(rows) + 4 * rows * K; }

void wl_sht_header_encode(uint8_t *h, const char *magic, const wl_sht_meta *m, uint32_t crc_albedo,
                          uint32_t crc_coef)
{
    memset(h, 0, WL_SHT_HEADER_BYTES);
    memcpy(h, magic, 8);
    wl_put32(h, 8, WL_SHT_VERSION);
    wl_put32(h, 12, WL_SHT_HEADER_BYTES);
    wl_put32(h, 16, m->K);
    wl_put32(h, 20, m->n);
    wl_put32(h, 24, m->mode);
    wl_put32(h, 28, m->width);
    wl_put32(h, 32, m->height);
    wl_put32(h, 36, m->chunk_rows);
    wl_put64(h, 40, m->rows);
    wl_put64(h, 48, m->job_hash);
    wl_put32(h, WL_SHT_CRC_ALBEDO_AT, crc_albedo);
    wl_put32(h, WL_SHT_CRC_COEF_AT, crc_coef);
    wl_put32(h, WL_SHT_HEADER_CRC_AT, wl_crc32(0, h, WL_SHT_HEADER_CRC_AT));
}

static int is_square_terms(uint32_t K)
{
    if (K < 1 || K > WL_SHT_MAX_TERMS) return 0; /* first: L * L below must not wrap */
    uint32_t L = 1;
    while (L * L < K) L++;
    return L * L == K;
}

/* The fields' ranges; NULL if they are fine, else what is wrong. */
static const char *meta_problem(const wl_sht_meta *m)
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

static void header_decode(const uint8_t *h, wl_sht_meta *m)
{
    m->K = wl_get32(h, 16);
    m->n = wl_get32(h, 20);
    m->mode = wl_get32(h, 24);
    m->width = wl_get32(h, 28);
    m->height = wl_get32(h, 32);
    m->chunk_rows = wl_get32(h, 36);
    m->rows = wl_get64(h, 40);
    m->job_hash = wl_get64(h, 48);
}

/* ---- Writer ----------------------------------------------------------------------------- */

struct wl_sht_writer_t {
    wl_context ctx; /* retained */
    wl_sht_meta meta;
    char *path, *jpath;
    FILE *f;
    uint64_t rows;   /* rows in the journal */
    size_t N, blocks, rows_pad;
    cl_mem table;    /* blocks x N float16: Y_i(d_t), zero past K */
    cl_mem texels;   /* rows_pad x N */
    cl_mem out;      /* chunk_rows x K */
    float *payload;  /* chunk_rows x (3 + K): a record's albedo, then coefficients */
};

static char *concat(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    char *s = malloc(la + lb + 1);
    if (!s) return NULL;
    memcpy(s, a, la);
    memcpy(s + la, b, lb + 1);
    return s;
}

void wl_sht_writer_abort(wl_sht_writer w)
{
    if (!w) return;
    if (w->f) fclose(w->f);
    wl_mem_free(w->table);
    wl_mem_free(w->texels);
    wl_mem_free(w->out);
    free(w->payload);
    free(w->path);
    free(w->jpath);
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
    size_t floats = w->blocks * w->N * 16;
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
                    tab[((k / 16) * w->N + t) * 16 + k % 16] = (float)y[k];
            }
    free(y);
    wl_result r = wl_mem_write(ctx, w->table, 0, floats * sizeof *tab, tab);
    free(tab);
    return r;
}

static wl_result jfail_io(wl_sht_writer w, const char *what)
{
    return wl_fail(w->ctx, WL_ERROR_IO, "cannot %s %s: %s", what, w->jpath, strerror(errno));
}

/* Reads one record header and payload into w->payload; 1 for a valid record, 0 at a clean end,
 * -1 for a torn or corrupt one. */
static int read_record(wl_sht_writer w, uint64_t *first, uint32_t *rows)
{
    uint8_t h[JREC_BYTES];
    size_t got = fread(h, 1, sizeof h, w->f);
    if (got == 0 && feof(w->f)) return 0;
    if (got != sizeof h || memcmp(h, JREC_MAGIC, 4) || wl_crc32(0, h, 20) != wl_get32(h, 20)) return -1;
    *rows = wl_get32(h, 4);
    *first = wl_get64(h, 8);
    if (*rows == 0 || *rows > w->meta.chunk_rows || *first + *rows > w->meta.rows) return -1;
    size_t bytes = (size_t)*rows * (3 + w->meta.K) * sizeof(float);
    if (fread(w->payload, 1, bytes, w->f) != bytes) return -1;
    if (wl_crc32(0, w->payload, bytes) != wl_get32(h, 16)) return -1;
    return 1;
}

wl_result wl_sht_writer_open(wl_context ctx, const char *path, const wl_sht_meta *meta, int resume,
                             uint64_t keep_rows, wl_sht_writer *out, uint64_t *rows_done)
{
    static const char fn[] = "wl_sht_writer_open";
    *out = NULL;
    *rows_done = 0;
    const char *bad = meta_problem(meta);
    if (bad) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %s: %s", fn, path, bad);
    wl_sht_writer w = calloc(1, sizeof *w);
    if (!w) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_context_retain(ctx);
    w->ctx = ctx;
    w->meta = *meta;
    w->N = (size_t)6 * meta->n * meta->n;
    w->blocks = (meta->K + 15) / 16;
    w->rows_pad = (meta->chunk_rows + WL_SHT_ROWS - 1) / WL_SHT_ROWS * WL_SHT_ROWS;
    w->path = concat(path, "");
    w->jpath = concat(path, ".partial");
    w->payload = malloc((size_t)meta->chunk_rows * (3 + meta->K) * sizeof(float));
    if (!w->path || !w->jpath || !w->payload) {
        wl_sht_writer_abort(w);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    size_t table_bytes = w->blocks * w->N * 16 * sizeof(float);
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

    uint8_t hdr[WL_SHT_HEADER_BYTES];
    wl_sht_header_encode(hdr, WL_SHT_JMAGIC, meta, 0, 0);
    if (resume && (w->f = fopen(w->jpath, "r+b"))) {
        uint8_t old[WL_SHT_HEADER_BYTES];
        if (fread(old, 1, sizeof old, w->f) != sizeof old || memcmp(old, hdr, sizeof hdr)) {
            wl_sht_writer_abort(w);
            return wl_fail(ctx, WL_ERROR_BAD_DATA,
                           "journal %s.partial belongs to another job (its header differs: another "
                           "scene, cube size or number of SH terms); remove it or start without "
                           "resume", path);
        }
        long good = WL_SHT_HEADER_BYTES;
        uint64_t first = 0;
        uint32_t rows = 0;
        /* Whole records in order, up to the rows the .wlt journal kept; a torn record (killed
         * mid-write) or one past keep_rows is cut off and computed again. */
        while (read_record(w, &first, &rows) == 1 && first == w->rows && first + rows <= keep_rows &&
               (rows == meta->chunk_rows || first + rows == meta->rows)) {
            w->rows += rows;
            good = ftell(w->f);
            if (good < 0) break;
        }
        if (good < 0 || fflush(w->f) || ftruncate(fileno(w->f), good) || fseek(w->f, good, SEEK_SET)) {
            r = jfail_io(w, "truncate");
            wl_sht_writer_abort(w);
            return r;
        }
    } else {
        if (w->f) fclose(w->f);
        w->f = fopen(w->jpath, "w+b");
        if (!w->f || fwrite(hdr, 1, sizeof hdr, w->f) != sizeof hdr || fflush(w->f)) {
            r = jfail_io(w, "write");
            wl_sht_writer_abort(w);
            return r;
        }
    }
    *rows_done = w->rows;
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
    if (first_row != w->rows || rows > w->meta.chunk_rows || first_row + rows > w->meta.rows)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: rows %llu..%llu do not follow the %llu rows of %s (chunks of %u, %llu in all)",
                       fn, (unsigned long long)first_row, (unsigned long long)(first_row + rows),
                       (unsigned long long)w->rows, w->jpath, w->meta.chunk_rows,
                       (unsigned long long)w->meta.rows);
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
    size_t bytes = rows * (3 + K) * sizeof(float);
    uint8_t h[JREC_BYTES];
    memcpy(h, JREC_MAGIC, 4);
    wl_put32(h, 4, (uint32_t)rows);
    wl_put64(h, 8, first_row);
    wl_put32(h, 16, wl_crc32(0, w->payload, bytes));
    wl_put32(h, 20, wl_crc32(0, h, 20));
    if (fwrite(h, 1, sizeof h, w->f) != sizeof h || fwrite(w->payload, 1, bytes, w->f) != bytes ||
        fflush(w->f))
        return jfail_io(w, "append to");
    w->rows += rows;
    return WL_OK;
}

static int pwrite_all(int fd, const void *data, size_t bytes, uint64_t at)
{
    const uint8_t *p = data;
    while (bytes) {
        ssize_t k = pwrite(fd, p, bytes, (off_t)at);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return 0;
        p += k;
        at += (uint64_t)k;
        bytes -= (size_t)k;
    }
    return 1;
}

static void sync_folder(const char *path)
{
    char *copy = concat(path, "");
    if (!copy) return;
    int fd = open(dirname(copy), O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    free(copy);
}

/* Streams the journal once into the two sections (each record's rows at their offsets, the CRCs
 * accumulated in row order), then the header. */
static wl_result write_final(wl_sht_writer w, int fd, const char *tmp)
{
    wl_context ctx = w->ctx;
    const wl_sht_meta *m = &w->meta;
    if (w->rows != m->rows)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s holds %llu rows, the job has %llu",
                       w->jpath, (unsigned long long)w->rows, (unsigned long long)m->rows);
    if (fflush(w->f) || fseek(w->f, WL_SHT_HEADER_BYTES, SEEK_SET)) return jfail_io(w, "read");
    uint32_t crc_a = 0, crc_c = 0;
    uint64_t rows = 0, first = 0, coef_at = wl_sht_coef_at(m->rows);
    uint32_t n = 0;
    while (rows < m->rows) {
        if (read_record(w, &first, &n) != 1 || first != rows)
            return wl_fail(ctx, WL_ERROR_BAD_DATA, "journal %s changed or is corrupt at row %llu",
                           w->jpath, (unsigned long long)rows);
        const float *alb = w->payload, *coef = w->payload + 3 * (size_t)n;
        size_t ab = (size_t)n * 3 * sizeof(float), cb = (size_t)n * m->K * sizeof(float);
        crc_a = wl_crc32(crc_a, alb, ab);
        crc_c = wl_crc32(crc_c, coef, cb);
        if (!pwrite_all(fd, alb, ab, wl_sht_albedo_at() + 12 * first) ||
            !pwrite_all(fd, coef, cb, coef_at + 4 * first * m->K))
            return wl_fail(ctx, WL_ERROR_IO, "cannot write %s: %s", tmp, strerror(errno));
        rows += n;
    }
    uint8_t pad[WL_SHT_ALIGN] = {0}, hdr[WL_SHT_HEADER_BYTES];
    uint64_t pad_at = wl_sht_albedo_at() + 12 * m->rows;
    wl_sht_header_encode(hdr, WL_SHT_MAGIC, m, crc_a, crc_c);
    if (!pwrite_all(fd, pad, (size_t)(coef_at - pad_at), pad_at) ||
        !pwrite_all(fd, hdr, sizeof hdr, 0) || ftruncate(fd, (off_t)wl_sht_file_bytes(m->rows, m->K)) ||
        fsync(fd))
        return wl_fail(ctx, WL_ERROR_IO, "cannot write %s: %s", tmp, strerror(errno));
    return WL_OK;
}

wl_result wl_sht_writer_finish(wl_sht_writer w)
{
    wl_context ctx = w->ctx;
    char tmp[PATH_CAP];
    if (snprintf(tmp, sizeof tmp, "%s.tmp-%ld", w->path, (long)getpid()) >= (int)sizeof tmp) {
        wl_result r = wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "path too long: %s", w->path);
        wl_sht_writer_abort(w);
        return r;
    }
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    wl_result r = fd >= 0 ? WL_OK : wl_fail(ctx, WL_ERROR_IO, "cannot create %s: %s", tmp, strerror(errno));
    if (r == WL_OK) r = write_final(w, fd, tmp);
    if (fd >= 0 && close(fd) && r == WL_OK)
        r = wl_fail(ctx, WL_ERROR_IO, "cannot write %s: %s", tmp, strerror(errno));
    if (r == WL_OK && rename(tmp, w->path))
        r = wl_fail(ctx, WL_ERROR_IO, "cannot rename %s to %s: %s", tmp, w->path, strerror(errno));
    if (r != WL_OK) {
        if (fd >= 0) remove(tmp);
        wl_sht_writer_abort(w); /* the journal stays */
        return r;
    }
    sync_folder(w->path);
    fclose(w->f);
    w->f = NULL;
    remove(w->jpath);
    wl_sht_writer_abort(w);
    return WL_OK;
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

/* Everything the product and the resolve rely on, before anything touches the device. */
wl_result wl_sht_parse(const uint8_t *d, size_t size, wl_sht_meta *m, wl_wlt_error *err)
{
    if (size < WL_SHT_HEADER_BYTES)
        return wl_wlt_fail(
            err, WL_ERROR_BAD_DATA,
            "%zu bytes is too short for an SH transport file (the header alone is %u)", size,
            WL_SHT_HEADER_BYTES);
    if (!memcmp(d, WL_SHT_JMAGIC, 8))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                           "an unfinished SH projection journal, not an SH transport file (resume "
                           "the precompute)");
    if (memcmp(d, WL_SHT_MAGIC, 8))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "not an SH transport file (bad magic)");
    uint32_t version = wl_get32(d, 8);
    if (version > WL_SHT_VERSION)
        return wl_wlt_fail(err, WL_ERROR_UNSUPPORTED,
                           "format version %u; this library reads version %u", version,
                           WL_SHT_VERSION);
    if (version != WL_SHT_VERSION || wl_get32(d, 12) != WL_SHT_HEADER_BYTES)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "bad version %u or header size %u", version,
                           wl_get32(d, 12));
    if (wl_crc32(0, d, WL_SHT_HEADER_CRC_AT) != wl_get32(d, WL_SHT_HEADER_CRC_AT))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "header checksum mismatch (corrupted)");
    header_decode(d, m);
    const char *bad = meta_problem(m);
    if (bad) return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "header: %s", bad);
    for (size_t i = 64; i < WL_SHT_HEADER_CRC_AT; i++)
        if (d[i])
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "header: reserved byte %zu is not zero", i);
    uint64_t want = wl_sht_file_bytes(m->rows, m->K);
    if (size != want)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                           "%zu bytes, but %llu rows x %u terms make %llu (truncated or extended)",
                           size, (unsigned long long)m->rows, m->K, (unsigned long long)want);
    uint64_t a0 = wl_sht_albedo_at(), c0 = wl_sht_coef_at(m->rows);
    if (wl_crc32(0, d + a0, (size_t)(12 * m->rows)) != wl_get32(d, WL_SHT_CRC_ALBEDO_AT))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "section albedo: checksum mismatch (corrupted)");
    if (wl_crc32(0, d + c0, (size_t)(4 * m->rows * m->K)) != wl_get32(d, WL_SHT_CRC_COEF_AT))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                           "section coefficients: checksum mismatch (corrupted)");
    for (uint64_t i = a0 + 12 * m->rows; i < c0; i++)
        if (d[i])
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "padding byte %llu is not zero",
                               (unsigned long long)i);
    for (uint64_t i = 0; i < 3 * m->rows; i++) {
        float v;
        memcpy(&v, d + a0 + 4 * i, 4);
        if (!(v >= 0.0f) || isinf(v))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                               "row %llu: albedo %g is negative or not finite",
                               (unsigned long long)(i / 3), (double)v);
    }
    for (uint64_t i = 0; i < m->rows * m->K; i++) {
        float v;
        memcpy(&v, d + c0 + 4 * i, 4);
        if (!isfinite(v))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "row %llu, term %llu: value is not finite",
                               (unsigned long long)(i / m->K), (unsigned long long)(i % m->K));
    }
    return WL_OK;
}

/* The .wlt a ".sh" was written beside: if it is there and its header is a valid one, it must be
 * the job the .sh was projected from (a later precompute without --sh leaves an old .sh behind). */
static wl_result check_sibling(wl_context ctx, const char *path, const wl_sht_meta *m)
{
    size_t len = strlen(path);
    if (len < 4 || strcmp(path + len - 3, ".sh")) return WL_OK;
    char wlt[PATH_CAP];
    if (len - 3 >= sizeof wlt) return WL_OK;
    memcpy(wlt, path, len - 3);
    wlt[len - 3] = 0;
    FILE *f = fopen(wlt, "rb");
    if (!f) return WL_OK;
    uint8_t h[WL_WLT_HEADER_BYTES];
    size_t got = fread(h, 1, sizeof h, f);
    fclose(f);
    if (got != sizeof h || memcmp(h, "WLT1", 4) || wl_crc32(0, h, 1020) != wl_get32(h, 1020)) return WL_OK;
    uint64_t rows = wl_get64(h, 56), job = wl_get64(h, 80);
    uint32_t n = wl_get32(h, 16);
    if (rows == m->rows && job == m->job_hash && n == m->n) return WL_OK;
    return wl_fail(ctx, WL_ERROR_BAD_DATA,
                   "%s does not belong to %s: it was projected from job %016llx (%llu rows, cube %u), "
                   "%s is job %016llx (%llu rows, cube %u); precompute again with --sh",
                   path, wlt, (unsigned long long)m->job_hash, (unsigned long long)m->rows, m->n, wlt,
                   (unsigned long long)job, (unsigned long long)rows, n);
}

static wl_result upload(wl_sh_transport s, const uint8_t *d)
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
    WL_CHECK(wl_mem_alloc(ctx, cbytes + 16 * sizeof(float), &s->coef));
    WL_CHECK(wl_mem_alloc(ctx, (rows ? rows : 1) * 4 * sizeof(float), &s->albedo));
    WL_CHECK(wl_mem_alloc(ctx, (rows ? rows : 1) * 4 * sizeof(float), &s->row_out));
    WL_CHECK(wl_mem_alloc(ctx, 3 * 16 * s->lblocks * sizeof(float), &s->light));
    float zero[16] = {0};
    if (cbytes) WL_CHECK(wl_mem_write(ctx, s->coef, 0, cbytes, d + wl_sht_coef_at(m->rows)));
    WL_CHECK(wl_mem_write(ctx, s->coef, cbytes, sizeof zero, zero));
    float *a4 = malloc((rows ? rows : 1) * 4 * sizeof *a4);
    if (!a4) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", s->path);
    for (size_t r = 0; r < rows; r++) {
        memcpy(a4 + 4 * r, d + wl_sht_albedo_at() + 12 * r, 12);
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
    wl_sht_meta m;
    wl_sh_transport s = NULL;
    wl_wlt_error e;
    wl_result r = wl_sht_parse(d, size, &m, &e);
    if (r != WL_OK) r = wl_fail(ctx, r, "%s: %s", path, e.message);
    if (r == WL_OK) r = check_sibling(ctx, path, &m);
    if (r == WL_OK && !(s = calloc(1, sizeof *s)))
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    if (r == WL_OK) {
        wl_context_retain(ctx);
        s->ctx = ctx;
        s->meta = m;
        s->lblocks = (m.K + 15) / 16;
        s->path = concat(path, "");
        s->light_host = malloc(3 * 16 * s->lblocks * sizeof *s->light_host);
        if (!s->path || !s->light_host) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    }
    if (r == WL_OK) r = upload(s, d);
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
    if (stats && stats->size != sizeof *stats)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: stats.size is %zu, expected sizeof(wl_relight_stats) = %zu", fn,
                       stats->size, sizeof *stats);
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
    size_t blocks = (K + 15) / 16, P = 16 * blocks;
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
        stats->terms = K;
        stats->nnz_touched = (uint64_t)rows * K;
        stats->product_ms = 1e3 * (tp1 - tp0);
        stats->resolve_ms = resolve_ms;
        stats->total_ms = 1e3 * (wl_now() - t0);
        /* coefficients and the row's albedo read, its RGB sum written */
        stats->bytes_streamed = (uint64_t)rows * (4 * (uint64_t)K + 32);
    }
    return WL_OK;
}
