/* The ".miss" side file (lib/formats/miss.h, docs/FORMATS.md): META (film, S, job, camera) and
 * MASK (a u64 per pixel) in the library's container. No device and no context: it is fuzzed
 * alone (tests/fuzz/fuzz_miss.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "formats/miss.h"
#include "io/bytes.h"

enum { S_META, S_MASK, S_COUNT };
#define ALIGN 64u
static const wl_container_spec SPEC = {
    .magic = WL_MISS_MAGIC, .version = WL_MISS_VERSION, .align = ALIGN,
    .what = "a wavelight .miss file", .old_magic = NULL, .hint = "precompute the scene again", .sections = S_COUNT};

/* META: u32 width, height, S, pattern (0 fixed, 1 adaptive: files before the adaptive pattern
 * had a zero there); u64 job hash; f64 camera to_world[16], fov_x, near, far, principal offset
 * x, y; f64 the adaptive tolerance (0 when fixed); zeros to 256 bytes. */
#define M_CAMERA 24u
#define M_TOLERANCE (M_CAMERA + 8u * 21u)
#define M_USED (M_TOLERANCE + 8u)

wl_result wl_miss_parse(const uint8_t *d, size_t size, wl_miss_view *v, wl_io_error *err)
{
    memset(v, 0, sizeof *v);
    wl_container_view cv;
    wl_result r = wl_container_parse(d, size, &SPEC, WL_CONTAINER_CHECK_CRC, &cv, err);
    if (r != WL_OK) return r;
    const uint8_t *m;
    if ((r = wl_container_get(&cv, "META", WL_MISS_META_BYTES, &m, NULL, err)) != WL_OK) return r;
    v->width = wl_get32(m, 0);
    v->height = wl_get32(m, 4);
    v->S = wl_get32(m, 8);
    v->job_hash = wl_get64(m, 16);
    if (v->width < 1 || v->height < 1 || v->width > WL_FILM_MAX || v->height > WL_FILM_MAX)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "film %ux%u is not in [1, %d] per side", v->width,
                          v->height, WL_FILM_MAX);
    if (v->S < 1 || v->S > WL_MAX_SAMPLES)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "%u samples per pixel edge is not in [1, %d]", v->S,
                          WL_MAX_SAMPLES);
    v->adaptive = wl_get32(m, 12);
    v->tolerance = wl_getd(m, M_TOLERANCE);
    if (v->adaptive > 1)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "META: pixel pattern %u is neither 0 (fixed) nor 1 "
                          "(adaptive)", v->adaptive);
    if (!(v->tolerance >= 0 && v->tolerance < 1e30) || (!v->adaptive && v->tolerance != 0))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "META: adaptive tolerance %g is not valid for "
                          "pattern %u", v->tolerance, v->adaptive);
    if (v->adaptive && v->S < 2)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "META: an adaptive pattern needs S >= 2, not %u", v->S);
    wl_camera *c = &v->camera;
    for (int k = 0; k < 16; k++) c->to_world[k] = wl_getd(m, M_CAMERA + 8 * (size_t)k);
    c->fov_x = wl_getd(m, M_CAMERA + 128);
    c->near_clip = wl_getd(m, M_CAMERA + 136);
    c->far_clip = wl_getd(m, M_CAMERA + 144);
    c->principal_offset[0] = wl_getd(m, M_CAMERA + 152);
    c->principal_offset[1] = wl_getd(m, M_CAMERA + 160);
    c->width = v->width;
    c->height = v->height;
    char why[256];
    const char *bad = wl_camera_problem(c, why, sizeof why);
    if (bad) return wl_io_fail(err, WL_ERROR_BAD_DATA, "camera: %s", bad);
    for (size_t i = M_USED; i < WL_MISS_META_BYTES; i++)
        if (m[i]) return wl_io_fail(err, WL_ERROR_BAD_DATA, "META: reserved byte %zu is not zero", i);
    const uint64_t pixels = (uint64_t)v->width * v->height;
    if ((r = wl_container_get(&cv, "MASK", 8 * pixels, &v->masks, NULL, err)) != WL_OK) return r;
    unsigned L = v->S * v->S;
    uint64_t all = L == 64 ? ~0ull : (1ull << L) - 1;
    for (uint64_t p = 0; p < pixels; p++)
        if (wl_get64(v->masks, 8 * p) & ~all)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "pixel %llu: a miss bit past the %u samples",
                              (unsigned long long)p, L);
    return WL_OK;
}

wl_result wl_miss_write(const char *path, const wl_miss_view *v, wl_io_error *err)
{
    const uint64_t pixels = (uint64_t)v->width * v->height;
    const wl_container_decl decl[S_COUNT] = {{"META", WL_MISS_META_BYTES}, {"MASK", 8 * pixels}};
    uint8_t m[WL_MISS_META_BYTES];
    memset(m, 0, sizeof m);
    wl_put32(m, 0, v->width);
    wl_put32(m, 4, v->height);
    wl_put32(m, 8, v->S);
    wl_put32(m, 12, v->adaptive);
    wl_put64(m, 16, v->job_hash);
    wl_putd(m, M_TOLERANCE, v->tolerance);
    const wl_camera *c = &v->camera;
    for (int k = 0; k < 16; k++) wl_putd(m, M_CAMERA + 8 * (size_t)k, c->to_world[k]);
    wl_putd(m, M_CAMERA + 128, c->fov_x);
    wl_putd(m, M_CAMERA + 136, c->near_clip);
    wl_putd(m, M_CAMERA + 144, c->far_clip);
    wl_putd(m, M_CAMERA + 152, c->principal_offset[0]);
    wl_putd(m, M_CAMERA + 160, c->principal_offset[1]);
    wl_container_writer *w;
    wl_result r = wl_container_create(path, WL_MISS_MAGIC, WL_MISS_VERSION, ALIGN, decl, S_COUNT, &w, err);
    if (r != WL_OK) return r;
    wl_container_put(w, S_META, m, sizeof m);
    wl_container_put(w, S_MASK, v->masks, (size_t)(8 * pixels));
    return wl_container_commit(w, err);
}
