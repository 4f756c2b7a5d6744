/* The transport object: maps and validates a .wlt file (lib/formats/wlt.c), uploads its tiles to the
 * device once with the per-tile rank tables and the rows' finish marks, and answers what it holds.
 * The per-frame product on it is lib/double_product/product.c. */
#define _POSIX_C_SOURCE 200809L
#define _DEFAULT_SOURCE /* MADV_HUGEPAGE */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <stddef.h>

#include "io/bytes.h"
#include "core/wl_internal.h"
#include "double_product/transport_internal.h"
#include "formats/wlt.h"

static const char *const section_names[WL_WLT_SECTIONS] = {"rows", "pixels", "importance",
                                                           "tiles", "blocks"};

void wl_transport_release(wl_transport t)
{
    if (!t) return;
    cl_mem m[] = {t->tiles_dir, t->blocks, t->row_factor, t->pixel_rows,
                  t->row_out, t->touched, t->background, t->out, t->rank,
                  t->row_end, t->leftover};
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++) wl_mem_free(m[i]);
    if (t->blocks_host) munmap(t->blocks_host, t->blocks_host_bytes);
    free(t->importance);
    free(t->touched_host);
    wl_context_release(t->ctx);
    free(t);
}

/* OpenCL refuses empty buffers; a transport without rows still gets valid (unused) ones. */
static wl_result alloc_upload(wl_context ctx, size_t bytes, const void *src, cl_mem *out)
{
    WL_CHECK(wl_mem_alloc(ctx, bytes ? bytes : 64, out));
    if (bytes && src) WL_CHECK(wl_mem_write(ctx, *out, 0, bytes, src));
    return WL_OK;
}

/* The tiles on a CPU device: host memory of our own, 2 MiB aligned with transparent huge pages
 * asked for, wrapped by CL_MEM_USE_HOST_PTR (no second copy). A frame reads a few hundred
 * 512-byte slabs scattered through each tile's block of megabytes; with 4 KiB pages nearly every
 * slab costs a TLB miss and a page walk (nested in a VM), which bounded the product more than the
 * bytes did (docs/TRANSPORT.md, "Measured"). Other devices copy into device memory. */
static wl_result alloc_blocks(wl_transport t, const void *src, size_t bytes, const char *path)
{
    wl_context ctx = t->ctx;
    if (!ctx->desc.is_cpu || bytes == 0) return alloc_upload(ctx, bytes, src, &t->blocks);
    const size_t huge = (size_t)2 << 20, size = (bytes + huge - 1) / huge * huge;
    uint8_t *raw = mmap(NULL, size + huge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED)
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: cannot allocate %.1f MiB for its tiles: %s",
                       path, (double)bytes / 1048576.0, strerror(errno));
    /* Keep only a 2 MiB aligned window of the mapping. */
    uint8_t *p = (uint8_t *)(((uintptr_t)raw + huge - 1) & ~(uintptr_t)(huge - 1));
    if (p > raw) munmap(raw, (size_t)(p - raw));
    if (p + size < raw + size + huge) munmap(p + size, (size_t)(raw + size + huge - (p + size)));
#ifdef MADV_HUGEPAGE
    madvise(p, size, MADV_HUGEPAGE); /* advice only: without THP it is still correct */
#endif
    memcpy(p, src, bytes);
    t->blocks_host = p;
    t->blocks_host_bytes = size;
    cl_int err;
    t->blocks = clCreateBuffer(ctx->cl, CL_MEM_READ_ONLY | CL_MEM_USE_HOST_PTR, bytes, p, &err);
    if (err != CL_SUCCESS) return wl_cl_fail(ctx, err, "clCreateBuffer (tiles in host memory)");
    return WL_OK;
}

/* Per tile and per 32 columns {bit mask of the columns the tile stores, how many it stores below
 * them}: the product kernel then finds a selected column in one load instead of searching the
 * tile's column list (kernels/double_product/sparse_product.cl, wl_rank). 6n²/4 bytes per tile (6 KiB at n = 64); built
 * when that stays under 1/16 of the tiles' bytes; WAVELIGHT_RELIGHT_RANK = 0 or 1 turns it off
 * or on whatever the size (the image is the same bits either way; test_relight compares). */
static wl_result build_rank(wl_transport t, const wl_wlt_view *v, const char *path)
{
    wl_context ctx = t->ctx;
    const size_t N = (size_t)6 * t->meta.n * t->meta.n, words = (N + 31) / 32;
    const size_t bytes = t->tiles * words * 2 * sizeof(uint32_t);
    const char *env = getenv("WAVELIGHT_RELIGHT_RANK");
    int want = env ? strcmp(env, "0") != 0 : bytes <= v->sec_bytes[WL_WLT_SEC_BLOCKS] / 16;
    if (!want || !t->tiles || words > UINT32_MAX / 2 || t->tiles > SIZE_MAX / words / 8) {
        t->rank_words = 0;
        return alloc_upload(ctx, 0, NULL, &t->rank);
    }
    uint32_t *r = calloc(t->tiles * words * 2, sizeof *r);
    if (!r) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    for (uint32_t i = 0; i < t->tiles; i++) {
        wl_wlt_tile tl;
        wl_wlt_tile_get(v, i, &tl);
        uint32_t *w = r + 2 * words * i;
        for (uint32_t c = 0; c < tl.columns; c++) {
            uint32_t j, b, e;
            wl_wlt_tile_column(&tl, c, &j, &b, &e);
            w[2 * (j / 32)] |= 1u << (j % 32); /* the parser checked j < N, ascending */
        }
        uint32_t below = 0;
        for (size_t k = 0; k < words; k++) {
            w[2 * k + 1] = below;
            below += (uint32_t)__builtin_popcount(w[2 * k]);
        }
    }
    wl_result res = alloc_upload(ctx, bytes, r, &t->rank);
    free(r);
    t->rank_words = (cl_uint)words;
    return res;
}

/* Which pixels the product kernels finish themselves (kernels/double_product/sparse_product.cl, wl_tile_finish): a pixel
 * whose rows all lie in one tile is summed there, from the tile's accumulators, by its last row;
 * its rows never go through row_out and the resolve does not read them again. The rest (pixels
 * without rows, showing the background, and the few whose rows straddle two tiles) are left to
 * wl_relight_resolve_list. The bits are the same either way; WAVELIGHT_RELIGHT_FUSE=0 leaves every
 * pixel to the resolve (test_relight compares). */
/* WL_ROW_STRADDLES and WL_ROW_INNER: kernels/wl_contract.h. */

static wl_result build_finish(wl_transport t, const wl_wlt_view *v, const char *path)
{
    wl_context ctx = t->ctx;
    const char *env = getenv("WAVELIGHT_RELIGHT_FUSE");
    const int fuse = !env || strcmp(env, "0") != 0;
    const size_t rows = t->rows, tr = t->meta.tile_rows ? t->meta.tile_rows : 1;
    uint32_t *end = malloc((rows ? rows : 1) * sizeof *end);
    uint32_t *left = malloc((t->pixels ? t->pixels : 1) * sizeof *left);
    if (!end || !left) {
        free(end);
        free(left);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    }
    size_t nleft = 0;
    for (size_t r = 0; r < rows; r++) end[r] = WL_ROW_STRADDLES;
    for (size_t p = 0; p < t->pixels; p++) {
        const uint32_t first = wl_get32(v->pixels_data, 8 * p), count = wl_get32(v->pixels_data, 8 * p + 4);
        const int one_tile = count && (first / tr) == ((size_t)first + count - 1) / tr;
        if (!fuse || !one_tile) {
            left[nleft++] = (uint32_t)p;
            continue;
        }
        for (uint32_t i = first; i + 1 < first + count; i++) end[i] = WL_ROW_INNER;
        end[first + count - 1] = (uint32_t)p;
        t->fused_pixels++;
    }
    t->leftover_count = nleft;
    for (size_t r = 0; r < rows; r++) t->straddle_rows += end[r] == WL_ROW_STRADDLES;
    wl_result res = alloc_upload(ctx, rows * sizeof *end, end, &t->row_end);
    if (res == WL_OK) res = alloc_upload(ctx, nleft * sizeof *left, left, &t->leftover);
    free(end);
    free(left);
    return res;
}

static wl_result upload(wl_transport t, const wl_wlt_view *v, const char *path)
{
    wl_context ctx = t->ctx;
    cl_ulong max_alloc = 0;
    clGetDeviceInfo(ctx->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof max_alloc, &max_alloc, NULL);
    uint64_t big = v->sec_bytes[WL_WLT_SEC_BLOCKS];
    if (max_alloc && big > max_alloc)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "%s: its tiles take %.1f MiB but the device allocates at most %.1f MiB per buffer",
                       path, (double)big / 1048576.0, (double)max_alloc / 1048576.0);
    size_t rows = t->rows;
    float *factor = malloc((rows ? rows : 1) * 4 * sizeof *factor);
    if (!factor) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
    for (size_t r = 0; r < rows; r++) {
        const uint8_t *p = v->rows_data + 24 * r;
        float a[3], cov, scale;
        memcpy(a, p + 4, 12);
        memcpy(&cov, p + 16, 4);
        memcpy(&scale, p + 20, 4);
        for (int c = 0; c < 3; c++) factor[4 * r + c] = scale * a[c];
        factor[4 * r + 3] = cov;
    }
    wl_result res = alloc_upload(ctx, rows * 4 * sizeof(float), factor, &t->row_factor);
    free(factor);
    WL_CHECK(res);
    WL_CHECK(alloc_upload(ctx, v->sec_bytes[WL_WLT_SEC_TILES], v->tiles_data, &t->tiles_dir));
    WL_CHECK(alloc_blocks(t, v->blocks_data, (size_t)big, path));
    WL_CHECK(build_rank(t, v, path));
    WL_CHECK(build_finish(t, v, path));
    WL_CHECK(alloc_upload(ctx, v->sec_bytes[WL_WLT_SEC_PIXELS], v->pixels_data, &t->pixel_rows));
    WL_CHECK(alloc_upload(ctx, rows * 4 * sizeof(float), NULL, &t->row_out));
    WL_CHECK(alloc_upload(ctx, t->tiles * 2 * sizeof(cl_uint), NULL, &t->touched));
    WL_CHECK(alloc_upload(ctx, t->pixels * 3 * sizeof(float), NULL, &t->background));
    WL_CHECK(alloc_upload(ctx, t->pixels * 3 * sizeof(float), NULL, &t->out));
    return wl_finish(ctx);
}

wl_result wl_transport_load(wl_context ctx, const char *path, wl_transport *out)
{
    static const char fn[] = "wl_transport_load";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!path) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: path is NULL", fn);
    const uint8_t *data;
    size_t size;
    WL_CHECK(wl_file_map(ctx, path, &data, &size));
    wl_wlt_view v;
    wl_io_error e = {0, ""};
    wl_result r = wl_wlt_parse(data, size, &v, &e);
    wl_transport t = NULL;
    if (r != WL_OK) {
        r = wl_fail(ctx, e.code, "%s: %s", path, e.message);
        goto done;
    }
    if (!(t = calloc(1, sizeof *t))) {
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
        goto done;
    }
    wl_context_retain(ctx);
    t->ctx = ctx;
    t->meta = v.meta;
    t->pixels = (size_t)v.pixels;
    t->rows = (size_t)v.rows;
    t->tiles = v.tiles;
    t->nnz = v.nnz;
    t->bytes = size;
    t->index_bytes = v.index_bytes;
    t->quantization = v.quantization;
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) t->sec_bytes[s] = v.sec_bytes[s];
    for (size_t p = 0; p < t->pixels; p++) {
        uint32_t count;
        memcpy(&count, v.pixels_data + 8 * p + 4, 4);
        t->pixels_with_rows += count > 0;
    }
    size_t N = (size_t)6 * v.meta.n * v.meta.n;
    t->importance = malloc(N * sizeof *t->importance);
    t->touched_host = malloc((t->tiles ? t->tiles : 1) * 2 * sizeof *t->touched_host);
    for (uint32_t i = 0; i < v.tiles; i++) {
        uint32_t nc;
        memcpy(&nc, v.tiles_data + 16 * (size_t)i + 8, 4);
        t->list_bytes += (uint64_t)nc * v.index_bytes;
    }
    if (!t->importance || !t->touched_host) {
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", path);
        goto done;
    }
    memcpy(t->importance, v.importance_data, N * sizeof *t->importance);
    r = upload(t, &v, path);
done:
    wl_file_unmap(data, size);
    if (r != WL_OK) {
        wl_transport_release(t);
        return r;
    }
    *out = t;
    return WL_OK;
}

wl_result wl_transport_get_info(wl_transport t, wl_transport_info *out)
{
    if (!t || !out)
        return wl_fail(t ? t->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_transport_get_info: NULL argument");
    /* The first version ended at job_hash. */
    WL_CHECK(wl_options_check(t->ctx, "wl_transport_get_info: info", "wl_transport_info", out,
                              sizeof *out, offsetof(wl_transport_info, film_width)));
    wl_transport_info full, *info = &full;
    memset(info, 0, sizeof *info);
    info->size = sizeof *info;
    const wl_wlt_meta *m = &t->meta;
    info->mode = (int32_t)m->mode;
    info->n = m->n;
    info->width = m->width;
    info->height = m->height;
    info->rows = t->rows;
    info->pixels = t->pixels;
    info->pixels_with_rows = t->pixels_with_rows;
    info->tiles = t->tiles;
    info->tile_rows = m->tile_rows;
    info->nnz = t->nnz;
    info->bytes = t->bytes;
    info->threshold = m->threshold;
    info->quantization = (int32_t)t->quantization;
    info->index_bytes = t->index_bytes;
    memcpy(info->camera_to_world, m->camera_to_world, sizeof info->camera_to_world);
    info->fov_x_degrees = m->fov_x * 180.0 / WL_PI; /* the file holds radians */
    info->near_clip = m->near_clip;
    info->far_clip = m->far_clip;
    info->envmap = t->meta.envmap;
    info->envmap_scale = m->envmap_scale;
    memcpy(info->envmap_to_world, m->envmap_to_world, sizeof info->envmap_to_world);
    info->job_hash = m->job_hash;
    info->film_width = m->film_width;
    info->film_height = m->film_height;
    info->has_constant = (int32_t)m->constant;
    for (int c = 0; c < 3; c++) info->constant_radiance[c] = m->constant_rgb[c];
    info->principal_offset[0] = m->principal_offset[0];
    info->principal_offset[1] = m->principal_offset[1];
    wl_options_store(out, info);
    return WL_OK;
}

wl_context wl_transport_context(wl_transport t) { return t ? t->ctx : NULL; }
const wl_wlt_meta *wl_transport_meta(wl_transport t) { return t ? &t->meta : NULL; }

const float *wl_transport_importance(wl_transport t) { return t ? t->importance : NULL; }

const char *wl_transport_section(wl_transport t, unsigned i, uint64_t *bytes)
{
    if (!t || i >= WL_WLT_SECTIONS) return NULL;
    if (bytes) *bytes = t->sec_bytes[i];
    return section_names[i];
}
