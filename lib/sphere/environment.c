/* The environment of a scene or a file (wl_environment): Mitsuba's envmap lookup with to_world,
 * a constant, its world-frame cubemap filter, and pixel backgrounds rebuilt from a precompute's
 * ".miss" file (docs/PRECOMPUTE.md). Shared by the reference and the relighting; no ray tracing. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "formats/miss.h"
#include "scene/scene.h"
#include "core/parallel.h"
#include "core/wl_internal.h"
#include "formats/wlt.h"

/* envmap.c's filter rule: sub-cells per texel edge, and its cap on the total work. */
#define FILTER_MAX_SUBCELLS 2048

struct wl_environment_t {
    wl_context ctx;     /* retained */
    int constant;
    double rgb[3];      /* constant radiance */
    float *image;       /* lat-long RGB, w x h */
    unsigned w, h;
    double scale;
    double to_local[9]; /* world -> envmap frame (the inverse of to_world's linear part) */
    int identity;       /* to_local is exactly the identity */
};

/* ---- Environments --------------------------------------------------------------------------- */

static wl_result env_new(wl_context ctx, wl_environment *out)
{
    *out = NULL;
    wl_environment e = calloc(1, sizeof *e);
    if (!e) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_context_retain(ctx);
    e->ctx = ctx;
    e->scale = 1.0;
    for (int k = 0; k < 9; k++) e->to_local[k] = k % 4 == 0;
    e->identity = 1;
    *out = e;
    return WL_OK;
}

void wl_environment_release(wl_environment env)
{
    if (!env) return;
    free(env->image);
    wl_context_release(env->ctx);
    free(env);
}

wl_result wl_environment_constant(wl_context ctx, const double rgb[3], wl_environment *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_environment_constant: out is NULL");
    *out = NULL;
    if (!ctx || !rgb)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_environment_constant: NULL argument");
    for (int c = 0; c < 3; c++)
        if (!(rgb[c] >= 0 && isfinite(rgb[c])))
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "constant radiance must be finite and >= 0");
    WL_CHECK(env_new(ctx, out));
    (*out)->constant = 1;
    memcpy((*out)->rgb, rgb, sizeof (*out)->rgb);
    return WL_OK;
}

static wl_result set_to_world(wl_environment e, const double m[16])
{
    double inv[16];
    if (!wl_mat4_invert(m, inv))
        return wl_fail(e->ctx, WL_ERROR_INVALID_ARGUMENT, "the environment's to_world is singular");
    e->identity = 1;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            e->to_local[3 * r + c] = inv[4 * r + c];
            if (inv[4 * r + c] != (r == c ? 1.0 : 0.0)) e->identity = 0;
        }
    return WL_OK;
}

wl_result wl_environment_load(wl_context ctx, const char *path, double scale,
                              const double to_world[16], wl_environment *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_environment_load: out is NULL");
    *out = NULL;
    if (!ctx || !path)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_environment_load: NULL argument");
    if (!(scale >= 0 && isfinite(scale)))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "environment scale %g is not finite and >= 0",
                       scale);
    wl_environment e;
    WL_CHECK(env_new(ctx, &e));
    e->scale = scale;
    wl_result r = to_world ? set_to_world(e, to_world) : WL_OK;
    unsigned channels = 0;
    if (r == WL_OK) r = wl_image_read_rgb(ctx, path, &e->image, &e->w, &e->h, &channels);
    if (r == WL_OK && (e->h < 2 || e->w != 2 * e->h))
        r = wl_fail(ctx, WL_ERROR_BAD_DATA,
                    "%s is %ux%u; a lat-long image must be 2:1 (width = 2 x height) and at least 4x2",
                    path, e->w, e->h);
    if (r == WL_OK) {
        size_t count = (size_t)e->w * e->h * 3;
        for (size_t k = 0; k < count && r == WL_OK; k++) {
            if (!isfinite(e->image[k]))
                r = wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: pixel (x %zu, y %zu) is NaN or infinite",
                            path, (k / 3) % e->w, (k / 3) / e->w);
            else if (e->image[k] < 0)
                e->image[k] = 0.0f; /* as wl_cubemap_load_latlong does */
        }
    }
    if (r != WL_OK) {
        wl_environment_release(e);
        return r;
    }
    *out = e;
    return WL_OK;
}

wl_result wl_environment_from_scene(wl_scene scene, const char *env_path, wl_environment *out)
{
    if (!out) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_environment_from_scene: out is NULL");
    *out = NULL;
    if (!scene) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_environment_from_scene: NULL scene");
    const wl_emitter *em = &scene->emitter;
    if (em->type == WL_EMITTER_TYPE_ENVMAP)
        return wl_environment_load(scene->ctx, env_path ? env_path : em->filename, em->scale,
                                   em->to_world, out);
    if (env_path) return wl_environment_load(scene->ctx, env_path, 1.0, NULL, out);
    double black[3] = {0, 0, 0};
    return wl_environment_constant(scene->ctx, em->type == WL_EMITTER_TYPE_CONSTANT ? em->radiance
                                                                                    : black, out);
}

/* Unscaled radiance along world direction d (need not be unit). */
static void env_lookup(const struct wl_environment_t *e, const double d[3], double rgb[3])
{
    const double *m = e->to_local;
    double l[3] = {m[0] * d[0] + m[1] * d[1] + m[2] * d[2], m[3] * d[0] + m[4] * d[1] + m[5] * d[2],
                   m[6] * d[0] + m[7] * d[1] + m[8] * d[2]};
    double u, v;
    wl_dir_to_latlong(l, &u, &v);
    wl_latlong_eval(e->image, e->w, e->h, u, v, rgb);
}

void wl_environment_eval(wl_environment env, const double dir[3], double rgb[3])
{
    if (!env || !dir || !rgb) {
        if (rgb) rgb[0] = rgb[1] = rgb[2] = 0;
        return;
    }
    if (env->constant) {
        memcpy(rgb, env->rgb, 3 * sizeof *rgb);
        return;
    }
    env_lookup(env, dir, rgb);
    for (int c = 0; c < 3; c++) rgb[c] *= env->scale;
}

/* ---- The world-frame cubemap ---------------------------------------------------------------- */

typedef struct filter_job {
    const struct wl_environment_t *e;
    unsigned n, m;
    float *out;
    atomic_uint next; /* face * n + texel row */
    int failed;
} filter_job;

static double rect_f(double x, double y) { return atan2(x * y, sqrt(x * x + y * y + 1.0)); }

/* envmap.c's filter with the lookup rotated into the envmap's frame: per texel m x m sub-cells,
 * each evaluated at its centre and weighted by its exact solid angle (corner form). */
static void filter_worker(void *shared, unsigned k)
{
    (void)k;
    filter_job *fj = shared;
    const unsigned n = fj->n, m = fj->m, nm = n * m;
    double *grid = malloc((size_t)(nm + 1) * sizeof *grid);
    if (!grid) {
        fj->failed = 1;
        return;
    }
    for (unsigned l = 0; l <= nm; l++) grid[l] = 2.0 * l / nm - 1.0;
    for (;;) {
        unsigned row = atomic_fetch_add(&fj->next, 1);
        if (row >= 6 * n) break;
        unsigned f = row / n, j = row % n;
        for (unsigned i = 0; i < n; i++) {
            double acc[3] = {0, 0, 0}, wsum = 0;
            for (unsigned K = j * m; K < (j + 1) * m; K++)
                for (unsigned L = i * m; L < (i + 1) * m; L++) {
                    double w = rect_f(grid[L + 1], grid[K + 1]) - rect_f(grid[L], grid[K + 1]) -
                               rect_f(grid[L + 1], grid[K]) + rect_f(grid[L], grid[K]);
                    double d[3], val[3];
                    wl_cube_face_point(f, 0.5 * (grid[L] + grid[L + 1]),
                                       0.5 * (grid[K] + grid[K + 1]), d);
                    env_lookup(fj->e, d, val);
                    wsum += w;
                    for (int c = 0; c < 3; c++) acc[c] += w * val[c];
                }
            float *o = fj->out + (((size_t)f * n + j) * n + i) * 3;
            for (int c = 0; c < 3; c++) o[c] = (float)(acc[c] / wsum);
        }
    }
    free(grid);
}

wl_result wl_environment_cubemap(wl_environment env, unsigned n, wl_cubemap *out)
{
    wl_context ctx = env ? env->ctx : NULL;
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_environment_cubemap: out is NULL");
    *out = NULL;
    if (!env) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_environment_cubemap: env is NULL");
    WL_CHECK(wl_check_cube_size(ctx, n));
    wl_cubemap cube = NULL;
    size_t texels = (size_t)6 * n * n;
    if (env->constant) {
        WL_CHECK(wl_cubemap_create(ctx, n, &cube));
        for (size_t t = 0; t < texels; t++)
            for (int c = 0; c < 3; c++) cube->data[3 * t + c] = (float)env->rgb[c];
        *out = cube;
        return WL_OK;
    }
    if (env->identity) {
        /* The very filter of wl_cubemap_load_latlong, so an unrotated scene lights bit-identically. */
        WL_CHECK(wl_cubemap_from_latlong(ctx, env->image, env->w, env->h, n, &cube));
    } else {
        WL_CHECK(wl_cubemap_create(ctx, n, &cube));
        double m = ceil(8.0 * env->h / (WL_PI * n));
        if (m < 1) m = 1;
        if (m > FILTER_MAX_SUBCELLS / n) m = FILTER_MAX_SUBCELLS / n;
        filter_job fj;
        fj.e = env;
        fj.n = n;
        fj.m = (unsigned)m;
        fj.out = cube->data;
        atomic_store(&fj.next, 0);
        fj.failed = 0;
        wl_parallel_run(wl_default_threads(), filter_worker, &fj);
        if (fj.failed) {
            wl_cubemap_release(cube);
            return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory while filtering");
        }
    }
    if (env->scale != 1.0)
        for (size_t k = 0; k < texels * 3; k++) cube->data[k] = (float)(cube->data[k] * env->scale);
    *out = cube;
    return WL_OK;
}

/* ---- Backgrounds from a ".miss" file ------------------------------------------------------- */

wl_result wl_background_from_misses(wl_environment env, const char *miss_path, unsigned width,
                                    unsigned height, float *rgb_out)
{
    wl_context ctx = env ? env->ctx : NULL;
    if (!env || !miss_path || !rgb_out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_background_from_misses: NULL argument");
    const uint8_t *b;
    size_t size;
    wl_miss_view mv;
    WL_CHECK(wl_miss_map(ctx, miss_path, &mv, &b, &size));
    wl_result r = WL_OK;
    if (mv.width != width || mv.height != height)
        r = wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s is for %ux%u pixels, not %ux%u", miss_path,
                    mv.width, mv.height, width, height);
    if (r != WL_OK) {
        wl_file_unmap(b, size);
        return r;
    }
    /* The precompute's camera, from the header: the same rays as wl_scene_camera_ray. */
    const wl_camera c = mv.camera;
    const unsigned S = mv.S;
    unsigned L = S * S;
    for (unsigned y = 0; y < height; y++)
        for (unsigned x = 0; x < width; x++) {
            size_t p = (size_t)y * width + x;
            uint64_t mask;
            memcpy(&mask, mv.masks + 8 * p, 8);
            /* A pixel with no rows shows the environment through all of its samples. */
            uint64_t all = L == 64 ? ~0ull : (1ull << L) - 1;
            if (!mask) mask = all;
            double acc[3] = {0, 0, 0};
            unsigned count = 0;
            for (unsigned j = 0; j < L; j++) {
                if (!(mask >> j & 1)) continue;
                double px, py, o[3], d[3], v[3];
                wl_pixel_sample(x, y, width, S, j, &px, &py);
                wl_camera_ray(&c, px, py, o, d);
                wl_environment_eval(env, d, v);
                for (int k = 0; k < 3; k++) acc[k] += v[k];
                count++;
            }
            for (int k = 0; k < 3; k++) rgb_out[3 * p + k] = (float)(acc[k] / count);
        }
    wl_file_unmap(b, size);
    return WL_OK;
}
