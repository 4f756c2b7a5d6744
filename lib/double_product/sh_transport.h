/* Private to the library: the SH baseline of a transport on the device: the writer that projects
 * the precompute's rows onto K SH and feeds the journal of the ".sh" file (lib/formats/sht.h)
 * chunk by chunk next to the .wlt's, and what lib/double_product/product.c lends the SH
 * product. */
#ifndef WL_SH_TRANSPORT_H
#define WL_SH_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

#include "core/wl_internal.h"
#include "formats/sht.h"
#include "formats/wlt.h"

#ifdef __cplusplus
extern "C" {
#endif

/* WL_SHT_ROWS, rows per work-item of the projection: kernels/wl_contract.h. */

/* The writer: a table Y_i(d_t) on the device in front of the .sh journal (wl_sht_journal_open:
 * meta->rows is the job's row count; resume keeps a journal of the same job up to the last
 * whole record at or below keep_rows, the rows the .wlt journal kept; *rows_done says how many
 * rows it holds). */
typedef struct wl_sht_writer_t *wl_sht_writer;

wl_result wl_sht_writer_open(wl_context ctx, const char *path, const wl_sht_meta *meta, int resume,
                             uint64_t keep_rows, wl_sht_writer *out, uint64_t *rows_done);
/* Projects rows dense rows (texel basis, rows x 6 n^2 floats, first row first_row, which must
 * follow the journal's last) on the device and appends them with their albedo as one record. */
wl_result wl_sht_writer_add(wl_sht_writer w, uint64_t first_row, size_t rows, const float *texels,
                            const wl_precompute_row *info);
/* Writes path (atomically, lib/io), removes the journal, frees w. */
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
