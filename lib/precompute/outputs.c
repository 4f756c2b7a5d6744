/* The outputs of the transport precompute (lib/precompute/output.h): the .wlt (primary), its SH
 * companion .sh, and the side file of the mode: .miss (image) or the mesh as .ply (vertex). */
#include <stdlib.h>
#include <string.h>

#include "double_product/sh_transport.h"
#include "formats/miss.h"
#include "precompute/output.h"

/* ---- .wlt: the encoded rows (lib/wavelet/encode.c in front of lib/formats/wlt.c) ---------- */

typedef struct wlt_state {
    wl_wlt_writer w;
    wl_wlt_row_info *info;
} wlt_state;

static int wlt_wanted(const wl_output_job *job) { return job->path != NULL; }

static void wlt_abort(wl_output *o)
{
    wlt_state *st = o->state;
    if (!st) return;
    wl_wlt_writer_abort(st->w); /* the journal stays for --resume */
    free(st->info);
    free(st);
    o->state = NULL;
}

static wl_result wlt_open(wl_output *o, const wl_output_job *job, uint64_t keep_rows)
{
    (void)keep_rows;
    wlt_state *st = calloc(1, sizeof *st);
    if (st) st->info = malloc(job->chunk_rows * sizeof *st->info);
    if (!st || !st->info) {
        free(st);
        return wl_fail(job->ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    o->state = st;
    size_t done = 0;
    wl_result r = wl_wlt_writer_open(job->ctx, job->path, job->meta, job->resume, &st->w, &done);
    if (r == WL_OK && done > job->rows)
        r = wl_fail(job->ctx, WL_ERROR_BAD_DATA, "%s.partial holds %zu rows, the job has %llu",
                    job->path, done, (unsigned long long)job->rows);
    o->rows_done = done;
    return r;
}

static wl_result wlt_add(wl_output *o, const wl_output_job *job, uint64_t first_row, size_t rows,
                         const float *texels, const wl_precompute_row *info)
{
    (void)job;
    (void)first_row;
    wlt_state *st = o->state;
    for (size_t i = 0; i < rows; i++) {
        st->info[i].pixel = info[i].pixel;
        memcpy(st->info[i].albedo, info[i].albedo, sizeof st->info[i].albedo);
        st->info[i].coverage = info[i].coverage;
    }
    return wl_wlt_writer_add(st->w, rows, texels, st->info);
}

static wl_result wlt_finish(wl_output *o, const wl_output_job *job)
{
    (void)job;
    wlt_state *st = o->state;
    wl_result r = wl_wlt_writer_finish(st->w);
    free(st->info);
    free(st);
    o->state = NULL;
    return r;
}

static const wl_output_ops wlt_output = {"wlt", wlt_wanted, wlt_open, wlt_add, wlt_finish, wlt_abort};

/* ---- .sh: the SH baseline, journaled beside the .wlt ---------------------------------------
 * It keeps at most the rows the .wlt journal kept (keep_rows), and if it kept fewer (lost, or the
 * earlier run had no sh_terms) those chunks are traced again for it alone. */

static int sh_wanted(const wl_output_job *job) { return job->path && job->sh_terms; }

static void sh_abort(wl_output *o)
{
    wl_sht_writer_abort(o->state);
    o->state = NULL;
}

static wl_result sh_open(wl_output *o, const wl_output_job *job, uint64_t keep_rows)
{
    char *shp = wl_path_join(job->path, ".sh");
    if (!shp) return wl_fail(job->ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_sht_meta sm = {job->sh_terms, job->n, (uint32_t)job->mode, job->width, job->height,
                      job->chunk_rows, job->rows, job->hash};
    wl_sht_writer w = NULL;
    uint64_t done = 0;
    wl_result r = wl_sht_writer_open(job->ctx, shp, &sm, job->resume, keep_rows, &w, &done);
    free(shp);
    o->state = w;
    o->rows_done = done;
    return r;
}

static wl_result sh_add(wl_output *o, const wl_output_job *job, uint64_t first_row, size_t rows,
                        const float *texels, const wl_precompute_row *info)
{
    (void)job;
    return wl_sht_writer_add(o->state, first_row, rows, texels, info);
}

static wl_result sh_finish(wl_output *o, const wl_output_job *job)
{
    (void)job;
    wl_result r = wl_sht_writer_finish(o->state);
    o->state = NULL;
    return r;
}

static const wl_output_ops sh_output = {"sh", sh_wanted, sh_open, sh_add, sh_finish, sh_abort};

/* ---- Side files, written once the rows are done --------------------------------------------- */

static wl_result side_open(wl_output *o, const wl_output_job *job, uint64_t keep_rows)
{
    (void)job;
    (void)keep_rows;
    o->rows_done = WL_OUTPUT_NO_ROWS;
    return WL_OK;
}

/* .miss (image mode, lib/formats/miss.h): the camera and, per pixel, which samples missed. */
static int miss_wanted(const wl_output_job *job) { return job->path && job->mode == WL_TRANSPORT_IMAGE; }

static wl_result miss_finish(wl_output *o, const wl_output_job *job)
{
    (void)o;
    char *side = wl_path_join(job->path, ".miss");
    if (!side) return wl_fail(job->ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_miss_view v = {job->width, job->height, job->S, (unsigned)job->adaptive,
                      job->adaptive ? job->aa_tolerance : 0.0, job->hash, job->scene->camera,
                      (const uint8_t *)job->miss};
    wl_io_error e;
    wl_result r = wl_miss_write(side, &v, &e);
    free(side);
    return r == WL_OK ? WL_OK : wl_fail(job->ctx, e.code, "%s", e.message);
}

static const wl_output_ops miss_output = {"miss", miss_wanted, side_open, NULL, miss_finish, NULL};

/* .ply (vertex mode): the mesh whose vertices are the rows, in file order (lib/formats/ply_write.c). */
static int mesh_wanted(const wl_output_job *job) { return job->path && job->mode == WL_TRANSPORT_VERTEX; }

static wl_result mesh_finish(wl_output *o, const wl_output_job *job)
{
    (void)o;
    const struct wl_scene_t *s = job->scene;
    char *side = wl_path_join(job->path, ".ply");
    if (!side) return wl_fail(job->ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_result r = wl_ply_write(job->ctx, side, s->vertex_count, s->positions, s->normals, NULL, 0.0f,
                               s->triangle_count, s->indices);
    free(side);
    return r;
}

static const wl_output_ops mesh_output = {"mesh", mesh_wanted, side_open, NULL, mesh_finish, NULL};

const wl_output_ops *const wl_transport_outputs[] = {&wlt_output, &sh_output, &miss_output, &mesh_output};
const unsigned wl_transport_output_count = sizeof wl_transport_outputs / sizeof wl_transport_outputs[0];
