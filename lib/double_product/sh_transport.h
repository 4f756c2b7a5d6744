/* Private to the library: the SH companion file of a transport (out_path + ".sh",
 * docs/TRANSPORT.md "SH companion file"): its layout, the journal writer the precompute feeds
 * chunk by chunk next to the .wlt's, and what lib/double_product/product.c lends the SH product. */
#ifndef WL_SH_TRANSPORT_H
#define WL_SH_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

#include "core/wl_internal.h"
#include "formats/wlt.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WL_SHT_MAGIC "WLSHROWS"   /* the finished file */
#define WL_SHT_JMAGIC "WLSHJRNL"  /* its journal, out_path + ".sh.partial" */
#define WL_SHT_VERSION 1u
#define WL_SHT_HEADER_BYTES 128u
#define WL_SHT_ALIGN 64u
#define WL_SHT_MAX_TERMS 1024u    /* WL_SH_MAX_ORDER^2 */
/* WL_SHT_ROWS, rows per work-item of the projection: kernels/wl_contract.h. */
/* Header fields (little-endian): magic[8], u32 version, u32 header bytes, u32 K, u32 n, u32 mode,
 * u32 width, u32 height, u32 chunk_rows, u64 rows, u64 job_hash, u32 albedo CRC, u32
 * coefficients CRC, zeros, u32 CRC-32 of bytes 0..123 at 124. */
#define WL_SHT_CRC_ALBEDO_AT 56u
#define WL_SHT_CRC_COEF_AT 60u
#define WL_SHT_HEADER_CRC_AT 124u

/* What identifies the file: the .wlt's job and shape, and the number of SH terms. */
typedef struct wl_sht_meta {
    uint32_t K, n, mode, width, height, chunk_rows;
    uint64_t rows, job_hash;
} wl_sht_meta;

/* Byte offsets of the two sections: rows x 3 f32 albedo at the header's end, then rows x K f32
 * coefficients 64-aligned; the file ends there. */
uint64_t wl_sht_albedo_at(void);
uint64_t wl_sht_coef_at(uint64_t rows);
uint64_t wl_sht_file_bytes(uint64_t rows, uint32_t K);
/* Encodes the 128-byte header (magic WL_SHT_MAGIC or WL_SHT_JMAGIC); CRCs as given. */
void wl_sht_header_encode(uint8_t *h, const char *magic, const wl_sht_meta *m, uint32_t crc_albedo,
                          uint32_t crc_coef);

/* Validates a whole .sh file in memory without a device: header, sizes, checksums, finite
 * values. On failure err holds the code and a message for the caller to prefix with the path. */
wl_result wl_sht_parse(const uint8_t *data, size_t size, wl_sht_meta *m, wl_wlt_error *err);

/* The writer: a table Y_i(d_t) on the device, a journal of projected chunks, and the final file.
 * open: meta->rows is the job's row count; resume keeps the journal of the same job (header
 * byte-equal) up to the last whole record at or below keep_rows (the rows the .wlt journal kept),
 * cutting off a torn or extra tail, and reports how many rows it holds in *rows_done. */
typedef struct wl_sht_writer_t *wl_sht_writer;

wl_result wl_sht_writer_open(wl_context ctx, const char *path, const wl_sht_meta *meta, int resume,
                             uint64_t keep_rows, wl_sht_writer *out, uint64_t *rows_done);
/* Projects rows dense rows (texel basis, rows x 6 n^2 floats, first row first_row, which must
 * follow the journal's last) on the device and appends them with their albedo as one record. */
wl_result wl_sht_writer_add(wl_sht_writer w, uint64_t first_row, size_t rows, const float *texels,
                            const wl_precompute_row *info);
/* Writes path (temporary + fsync + rename), removes the journal, frees w. */
wl_result wl_sht_writer_finish(wl_sht_writer w);
void wl_sht_writer_abort(wl_sht_writer w); /* keeps the journal, frees w; NULL ok */

/* ---- Lent by lib/double_product/product.c (its last block; wl_transport_context is in lib/formats/wlt.h) ---- */
/* Rows to pixels as wl_relight does, from per-row RGB already times the albedo (row_values:
 * rows float4), with t's coverage and the background (NULL: black), into out_rgb (host,
 * width x height x 3). resolve_ms, if not NULL, receives the resolve kernel's time (waited for). */
wl_result wl_transport_resolve_rows(wl_transport t, cl_mem row_values, const float *background_rgb,
                                    float *out_rgb, double *resolve_ms);

#ifdef __cplusplus
}
#endif

#endif
