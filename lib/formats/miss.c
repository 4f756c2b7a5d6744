/* The ".miss" side file of an image-mode precompute (docs/PRECOMPUTE.md): its validating parser,
 * which needs neither a device nor a context, so it can be fuzzed alone (tests/fuzz). The writer
 * is write_miss in lib/precompute/precompute.c. */
#include <stdio.h>
#include <string.h>

#include "io/bytes.h"
#include "precompute/precompute_internal.h"

wl_result wl_miss_parse(const uint8_t *d, size_t size, wl_miss_view *v, wl_wlt_error *err)
{
    memset(v, 0, sizeof *v);
    if (size < WL_MISS_HEADER_BYTES || memcmp(d, WL_MISS_MAGIC, 8) != 0)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "not a wavelight .miss file");
    if (wl_get32(d, 8) != WL_MISS_VERSION)
        return wl_wlt_fail(err, WL_ERROR_UNSUPPORTED, "version %u, this library reads %u",
                           wl_get32(d, 8), WL_MISS_VERSION);
    v->width = wl_get32(d, 12);
    v->height = wl_get32(d, 16);
    v->S = wl_get32(d, 20);
    v->job_hash = wl_get64(d, 24);
    uint64_t pixels = (uint64_t)v->width * v->height;
    if (v->width < 1 || v->height < 1 || v->width > WL_FILM_MAX || v->height > WL_FILM_MAX)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "film %ux%u is not in [1, %d] per side",
                           v->width, v->height, WL_FILM_MAX);
    uint64_t want = WL_MISS_HEADER_BYTES + 8 * pixels + 4;
    if (size != want || wl_crc32(0, d, (size_t)want - 4) != wl_get32(d, (size_t)want - 4))
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "truncated or corrupted (size or checksum)");
    if (v->S < 1 || v->S > WL_MAX_SAMPLES)
        return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "%u samples per pixel edge is not in [1, %d]",
                           v->S, WL_MAX_SAMPLES);
    wl_camera *c = &v->camera;
    size_t at = 32;
    for (int k = 0; k < 16; k++, at += 8)
        c->to_world[k] = wl_getd(d, at);
    c->fov_x = wl_getd(d, at);
    c->near_clip = wl_getd(d, at + 8);
    c->far_clip = wl_getd(d, at + 16);
    c->principal_offset[0] = wl_getd(d, at + 24);
    c->principal_offset[1] = wl_getd(d, at + 32);
    c->width = v->width;
    c->height = v->height;
    char why[256];
    const char *bad = wl_camera_problem(c, why, sizeof why);
    if (bad) return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "camera: %s", bad);
    for (size_t i = at + 40; i < WL_MISS_HEADER_BYTES; i++)
        if (d[i])
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "header: reserved byte %zu is not zero", i);
    unsigned L = v->S * v->S;
    uint64_t all = L == 64 ? ~0ull : (1ull << L) - 1;
    v->masks = d + WL_MISS_HEADER_BYTES;
    for (uint64_t p = 0; p < pixels; p++)
        if (wl_get64(v->masks, 8 * p) & ~all)
            return wl_wlt_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: a miss bit past the %u samples",
                               (unsigned long long)p, L);
    return WL_OK;
}
