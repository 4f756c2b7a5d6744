/* The .wlt transport file (docs/FORMATS.md, the tiled layout in docs/TRANSPORT.md): its records in
 * the journal of lib/io/journal.c, the conversion of a journal into the tiled file in the
 * container of lib/io/container.c, and the parser that validates every byte the relight kernel
 * trusts. No OpenCL and no context: it is fuzzed alone. */
#define _POSIX_C_SOURCE 200809L
#include "io/bytes.h"
#include "scene/scene.h"
#include "formats/wlt.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the .wlt reader and writer assume a little-endian host (the file is little-endian)"
#endif

#define ROW_BYTES 24       /* u32 pixel, f32 albedo[3], f32 coverage, f32 scale */
#define JROW_BYTES 28      /* the same + u32 nnz, in the journal */
#define PIXEL_BYTES 8
#define TILE_BYTES 16
/* Byte offsets within the META section (docs/FORMATS.md); the rest of its 768 bytes is zero. */
#define M_MODE 0
#define M_N 4
#define M_WIDTH 8
#define M_HEIGHT 12
#define M_TILE_ROWS 16
#define M_TILES 20
#define M_QUANT 24
#define M_INDEX_BYTES 28
#define M_THRESHOLD 32
#define M_CHUNK_ROWS 36
#define M_DIVISOR 40
#define M_CONSTANT 44      /* u32 flag, then f32 rgb[3] at 48 */
#define M_CONSTANT_RGB 48
#define M_FILM 60          /* u32 film width, height (vertex mode) */
#define M_HALF_BAND 68     /* u32: byte files, the corner of each face kept in half slabs */
#define M_PIXELS 72        /* u64 pixels, rows, nnz, columns, job hash */
#define M_ROWS 80
#define M_NNZ 88
#define M_COLUMNS 96
#define M_JOB 104
#define M_CAMERA 112       /* f64 camera_to_world[16], fov_x, near, far, principal offset[2] */
#define M_ENV_SCALE 280    /* f64 scale, envmap_to_world[16] */
#define M_ENVMAP 416       /* char[256], NUL-terminated */
#define M_RESERVED (M_ENVMAP + WL_WLT_PATH_MAX)
_Static_assert(M_RESERVED <= WL_WLT_META_BYTES, "META layout");

static const char JOURNAL_TAG[4] = {'W', 'L', 'T', ' '};
static const char *const TAGS[WL_WLT_SECTIONS] = {"ROWS", "PIXL", "IMPO", "TILE", "BLKS"};

static const wl_container_spec SPEC = {
    .magic = WL_WLT_MAGIC, .version = WL_WLT_VERSION, .align = WL_WLT_ALIGN,
    .what = "a wavelight transport file", .old_magic = "WLT1",
    .hint = "precompute the scene again", .sections = 1 + WL_WLT_SECTIONS};

uint32_t wl_wlt_index_bytes(unsigned n) { return 6ull * n * n <= 65536ull ? 2u : 4u; }

#define align_up wl_align_up

void wl_wlt_block_parts(uint32_t columns, uint32_t index_bytes, uint64_t *desc_at,
                        uint64_t *payload_at)
{
    uint64_t d = align_up((uint64_t)columns * index_bytes, 4);
    *desc_at = d;
    *payload_at = d + 4ull * columns;
}

uint64_t wl_wlt_block_bytes(uint32_t columns, uint32_t words, uint32_t index_bytes)
{
    uint64_t d, p;
    wl_wlt_block_parts(columns, index_bytes, &d, &p);
    return align_up(p + 4ull * words, WL_WLT_ALIGN);
}

uint32_t wl_wlt_slab_halves(uint32_t rows)
{
    return (uint32_t)align_up(rows, WL_WLT_SLAB_ROWS);
}

uint32_t wl_wlt_slab_words(uint32_t rows, int bytes)
{
    uint32_t h = wl_wlt_slab_halves(rows);
    return bytes ? 1 + h / 4 : h / 2;
}

int wl_wlt_column_bytes(const wl_wlt_meta *m, uint32_t col)
{
    if (m->quantization != WL_WLT_QUANT_BYTE) return 0;
    const uint32_t p = col % (m->n * m->n), y = p / m->n, x = p % m->n;
    return !(y < m->half_band && x < m->half_band);
}

float wl_wlt_byte_scale(float maxabs) { return maxabs / 127.0f; }

int wl_wlt_byte_quantize(float v, float scale)
{
    float q = rintf(v / scale); /* the default rounding: to nearest, ties to even */
    return q > 127.0f ? 127 : q < -127.0f ? -127 : (int)q;
}

void wl_wlt_tile_get(const wl_wlt_view *v, uint32_t t, wl_wlt_tile *out)
{
    const uint8_t *d = v->tiles_data + 16 * (size_t)t;
    uint64_t off, desc_at, payload_at;
    memcpy(&off, d, 8);
    memcpy(&out->columns, d + 8, 4);
    memcpy(&out->words, d + 12, 4);
    out->rows = (uint32_t)((uint64_t)t + 1 < v->tiles
                               ? v->meta.tile_rows
                               : v->rows - (uint64_t)t * v->meta.tile_rows);
    out->slab_halves = wl_wlt_slab_halves(out->rows);
    out->quantization = v->quantization;
    out->index_bytes = v->index_bytes;
    out->block = v->blocks_data + off;
    wl_wlt_block_parts(out->columns, v->index_bytes, &desc_at, &payload_at);
    out->payload = out->block + payload_at;
}

int wl_wlt_tile_column(const wl_wlt_tile *tl, uint32_t c, uint32_t *index, uint32_t *begin,
                       uint32_t *end)
{
    uint64_t desc_at, payload_at;
    wl_wlt_block_parts(tl->columns, tl->index_bytes, &desc_at, &payload_at);
    uint32_t col = 0, w, prev = 0;
    memcpy(&col, tl->block + (size_t)c * tl->index_bytes, tl->index_bytes);
    memcpy(&w, tl->block + desc_at + 4 * (size_t)c, 4);
    if (c) memcpy(&prev, tl->block + desc_at + 4 * (size_t)(c - 1), 4);
    *index = col;
    *begin = prev & ~WL_WLT_DENSE_FLAG;
    *end = w & ~WL_WLT_DENSE_FLAG;
    return (w & WL_WLT_DENSE_FLAG) != 0;
}

double wl_wlt_slab_value(const wl_wlt_tile *tl, uint32_t begin, uint32_t end, uint32_t r)
{
    const uint8_t *slab = tl->payload + 4 * (size_t)begin;
    if (end - begin != tl->slab_halves / 2) {
        float sc;
        memcpy(&sc, slab, 4);
        return (double)(int8_t)slab[4 + (size_t)r] * (double)sc;
    }
    uint16_t h;
    memcpy(&h, slab + 2 * (size_t)r, 2);
    return wl_half_to_float(h);
}

const char *wl_wlt_section_name(unsigned s)
{
    static const char *const names[WL_WLT_SECTIONS] = {"rows", "pixels", "importance", "tiles",
                                                       "blocks"};
    return s < WL_WLT_SECTIONS ? names[s] : "unknown";
}

/* ---- The META section ------------------------------------------------------------------------ */

typedef struct layout {
    uint32_t tiles, index_bytes;
    uint64_t pixels, rows, nnz, columns;
} layout;

/* META: the job's parameters and the file's counts; the journal's job is the same with zero
 * counts, so a resumed job must match it byte for byte. */
static void meta_encode(uint8_t *b, const wl_wlt_meta *m, const layout *l)
{
    memset(b, 0, WL_WLT_META_BYTES);
    wl_put32(b, M_MODE, m->mode);
    wl_put32(b, M_N, m->n);
    wl_put32(b, M_WIDTH, m->width);
    wl_put32(b, M_HEIGHT, m->height);
    wl_put32(b, M_TILE_ROWS, m->tile_rows);
    wl_put32(b, M_TILES, l->tiles);
    wl_put32(b, M_QUANT, m->quantization);
    wl_put32(b, M_INDEX_BYTES, wl_wlt_index_bytes(m->n));
    wl_putf(b, M_THRESHOLD, m->threshold);
    wl_put32(b, M_CHUNK_ROWS, m->chunk_rows);
    wl_put32(b, M_DIVISOR, m->dense_divisor);
    wl_put32(b, M_HALF_BAND, m->half_band);
    wl_put32(b, M_CONSTANT, m->constant);
    for (int c = 0; c < 3; c++) wl_putf(b, M_CONSTANT_RGB + 4 * c, m->constant_rgb[c]);
    wl_put32(b, M_FILM, m->film_width);
    wl_put32(b, M_FILM + 4, m->film_height);
    wl_put64(b, M_PIXELS, l->pixels);
    wl_put64(b, M_ROWS, l->rows);
    wl_put64(b, M_NNZ, l->nnz);
    wl_put64(b, M_COLUMNS, l->columns);
    wl_put64(b, M_JOB, m->job_hash);
    for (int i = 0; i < 16; i++) wl_putd(b, M_CAMERA + 8 * i, m->camera_to_world[i]);
    wl_putd(b, M_CAMERA + 128, m->fov_x);
    wl_putd(b, M_CAMERA + 136, m->near_clip);
    wl_putd(b, M_CAMERA + 144, m->far_clip);
    wl_putd(b, M_CAMERA + 152, m->principal_offset[0]);
    wl_putd(b, M_CAMERA + 160, m->principal_offset[1]);
    wl_putd(b, M_ENV_SCALE, m->envmap_scale);
    for (int i = 0; i < 16; i++) wl_putd(b, M_ENV_SCALE + 8 + 8 * i, m->envmap_to_world[i]);
    memcpy(b + M_ENVMAP, m->envmap, strnlen(m->envmap, WL_WLT_PATH_MAX - 1));
}

static void meta_decode(const uint8_t *b, wl_wlt_meta *m, layout *l)
{
    memset(m, 0, sizeof *m);
    m->mode = wl_get32(b, M_MODE);
    m->n = wl_get32(b, M_N);
    m->width = wl_get32(b, M_WIDTH);
    m->height = wl_get32(b, M_HEIGHT);
    m->tile_rows = wl_get32(b, M_TILE_ROWS);
    m->threshold = wl_getf(b, M_THRESHOLD);
    m->chunk_rows = wl_get32(b, M_CHUNK_ROWS);
    m->dense_divisor = wl_get32(b, M_DIVISOR);
    m->quantization = wl_get32(b, M_QUANT);
    m->half_band = wl_get32(b, M_HALF_BAND);
    m->constant = wl_get32(b, M_CONSTANT);
    for (int c = 0; c < 3; c++) m->constant_rgb[c] = wl_getf(b, M_CONSTANT_RGB + 4 * c);
    m->film_width = wl_get32(b, M_FILM);
    m->film_height = wl_get32(b, M_FILM + 4);
    m->job_hash = wl_get64(b, M_JOB);
    for (int i = 0; i < 16; i++) m->camera_to_world[i] = wl_getd(b, M_CAMERA + 8 * i);
    m->fov_x = wl_getd(b, M_CAMERA + 128);
    m->near_clip = wl_getd(b, M_CAMERA + 136);
    m->far_clip = wl_getd(b, M_CAMERA + 144);
    m->principal_offset[0] = wl_getd(b, M_CAMERA + 152);
    m->principal_offset[1] = wl_getd(b, M_CAMERA + 160);
    m->envmap_scale = wl_getd(b, M_ENV_SCALE);
    for (int i = 0; i < 16; i++) m->envmap_to_world[i] = wl_getd(b, M_ENV_SCALE + 8 + 8 * i);
    memcpy(m->envmap, b + M_ENVMAP, WL_WLT_PATH_MAX);
    m->envmap[WL_WLT_PATH_MAX - 1] = 0;
    l->tiles = wl_get32(b, M_TILES);
    l->index_bytes = wl_get32(b, M_INDEX_BYTES);
    l->pixels = wl_get64(b, M_PIXELS);
    l->rows = wl_get64(b, M_ROWS);
    l->nnz = wl_get64(b, M_NNZ);
    l->columns = wl_get64(b, M_COLUMNS);
}

static uint64_t meta_pixels(const wl_wlt_meta *m) { return (uint64_t)m->width * m->height; }

static wl_result check_meta(const wl_wlt_meta *m, wl_io_error *err)
{
    if (m->mode != WL_TRANSPORT_IMAGE && m->mode != WL_TRANSPORT_VERTEX)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "mode %u is neither image (0) nor vertex (1)", m->mode);
    if (m->n < 1 || m->n > WL_CUBE_MAX || (m->n & (m->n - 1)))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "cube size %u is not a power of two in [1, %u]", m->n,
                    WL_CUBE_MAX);
    if (m->width < 1 || m->height < 1 || meta_pixels(m) > UINT32_MAX)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "size %u x %u is empty or has more than 2^32 pixels",
                    m->width, m->height);
    if (m->mode == WL_TRANSPORT_VERTEX && m->height != 1)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "vertex mode needs height 1, not %u", m->height);
    if (m->tile_rows < 1 || m->tile_rows > WL_WLT_MAX_TILE_ROWS)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "tile rows %u is not in [1, %u]", m->tile_rows,
                    WL_WLT_MAX_TILE_ROWS);
    if (m->chunk_rows < 1)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "chunk rows is 0");
    if (m->dense_divisor < 1 || m->dense_divisor > WL_WLT_MAX_DENSE_DIVISOR)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "dense divisor %u is not in [1, %d]", m->dense_divisor,
                    WL_WLT_MAX_DENSE_DIVISOR);
    if (!(m->threshold >= 0.0f && m->threshold < 1.0f))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "threshold %g is not in [0, 1)", (double)m->threshold);
    if (m->mode == WL_TRANSPORT_IMAGE && (m->film_width || m->film_height))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "image mode with a film size %u x %u (must be 0)",
                    m->film_width, m->film_height);
    if ((m->film_width == 0) != (m->film_height == 0) ||
        (uint64_t)m->film_width * m->film_height > UINT32_MAX)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "film size %u x %u is half empty or over 2^32 pixels",
                    m->film_width, m->film_height);
    if (m->constant > 1)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "constant-environment flag %u is neither 0 nor 1",
                    m->constant);
    for (int c = 0; c < 3; c++) {
        float v = m->constant_rgb[c];
        uint32_t bits;
        memcpy(&bits, &v, 4);
        if (m->constant ? !(v >= 0.0f && v <= 3.4028234663852886e38f) : bits != 0)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "constant radiance %g is %s", (double)v,
                        m->constant ? "negative or not finite" : "set without its flag");
    }
    /* The camera: all zero where none was recorded (files that tools and tests write), else one
     * that every reader can trace (the checks of the scene reader, wl_camera_problem). */
    wl_camera c;
    memset(&c, 0, sizeof c);
    memcpy(c.to_world, m->camera_to_world, sizeof c.to_world);
    c.fov_x = m->fov_x;
    c.near_clip = m->near_clip;
    c.far_clip = m->far_clip;
    memcpy(c.principal_offset, m->principal_offset, sizeof c.principal_offset);
    static const wl_camera none;
    if (memcmp(c.to_world, none.to_world, sizeof c.to_world) || c.fov_x != 0 || c.near_clip != 0 ||
        c.far_clip != 0 || c.principal_offset[0] != 0 || c.principal_offset[1] != 0) {
        int vertex_film = m->mode == WL_TRANSPORT_VERTEX;
        c.width = vertex_film ? (m->film_width ? m->film_width : 1) : m->width;
        c.height = vertex_film ? (m->film_height ? m->film_height : 1) : m->height;
        char why[256];
        const char *bad = wl_camera_problem(&c, why, sizeof why);
        if (bad) return wl_io_fail(err, WL_ERROR_BAD_DATA, "camera: %s", bad);
    }
    if (!(m->envmap_scale >= 0 && m->envmap_scale <= 3.4028234663852886e38))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "environment scale %g is negative or not finite",
                    m->envmap_scale);
    for (int i = 0; i < 16; i++)
        if (!isfinite(m->envmap_to_world[i]))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "environment-to-world entry %d is not finite", i);
    return WL_OK;
}

/* ---- Parser -------------------------------------------------------------------------------- */

static int finite_nonneg(float v) { return v >= 0.0f && v <= 3.4028234663852886e38f; }
static int half_finite(uint16_t h) { return (h & 0x7c00u) != 0x7c00u; }

/* The container and META alone (sections' CRCs only if check_crc): what wl_wlt_peek and
 * wl_wlt_parse share. */
static wl_result parse_frame(const uint8_t *data, size_t size, unsigned flags, wl_wlt_view *v,
                             wl_container_view *cv, wl_io_error *err)
{
    memset(v, 0, sizeof *v);
    wl_result r = wl_container_parse(data, size, &SPEC, flags, cv, err);
    if (r != WL_OK) return r;
    v->version = cv->version;
    const uint8_t *mb;
    if ((r = wl_container_get(cv, "META", WL_WLT_META_BYTES, &mb, NULL, err)) != WL_OK) return r;
    if ((flags & WL_CONTAINER_CHECK_CRC) == 0 &&
        wl_crc32(0, mb, WL_WLT_META_BYTES) != cv->section[0].crc)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "section META: checksum mismatch (corrupted)");
    layout l;
    meta_decode(mb, &v->meta, &l);
    if (mb[M_ENVMAP + WL_WLT_PATH_MAX - 1] != 0)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "envmap name is not NUL-terminated");
    for (size_t i = M_RESERVED; i < WL_WLT_META_BYTES; i++)
        if (mb[i]) return wl_io_fail(err, WL_ERROR_BAD_DATA, "reserved META bytes are not zero");
    if ((r = check_meta(&v->meta, err)) != WL_OK) return r;
    v->tiles = l.tiles;
    v->quantization = v->meta.quantization;
    v->index_bytes = l.index_bytes;
    v->pixels = l.pixels;
    v->rows = l.rows;
    v->nnz = l.nnz;
    v->columns = l.columns;
    return WL_OK;
}

wl_result wl_wlt_peek(const uint8_t *data, size_t size, wl_wlt_view *v, wl_io_error *err)
{
    wl_container_view cv;
    return parse_frame(data, size, 0, v, &cv, err);
}

wl_result wl_wlt_parse(const uint8_t *data, size_t size, wl_wlt_view *v, wl_io_error *err)
{
    wl_container_view cv;
    wl_result r = parse_frame(data, size, WL_CONTAINER_CHECK_CRC, v, &cv, err);
    if (r != WL_OK) return r;
    const wl_wlt_meta *m = &v->meta;
    const uint64_t N = 6ull * m->n * m->n;
    if (v->quantization != WL_WLT_QUANT_HALF && v->quantization != WL_WLT_QUANT_BYTE)
        return wl_io_fail(err, WL_ERROR_UNSUPPORTED,
                          "quantization %u is unknown (1: half x row scale, 2: 8-bit slabs)",
                          v->quantization);
    if (v->quantization == WL_WLT_QUANT_BYTE ? m->half_band > m->n : m->half_band != 0)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "half band %u is out of range (%s)", m->half_band,
                          v->quantization == WL_WLT_QUANT_BYTE ? "at most the cube size"
                                                               : "0 in a half file");
    if (v->index_bytes != wl_wlt_index_bytes(m->n))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "index width %u bytes, expected %u for cube %u",
                    v->index_bytes, wl_wlt_index_bytes(m->n), m->n);
    if (v->pixels != meta_pixels(m))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "pixel count %llu is not %u x %u",
                    (unsigned long long)v->pixels, m->width, m->height);
    if (v->rows > UINT32_MAX)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "row count %llu exceeds 2^32 - 1",
                    (unsigned long long)v->rows);
    if ((uint64_t)v->tiles != (v->rows + m->tile_rows - 1) / m->tile_rows)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "tile count %u does not match %llu rows in tiles of %u",
                    v->tiles, (unsigned long long)v->rows, m->tile_rows);

    const uint64_t expect[WL_WLT_SECTIONS] = {v->rows * ROW_BYTES, v->pixels * PIXEL_BYTES, N * 4,
                                              (uint64_t)v->tiles * TILE_BYTES,
                                              WL_CONTAINER_OPEN_ENDED};
    const uint8_t **ptrs[WL_WLT_SECTIONS] = {&v->rows_data, &v->pixels_data, &v->importance_data,
                                             &v->tiles_data, &v->blocks_data};
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) {
        /* in the order of the table, after META */
        if (memcmp(cv.section[1 + s].tag, TAGS[s], 4))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %u is %s, expected %s", 1 + s,
                              cv.section[1 + s].tag, TAGS[s]);
        if ((r = wl_container_get(&cv, TAGS[s], expect[s], ptrs[s], &v->sec_bytes[s], err)) != WL_OK)
            return r;
        v->sec_offset[s] = cv.section[1 + s].offset;
    }

    /* Rows: their pixel, and factors the resolve multiplies by. */
    for (uint64_t i = 0; i < v->rows; i++) {
        const uint8_t *p = v->rows_data + ROW_BYTES * i;
        uint32_t pix = wl_get32(p, 0);
        float a0 = wl_getf(p, 4), a1 = wl_getf(p, 8), a2 = wl_getf(p, 12), cov = wl_getf(p, 16),
              sc = wl_getf(p, 20);
        if (pix >= v->pixels)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "row %llu: pixel %u is out of range (%llu pixels)",
                        (unsigned long long)i, pix, (unsigned long long)v->pixels);
        if (!finite_nonneg(a0) || !finite_nonneg(a1) || !finite_nonneg(a2))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "row %llu: albedo is negative or not finite",
                        (unsigned long long)i);
        if (!(cov >= 0.0f && cov <= 1.0f))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "row %llu: coverage %g is not in [0, 1]",
                        (unsigned long long)i, (double)cov);
        if (!finite_nonneg(sc))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "row %llu: scale is negative or not finite",
                        (unsigned long long)i);
    }
    /* Pixels: each range holds only that pixel's rows and the ranges cover every row, so they
     * are disjoint and the resolve reads each row once. */
    uint64_t covered = 0;
    for (uint64_t p = 0; p < v->pixels; p++) {
        uint32_t first = wl_get32(v->pixels_data, PIXEL_BYTES * p),
                 count = wl_get32(v->pixels_data, PIXEL_BYTES * p + 4);
        if (count == 0 && first != 0)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: no rows but first row %u",
                        (unsigned long long)p, first);
        if ((uint64_t)first + count > v->rows)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: rows %u..%llu are out of range",
                        (unsigned long long)p, first, (unsigned long long)first + count);
        for (uint32_t r2 = first; r2 < first + count; r2++)
            if (wl_get32(v->rows_data, ROW_BYTES * (uint64_t)r2) != p)
                return wl_io_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: its row %u belongs to pixel %u",
                            (unsigned long long)p, r2, wl_get32(v->rows_data, ROW_BYTES * (uint64_t)r2));
        covered += count;
    }
    if (covered != v->rows)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "pixel ranges cover %llu rows of %llu",
                    (unsigned long long)covered, (unsigned long long)v->rows);
    for (uint64_t i = 0; i < N; i++)
        if (!finite_nonneg(wl_getf(v->importance_data, 4 * i)))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "importance %llu is negative or not finite",
                        (unsigned long long)i);

    /* Tiles: contiguous blocks in order. Each column is a dense slab or sparse packed entries,
     * as the divisor rule says (so the flag is checked, not trusted); slabs are the tile's rows
     * rounded up with zero padding, entries hold distinct ascending rows (work-items own rows). */
    const uint32_t D = m->dense_divisor;
    uint64_t at = 0, nnz = 0, cols = 0;
    for (uint32_t t = 0; t < v->tiles; t++) {
        const uint8_t *d = v->tiles_data + TILE_BYTES * (uint64_t)t;
        uint64_t off = wl_get64(d, 0);
        uint32_t nc = wl_get32(d, 8), nw = wl_get32(d, 12);
        uint32_t nrows = (uint32_t)((uint64_t)t + 1 < v->tiles ? m->tile_rows
                                                               : v->rows - (uint64_t)t * m->tile_rows);
        const uint32_t slab_words = wl_wlt_slab_words(nrows, 0); /* the longer kind */
        if (off != at)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "tile %u: block at %llu, expected %llu", t,
                        (unsigned long long)off, (unsigned long long)at);
        if (nc > N || (uint64_t)nw > (uint64_t)nc * (nrows > slab_words ? nrows : slab_words) ||
            (nw == 0) != (nc == 0))
            return wl_io_fail(err, WL_ERROR_BAD_DATA,
                        "tile %u: %u columns and %u payload words are impossible", t, nc, nw);
        uint64_t bytes = wl_wlt_block_bytes(nc, nw, v->index_bytes);
        if (bytes > v->sec_bytes[WL_WLT_SEC_BLOCKS] - at)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "tile %u: block runs past the blocks section", t);
        const uint8_t *b = v->blocks_data + off;
        uint64_t desc_at, payload_at;
        wl_wlt_block_parts(nc, v->index_bytes, &desc_at, &payload_at);
        const uint8_t *pl = b + payload_at;
        uint32_t prev_col = 0, prev_end = 0;
        for (uint32_t c = 0; c < nc; c++) {
            uint32_t col = v->index_bytes == 2 ? (uint32_t)b[2 * c] | (uint32_t)b[2 * c + 1] << 8
                                               : wl_get32(b, 4 * (size_t)c);
            uint32_t word = wl_get32(b, desc_at + 4 * (uint64_t)c), cend = word & ~WL_WLT_DENSE_FLAG;
            int dense = (word & WL_WLT_DENSE_FLAG) != 0;
            if (col >= N || (c > 0 && col <= prev_col))
                return wl_io_fail(err, WL_ERROR_BAD_DATA,
                            "tile %u: column %u (index %u) is out of range or not ascending", t, c,
                            col);
            if (cend <= prev_end || cend > nw)
                return wl_io_fail(err, WL_ERROR_BAD_DATA,
                            "tile %u: column %u ends at word %u (not monotonic or past %u)", t, c,
                            cend, nw);
            uint32_t count = 0;
            const int bytes8 = wl_wlt_column_bytes(m, col);
            if (dense) {
                const uint32_t want = wl_wlt_slab_words(nrows, bytes8);
                if (cend - prev_end != want)
                    return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                "tile %u: column %u is flagged dense but its slab is %u words, not "
                                "%u", t, col, cend - prev_end, want);
                const uint8_t *slab = pl + 4 * (uint64_t)prev_end;
                if (bytes8) {
                    float sc = wl_getf(slab, 0);
                    /* the decoded values stay inside the half range, as in a half file */
                    if (!(sc > 0.0f && sc <= 65504.0f / 127.0f))
                        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u has slab scale %g (not in (0, 65504 / 127])",
                                    t, col, (double)sc);
                    for (uint32_t r2 = 0; r2 < 4 * (want - 1); r2++) {
                        uint8_t q = slab[4 + r2];
                        if (q == 0) continue;
                        if (r2 >= nrows)
                            return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                        "tile %u: column %u has a value in padding row %u", t, col, r2);
                        if (q == 0x80u)
                            return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                        "tile %u: column %u holds -128 (bytes are in [-127, 127])", t,
                                        col);
                        count++;
                    }
                }
                for (uint32_t r2 = 0; !bytes8 && r2 < 2 * want; r2++) {
                    uint16_t h;
                    memcpy(&h, slab + 2 * (size_t)r2, 2);
                    if (h == 0) continue;
                    if (r2 >= nrows)
                        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u has a value in padding row %u", t, col, r2);
                    if (!half_finite(h) || h == 0x8000u)
                        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u holds a non-finite value or -0", t, col);
                    count++;
                }
                if ((uint64_t)count * D <= nrows)
                    return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                "tile %u: column %u is flagged dense with %u of %u rows (divisor "
                                "%u: it must be sparse)", t, col, count, nrows, D);
            } else {
                count = cend - prev_end;
                /* In a byte file the rule counts the entries whose byte would be non-zero. */
                uint32_t would = count;
                if (bytes8) {
                    float mx = 0.0f;
                    for (uint32_t e = prev_end; e < cend; e++) {
                        uint16_t h = (uint16_t)(wl_get32(pl, 4 * (uint64_t)e) & 0xffffu);
                        float a = fabsf(wl_half_to_float(h));
                        if (half_finite(h) && a > mx) mx = a;
                    }
                    would = 0;
                    for (uint32_t e = prev_end; mx > 0.0f && e < cend; e++) {
                        uint16_t h = (uint16_t)(wl_get32(pl, 4 * (uint64_t)e) & 0xffffu);
                        would += half_finite(h) &&
                                 wl_wlt_byte_quantize(wl_half_to_float(h), wl_wlt_byte_scale(mx)) != 0;
                    }
                }
                if ((uint64_t)would * D > nrows)
                    return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                "tile %u: column %u is flagged sparse with %u of %u rows (divisor "
                                "%u: it must be dense)", t, col, would, nrows, D);
                int prev_row = -1;
                for (uint32_t e = prev_end; e < cend; e++) {
                    uint32_t w = wl_get32(pl, 4 * (uint64_t)e);
                    uint32_t row = w >> 16;
                    uint16_t h = (uint16_t)(w & 0xffffu);
                    if (row >= nrows || (int)row <= prev_row)
                        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u has row %u out of range or repeated", t,
                                    col, row);
                    prev_row = (int)row;
                    if (!half_finite(h) || (h & 0x7fffu) == 0)
                        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u holds a non-finite or zero value", t, col);
                }
            }
            nnz += count;
            prev_col = col;
            prev_end = cend;
        }
        if (prev_end != nw)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "tile %u: columns hold %u payload words, not %u", t,
                        prev_end, nw);
        for (uint64_t i = payload_at + 4ull * nw; i < bytes; i++)
            if (b[i]) return wl_io_fail(err, WL_ERROR_BAD_DATA, "tile %u: padding is not zero", t);
        at += bytes;
        cols += nc;
    }
    if (at != v->sec_bytes[WL_WLT_SEC_BLOCKS])
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "blocks section is %llu bytes but the tiles use %llu",
                    (unsigned long long)v->sec_bytes[WL_WLT_SEC_BLOCKS], (unsigned long long)at);
    if (nnz != v->nnz || cols != v->columns)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "tiles hold %llu entries in %llu columns; the header "
                    "says %llu in %llu", (unsigned long long)nnz, (unsigned long long)cols,
                    (unsigned long long)v->nnz, (unsigned long long)v->columns);
    return WL_OK;
}

/* ---- Journal ------------------------------------------------------------------------------- */

/* A record's payload (lib/io/journal.c frames it; its count is the chunk's rows): per row
 * JROW_BYTES (u32 pixel, f32 albedo[3], f32 coverage, f32 scale, u32 nnz), the rows' indices (u32)
 * and values (half), padding to 8, and the chunk's 6 n^2 importance sums (f64). */
struct wl_wlt_journal {
    wl_wlt_meta meta;
    wl_journal *jr;
    uint64_t N, pixels;
    size_t rows, records, nnz;
    int closed_short;   /* a chunk shorter than chunk_rows ended the job */
    uint8_t *seen;      /* pixel bitmap: rows of a pixel must be consecutive */
    int64_t last_pixel;
};

size_t wl_wlt_journal_rows(const wl_wlt_journal *j) { return j ? j->rows : 0; }

static void journal_free(wl_wlt_journal *j, int remove_file)
{
    if (!j) return;
    wl_journal_close(j->jr, remove_file);
    free(j->seen);
    free(j);
}

void wl_wlt_journal_abort(wl_wlt_journal *j) { journal_free(j, 0); }

static size_t payload_bytes(size_t rows, uint64_t nnz, uint64_t N)
{
    return (size_t)align_up(JROW_BYTES * rows + 6 * nnz, 8) + 8 * N;
}

/* Rows of a pixel must be consecutive so the file can map a pixel to one row range. */
static wl_result note_pixel(wl_wlt_journal *j, uint32_t pix, wl_io_error *err)
{
    if ((int64_t)pix == j->last_pixel) return WL_OK;
    if (j->seen[pix >> 3] & (1u << (pix & 7)))
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                    "rows of pixel %u are not consecutive (it reappears after pixel %lld)", pix,
                    (long long)j->last_pixel);
    j->seen[pix >> 3] |= (uint8_t)(1u << (pix & 7));
    j->last_pixel = pix;
    return WL_OK;
}

static wl_result check_chunk(const wl_wlt_journal *j, const wl_wlt_chunk *c, wl_io_error *err)
{
    const uint32_t *idx = c->index;
    const uint16_t *val = c->value;
    for (size_t r = 0; r < c->rows; r++) {
        const wl_wlt_row_info *in = &c->info[r];
        if (in->pixel >= j->pixels)
            return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "row %zu: pixel %u out of range (%llu)",
                        j->rows + r, in->pixel, (unsigned long long)j->pixels);
        if (!finite_nonneg(in->albedo[0]) || !finite_nonneg(in->albedo[1]) ||
            !finite_nonneg(in->albedo[2]) || !(in->coverage >= 0.0f && in->coverage <= 1.0f) ||
            !finite_nonneg(c->scale[r]))
            return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                        "row %zu: albedo, coverage or scale out of range", j->rows + r);
        if (c->nnz[r] > j->N)
            return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "row %zu: %u coefficients of %llu",
                        j->rows + r, c->nnz[r], (unsigned long long)j->N);
        for (uint32_t e = 0; e < c->nnz[r]; e++) {
            if (idx[e] >= j->N || (e && idx[e] <= idx[e - 1]))
                return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                            "row %zu: coefficient indices out of range or not ascending",
                            j->rows + r);
            if (!half_finite(val[e]))
                return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "row %zu: non-finite value",
                            j->rows + r);
        }
        idx += c->nnz[r];
        val += c->nnz[r];
    }
    for (uint64_t i = 0; i < j->N; i++)
        if (!(c->importance[i] >= 0.0 && isfinite(c->importance[i])))
            return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "importance %llu is negative or not finite",
                        (unsigned long long)i);
    return WL_OK;
}

/* A record's payload as a chunk (pointers into it: the arrays are aligned within the journal's
 * malloc'd buffer). 0 if its size does not match its rows and entries: a record of another
 * layout, treated as a torn tail. info, scale and nnz: rows entries each, the caller's. */
static int record_chunk(uint64_t N, uint32_t rows, const uint8_t *payload, size_t bytes,
                        wl_wlt_row_info *info, float *scale, uint32_t *nnz, wl_wlt_chunk *c)
{
    if (bytes < payload_bytes(rows, 0, N)) return 0;
    uint64_t total = 0;
    for (uint32_t r = 0; r < rows; r++) {
        const uint8_t *q = payload + JROW_BYTES * (size_t)r;
        info[r].pixel = wl_get32(q, 0);
        for (int k = 0; k < 3; k++) info[r].albedo[k] = wl_getf(q, 4 + 4 * (size_t)k);
        info[r].coverage = wl_getf(q, 16);
        scale[r] = wl_getf(q, 20);
        nnz[r] = wl_get32(q, 24);
        total += nnz[r];
    }
    if (total > (uint64_t)rows * N || payload_bytes(rows, total, N) != bytes) return 0;
    const uint8_t *idx = payload + JROW_BYTES * (size_t)rows;
    wl_wlt_chunk ch = {rows, info, scale, nnz, (const uint32_t *)(const void *)idx,
                       (const uint16_t *)(const void *)(idx + 4 * total),
                       (const double *)(const void *)(payload + align_up(JROW_BYTES * (size_t)rows +
                                                                          6 * total, 8))};
    *c = ch;
    return 1;
}

/* A record read back on resume gets the checks journal_append gave its chunk when it was written
 * (the journal is a file like any other: it may have been cut, edited or come from elsewhere). */
static wl_journal_verdict check_record(void *user, uint32_t rows, const uint8_t *payload,
                                       size_t bytes, wl_io_error *err)
{
    wl_wlt_journal *j = user;
    if (rows == 0 || rows > j->meta.chunk_rows) return WL_JOURNAL_STOP;
    if (j->closed_short) {
        wl_io_fail(err, WL_ERROR_BAD_DATA, "a record follows the short last one");
        return WL_JOURNAL_REFUSE;
    }
    wl_wlt_row_info *info = malloc(rows * sizeof *info);
    float *scale = malloc(rows * sizeof *scale);
    uint32_t *nnz = malloc(rows * sizeof *nnz);
    wl_journal_verdict v = WL_JOURNAL_KEEP;
    wl_wlt_chunk c;
    if (!info || !scale || !nnz) {
        wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
        v = WL_JOURNAL_REFUSE;
    } else if (!record_chunk(j->N, rows, payload, bytes, info, scale, nnz, &c)) {
        v = WL_JOURNAL_STOP;
    } else if (check_chunk(j, &c, err) != WL_OK) {
        v = WL_JOURNAL_REFUSE;
    } else {
        for (uint32_t i = 0; i < rows && v == WL_JOURNAL_KEEP; i++)
            if (note_pixel(j, info[i].pixel, NULL) != WL_OK) {
                wl_io_fail(err, WL_ERROR_BAD_DATA, "a pixel's rows are not consecutive");
                v = WL_JOURNAL_REFUSE;
            } else {
                j->nnz += nnz[i];
            }
    }
    if (v == WL_JOURNAL_KEEP) {
        if (rows < j->meta.chunk_rows) j->closed_short = 1;
        j->rows += rows;
        j->records++;
    }
    free(info);
    free(scale);
    free(nnz);
    return v;
}

wl_result wl_wlt_journal_open(const char *path, const wl_wlt_meta *meta_in, int resume,
                              wl_wlt_journal **out, size_t *rows_done, wl_io_error *err)
{
    *out = NULL;
    if (rows_done) *rows_done = 0;
    wl_wlt_meta meta = *meta_in;
    if (meta.tile_rows == 0) meta.tile_rows = WL_WLT_DEFAULT_TILE_ROWS;
    if (meta.dense_divisor == 0) meta.dense_divisor = WL_WLT_DEFAULT_DENSE_DIVISOR;
    if (meta.quantization == 0) meta.quantization = WL_WLT_DEFAULT_QUANT;
    meta.envmap[WL_WLT_PATH_MAX - 1] = 0;
    if (meta.quantization != WL_WLT_QUANT_HALF && meta.quantization != WL_WLT_QUANT_BYTE)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                          "quantization %u is neither 1 (half) nor 2 (8-bit slabs)",
                          meta.quantization);
    if (meta.quantization == WL_WLT_QUANT_BYTE ? meta.half_band > meta.n : meta.half_band != 0)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                          "half band %u: at most the cube size in a byte file, 0 in a half file",
                          meta.half_band);
    wl_result r = check_meta(&meta, err);
    if (r != WL_OK) {
        err->code = WL_ERROR_INVALID_ARGUMENT;
        return WL_ERROR_INVALID_ARGUMENT;
    }
    wl_wlt_journal *j = calloc(1, sizeof *j);
    if (!j) return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    j->meta = meta;
    j->N = 6ull * meta.n * meta.n;
    j->pixels = meta_pixels(&meta);
    j->last_pixel = -1;
    j->seen = calloc((size_t)(j->pixels + 7) / 8, 1);
    if (!j->seen) {
        journal_free(j, 0);
        return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    uint8_t job[WL_WLT_META_BYTES];
    layout empty;
    memset(&empty, 0, sizeof empty);
    meta_encode(job, &meta, &empty);
    wl_journal_spec spec = {JOURNAL_TAG, WL_WLT_VERSION, job, sizeof job,
                            payload_bytes(meta.chunk_rows, (uint64_t)meta.chunk_rows * j->N, j->N),
                            check_record, j};
    r = wl_journal_open(path, &spec, resume, &j->jr, NULL, NULL, err);
    if (r != WL_OK) {
        journal_free(j, 0);
        return r;
    }
    if (rows_done) *rows_done = j->rows;
    *out = j;
    return WL_OK;
}

wl_result wl_wlt_journal_append(wl_wlt_journal *j, const wl_wlt_chunk *c, wl_io_error *err)
{
    if (c->rows == 0) return WL_OK;
    if (j->closed_short)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT,
                    "a chunk of fewer than %u rows was the last one; no rows may follow",
                    j->meta.chunk_rows);
    if (c->rows > j->meta.chunk_rows)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "chunk of %zu rows exceeds chunk_rows %u",
                    c->rows, j->meta.chunk_rows);
    if (j->rows + c->rows > UINT32_MAX)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "more than 2^32 - 1 rows");
    wl_result r = check_chunk(j, c, err);
    if (r != WL_OK) return r;
    uint64_t nnz = 0;
    for (size_t i = 0; i < c->rows; i++) nnz += c->nnz[i];
    size_t bytes = payload_bytes(c->rows, nnz, j->N);
    uint8_t *p = calloc(1, bytes);
    if (!p) return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory (%zu bytes)", bytes);
    /* Pixel order is checked before anything is written, so a refused chunk leaves no trace. */
    int64_t last = j->last_pixel;
    for (size_t i = 0; i < c->rows; i++) {
        if ((r = note_pixel(j, c->info[i].pixel, err)) != WL_OK) {
            for (size_t k = 0; k < i; k++) /* undo the marks of this chunk */
                if ((int64_t)c->info[k].pixel != last)
                    j->seen[c->info[k].pixel >> 3] &= (uint8_t)~(1u << (c->info[k].pixel & 7));
            j->last_pixel = last;
            free(p);
            return r;
        }
        uint8_t *q = p + JROW_BYTES * i;
        wl_put32(q, 0, c->info[i].pixel);
        for (int k = 0; k < 3; k++) wl_putf(q, 4 + 4 * k, c->info[i].albedo[k]);
        wl_putf(q, 16, c->info[i].coverage);
        wl_putf(q, 20, c->scale[i]);
        wl_put32(q, 24, c->nnz[i]);
    }
    size_t at = JROW_BYTES * c->rows;
    if (nnz) { /* all-zero chunks (occluded pixels) come with no arrays at all */
        memcpy(p + at, c->index, 4 * nnz);
        memcpy(p + at + 4 * nnz, c->value, 2 * nnz);
    }
    memcpy(p + align_up(at + 6 * nnz, 8), c->importance, 8 * j->N);
    r = wl_journal_append(j->jr, (uint32_t)c->rows, p, bytes, err);
    free(p);
    if (r != WL_OK) return r;
    if (c->rows < j->meta.chunk_rows) j->closed_short = 1;
    j->rows += c->rows;
    j->nnz += nnz;
    j->records++;
    return WL_OK;
}

/* ---- Finish: journal -> tiled file ---------------------------------------------------------- */

/* One tile's rows, turned into a column-compressed block by a stable counting sort. */
typedef struct tile_builder {
    uint32_t rows, index_bytes, divisor, quant;
    const wl_wlt_meta *meta;
    uint64_t N;
    uint32_t *count;  /* N: entries per column, then the column's next slot */
    float *cmax;      /* byte files, N: the column's largest |value|, then its slab scale */
    uint32_t *cq;     /* byte files, N: the column's entries whose byte is non-zero */
    uint32_t *cols;   /* distinct columns */
    size_t ncols;
    uint32_t *e_col;  /* entries in row order */
    uint16_t *e_val;
    uint8_t *e_row;
    size_t ne, cap;
    uint8_t *block;   /* the serialised block */
    size_t block_cap;
} tile_builder;

static int tb_reserve(tile_builder *b, size_t more)
{
    if (b->ne + more <= b->cap) return 0;
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->ne + more) cap *= 2;
    uint32_t *c = realloc(b->e_col, cap * sizeof *c);
    if (c) b->e_col = c;
    uint16_t *v = realloc(b->e_val, cap * sizeof *v);
    if (v) b->e_val = v;
    uint8_t *r = realloc(b->e_row, cap);
    if (r) b->e_row = r;
    if (!c || !v || !r) return -1;
    b->cap = cap;
    return 0;
}

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return x < y ? -1 : x > y;
}

/* The entries of column col that the dense / sparse rule counts: all of them, or in a byte
 * file those whose byte is non-zero. */
static uint32_t tb_rule_count(const tile_builder *b, uint32_t col)
{
    return wl_wlt_column_bytes(b->meta, col) ? b->cq[col] : b->count[col];
}

/* Serialises the current tile into b->block; returns its size or 0 on allocation failure
 * with *ok cleared. Columns with more than rows / D entries (in a byte file: entries whose byte
 * is non-zero) become zero-padded slabs, the rest packed (row << 16 | half) entries, rows
 * ascending. *nnz_out: the entries stored (a byte slab drops those whose byte is 0). */
static uint64_t tb_emit(tile_builder *b, uint32_t *nc_out, uint32_t *nw_out, uint64_t *nnz_out,
                        int *ok)
{
    const int bytes8 = b->quant == WL_WLT_QUANT_BYTE;
    b->ncols = 0;
    for (size_t e = 0; e < b->ne; e++)
        if (b->count[b->e_col[e]]++ == 0) b->cols[b->ncols++] = b->e_col[e];
    qsort(b->cols, b->ncols, sizeof *b->cols, cmp_u32);
    if (bytes8) {
        for (size_t e = 0; e < b->ne; e++) {
            float a = fabsf(wl_half_to_float(b->e_val[e]));
            if (a > b->cmax[b->e_col[e]]) b->cmax[b->e_col[e]] = a;
        }
        for (size_t c = 0; c < b->ncols; c++)
            b->cmax[b->cols[c]] = wl_wlt_byte_scale(b->cmax[b->cols[c]]);
        for (size_t e = 0; e < b->ne; e++)
            b->cq[b->e_col[e]] +=
                wl_wlt_byte_quantize(wl_half_to_float(b->e_val[e]), b->cmax[b->e_col[e]]) != 0;
    }
    const uint32_t nc = (uint32_t)b->ncols;
    uint32_t nw = 0;
    uint64_t nnz = 0;
    for (uint32_t c = 0; c < nc; c++) {
        uint32_t k = b->count[b->cols[c]], m = tb_rule_count(b, b->cols[c]);
        int dense = (uint64_t)m * b->divisor > b->rows;
        nw += dense ? wl_wlt_slab_words(b->rows, wl_wlt_column_bytes(b->meta, b->cols[c])) : k;
        nnz += dense ? m : k;
    }
    uint64_t desc_at, payload_at, bytes = wl_wlt_block_bytes(nc, nw, b->index_bytes);
    wl_wlt_block_parts(nc, b->index_bytes, &desc_at, &payload_at);
    if (bytes > b->block_cap) {
        uint8_t *p = realloc(b->block, (size_t)bytes);
        if (!p) {
            *ok = 0;
            return 0;
        }
        b->block = p;
        b->block_cap = (size_t)bytes;
    }
    if (bytes) memset(b->block, 0, (size_t)bytes); /* an empty tile has no block yet */
    uint8_t *pl = b->block ? b->block + payload_at : NULL; /* an empty first tile: no block */
    uint32_t run = 0;
    for (uint32_t c = 0; c < nc; c++) {
        uint32_t col = b->cols[c], k = b->count[col];
        int dense = (uint64_t)tb_rule_count(b, col) * b->divisor > b->rows;
        const int cb = wl_wlt_column_bytes(b->meta, col);
        if (dense && cb) memcpy(pl + 4 * (size_t)run, &b->cmax[col], 4); /* then its bytes */
        if (b->index_bytes == 2) {
            uint16_t s = (uint16_t)col;
            memcpy(b->block + 2 * (size_t)c, &s, 2);
        } else {
            memcpy(b->block + 4 * (size_t)c, &col, 4);
        }
        b->count[col] = run | (dense ? WL_WLT_DENSE_FLAG : 0); /* the column's next word */
        run += dense ? wl_wlt_slab_words(b->rows, cb) : k;
        uint32_t word = run | (dense ? WL_WLT_DENSE_FLAG : 0);
        memcpy(b->block + desc_at + 4 * (size_t)c, &word, 4);
    }
    /* Entries arrive in row order, so each sparse column's rows come out ascending. */
    for (size_t e = 0; e < b->ne; e++) {
        uint32_t *slot = &b->count[b->e_col[e]];
        if ((*slot & WL_WLT_DENSE_FLAG) && bytes8 && wl_wlt_column_bytes(b->meta, b->e_col[e])) {
            size_t at = 4 * (size_t)(*slot & ~WL_WLT_DENSE_FLAG) + 4 + (size_t)b->e_row[e];
            int q = wl_wlt_byte_quantize(wl_half_to_float(b->e_val[e]), b->cmax[b->e_col[e]]);
            pl[at] = (uint8_t)(int8_t)q;
        } else if (*slot & WL_WLT_DENSE_FLAG) {
            size_t at = 4 * (size_t)(*slot & ~WL_WLT_DENSE_FLAG) + 2 * (size_t)b->e_row[e];
            memcpy(pl + at, &b->e_val[e], 2);
        } else {
            uint32_t w = (uint32_t)b->e_row[e] << 16 | b->e_val[e];
            memcpy(pl + 4 * (size_t)(*slot)++, &w, 4);
        }
    }
    for (uint32_t c = 0; c < nc; c++) {
        b->count[b->cols[c]] = 0;
        if (bytes8) {
            b->cmax[b->cols[c]] = 0.0f;
            b->cq[b->cols[c]] = 0;
        }
    }
    *nc_out = nc;
    *nw_out = nw;
    *nnz_out = nnz;
    b->ne = 0;
    b->rows = 0;
    return bytes;
}

static void tb_free(tile_builder *b)
{
    free(b->count);
    free(b->cmax);
    free(b->cq);
    free(b->cols);
    free(b->e_col);
    free(b->e_val);
    free(b->e_row);
    free(b->block);
}

enum { S_META, S_ROWS, S_PIXELS, S_IMPORTANCE, S_TILES, S_BLOCKS, S_COUNT };

wl_result wl_wlt_journal_finish(wl_wlt_journal *j, wl_io_error *err)
{
    const wl_wlt_meta *m = &j->meta;
    const uint64_t N = j->N, rows = j->rows;
    const uint32_t R = m->tile_rows;
    layout l;
    memset(&l, 0, sizeof l);
    l.pixels = j->pixels;
    l.rows = rows;
    l.tiles = (uint32_t)((rows + R - 1) / R);
    l.index_bytes = wl_wlt_index_bytes(m->n);
    const wl_container_decl decl[S_COUNT] = {
        {"META", WL_WLT_META_BYTES},       {TAGS[0], rows * ROW_BYTES},
        {TAGS[1], l.pixels * PIXEL_BYTES}, {TAGS[2], N * 4},
        {TAGS[3], (uint64_t)l.tiles * TILE_BYTES}, {TAGS[4], WL_CONTAINER_OPEN_ENDED}};

    uint32_t *pix = calloc((size_t)l.pixels * 2, sizeof *pix);
    double *imp = calloc((size_t)N, sizeof *imp);
    uint8_t *tiles = calloc((size_t)l.tiles + 1, TILE_BYTES);
    tile_builder tb;
    memset(&tb, 0, sizeof tb);
    tb.N = N;
    tb.index_bytes = l.index_bytes;
    tb.divisor = m->dense_divisor;
    tb.quant = m->quantization;
    tb.meta = m;
    tb.count = calloc((size_t)N, sizeof *tb.count);
    if (tb.quant == WL_WLT_QUANT_BYTE) {
        tb.cmax = calloc((size_t)N, sizeof *tb.cmax);
        tb.cq = calloc((size_t)N, sizeof *tb.cq);
    }
    tb.cols = malloc((size_t)N * sizeof *tb.cols);
    wl_container_writer *w = NULL;
    wl_result r = WL_OK;
    if (!pix || !imp || !tiles || !tb.count || !tb.cols ||
        (tb.quant == WL_WLT_QUANT_BYTE && (!tb.cmax || !tb.cq))) {
        r = wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
        goto done;
    }
    if ((r = wl_journal_rewind(j->jr, err)) != WL_OK) goto done;
    if ((r = wl_container_create(wl_journal_target(j->jr), WL_WLT_MAGIC, WL_WLT_VERSION, WL_WLT_ALIGN, decl, S_COUNT,
                                 &w, err)) != WL_OK)
        goto done;

    uint64_t row = 0, block_at = 0;
    uint32_t tile = 0;
    for (size_t rec = 0; rec < j->records; rec++) {
        uint32_t nrows = 0;
        size_t bytes = 0;
        const uint8_t *payload = NULL;
        if (wl_journal_next(j->jr, &nrows, &payload, &bytes, err) != 1 ||
            payload_bytes(nrows, 0, N) > bytes) {
            r = wl_io_fail(err, WL_ERROR_BAD_DATA, "journal %s changed or is corrupt at record %zu",
                           wl_journal_path(j->jr), rec);
            goto done;
        }
        uint64_t nnz = 0;
        for (uint32_t i = 0; i < nrows; i++) nnz += wl_get32(payload, JROW_BYTES * (size_t)i + 24);
        if (payload_bytes(nrows, nnz, N) != bytes) {
            r = wl_io_fail(err, WL_ERROR_BAD_DATA, "journal %s changed or is corrupt at record %zu",
                           wl_journal_path(j->jr), rec);
            goto done;
        }
        const uint8_t *idx = payload + JROW_BYTES * (size_t)nrows;
        const uint8_t *val = idx + 4 * nnz;
        const uint8_t *ip = payload + align_up(JROW_BYTES * (size_t)nrows + 6 * nnz, 8);
        for (uint64_t i = 0; i < N; i++) imp[i] += wl_getd(ip, 8 * i);
        for (uint32_t i = 0; i < nrows; i++, row++) {
            const uint8_t *q = payload + JROW_BYTES * (size_t)i;
            uint32_t p = wl_get32(q, 0), k = wl_get32(q, 24);
            wl_container_put(w, S_ROWS, q, ROW_BYTES);
            if (pix[2 * p + 1] == 0) pix[2 * p] = (uint32_t)row;
            pix[2 * p + 1]++;
            if (tb_reserve(&tb, k)) {
                r = wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
                goto done;
            }
            for (uint32_t e = 0; e < k; e++) {
                tb.e_col[tb.ne] = wl_get32(idx, 4 * (size_t)e);
                memcpy(&tb.e_val[tb.ne], val + 2 * (size_t)e, 2);
                tb.e_row[tb.ne] = (uint8_t)tb.rows;
                if (tb.e_col[tb.ne] >= N) {
                    r = wl_io_fail(err, WL_ERROR_BAD_DATA, "journal %s: index out of range",
                                   wl_journal_path(j->jr));
                    goto done;
                }
                /* a zero contributes nothing; dropping it keeps slabs' zeros meaning "absent" */
                if (tb.e_val[tb.ne] & 0x7fffu) tb.ne++;
            }
            idx += 4 * (size_t)k;
            val += 2 * (size_t)k;
            if (++tb.rows == R || row + 1 == rows) {
                uint32_t nc, nw;
                uint64_t ne = 0;
                int ok = 1;
                uint64_t b = tb_emit(&tb, &nc, &nw, &ne, &ok);
                if (!ok) {
                    r = wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
                    goto done;
                }
                wl_put64(tiles, TILE_BYTES * (size_t)tile, block_at);
                wl_put32(tiles, TILE_BYTES * (size_t)tile + 8, nc);
                wl_put32(tiles, TILE_BYTES * (size_t)tile + 12, nw);
                wl_container_put(w, S_BLOCKS, tb.block, (size_t)b);
                block_at += b;
                l.nnz += ne;
                l.columns += nc;
                tile++;
            }
        }
    }
    float *impf = (float *)tb.cols; /* N floats fit in the column scratch */
    for (uint64_t i = 0; i < N; i++) {
        impf[i] = (float)imp[i];
        if (!(impf[i] <= 3.4028234663852886e38f)) { /* finite doubles can sum past float */
            r = wl_io_fail(err, WL_ERROR_BAD_DATA, "journal %s: importance %llu overflows a float",
                           wl_journal_path(j->jr), (unsigned long long)i);
            goto done;
        }
    }
    uint8_t meta[WL_WLT_META_BYTES];
    meta_encode(meta, m, &l);
    wl_container_put(w, S_META, meta, sizeof meta);
    wl_container_put(w, S_PIXELS, pix, (size_t)decl[S_PIXELS].bytes);
    wl_container_put(w, S_IMPORTANCE, impf, (size_t)decl[S_IMPORTANCE].bytes);
    wl_container_put(w, S_TILES, tiles, (size_t)decl[S_TILES].bytes);
    r = wl_container_commit(w, err);
    w = NULL;

done:
    wl_container_abort(w);
    free(pix);
    free(imp);
    free(tiles);
    tb_free(&tb);
    journal_free(j, r == WL_OK); /* a finished job's journal is removed */
    return r;
}
