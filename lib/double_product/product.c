/* The per-frame product on a loaded transport (lib/double_product/transport.c): launches
 * kernels/double_product/sparse_product.cl on a wl_lighting selection, the tiled sparse product,
 * then the row-to-pixel resolve with the background; and the resolve it lends the SH baseline. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/wl_internal.h"
#include "double_product/sh_transport.h"
#include "double_product/transport_internal.h"
#include "formats/wlt.h"

/* The product kernel and its group size. A CPU runs a group in one thread, so there one
 * work-item per tile walks float16 chunks of rows (more work-items only split the chunks); a GPU
 * spreads a tile's rows over the group. Both give the same bits for any group size (tests force
 * sizes through WAVELIGHT_LOCAL_SIZE and the kernel through WAVELIGHT_RELIGHT_KERNEL = chunks or
 * rows). */
static wl_result tile_kernel(wl_context ctx, cl_kernel *k, size_t *local)
{
    const char *force = getenv("WAVELIGHT_RELIGHT_KERNEL");
    int chunks = force ? strcmp(force, "rows") != 0 : ctx->desc.is_cpu;
    WL_CHECK(wl_get_kernel(ctx, "sparse_product", chunks ? "wl_relight_tiles_chunks" : "wl_relight_tiles_rows",
                           k));
    *local = chunks && !getenv("WAVELIGHT_LOCAL_SIZE") ? 1 : wl_kernel_group_size(ctx, *k);
    return WL_OK;
}

static wl_result relight_run(wl_transport t, wl_lighting l, cl_mem bg, cl_mem out,
                             wl_relight_stats *stats, const char *fn)
{
    wl_context ctx = t->ctx;
    if (!l) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: lighting is NULL", fn);
    if (wl_lighting_context(l) != ctx)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: the lighting belongs to another context than the transport", fn);
    if (wl_lighting_cube_size(l) != t->meta.n)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: the lighting is for cube size %u but the transport for %u", fn,
                       wl_lighting_cube_size(l), t->meta.n);
    char what[64];
    snprintf(what, sizeof what, "%s: stats", fn);
    /* The first version ended before bytes_streamed. */
    if (stats)
        WL_CHECK(wl_options_check(ctx, what, "wl_relight_stats", stats, sizeof *stats,
                                  offsetof(wl_relight_stats, bytes_streamed)));
    cl_mem sel_index, sel_rgb;
    size_t count;
    WL_CHECK(wl_lighting_device_selection(l, &sel_index, &sel_rgb, &count));
    cl_kernel kt, kr;
    size_t local;
    WL_CHECK(tile_kernel(ctx, &kt, &local));
    WL_CHECK(wl_get_kernel(ctx, "sparse_product", "wl_relight_resolve_list", &kr));
    double t0 = 0, t1 = 0, t2 = 0;
    if (stats) {
        WL_CHECK(wl_finish(ctx));
        t0 = wl_now();
    }
    cl_uint has_bg = bg != NULL;
    cl_mem bgm = bg ? bg : t->row_out; /* unread without a background */
    if (t->tiles) {
        cl_uint wide = t->index_bytes == 4, tr = t->meta.tile_rows, rows = (cl_uint)t->rows,
                sc = (cl_uint)count;
        cl_uint padded = (tr + WL_WLT_SLAB_ROWS - 1) / WL_WLT_SLAB_ROWS * WL_WLT_SLAB_ROWS;
        WL_CHECK(wl_set_args(ctx, kt, "wl_relight_tiles", 19, sizeof(cl_mem), &t->tiles_dir,
                             sizeof(cl_mem), &t->blocks, sizeof wide, &wide, sizeof tr, &tr,
                             sizeof rows, &rows, sizeof(cl_mem), &sel_index, sizeof(cl_mem),
                             &sel_rgb, sizeof sc, &sc, sizeof(cl_mem), &t->row_factor,
                             sizeof(cl_mem), &t->row_out, sizeof(cl_mem), &t->touched,
                             sizeof(cl_mem), &t->rank, sizeof t->rank_words, &t->rank_words,
                             sizeof(cl_mem), &t->row_end, sizeof(cl_mem), &t->pixel_rows,
                             sizeof(cl_mem), &bgm, sizeof has_bg, &has_bg, sizeof(cl_mem), &out,
                             3 * (size_t)padded * sizeof(float), (const void *)NULL));
        WL_CHECK(wl_launch_1d(ctx, kt, t->tiles * local, local));
    }
    if (stats) {
        WL_CHECK(wl_finish(ctx));
        t1 = wl_now();
    }
    if (t->leftover_count) {
        cl_uint n = (cl_uint)t->leftover_count;
        WL_CHECK(wl_set_args(ctx, kr, "wl_relight_resolve_list", 8, sizeof(cl_mem), &t->leftover,
                             sizeof n, &n, sizeof(cl_mem), &t->pixel_rows, sizeof(cl_mem),
                             &t->row_out, sizeof(cl_mem), &t->row_factor, sizeof(cl_mem), &bgm,
                             sizeof has_bg, &has_bg, sizeof(cl_mem), &out));
        WL_CHECK(wl_launch_1d(ctx, kr, t->leftover_count, 0));
    }
    if (stats) {
        WL_CHECK(wl_finish(ctx));
        t2 = wl_now();
        uint64_t touched = 0, payload = 0;
        if (t->tiles) {
            WL_CHECK(wl_mem_read(ctx, t->touched, 0, t->tiles * 2 * sizeof(cl_uint),
                                 t->touched_host));
            for (size_t i = 0; i < t->tiles; i++) {
                touched += t->touched_host[2 * i];
                payload += t->touched_host[2 * i + 1];
            }
        }
        t->last_payload = payload;
        /* The product kernels' row traffic: per row its factor (16 bytes) and mark (4); per pixel
         * they finish its row range (8), background (12) and value (12); per row of a pixel
         * across two tiles its sum (16). */
        t->last_rows_bytes = (uint64_t)t->rows * 20 + (uint64_t)t->fused_pixels * (bg ? 32 : 20) +
                             (uint64_t)t->straddle_rows * 16;
        wl_relight_stats full;
        memset(&full, 0, sizeof full);
        full.terms = count;
        full.nnz_touched = touched;
        full.product_ms = 1e3 * (t1 - t0);
        full.resolve_ms = 1e3 * (t2 - t1);
        full.total_ms = 1e3 * (t2 - t0);
        full.bytes_streamed = payload + t->last_rows_bytes;
        /* Fields added after the caller's version are not written. */
        wl_options_store(stats, &full);
    }
    return WL_OK;
}

wl_result wl_relight(wl_transport t, wl_lighting l, const float *background_rgb, float *out_rgb,
                     wl_relight_stats *stats)
{
    static const char fn[] = "wl_relight";
    if (!t) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: transport is NULL", fn);
    wl_context ctx = t->ctx;
    if (!out_rgb) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out_rgb is NULL", fn);
    double t0 = wl_now();
    size_t bytes = t->pixels * 3 * sizeof(float);
    if (background_rgb) WL_CHECK(wl_mem_write(ctx, t->background, 0, bytes, background_rgb));
    WL_CHECK(relight_run(t, l, background_rgb ? t->background : NULL, t->out, stats, fn));
    WL_CHECK(wl_mem_read(ctx, t->out, 0, bytes, out_rgb));
    if (stats) stats->total_ms = 1e3 * (wl_now() - t0);
    return WL_OK;
}

wl_result wl_relight_buffer(wl_transport t, wl_lighting l, wl_buffer background, wl_buffer out,
                            wl_relight_stats *stats)
{
    static const char fn[] = "wl_relight_buffer";
    if (!t) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: transport is NULL", fn);
    wl_context ctx = t->ctx;
    size_t bytes = t->pixels * 3 * sizeof(float);
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    if (out->ctx != ctx || (background && background->ctx != ctx))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: buffer belongs to another context", fn);
    if (out->size < bytes || (background && background->size < bytes))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: buffers must hold %zu bytes (width x height x 3 floats)", fn, bytes);
    return relight_run(t, l, background ? background->mem : NULL, out->mem, stats, fn);
}

void wl_transport_streamed(wl_transport t, uint64_t *payload, uint64_t *lists, uint64_t *rows)
{
    *payload = t ? t->last_payload : 0;
    *lists = t ? t->list_bytes : 0;
    *rows = t ? t->last_rows_bytes : 0;
}

/* ---- Lent to the SH baseline (lib/double_product/sh_transport.c, declared in lib/double_product/sh_transport.h) ---------- */
/* Kept apart from the wavelet path above: the SH product computes its own per-row RGB (albedo
 * applied) and reuses the resolve kernel, the rows' coverage and the pixel ranges from here. */

wl_result wl_transport_resolve_rows(wl_transport t, cl_mem row_values, const float *background_rgb,
                                    float *out_rgb, double *resolve_ms)
{
    wl_context ctx = t->ctx;
    size_t bytes = t->pixels * 3 * sizeof(float);
    if (background_rgb) WL_CHECK(wl_mem_write(ctx, t->background, 0, bytes, background_rgb));
    cl_kernel kr;
    WL_CHECK(wl_get_kernel(ctx, "sparse_product", "wl_relight_resolve", &kr));
    double t0 = 0;
    if (resolve_ms) {
        WL_CHECK(wl_finish(ctx));
        t0 = wl_now();
    }
    cl_uint has_bg = background_rgb != NULL, pixels = (cl_uint)t->pixels;
    cl_mem bgm = background_rgb ? t->background : row_values;
    WL_CHECK(wl_set_args(ctx, kr, "wl_relight_resolve", 7, sizeof(cl_mem), &t->pixel_rows,
                         sizeof(cl_mem), &row_values, sizeof(cl_mem), &t->row_factor,
                         sizeof(cl_mem), &bgm, sizeof has_bg, &has_bg, sizeof pixels, &pixels,
                         sizeof(cl_mem), &t->out));
    WL_CHECK(wl_launch_1d(ctx, kr, t->pixels, 0));
    if (resolve_ms) {
        WL_CHECK(wl_finish(ctx));
        *resolve_ms = 1e3 * (wl_now() - t0);
    }
    return bytes ? wl_mem_read(ctx, t->out, 0, bytes, out_rgb) : WL_OK;
}
