/* Private to the library: what the precompute writes, as pluggable outputs (docs/ARCHITECTURE.md,
 * "How to add a method"). The driver (lib/precompute/precompute.c) traces rows chunk by chunk and
 * hands each chunk to every output that takes rows; outputs that take none (side files) are
 * written at the end. A method that needs another product of the same rays (the 2004 triple
 * product's visibility, say) is one more output here, not another branch in the driver. */
#ifndef WL_PRECOMPUTE_OUTPUT_H
#define WL_PRECOMPUTE_OUTPUT_H

#include <stddef.h>
#include <stdint.h>

#include "core/wl_internal.h"
#include "formats/wlt.h"
#include "scene/scene.h"

/* What every output may know of the job (read-only, valid from open to finish). */
typedef struct wl_output_job {
    wl_context ctx;
    const struct wl_scene_t *scene;
    const char *path;      /* the .wlt's; side files are path + their suffix */
    int32_t mode;          /* WL_TRANSPORT_IMAGE or WL_TRANSPORT_VERTEX */
    unsigned n, width, height, S, chunk_rows, sh_terms;
    int adaptive;          /* image mode: the adaptive pixel pattern (S its grid) */
    double aa_tolerance;   /* its tolerance; 0 when fixed */
    uint64_t rows, hash;   /* rows of the whole job; its checksum (wl_wlt_meta.job_hash) */
    int resume;
    const wl_wlt_meta *meta;   /* the .wlt's META */
    const uint64_t *miss;      /* image mode: per pixel, bit j = sample j missed (the prepass's) */
} wl_output_job;

/* rows_done: on open, the rows the output holds already (a resumed journal), which it need not
 * be given again; WL_OUTPUT_NO_ROWS for outputs that take no rows. keep_rows: the primary's
 * rows_done (the first output's), which no other output may exceed. */
#define WL_OUTPUT_NO_ROWS UINT64_MAX

typedef struct wl_output wl_output;
typedef struct wl_output_ops {
    const char *name;
    /* Whether the job wants this output (e.g. .sh only with sh_terms, .miss only in image mode). */
    int (*wanted)(const wl_output_job *job);
    wl_result (*open)(wl_output *o, const wl_output_job *job, uint64_t keep_rows);
    /* rows rows from first_row on (chunks in order, each first_row >= rows_done). NULL: takes none. */
    wl_result (*add)(wl_output *o, const wl_output_job *job, uint64_t first_row, size_t rows,
                     const float *texels, const wl_precompute_row *info);
    wl_result (*finish)(wl_output *o, const wl_output_job *job); /* frees its state */
    void (*abort)(wl_output *o);   /* keeps a journal for a resume, frees its state; NULL ok */
} wl_output_ops;

struct wl_output {
    const wl_output_ops *ops;
    void *state;
    uint64_t rows_done;
};

/* The outputs of a transport precompute, the primary (.wlt) first. */
extern const wl_output_ops *const wl_transport_outputs[];
extern const unsigned wl_transport_output_count;

#endif
