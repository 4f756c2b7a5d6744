/* Private to the library: the .wlt transport file (docs/TRANSPORT.md). The format, its journal
 * writer and its validating parser live in lib/formats/wlt.c, which needs neither OpenCL nor a context
 * (so the loader can be fuzzed alone); lib/wavelet/encode.c adds the device encoder in front of it. */
#ifndef WL_WLT_H
#define WL_WLT_H

#include <stddef.h>
#include <stdint.h>

#include "io/io.h"
#include "wavelight.h"

#ifdef __cplusplus
extern "C" {
#endif

/* 3: the sections of version 2 (dense column slabs + packed sparse entries) in the library's
 * container (docs/FORMATS.md), the header fields in its META section. Version 2 files began "WLT1"
 * and are refused by name. */
#define WL_WLT_VERSION 3
#define WL_WLT_MAGIC "WLTRANSP"
#define WL_WLT_META_BYTES 768 /* the META section; the journal's job is the same bytes */
#define WL_WLT_ALIGN 64
#define WL_WLT_MAX_TILE_ROWS 256 /* entry rows are stored as uint8 */
#define WL_WLT_DEFAULT_TILE_ROWS 256
#define WL_WLT_DEFAULT_THRESHOLD 0.0015f /* image error ~0.07% (docs/TRANSPORT.md) */
#define WL_WLT_QUANT_HALF 1 /* values: IEEE half of coefficient / row scale (--bits 16) */
/* Dense slabs: one f32 slab scale s, then a signed byte q per row (value q x s, |q| <= 127,
 * s = the slab's largest |half value| / 127); sparse columns as in WL_WLT_QUANT_HALF (--bits 8). */
#define WL_WLT_QUANT_BYTE 2
/* The journal's default (files that tools and tests write). The precompute's is bytes
 * (WL_WLT_PRECOMPUTE_QUANT), since the error they add (docs/TRANSPORT.md, "8-bit slabs") stays
 * under the threshold's, with each face's 4 x 4 corner (the scaling coefficient and band sizes
 * 1, 2) in halves: those carry the most light and most of the bytes' error. */
#define WL_WLT_DEFAULT_QUANT WL_WLT_QUANT_HALF
#define WL_WLT_PRECOMPUTE_QUANT WL_WLT_QUANT_BYTE
#define WL_WLT_DEFAULT_HALF_BAND 4
#define WL_WLT_PATH_MAX 256
/* A tile's column is stored densely (a slab of halves, one per row) when its entries x D exceed
 * the tile's rows, sparse (packed row << 16 | half words) otherwise; D = 1 never makes a slab.
 * 4 measured fastest (docs/TRANSPORT.md). */
#define WL_WLT_DEFAULT_DENSE_DIVISOR 4
#define WL_WLT_MAX_DENSE_DIVISOR 256
/* WL_WLT_SLAB_ROWS (slabs padded to a multiple of 16 rows, one float16 chunk): kernels/wl_contract.h. */
#include "wl_contract.h" /* WL_WLT_DENSE_FLAG: in a column's descriptor word */
enum {
    WL_WLT_SEC_ROWS = 0,   /* rows x {u32 pixel, f32 albedo[3], f32 coverage, f32 scale} */
    WL_WLT_SEC_PIXELS,     /* pixels x {u32 first_row, u32 row_count} */
    WL_WLT_SEC_IMPORTANCE, /* 6 n^2 f32 */
    WL_WLT_SEC_TILES,      /* tiles x {u64 block offset, u32 columns, u32 entries} */
    WL_WLT_SEC_BLOCKS,     /* the tiles' blocks: column list, descriptors, slabs and entries */
    WL_WLT_SECTIONS
};

/* What the precompute knows before the first row: it identifies the job (a resumed journal must
 * carry the same bytes) and is copied into the final header. */
typedef struct wl_wlt_meta {
    uint32_t mode;         /* WL_TRANSPORT_IMAGE or WL_TRANSPORT_VERTEX */
    uint32_t n;            /* cube size */
    uint32_t width, height;/* image; vertex mode: vertex count and 1 */
    uint32_t tile_rows;    /* 0: WL_WLT_DEFAULT_TILE_ROWS; at most WL_WLT_MAX_TILE_ROWS */
    uint32_t chunk_rows;   /* rows per append (the last may be fewer); fixes the summation
                              order of the importance, so resumed files are bitwise equal */
    uint32_t dense_divisor;/* 0: WL_WLT_DEFAULT_DENSE_DIVISOR; see WL_WLT_DENSE_FLAG */
    uint32_t quantization; /* WL_WLT_QUANT_*; 0: WL_WLT_DEFAULT_QUANT. The journal holds halves
                              either way; the tiles are quantized when the file is written */
    uint32_t half_band;    /* byte files: dense columns at face positions y, x < half_band (the
                              scaling coefficient and the coarsest details) stay half slabs;
                              at most n. Half files: 0 */
    float threshold;       /* relative L2 budget per row */
    uint64_t job_hash;     /* the precompute's checksum of its inputs and parameters */
    double camera_to_world[16], fov_x, near_clip, far_clip;
    double envmap_scale, envmap_to_world[16];
    char envmap[WL_WLT_PATH_MAX]; /* NUL-terminated */
    /* Header bytes 760..799; files of earlier builds hold zeros there, which stay valid. */
    uint32_t film_width, film_height; /* vertex mode: the scene's film (0 x 0: not recorded);
                                         image mode: 0 (width and height are the film) */
    float constant_rgb[3];  /* the scene's constant environment (no emitter: 0), if constant */
    uint32_t constant;      /* 1: the environment is constant_rgb; 0: the envmap, or none recorded */
    double principal_offset[2]; /* the camera's principal point offset, fractions of the film */
} wl_wlt_meta;

typedef struct wl_wlt_row_info {
    uint32_t pixel;   /* pixel (y * width + x) or vertex id */
    float albedo[3];  /* RGB factor of the row's material group */
    float coverage;   /* fraction of the pixel footprint covered by this group, [0, 1] */
} wl_wlt_row_info;

/* Encoded rows as appended to the journal: per row its info, scale and nnz; the rows' kept
 * coefficient indices (ascending within a row) and half values, concatenated. */
typedef struct wl_wlt_chunk {
    size_t rows;
    const wl_wlt_row_info *info;
    const float *scale;
    const uint32_t *nnz;
    const uint32_t *index;
    const uint16_t *value;
    const double *importance; /* 6 n^2: this chunk's sum of |T_ri| luminance(albedo_r) */
} wl_wlt_chunk;

typedef struct wl_wlt_journal wl_wlt_journal;

/* Opens OUT.wlt.partial next to path. resume = 0 starts over; otherwise a journal of the same
 * job is kept (a torn last record is cut off) and *rows_done says how many rows it holds. */
wl_result wl_wlt_journal_open(const char *path, const wl_wlt_meta *meta, int resume,
                              wl_wlt_journal **out, size_t *rows_done, wl_io_error *err);
/* Appends one chunk and flushes it to the file. */
wl_result wl_wlt_journal_append(wl_wlt_journal *j, const wl_wlt_chunk *c, wl_io_error *err);
/* Writes the tiled file (OUT.wlt.tmp-<pid>, fsync, rename), removes the journal, frees j. */
wl_result wl_wlt_journal_finish(wl_wlt_journal *j, wl_io_error *err);
/* Closes and frees j, keeping the journal for a resume. NULL ok. */
void wl_wlt_journal_abort(wl_wlt_journal *j);
size_t wl_wlt_journal_rows(const wl_wlt_journal *j);

/* A validated file in memory: pointers into the caller's bytes. */
typedef struct wl_wlt_view {
    wl_wlt_meta meta;
    uint32_t version;
    uint32_t quantization, index_bytes, tiles;
    uint64_t pixels, rows, nnz, columns;
    uint64_t sec_offset[WL_WLT_SECTIONS], sec_bytes[WL_WLT_SECTIONS];
    const uint8_t *rows_data, *pixels_data, *importance_data, *tiles_data, *blocks_data;
} wl_wlt_view;

/* Checks everything the relight kernel and the host rely on (see docs/TRANSPORT.md). */
wl_result wl_wlt_parse(const uint8_t *data, size_t size, wl_wlt_view *v, wl_io_error *err);
/* The container's frame and META only (no section CRC but META's, no section contents): what
 * another format needs to know of the .wlt it belongs to. v's section pointers stay NULL. */
wl_result wl_wlt_peek(const uint8_t *data, size_t size, wl_wlt_view *v, wl_io_error *err);
const char *wl_wlt_section_name(unsigned s);

/* Bytes of one tile's block: columns (index_bytes each), pad to 4, one u32 descriptor per
 * column, `words` u32 of payload (slabs and packed entries), the whole padded to WL_WLT_ALIGN. */
uint64_t wl_wlt_block_bytes(uint32_t columns, uint32_t words, uint32_t index_bytes);
void wl_wlt_block_parts(uint32_t columns, uint32_t index_bytes, uint64_t *desc_at,
                        uint64_t *payload_at);
/* Halves in a dense slab of a tile with `rows` rows: rows rounded up to WL_WLT_SLAB_ROWS. */
uint32_t wl_wlt_slab_halves(uint32_t rows);
/* Payload words of a dense slab: slab_halves / 2 (halves), 1 + slab_halves / 4 (bytes); never
 * equal, so a slab's length says which it is. */
uint32_t wl_wlt_slab_words(uint32_t rows, int bytes);
/* Whether a dense column col of a file with this META is stored in bytes (WL_WLT_QUANT_BYTE, and
 * col outside the half_band corner of its face). */
int wl_wlt_column_bytes(const wl_wlt_meta *m, uint32_t col);
/* The byte quantization (WL_WLT_QUANT_BYTE) of values whose largest magnitude is maxabs (> 0):
 * the slab scale, and q = round-to-nearest-even(v / scale) clamped to [-127, 127]. Writer and
 * parser share them, so the parser can check the dense / sparse rule on the bytes a column
 * would have. */
float wl_wlt_byte_scale(float maxabs);
int wl_wlt_byte_quantize(float v, float scale);

/* One tile of a parsed view, and its column c: index, dense flag, payload words [begin, end).
 * Dense (half): halves 2 begin .. 2 begin + slab_halves (row r at 2 begin + r, 0 = absent);
 * dense (byte): word begin the f32 scale, row r's signed byte at byte 4 (begin + 1) + r. Sparse:
 * words row << 16 | half, rows ascending. */
typedef struct wl_wlt_tile {
    uint32_t columns, words, rows, slab_halves;
    uint32_t quantization;
    const uint8_t *block, *payload;
    uint32_t index_bytes;
} wl_wlt_tile;
void wl_wlt_tile_get(const wl_wlt_view *v, uint32_t t, wl_wlt_tile *out);
int wl_wlt_tile_column(const wl_wlt_tile *tl, uint32_t c, uint32_t *index, uint32_t *begin,
                       uint32_t *end);
/* Row r's value in the dense slab of payload words [begin, end): the half, or q x scale (exact
 * in double); 0 for an absent row. */
double wl_wlt_slab_value(const wl_wlt_tile *tl, uint32_t begin, uint32_t end, uint32_t r);

/* ---- The encoder in front of the journal (lib/wavelet/encode.c) ---- */

typedef struct wl_wlt_writer_t *wl_wlt_writer;

/* Opens the journal of path (see wl_wlt_journal_open) and the device buffers for chunks of
 * meta->chunk_rows rows. */
wl_result wl_wlt_writer_open(wl_context ctx, const char *path, const wl_wlt_meta *meta,
                             int resume, wl_wlt_writer *out, size_t *rows_done);
/* Encodes rows dense rows (texel basis, rows x 6 n^2 floats) on the device: forward Haar, then
 * per row the threshold, scale and half quantization; appends them as one journal record. */
wl_result wl_wlt_writer_add(wl_wlt_writer w, size_t rows, const float *texels,
                            const wl_wlt_row_info *info);
/* Appends rows already in the wavelet basis and quantized (benchmarks, tests). */
wl_result wl_wlt_writer_add_encoded(wl_wlt_writer w, const wl_wlt_chunk *chunk);
wl_result wl_wlt_writer_finish(wl_wlt_writer w); /* writes the file, frees w */
void wl_wlt_writer_abort(wl_wlt_writer w);       /* keeps the journal, frees w; NULL ok */
size_t wl_wlt_writer_rows(wl_wlt_writer w);

/* Threshold and quantize one row of N wavelet coefficients: keeps the largest magnitudes until
 * the dropped energy is <= threshold^2 of the row's (ties: the lower index is kept), scale =
 * the largest |c|, values half(c / scale) (entries that round to 0 are dropped). Writes the
 * kept ascending indices and values and returns their count. scratch: N uint64. */
size_t wl_wlt_encode_row(const float *coef, size_t N, float threshold, uint32_t *index,
                         uint16_t *value, float *scale, uint64_t *scratch);

/* Bytes the last frame with stats streamed (lib/double_product/product.c): slab and entry payload plus the
 * matched columns' descriptors; the tiles' column lists (an upper bound: the merge reads parts);
 * row factors read and row sums written by the product. */
void wl_transport_streamed(wl_transport t, uint64_t *payload, uint64_t *lists, uint64_t *rows);
/* The context a transport was loaded on and its header (lib/double_product/transport.c); NULL for NULL. */
wl_context wl_transport_context(wl_transport t);
const wl_wlt_meta *wl_transport_meta(wl_transport t);

/* Index width of the file format for cube size n: 2 bytes when 6 n^2 <= 65536, else 4. */
uint32_t wl_wlt_index_bytes(unsigned n);

#ifdef __cplusplus
}
#endif

#endif
