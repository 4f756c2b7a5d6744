/* The .wlt transport file (layout in docs/TRANSPORT.md): CRC-32 and half conversion, the append-only
 * journal with resume, the conversion of a journal into the tiled file, and the parser that
 * validates every byte the relight kernel trusts. No OpenCL and no context: it is fuzzed alone. */
#define _POSIX_C_SOURCE 200809L
#include "io/bytes.h"
#include "scene/scene.h"
#include "formats/wlt.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the .wlt reader and writer assume a little-endian host (the file is little-endian)"
#endif

#define ROW_BYTES 24       /* u32 pixel, f32 albedo[3], f32 coverage, f32 scale */
#define JROW_BYTES 28      /* the same + u32 nnz, in the journal */
#define PIXEL_BYTES 8
#define TILE_BYTES 16
#define JREC_BYTES 24
#define HDR_CRC_AT (WL_WLT_HEADER_BYTES - 4)
#define SEC_TABLE_AT 640
#define HDR_FILM_AT 760     /* u32 film width, height (vertex mode) */
#define HDR_CONSTANT_AT 768 /* f32 rgb[3], u32 flag */
#define HDR_OFFSET_AT 784   /* f64 principal point offset x, y */
#define HDR_RESERVED_AT 800 /* zero up to the CRC */
_Static_assert(SEC_TABLE_AT + 24 * WL_WLT_SECTIONS == HDR_FILM_AT, "header layout");

static const char MAGIC_FILE[4] = {'W', 'L', 'T', '1'};
static const char MAGIC_JOURNAL[4] = {'W', 'L', 'T', 'J'};
static const char MAGIC_RECORD[4] = {'W', 'L', 'J', 'C'};

wl_result wl_wlt_fail(wl_wlt_error *err, wl_result code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
        err->code = code;
    }
    return code;
}

/* ---- CRC-32 (zlib polynomial), slicing by 8: the loader checks ~1 GB files ----------------- */

static uint32_t crc_table[8][256];
static pthread_once_t crc_once = PTHREAD_ONCE_INIT;

static void crc_init(void)
{
    for (uint32_t i = 0; i < 256; i++) {
        uint32_t c = i;
        for (int k = 0; k < 8; k++) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_table[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; i++)
        for (int t = 1; t < 8; t++)
            crc_table[t][i] = (crc_table[t - 1][i] >> 8) ^ crc_table[0][crc_table[t - 1][i] & 0xff];
}

uint32_t wl_crc32(uint32_t crc, const void *data, size_t bytes)
{
    pthread_once(&crc_once, crc_init);
    const uint8_t *p = data;
    uint32_t c = ~crc;
    while (bytes >= 8) {
        uint32_t lo, hi;
        memcpy(&lo, p, 4);
        memcpy(&hi, p + 4, 4);
        lo ^= c;
        c = crc_table[7][lo & 0xff] ^ crc_table[6][(lo >> 8) & 0xff] ^
            crc_table[5][(lo >> 16) & 0xff] ^ crc_table[4][lo >> 24] ^ crc_table[3][hi & 0xff] ^
            crc_table[2][(hi >> 8) & 0xff] ^ crc_table[1][(hi >> 16) & 0xff] ^ crc_table[0][hi >> 24];
        p += 8;
        bytes -= 8;
    }
    while (bytes--) c = crc_table[0][(c ^ *p++) & 0xff] ^ (c >> 8);
    return ~c;
}

/* ---- IEEE half ----------------------------------------------------------------------------- */

uint16_t wl_half_from_float(float f)
{
    uint32_t x;
    memcpy(&x, &f, 4);
    uint16_t sign = (uint16_t)((x >> 16) & 0x8000u);
    uint32_t ax = x & 0x7fffffffu;
    if (ax > 0x7f800000u) return sign | 0x7e00u; /* NaN stays NaN */
    if (ax >= 0x477ff000u) return sign | 0x7c00u; /* >= 65520 rounds to infinity */
    uint32_t e = ax >> 23, mant = ax & 0x7fffffu;
    if (e < 113) { /* below 2^-14: a half subnormal (or zero), unit 2^-24 */
        if (e < 102) return sign;
        mant |= 0x800000u;
        uint32_t shift = 126 - e, q = mant >> shift, rem = mant & ((1u << shift) - 1),
                 halfway = 1u << (shift - 1);
        if (rem > halfway || (rem == halfway && (q & 1))) q++;
        return sign | (uint16_t)q;
    }
    uint32_t q = ((e - 112) << 10) | (mant >> 13), rem = mant & 0x1fffu;
    if (rem > 0x1000u || (rem == 0x1000u && (q & 1))) q++;
    return sign | (uint16_t)q;
}

float wl_half_to_float(uint16_t h)
{
    uint32_t sign = (uint32_t)(h & 0x8000u) << 16, e = (h >> 10) & 0x1f, m = h & 0x3ffu, x;
    if (e == 0) {
        float v = (float)m * (1.0f / 16777216.0f); /* exact: m < 2^10 */
        return sign ? -v : v;
    }
    if (e == 31)
        x = sign | 0x7f800000u | (m << 13);
    else
        x = sign | ((e + 112) << 23) | (m << 13);
    float f;
    memcpy(&f, &x, 4);
    return f;
}

uint32_t wl_wlt_index_bytes(unsigned n) { return 6ull * n * n <= 65536ull ? 2u : 4u; }

static uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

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

const char *wl_wlt_section_name(unsigned s)
{
    static const char *const names[WL_WLT_SECTIONS] = {"rows", "pixels", "importance", "tiles",
                                                       "blocks"};
    return s < WL_WLT_SECTIONS ? names[s] : "unknown";
}

/* ---- Header serialisation ------------------------------------------------------------------ */


typedef struct layout {
    uint32_t tiles, index_bytes;
    uint64_t pixels, rows, nnz, columns;
    uint64_t off[WL_WLT_SECTIONS], bytes[WL_WLT_SECTIONS];
    uint32_t crc[WL_WLT_SECTIONS];
} layout;

/* The 1024-byte header; the journal's is the same with its own magic and zero counts. */
static void header_encode(uint8_t *b, const char magic[4], const wl_wlt_meta *m, const layout *l)
{
    memset(b, 0, WL_WLT_HEADER_BYTES);
    memcpy(b, magic, 4);
    wl_put32(b, 4, WL_WLT_VERSION);
    wl_put32(b, 8, WL_WLT_HEADER_BYTES);
    wl_put32(b, 12, m->mode);
    wl_put32(b, 16, m->n);
    wl_put32(b, 20, m->width);
    wl_put32(b, 24, m->height);
    wl_put32(b, 28, m->tile_rows);
    wl_put32(b, 32, l->tiles);
    wl_put32(b, 36, WL_WLT_QUANT_HALF);
    wl_put32(b, 40, wl_wlt_index_bytes(m->n));
    wl_putf(b, 44, m->threshold);
    wl_put64(b, 48, l->pixels);
    wl_put64(b, 56, l->rows);
    wl_put64(b, 64, l->nnz);
    wl_put64(b, 72, l->columns);
    wl_put64(b, 80, m->job_hash);
    wl_put32(b, 88, m->chunk_rows);
    wl_put32(b, 92, m->dense_divisor);
    for (int i = 0; i < 16; i++) wl_putd(b, 96 + 8 * i, m->camera_to_world[i]);
    wl_putd(b, 224, m->fov_x);
    wl_putd(b, 232, m->near_clip);
    wl_putd(b, 240, m->far_clip);
    wl_putd(b, 248, m->envmap_scale);
    for (int i = 0; i < 16; i++) wl_putd(b, 256 + 8 * i, m->envmap_to_world[i]);
    memcpy(b + 384, m->envmap, strnlen(m->envmap, WL_WLT_PATH_MAX - 1));
    wl_put32(b, HDR_FILM_AT, m->film_width);
    wl_put32(b, HDR_FILM_AT + 4, m->film_height);
    for (int c = 0; c < 3; c++) wl_putf(b, HDR_CONSTANT_AT + 4 * c, m->constant_rgb[c]);
    wl_put32(b, HDR_CONSTANT_AT + 12, m->constant);
    wl_putd(b, HDR_OFFSET_AT, m->principal_offset[0]);
    wl_putd(b, HDR_OFFSET_AT + 8, m->principal_offset[1]);
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) {
        wl_put64(b, SEC_TABLE_AT + 24 * s, l->off[s]);
        wl_put64(b, SEC_TABLE_AT + 24 * s + 8, l->bytes[s]);
        wl_put32(b, SEC_TABLE_AT + 24 * s + 16, l->crc[s]);
    }
    wl_put32(b, HDR_CRC_AT, wl_crc32(0, b, HDR_CRC_AT));
}

static void header_decode_meta(const uint8_t *b, wl_wlt_meta *m)
{
    memset(m, 0, sizeof *m);
    m->mode = wl_get32(b, 12);
    m->n = wl_get32(b, 16);
    m->width = wl_get32(b, 20);
    m->height = wl_get32(b, 24);
    m->tile_rows = wl_get32(b, 28);
    m->threshold = wl_getf(b, 44);
    m->job_hash = wl_get64(b, 80);
    m->chunk_rows = wl_get32(b, 88);
    m->dense_divisor = wl_get32(b, 92);
    for (int i = 0; i < 16; i++) m->camera_to_world[i] = wl_getd(b, 96 + 8 * i);
    m->fov_x = wl_getd(b, 224);
    m->near_clip = wl_getd(b, 232);
    m->far_clip = wl_getd(b, 240);
    m->envmap_scale = wl_getd(b, 248);
    for (int i = 0; i < 16; i++) m->envmap_to_world[i] = wl_getd(b, 256 + 8 * i);
    memcpy(m->envmap, b + 384, WL_WLT_PATH_MAX);
    m->envmap[WL_WLT_PATH_MAX - 1] = 0;
    m->film_width = wl_get32(b, HDR_FILM_AT);
    m->film_height = wl_get32(b, HDR_FILM_AT + 4);
    for (int c = 0; c < 3; c++) m->constant_rgb[c] = wl_getf(b, HDR_CONSTANT_AT + 4 * c);
    m->constant = wl_get32(b, HDR_CONSTANT_AT + 12);
    m->principal_offset[0] = wl_getd(b, HDR_OFFSET_AT);
    m->principal_offset[1] = wl_getd(b, HDR_OFFSET_AT + 8);
}

static uint64_t meta_pixels(const wl_wlt_meta *m) { return (uint64_t)m->width * m->height; }

static wl_result check_meta(const wl_wlt_meta *m, wl_wlt_error *err)
{
    if (m->mode != WL_TRANSPORT_IMAGE && m->mode != WL_TRANSPORT_VERTEX)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "mode %u is neither image (0) nor vertex (1)", m->mode);
    if (m->n < 1 || m->n > WL_CUBE_MAX || (m->n & (m->n - 1)))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "cube size %u is not a power of two in [1, %u]", m->n,
                    WL_CUBE_MAX);
    if (m->width < 1 || m->height < 1 || meta_pixels(m) > UINT32_MAX)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "size %u x %u is empty or has more than 2^32 pixels",
                    m->width, m->height);
    if (m->mode == WL_TRANSPORT_VERTEX && m->height != 1)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "vertex mode needs height 1, not %u", m->height);
    if (m->tile_rows < 1 || m->tile_rows > WL_WLT_MAX_TILE_ROWS)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tile rows %u is not in [1, %u]", m->tile_rows,
                    WL_WLT_MAX_TILE_ROWS);
    if (m->chunk_rows < 1)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "chunk rows is 0");
    if (m->dense_divisor < 1 || m->dense_divisor > WL_WLT_MAX_DENSE_DIVISOR)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "dense divisor %u is not in [1, %d]", m->dense_divisor,
                    WL_WLT_MAX_DENSE_DIVISOR);
    if (!(m->threshold >= 0.0f && m->threshold < 1.0f))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "threshold %g is not in [0, 1)", (double)m->threshold);
    if (m->mode == WL_TRANSPORT_IMAGE && (m->film_width || m->film_height))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "image mode with a film size %u x %u (must be 0)",
                    m->film_width, m->film_height);
    if ((m->film_width == 0) != (m->film_height == 0) ||
        (uint64_t)m->film_width * m->film_height > UINT32_MAX)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "film size %u x %u is half empty or over 2^32 pixels",
                    m->film_width, m->film_height);
    if (m->constant > 1)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "constant-environment flag %u is neither 0 nor 1",
                    m->constant);
    for (int c = 0; c < 3; c++) {
        float v = m->constant_rgb[c];
        uint32_t bits;
        memcpy(&bits, &v, 4);
        if (m->constant ? !(v >= 0.0f && v <= 3.4028234663852886e38f) : bits != 0)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "constant radiance %g is %s", (double)v,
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
        if (bad) return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "camera: %s", bad);
    }
    if (!(m->envmap_scale >= 0 && m->envmap_scale <= 3.4028234663852886e38))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "environment scale %g is negative or not finite",
                    m->envmap_scale);
    for (int i = 0; i < 16; i++)
        if (!isfinite(m->envmap_to_world[i]))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "environment-to-world entry %d is not finite", i);
    return WL_OK;
}

/* ---- Parser -------------------------------------------------------------------------------- */

static int finite_nonneg(float v) { return v >= 0.0f && v <= 3.4028234663852886e38f; }
static int half_finite(uint16_t h) { return (h & 0x7c00u) != 0x7c00u; }

wl_result wl_wlt_parse(const uint8_t *data, size_t size, wl_wlt_view *v, wl_wlt_error *err)
{
    memset(v, 0, sizeof *v);
    if (size < WL_WLT_HEADER_BYTES)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                    "file is %zu bytes, shorter than the %d-byte header (truncated?)", size,
                    WL_WLT_HEADER_BYTES);
    if (memcmp(data, MAGIC_JOURNAL, 4) == 0)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                    "is an unfinished precompute journal, not a transport file (resume the "
                    "precompute to finish it)");
    if (memcmp(data, MAGIC_FILE, 4) != 0)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "not a wavelight transport file (no WLT1 magic)");
    v->version = wl_get32(data, 4);
    if (v->version != WL_WLT_VERSION)
        return wl_wlt_fail(err, WL_ERROR_UNSUPPORTED,
                    "format version %u; this library reads version %d", v->version, WL_WLT_VERSION);
    uint32_t crc = wl_get32(data, HDR_CRC_AT);
    if (wl_crc32(0, data, HDR_CRC_AT) != crc)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "header checksum mismatch (corrupted header)");
    if (wl_get32(data, 8) != WL_WLT_HEADER_BYTES)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "header size %u, expected %d", wl_get32(data, 8),
                    WL_WLT_HEADER_BYTES);
    header_decode_meta(data, &v->meta);
    if (data[384 + WL_WLT_PATH_MAX - 1] != 0)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "envmap name is not NUL-terminated");
    wl_result r = check_meta(&v->meta, err);
    if (r != WL_OK) return r;
    const wl_wlt_meta *m = &v->meta;
    v->tiles = wl_get32(data, 32);
    v->quantization = wl_get32(data, 36);
    v->index_bytes = wl_get32(data, 40);
    v->pixels = wl_get64(data, 48);
    v->rows = wl_get64(data, 56);
    v->nnz = wl_get64(data, 64);
    v->columns = wl_get64(data, 72);
    const uint64_t N = 6ull * m->n * m->n;
    if (v->quantization != WL_WLT_QUANT_HALF)
        return wl_wlt_fail(err, WL_ERROR_UNSUPPORTED, "quantization %u is unknown (1: half x row scale)",
                    v->quantization);
    if (v->index_bytes != wl_wlt_index_bytes(m->n))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "index width %u bytes, expected %u for cube %u",
                    v->index_bytes, wl_wlt_index_bytes(m->n), m->n);
    if (v->pixels != meta_pixels(m))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "pixel count %llu is not %u x %u",
                    (unsigned long long)v->pixels, m->width, m->height);
    if (v->rows > UINT32_MAX)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "row count %llu exceeds 2^32 - 1",
                    (unsigned long long)v->rows);
    if ((uint64_t)v->tiles != (v->rows + m->tile_rows - 1) / m->tile_rows)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tile count %u does not match %llu rows in tiles of %u",
                    v->tiles, (unsigned long long)v->rows, m->tile_rows);
    for (size_t i = HDR_RESERVED_AT; i < HDR_CRC_AT; i++)
        if (data[i]) return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "reserved header bytes are not zero");

    const uint64_t expect[WL_WLT_SECTIONS] = {v->rows * ROW_BYTES, v->pixels * PIXEL_BYTES, N * 4,
                                              (uint64_t)v->tiles * TILE_BYTES, 0};
    uint64_t end = WL_WLT_HEADER_BYTES;
    const uint8_t **ptrs[WL_WLT_SECTIONS] = {&v->rows_data, &v->pixels_data, &v->importance_data,
                                             &v->tiles_data, &v->blocks_data};
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) {
        uint64_t off = wl_get64(data, SEC_TABLE_AT + 24 * s), bytes = wl_get64(data, SEC_TABLE_AT + 24 * s + 8);
        const char *name = wl_wlt_section_name(s);
        if (wl_get32(data, SEC_TABLE_AT + 24 * s + 20))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "section %s: reserved field is not zero", name);
        if (off % WL_WLT_ALIGN)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "section %s: offset %llu is not %d-byte aligned",
                        name, (unsigned long long)off, WL_WLT_ALIGN);
        if (off < end)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "section %s: offset %llu overlaps what precedes it",
                        name, (unsigned long long)off);
        if (off > size || bytes > size - off)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                        "section %s: bytes %llu..%llu lie past the end of the %zu-byte file "
                        "(truncated?)", name, (unsigned long long)off,
                        (unsigned long long)(off + bytes), size);
        if (s != WL_WLT_SEC_BLOCKS && bytes != expect[s])
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "section %s: %llu bytes, expected %llu", name,
                        (unsigned long long)bytes, (unsigned long long)expect[s]);
        if (wl_crc32(0, data + off, (size_t)bytes) != wl_get32(data, SEC_TABLE_AT + 24 * s + 16))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "section %s: checksum mismatch (corrupted)", name);
        v->sec_offset[s] = off;
        v->sec_bytes[s] = bytes;
        *ptrs[s] = data + off;
        end = off + bytes;
    }
    if (end != size)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "%llu bytes follow the last section",
                    (unsigned long long)(size - end));

    /* Rows: their pixel, and factors the resolve multiplies by. */
    for (uint64_t i = 0; i < v->rows; i++) {
        const uint8_t *p = v->rows_data + ROW_BYTES * i;
        uint32_t pix = wl_get32(p, 0);
        float a0 = wl_getf(p, 4), a1 = wl_getf(p, 8), a2 = wl_getf(p, 12), cov = wl_getf(p, 16),
              sc = wl_getf(p, 20);
        if (pix >= v->pixels)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "row %llu: pixel %u is out of range (%llu pixels)",
                        (unsigned long long)i, pix, (unsigned long long)v->pixels);
        if (!finite_nonneg(a0) || !finite_nonneg(a1) || !finite_nonneg(a2))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "row %llu: albedo is negative or not finite",
                        (unsigned long long)i);
        if (!(cov >= 0.0f && cov <= 1.0f))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "row %llu: coverage %g is not in [0, 1]",
                        (unsigned long long)i, (double)cov);
        if (!finite_nonneg(sc))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "row %llu: scale is negative or not finite",
                        (unsigned long long)i);
    }
    /* Pixels: each range holds only that pixel's rows and the ranges cover every row, so they
     * are disjoint and the resolve reads each row once. */
    uint64_t covered = 0;
    for (uint64_t p = 0; p < v->pixels; p++) {
        uint32_t first = wl_get32(v->pixels_data, PIXEL_BYTES * p),
                 count = wl_get32(v->pixels_data, PIXEL_BYTES * p + 4);
        if (count == 0 && first != 0)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: no rows but first row %u",
                        (unsigned long long)p, first);
        if ((uint64_t)first + count > v->rows)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: rows %u..%llu are out of range",
                        (unsigned long long)p, first, (unsigned long long)first + count);
        for (uint32_t r2 = first; r2 < first + count; r2++)
            if (wl_get32(v->rows_data, ROW_BYTES * (uint64_t)r2) != p)
                return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: its row %u belongs to pixel %u",
                            (unsigned long long)p, r2, wl_get32(v->rows_data, ROW_BYTES * (uint64_t)r2));
        covered += count;
    }
    if (covered != v->rows)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "pixel ranges cover %llu rows of %llu",
                    (unsigned long long)covered, (unsigned long long)v->rows);
    for (uint64_t i = 0; i < N; i++)
        if (!finite_nonneg(wl_getf(v->importance_data, 4 * i)))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "importance %llu is negative or not finite",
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
        const uint32_t slab_words = wl_wlt_slab_halves(nrows) / 2;
        if (off != at)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tile %u: block at %llu, expected %llu", t,
                        (unsigned long long)off, (unsigned long long)at);
        if (nc > N || (uint64_t)nw > (uint64_t)nc * (nrows > slab_words ? nrows : slab_words) ||
            (nw == 0) != (nc == 0))
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                        "tile %u: %u columns and %u payload words are impossible", t, nc, nw);
        uint64_t bytes = wl_wlt_block_bytes(nc, nw, v->index_bytes);
        if (bytes > v->sec_bytes[WL_WLT_SEC_BLOCKS] - at)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tile %u: block runs past the blocks section", t);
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
                return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                            "tile %u: column %u (index %u) is out of range or not ascending", t, c,
                            col);
            if (cend <= prev_end || cend > nw)
                return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                            "tile %u: column %u ends at word %u (not monotonic or past %u)", t, c,
                            cend, nw);
            uint32_t count = 0;
            if (dense) {
                if (cend - prev_end != slab_words)
                    return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                "tile %u: column %u is flagged dense but its slab is %u words, not "
                                "%u", t, col, cend - prev_end, slab_words);
                const uint8_t *slab = pl + 4 * (uint64_t)prev_end;
                for (uint32_t r2 = 0; r2 < 2 * slab_words; r2++) {
                    uint16_t h;
                    memcpy(&h, slab + 2 * (size_t)r2, 2);
                    if (h == 0) continue;
                    if (r2 >= nrows)
                        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u has a value in padding row %u", t, col, r2);
                    if (!half_finite(h) || h == 0x8000u)
                        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u holds a non-finite value or -0", t, col);
                    count++;
                }
                if ((uint64_t)count * D <= nrows)
                    return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                "tile %u: column %u is flagged dense with %u of %u rows (divisor "
                                "%u: it must be sparse)", t, col, count, nrows, D);
            } else {
                count = cend - prev_end;
                if ((uint64_t)count * D > nrows)
                    return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                "tile %u: column %u is flagged sparse with %u of %u rows (divisor "
                                "%u: it must be dense)", t, col, count, nrows, D);
                int prev_row = -1;
                for (uint32_t e = prev_end; e < cend; e++) {
                    uint32_t w = wl_get32(pl, 4 * (uint64_t)e);
                    uint32_t row = w >> 16;
                    uint16_t h = (uint16_t)(w & 0xffffu);
                    if (row >= nrows || (int)row <= prev_row)
                        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u has row %u out of range or repeated", t,
                                    col, row);
                    prev_row = (int)row;
                    if (!half_finite(h) || (h & 0x7fffu) == 0)
                        return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                                    "tile %u: column %u holds a non-finite or zero value", t, col);
                }
            }
            nnz += count;
            prev_col = col;
            prev_end = cend;
        }
        if (prev_end != nw)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tile %u: columns hold %u payload words, not %u", t,
                        prev_end, nw);
        for (uint64_t i = payload_at + 4ull * nw; i < bytes; i++)
            if (b[i]) return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tile %u: padding is not zero", t);
        at += bytes;
        cols += nc;
    }
    if (at != v->sec_bytes[WL_WLT_SEC_BLOCKS])
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "blocks section is %llu bytes but the tiles use %llu",
                    (unsigned long long)v->sec_bytes[WL_WLT_SEC_BLOCKS], (unsigned long long)at);
    if (nnz != v->nnz || cols != v->columns)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "tiles hold %llu entries in %llu columns; the header "
                    "says %llu in %llu", (unsigned long long)nnz, (unsigned long long)cols,
                    (unsigned long long)v->nnz, (unsigned long long)v->columns);
    return WL_OK;
}

/* ---- Journal ------------------------------------------------------------------------------- */

struct wl_wlt_journal {
    wl_wlt_meta meta;
    char *path, *jpath;
    FILE *f;
    uint64_t N, pixels;
    size_t rows, records, nnz;
    int closed_short;   /* a chunk shorter than chunk_rows ended the job */
    uint8_t *seen;      /* pixel bitmap: rows of a pixel must be consecutive */
    int64_t last_pixel;
};

static char *str_concat(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    char *s = malloc(la + lb + 1);
    if (!s) return NULL;
    memcpy(s, a, la);
    memcpy(s + la, b, lb + 1);
    return s;
}

size_t wl_wlt_journal_rows(const wl_wlt_journal *j) { return j ? j->rows : 0; }

static void journal_free(wl_wlt_journal *j)
{
    if (!j) return;
    if (j->f) fclose(j->f);
    free(j->path);
    free(j->jpath);
    free(j->seen);
    free(j);
}

void wl_wlt_journal_abort(wl_wlt_journal *j)
{
    if (j && j->f) fflush(j->f);
    journal_free(j);
}

static wl_result io_fail(wl_wlt_error *err, const char *what, const char *path)
{
    return wl_wlt_fail(err, WL_ERROR_IO, "%s %s: %s", what, path, strerror(errno));
}

static size_t payload_bytes(size_t rows, uint64_t nnz, uint64_t N)
{
    return (size_t)align_up(JROW_BYTES * rows + 6 * nnz, 8) + 8 * N;
}

/* Rows of a pixel must be consecutive so the file can map a pixel to one row range. */
static wl_result note_pixel(wl_wlt_journal *j, uint32_t pix, wl_wlt_error *err)
{
    if ((int64_t)pix == j->last_pixel) return WL_OK;
    if (j->seen[pix >> 3] & (1u << (pix & 7)))
        return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT,
                    "rows of pixel %u are not consecutive (it reappears after pixel %lld)", pix,
                    (long long)j->last_pixel);
    j->seen[pix >> 3] |= (uint8_t)(1u << (pix & 7));
    j->last_pixel = pix;
    return WL_OK;
}

static wl_result check_chunk(const wl_wlt_journal *j, const wl_wlt_chunk *c, wl_wlt_error *err)
{
    const uint32_t *idx = c->index;
    const uint16_t *val = c->value;
    for (size_t r = 0; r < c->rows; r++) {
        const wl_wlt_row_info *in = &c->info[r];
        if (in->pixel >= j->pixels)
            return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT, "row %zu: pixel %u out of range (%llu)",
                        j->rows + r, in->pixel, (unsigned long long)j->pixels);
        if (!finite_nonneg(in->albedo[0]) || !finite_nonneg(in->albedo[1]) ||
            !finite_nonneg(in->albedo[2]) || !(in->coverage >= 0.0f && in->coverage <= 1.0f) ||
            !finite_nonneg(c->scale[r]))
            return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT,
                        "row %zu: albedo, coverage or scale out of range", j->rows + r);
        if (c->nnz[r] > j->N)
            return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT, "row %zu: %u coefficients of %llu",
                        j->rows + r, c->nnz[r], (unsigned long long)j->N);
        for (uint32_t e = 0; e < c->nnz[r]; e++) {
            if (idx[e] >= j->N || (e && idx[e] <= idx[e - 1]))
                return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT,
                            "row %zu: coefficient indices out of range or not ascending",
                            j->rows + r);
            if (!half_finite(val[e]))
                return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT, "row %zu: non-finite value",
                            j->rows + r);
        }
        idx += c->nnz[r];
        val += c->nnz[r];
    }
    for (uint64_t i = 0; i < j->N; i++)
        if (!(c->importance[i] >= 0.0 && isfinite(c->importance[i])))
            return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT, "importance %llu is negative or not finite",
                        (unsigned long long)i);
    return WL_OK;
}

/* Reads one record; *payload grows as needed. Returns 1 for a record, 0 for a clean end, -1 for
 * a torn or corrupt tail. */
static int read_record(FILE *f, uint64_t N, uint32_t chunk_rows, uint8_t **payload,
                       size_t *cap, uint32_t *rows_out, size_t *bytes_out)
{
    uint8_t h[JREC_BYTES];
    size_t got = fread(h, 1, JREC_BYTES, f);
    if (got == 0 && feof(f)) return 0;
    if (got != JREC_BYTES || memcmp(h, MAGIC_RECORD, 4) || wl_crc32(0, h, 20) != wl_get32(h, 20))
        return -1;
    uint32_t rows = wl_get32(h, 4);
    uint64_t bytes = wl_get64(h, 8);
    if (rows == 0 || rows > chunk_rows || bytes < payload_bytes(rows, 0, N) ||
        bytes > payload_bytes(rows, (uint64_t)rows * N, N))
        return -1;
    if (bytes > *cap) {
        uint8_t *p = realloc(*payload, (size_t)bytes);
        if (!p) return -1;
        *payload = p;
        *cap = (size_t)bytes;
    }
    if (fread(*payload, 1, (size_t)bytes, f) != bytes) return -1;
    if (wl_crc32(0, *payload, (size_t)bytes) != wl_get32(h, 16)) return -1;
    uint64_t nnz = 0;
    for (uint32_t r = 0; r < rows; r++) nnz += wl_get32(*payload, JROW_BYTES * (size_t)r + 24);
    if (payload_bytes(rows, nnz, N) != bytes) return -1;
    *rows_out = rows;
    *bytes_out = (size_t)bytes;
    return 1;
}

/* A record read back on resume gets the checks journal_append gave its chunk when it was written
 * (the journal is a file like any other: it may have been cut, edited or come from elsewhere). */
static wl_result check_record(const wl_wlt_journal *j, const uint8_t *payload, uint32_t rows,
                              wl_wlt_error *err)
{
    wl_wlt_row_info *info = malloc(rows * sizeof *info);
    float *scale = malloc(rows * sizeof *scale);
    uint32_t *nnz = malloc(rows * sizeof *nnz);
    if (!info || !scale || !nnz) {
        free(info);
        free(scale);
        free(nnz);
        return wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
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
    /* read_record checked the sizes; the arrays are aligned within the malloc'd payload. */
    const uint8_t *idx = payload + JROW_BYTES * (size_t)rows;
    wl_wlt_chunk c = {rows, info, scale, nnz, (const uint32_t *)(const void *)idx,
                      (const uint16_t *)(const void *)(idx + 4 * total),
                      (const double *)(const void *)(payload + align_up(JROW_BYTES * (size_t)rows +
                                                                         6 * total, 8))};
    wl_result r = check_chunk(j, &c, err);
    free(info);
    free(scale);
    free(nnz);
    return r;
}

wl_result wl_wlt_journal_open(const char *path, const wl_wlt_meta *meta_in, int resume,
                              wl_wlt_journal **out, size_t *rows_done, wl_wlt_error *err)
{
    *out = NULL;
    if (rows_done) *rows_done = 0;
    wl_wlt_meta meta = *meta_in;
    if (meta.tile_rows == 0) meta.tile_rows = WL_WLT_DEFAULT_TILE_ROWS;
    if (meta.dense_divisor == 0) meta.dense_divisor = WL_WLT_DEFAULT_DENSE_DIVISOR;
    meta.envmap[WL_WLT_PATH_MAX - 1] = 0;
    wl_result r = check_meta(&meta, err);
    if (r != WL_OK) {
        err->code = WL_ERROR_INVALID_ARGUMENT;
        return WL_ERROR_INVALID_ARGUMENT;
    }
    wl_wlt_journal *j = calloc(1, sizeof *j);
    if (!j) return wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    j->meta = meta;
    j->N = 6ull * meta.n * meta.n;
    j->pixels = meta_pixels(&meta);
    j->last_pixel = -1;
    j->path = str_concat(path, "");
    j->jpath = str_concat(path, ".partial");
    j->seen = calloc((size_t)(j->pixels + 7) / 8, 1);
    if (!j->path || !j->jpath || !j->seen) {
        journal_free(j);
        return wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    uint8_t hdr[WL_WLT_HEADER_BYTES];
    layout empty;
    memset(&empty, 0, sizeof empty);
    header_encode(hdr, MAGIC_JOURNAL, &meta, &empty);

    if (resume && (j->f = fopen(j->jpath, "r+b"))) {
        uint8_t old[WL_WLT_HEADER_BYTES];
        if (fread(old, 1, sizeof old, j->f) != sizeof old || memcmp(old, hdr, sizeof hdr)) {
            journal_free(j);
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                        "journal %s.partial belongs to another job (its header differs); remove "
                        "it or start without resume", path);
        }
        uint8_t *payload = NULL;
        size_t cap = 0, bytes = 0;
        uint32_t rows = 0;
        long good = WL_WLT_HEADER_BYTES;
        int rc;
        while ((rc = read_record(j->f, j->N, meta.chunk_rows, &payload, &cap, &rows, &bytes)) == 1) {
            if (j->closed_short) {
                snprintf(err->message, sizeof err->message, "a record follows the short last one");
                rc = -2;
                break;
            }
            if (check_record(j, payload, rows, err) != WL_OK) {
                rc = -2;
                break;
            }
            for (uint32_t i = 0; i < rows; i++) {
                uint32_t pix = wl_get32(payload, JROW_BYTES * (size_t)i);
                if (pix >= j->pixels || note_pixel(j, pix, NULL) != WL_OK) rc = -2;
                j->nnz += wl_get32(payload, JROW_BYTES * (size_t)i + 24);
            }
            if (rc == -2) {
                snprintf(err->message, sizeof err->message, "a pixel's rows are not consecutive");
                break;
            }
            if (rows < meta.chunk_rows) j->closed_short = 1;
            j->rows += rows;
            j->records++;
            good = ftell(j->f);
        }
        free(payload);
        if (rc == -2) {
            char why[sizeof err->message];
            snprintf(why, sizeof why, "%s", err->message);
            size_t at_record = j->records;
            journal_free(j);
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA,
                               "journal %s.partial is inconsistent at record %zu (%s); remove it",
                               path, at_record, why);
        }
        /* A torn record (killed mid-write) is dropped: its chunk is computed again. */
        if (fflush(j->f) || ftruncate(fileno(j->f), good) || fseek(j->f, good, SEEK_SET)) {
            wl_result e = io_fail(err, "cannot truncate", j->jpath);
            journal_free(j);
            return e;
        }
    } else {
        if (j->f) fclose(j->f);
        j->f = fopen(j->jpath, "w+b");
        if (!j->f || fwrite(hdr, 1, sizeof hdr, j->f) != sizeof hdr || fflush(j->f)) {
            wl_result e = io_fail(err, "cannot write", j->jpath);
            journal_free(j);
            return e;
        }
    }
    if (rows_done) *rows_done = j->rows;
    *out = j;
    return WL_OK;
}

wl_result wl_wlt_journal_append(wl_wlt_journal *j, const wl_wlt_chunk *c, wl_wlt_error *err)
{
    if (c->rows == 0) return WL_OK;
    if (j->closed_short)
        return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT,
                    "a chunk of fewer than %u rows was the last one; no rows may follow",
                    j->meta.chunk_rows);
    if (c->rows > j->meta.chunk_rows)
        return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT, "chunk of %zu rows exceeds chunk_rows %u",
                    c->rows, j->meta.chunk_rows);
    if (j->rows + c->rows > UINT32_MAX)
        return wl_wlt_fail(err, WL_ERROR_INVALID_ARGUMENT, "more than 2^32 - 1 rows");
    wl_result r = check_chunk(j, c, err);
    if (r != WL_OK) return r;
    uint64_t nnz = 0;
    for (size_t i = 0; i < c->rows; i++) nnz += c->nnz[i];
    size_t bytes = payload_bytes(c->rows, nnz, j->N);
    uint8_t *p = calloc(1, bytes);
    if (!p) return wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory (%zu bytes)", bytes);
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
    uint8_t h[JREC_BYTES];
    memcpy(h, MAGIC_RECORD, 4);
    wl_put32(h, 4, (uint32_t)c->rows);
    wl_put64(h, 8, bytes);
    wl_put32(h, 16, wl_crc32(0, p, bytes));
    wl_put32(h, 20, wl_crc32(0, h, 20));
    int ok = fwrite(h, 1, sizeof h, j->f) == sizeof h && fwrite(p, 1, bytes, j->f) == bytes &&
             fflush(j->f) == 0;
    free(p);
    if (!ok) return io_fail(err, "cannot append to", j->jpath);
    if (c->rows < j->meta.chunk_rows) j->closed_short = 1;
    j->rows += c->rows;
    j->nnz += nnz;
    j->records++;
    return WL_OK;
}

/* ---- Finish: journal -> tiled file ---------------------------------------------------------- */

typedef struct out_stream {
    int fd;
    uint64_t at;
    uint32_t crc;
    uint8_t *buf;
    size_t len, cap;
    int failed;
} out_stream;

static void os_flush(out_stream *s)
{
    size_t done = 0;
    while (!s->failed && done < s->len) {
        ssize_t w = pwrite(s->fd, s->buf + done, s->len - done, (off_t)(s->at + done));
        if (w <= 0) s->failed = 1;
        else done += (size_t)w;
    }
    s->at += s->len;
    s->len = 0;
}

static void os_put(out_stream *s, const void *data, size_t bytes)
{
    const uint8_t *p = data;
    s->crc = wl_crc32(s->crc, p, bytes);
    while (bytes) {
        size_t n = s->cap - s->len < bytes ? s->cap - s->len : bytes;
        memcpy(s->buf + s->len, p, n);
        s->len += n;
        p += n;
        bytes -= n;
        if (s->len == s->cap) os_flush(s);
    }
}

static void os_zeros(out_stream *s, size_t bytes)
{
    static const uint8_t z[WL_WLT_ALIGN];
    while (bytes) {
        size_t n = bytes < sizeof z ? bytes : sizeof z;
        os_put(s, z, n);
        bytes -= n;
    }
}

/* One tile's rows, turned into a column-compressed block by a stable counting sort. */
typedef struct tile_builder {
    uint32_t rows, index_bytes, divisor;
    uint64_t N;
    uint32_t *count;  /* N: entries per column, then the column's next slot */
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

/* Serialises the current tile into b->block; returns its size or 0 on allocation failure
 * with *ok cleared. Columns with more than rows / D entries become zero-padded slabs, the rest
 * packed (row << 16 | half) entries, rows ascending. */
static uint64_t tb_emit(tile_builder *b, uint32_t *nc_out, uint32_t *nw_out, int *ok)
{
    b->ncols = 0;
    for (size_t e = 0; e < b->ne; e++)
        if (b->count[b->e_col[e]]++ == 0) b->cols[b->ncols++] = b->e_col[e];
    qsort(b->cols, b->ncols, sizeof *b->cols, cmp_u32);
    const uint32_t nc = (uint32_t)b->ncols, slab_words = wl_wlt_slab_halves(b->rows) / 2;
    uint32_t nw = 0;
    for (uint32_t c = 0; c < nc; c++) {
        uint32_t k = b->count[b->cols[c]];
        nw += (uint64_t)k * b->divisor > b->rows ? slab_words : k;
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
        int dense = (uint64_t)k * b->divisor > b->rows;
        if (b->index_bytes == 2) {
            uint16_t s = (uint16_t)col;
            memcpy(b->block + 2 * (size_t)c, &s, 2);
        } else {
            memcpy(b->block + 4 * (size_t)c, &col, 4);
        }
        b->count[col] = run | (dense ? WL_WLT_DENSE_FLAG : 0); /* the column's next word */
        run += dense ? slab_words : k;
        uint32_t word = run | (dense ? WL_WLT_DENSE_FLAG : 0);
        memcpy(b->block + desc_at + 4 * (size_t)c, &word, 4);
    }
    /* Entries arrive in row order, so each sparse column's rows come out ascending. */
    for (size_t e = 0; e < b->ne; e++) {
        uint32_t *slot = &b->count[b->e_col[e]];
        if (*slot & WL_WLT_DENSE_FLAG) {
            size_t at = 4 * (size_t)(*slot & ~WL_WLT_DENSE_FLAG) + 2 * (size_t)b->e_row[e];
            memcpy(pl + at, &b->e_val[e], 2);
        } else {
            uint32_t w = (uint32_t)b->e_row[e] << 16 | b->e_val[e];
            memcpy(pl + 4 * (size_t)(*slot)++, &w, 4);
        }
    }
    for (uint32_t c = 0; c < nc; c++) b->count[b->cols[c]] = 0;
    *nc_out = nc;
    *nw_out = nw;
    b->ne = 0;
    b->rows = 0;
    return bytes;
}

static void tb_free(tile_builder *b)
{
    free(b->count);
    free(b->cols);
    free(b->e_col);
    free(b->e_val);
    free(b->e_row);
    free(b->block);
}

static wl_result fsync_dir_of(const char *path)
{
    char *dir = str_concat(path, "");
    if (!dir) return WL_ERROR_OUT_OF_MEMORY;
    char *slash = strrchr(dir, '/');
    if (slash) *(slash == dir ? slash + 1 : slash) = 0;
    int fd = open(slash ? dir : ".", O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    free(dir);
    return WL_OK;
}

wl_result wl_wlt_journal_finish(wl_wlt_journal *j, wl_wlt_error *err)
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
    l.bytes[WL_WLT_SEC_ROWS] = rows * ROW_BYTES;
    l.bytes[WL_WLT_SEC_PIXELS] = l.pixels * PIXEL_BYTES;
    l.bytes[WL_WLT_SEC_IMPORTANCE] = N * 4;
    l.bytes[WL_WLT_SEC_TILES] = (uint64_t)l.tiles * TILE_BYTES;
    uint64_t at = WL_WLT_HEADER_BYTES;
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) {
        l.off[s] = align_up(at, WL_WLT_ALIGN);
        at = l.off[s] + l.bytes[s];
    }

    char suffix[64];
    snprintf(suffix, sizeof suffix, ".tmp-%ld", (long)getpid());
    char *tmp = str_concat(j->path, suffix);
    uint32_t *pix = calloc((size_t)l.pixels * 2, sizeof *pix);
    double *imp = calloc((size_t)N, sizeof *imp);
    uint8_t *tiles = calloc((size_t)l.tiles + 1, TILE_BYTES);
    uint8_t *payload = NULL;
    size_t pcap = 0;
    tile_builder tb;
    memset(&tb, 0, sizeof tb);
    tb.N = N;
    tb.index_bytes = l.index_bytes;
    tb.divisor = m->dense_divisor;
    tb.count = calloc((size_t)N, sizeof *tb.count);
    tb.cols = malloc((size_t)N * sizeof *tb.cols);
    out_stream rs = {-1, l.off[WL_WLT_SEC_ROWS], 0, malloc(1 << 20), 0, 1 << 20, 0};
    out_stream bs = {-1, l.off[WL_WLT_SEC_BLOCKS], 0, malloc(1 << 20), 0, 1 << 20, 0};
    FILE *in = NULL;
    int fd = -1;
    wl_result r = WL_OK;
    if (!tmp || !pix || !imp || !tiles || !tb.count || !tb.cols || !rs.buf || !bs.buf) {
        r = wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
        goto done;
    }
    if (fflush(j->f) || !(in = fopen(j->jpath, "rb")) ||
        fseek(in, WL_WLT_HEADER_BYTES, SEEK_SET)) {
        r = io_fail(err, "cannot read", j->jpath);
        goto done;
    }
    fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
        r = io_fail(err, "cannot create", tmp);
        goto done;
    }
    rs.fd = bs.fd = fd;

    uint64_t row = 0, block_at = 0;
    uint32_t tile = 0;
    for (size_t rec = 0; rec < j->records; rec++) {
        uint32_t nrows = 0;
        size_t bytes = 0;
        if (read_record(in, N, m->chunk_rows, &payload, &pcap, &nrows, &bytes) != 1) {
            r = wl_wlt_fail(err, WL_ERROR_BAD_DATA, "journal %s changed or is corrupt at record %zu",
                     j->jpath, rec);
            goto done;
        }
        uint64_t nnz = 0;
        for (uint32_t i = 0; i < nrows; i++) nnz += wl_get32(payload, JROW_BYTES * (size_t)i + 24);
        const uint8_t *idx = payload + JROW_BYTES * (size_t)nrows;
        const uint8_t *val = idx + 4 * nnz;
        const uint8_t *ip = payload + align_up(JROW_BYTES * (size_t)nrows + 6 * nnz, 8);
        for (uint64_t i = 0; i < N; i++) imp[i] += wl_getd(ip, 8 * i);
        for (uint32_t i = 0; i < nrows; i++, row++) {
            const uint8_t *q = payload + JROW_BYTES * (size_t)i;
            uint32_t p = wl_get32(q, 0), k = wl_get32(q, 24);
            os_put(&rs, q, ROW_BYTES);
            if (pix[2 * p + 1] == 0) pix[2 * p] = (uint32_t)row;
            pix[2 * p + 1]++;
            if (tb_reserve(&tb, k)) {
                r = wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
                goto done;
            }
            for (uint32_t e = 0; e < k; e++) {
                tb.e_col[tb.ne] = wl_get32(idx, 4 * (size_t)e);
                memcpy(&tb.e_val[tb.ne], val + 2 * (size_t)e, 2);
                tb.e_row[tb.ne] = (uint8_t)tb.rows;
                if (tb.e_col[tb.ne] >= N) {
                    r = wl_wlt_fail(err, WL_ERROR_BAD_DATA, "journal %s: index out of range", j->jpath);
                    goto done;
                }
                /* a zero contributes nothing; dropping it keeps slabs' zeros meaning "absent" */
                if (tb.e_val[tb.ne] & 0x7fffu) tb.ne++;
            }
            idx += 4 * (size_t)k;
            val += 2 * (size_t)k;
            if (++tb.rows == R || row + 1 == rows) {
                uint32_t nc, nw;
                uint64_t ne = tb.ne;
                int ok = 1;
                uint64_t b = tb_emit(&tb, &nc, &nw, &ok);
                if (!ok) {
                    r = wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
                    goto done;
                }
                wl_put64(tiles, TILE_BYTES * (size_t)tile, block_at);
                wl_put32(tiles, TILE_BYTES * (size_t)tile + 8, nc);
                wl_put32(tiles, TILE_BYTES * (size_t)tile + 12, nw);
                os_put(&bs, tb.block, (size_t)b);
                block_at += b;
                l.nnz += ne;
                l.columns += nc;
                tile++;
            }
        }
    }
    os_flush(&rs);
    os_flush(&bs);
    l.bytes[WL_WLT_SEC_BLOCKS] = block_at;
    l.crc[WL_WLT_SEC_ROWS] = rs.crc;
    l.crc[WL_WLT_SEC_BLOCKS] = bs.crc;
    float *impf = (float *)tb.cols; /* N floats fit in the column scratch */
    for (uint64_t i = 0; i < N; i++) {
        impf[i] = (float)imp[i];
        if (!(impf[i] <= 3.4028234663852886e38f)) { /* finite doubles can sum past float */
            r = wl_wlt_fail(err, WL_ERROR_BAD_DATA, "journal %s: importance %llu overflows a float",
                            j->jpath, (unsigned long long)i);
            goto done;
        }
    }
    l.crc[WL_WLT_SEC_PIXELS] = wl_crc32(0, pix, (size_t)l.bytes[WL_WLT_SEC_PIXELS]);
    l.crc[WL_WLT_SEC_IMPORTANCE] = wl_crc32(0, impf, (size_t)l.bytes[WL_WLT_SEC_IMPORTANCE]);
    l.crc[WL_WLT_SEC_TILES] = wl_crc32(0, tiles, (size_t)l.bytes[WL_WLT_SEC_TILES]);
    uint8_t hdr[WL_WLT_HEADER_BYTES];
    header_encode(hdr, MAGIC_FILE, m, &l);
    out_stream hs = {fd, 0, 0, malloc(1 << 20), 0, 1 << 20, 0};
    if (!hs.buf) {
        r = wl_wlt_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
        goto done;
    }
    /* Everything between sections is zero padding, so equal inputs give equal bytes. */
    os_put(&hs, hdr, sizeof hdr);
    os_zeros(&hs, (size_t)(l.off[WL_WLT_SEC_ROWS] - hs.at - hs.len));
    os_flush(&hs);
    hs.at = l.off[WL_WLT_SEC_ROWS] + l.bytes[WL_WLT_SEC_ROWS];
    os_zeros(&hs, (size_t)(l.off[WL_WLT_SEC_PIXELS] - hs.at));
    os_put(&hs, pix, (size_t)l.bytes[WL_WLT_SEC_PIXELS]);
    os_zeros(&hs, (size_t)(l.off[WL_WLT_SEC_IMPORTANCE] - hs.at - hs.len));
    os_put(&hs, impf, (size_t)l.bytes[WL_WLT_SEC_IMPORTANCE]);
    os_zeros(&hs, (size_t)(l.off[WL_WLT_SEC_TILES] - hs.at - hs.len));
    os_put(&hs, tiles, (size_t)l.bytes[WL_WLT_SEC_TILES]);
    os_zeros(&hs, (size_t)(l.off[WL_WLT_SEC_BLOCKS] - hs.at - hs.len));
    os_flush(&hs);
    int failed = hs.failed || rs.failed || bs.failed;
    free(hs.buf);
    if (failed || ftruncate(fd, (off_t)(l.off[WL_WLT_SEC_BLOCKS] + block_at)) || fsync(fd)) {
        r = io_fail(err, "cannot write", tmp);
        goto done;
    }
    if (close(fd)) {
        fd = -1;
        r = io_fail(err, "cannot write", tmp);
        goto done;
    }
    fd = -1;
    if (rename(tmp, j->path)) {
        r = io_fail(err, "cannot rename the finished file to", j->path);
        goto done;
    }
    fsync_dir_of(j->path);
    fclose(in);
    in = NULL;
    fclose(j->f);
    j->f = NULL;
    unlink(j->jpath);

done:
    if (in) fclose(in);
    if (fd >= 0) close(fd);
    if (r != WL_OK && tmp) unlink(tmp);
    free(tmp);
    free(pix);
    free(imp);
    free(tiles);
    free(payload);
    free(rs.buf);
    free(bs.buf);
    tb_free(&tb);
    journal_free(j);
    return r;
}
