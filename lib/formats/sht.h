/* Private to the library: the ".sh" companion file of a transport (out_path + ".sh", the SH
 * baseline of the precompute; docs/FORMATS.md): its META, its two sections, its journal and its
 * validating parser. No device and no context: lib/double_product/sh_transport.c projects the
 * rows on the device in front of the journal and uploads a parsed file behind it. */
#ifndef WL_SHT_H
#define WL_SHT_H

#include <stddef.h>
#include <stdint.h>

#include "io/io.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WL_SHT_MAGIC "WLSHROWS" /* version 1 had the same magic and its version at byte 8 */
#define WL_SHT_VERSION 2u       /* 2: in the library's container (docs/FORMATS.md) */
#define WL_SHT_ALIGN 64u
#define WL_SHT_META_BYTES 64u
#define WL_SHT_MAX_TERMS 1024u  /* WL_SH_MAX_ORDER^2 */

/* What identifies the file: the .wlt's job and shape, and the number of SH terms. */
typedef struct wl_sht_meta {
    uint32_t K, n, mode, width, height, chunk_rows;
    uint64_t rows, job_hash;
} wl_sht_meta;

/* A validated file: its META and pointers into the caller's bytes. */
typedef struct wl_sht_view {
    wl_sht_meta meta;
    const float *albedo; /* rows x 3 (the row's RGB factor) */
    const float *coef;   /* rows x K (its projection onto Y_0 .. Y_K-1) */
} wl_sht_view;

/* NULL if meta's fields are in range, else what is wrong. */
const char *wl_sht_meta_problem(const wl_sht_meta *m);

/* Validates a whole .sh file in memory: frame, META, checksums, finite values. On failure err
 * holds the code and a message for the caller to prefix with the path. */
wl_result wl_sht_parse(const uint8_t *data, size_t size, wl_sht_view *v, wl_io_error *err);

/* The journal (path + ".partial"): one record per chunk of rows, their albedo then coefficients.
 * open: meta->rows is the job's row count; resume keeps a journal of the same job up to the last
 * whole record at or below keep_rows (the rows the .wlt journal kept), cutting off a torn or
 * extra tail; *rows_done says how many rows it holds. */
typedef struct wl_sht_journal wl_sht_journal;

wl_result wl_sht_journal_open(const char *path, const wl_sht_meta *meta, int resume,
                              uint64_t keep_rows, wl_sht_journal **out, uint64_t *rows_done,
                              wl_io_error *err);
uint64_t wl_sht_journal_rows(const wl_sht_journal *j);
/* Appends rows (first_row must follow the journal's last): albedo rows x 3, coef rows x K. */
wl_result wl_sht_journal_append(wl_sht_journal *j, uint64_t first_row, size_t rows,
                                const float *albedo, const float *coef, wl_io_error *err);
/* Writes path atomically from the journal, removes the journal, frees j (also on failure, when
 * the journal stays for a resume). */
wl_result wl_sht_journal_finish(wl_sht_journal *j, wl_io_error *err);
void wl_sht_journal_abort(wl_sht_journal *j); /* keeps the journal, frees j; NULL ok */

#ifdef __cplusplus
}
#endif

#endif
