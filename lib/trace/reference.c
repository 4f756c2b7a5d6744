/* The brute-force reference of the precompute's discretized integral (double precision, every
 * texel and sub-cell, no wavelets, no OpenCL), lit by an environment of lib/sphere/environment.c
 * (docs/PRECOMPUTE.md). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stddef.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "trace/aa.h"
#include "trace/rays.h"
#include "trace/sampling.h"
#include "scene/scene.h"
#include "core/parallel.h"
#include "core/wl_internal.h"

/* ---- The reference -------------------------------------------------------------------------- */

typedef struct ref_job {
    const struct wl_scene_t *s;
    wl_rays rays;
    wl_environment env;
    const float *cube;    /* lighting, 6 n^2 RGB */
    unsigned n, S, L, D;  /* the grid's S x S samples, D x D sub-cells per texel */
    size_t N;
    wl_aa aa;             /* the pixel pattern: the precompute's rule (lib/trace/aa.c) */
    double *cells;        /* [texel][sub-cell] x {dir[3], omega} */
    wl_subcell *centres;  /* adaptive: the texel centres, for the decision's probe rows */
    atomic_int failed;    /* a worker's probe rows did not fit in memory */
    unsigned char *lit;   /* texels with nonzero lighting */
    float *out;
    atomic_uint next;     /* pixel row */
} ref_job;

/* One pixel sample that hit: sum over every texel and sub-cell of V f Omega L, full RGB BSDF. */
static void shade_hit(const ref_job *rj, const wl_surface *h, double out[3])
{
    const wl_material *mat = &rj->s->materials[h->material].m;
    float above[3], below[3];
    wl_rays_origins(&rj->rays, h, above, below);
    out[0] = out[1] = out[2] = 0;
    for (size_t t = 0; t < rj->N; t++) {
        if (!rj->lit[t]) continue; /* V f Omega 0 = 0: no ray needed */
        const float *Lt = rj->cube + 3 * t;
        double sum[3] = {0, 0, 0};
        const unsigned LD = rj->D * rj->D;
        for (unsigned s = 0; s < LD; s++) {
            const double *c = rj->cells + ((size_t)t * LD + s) * 4;
            double f[3];
            wl_bsdf_eval(mat, h->ns, h->wi, c, f);
            if (!(f[0] > 0 || f[1] > 0 || f[2] > 0)) continue;
            float d[3] = {(float)c[0], (float)c[1], (float)c[2]};
            const float *o = c[0] * h->ng[0] + c[1] * h->ng[1] + c[2] * h->ng[2] >= 0 ? above : below;
            if (wl_rays_occluded1(&rj->rays, o, d)) continue;
            for (int k = 0; k < 3; k++) sum[k] += f[k] * c[3];
        }
        for (int k = 0; k < 3; k++) out[k] += sum[k] * Lt[k];
    }
}

/* Which samples of its grid pixel (x, y) takes: all, or (a probe pixel of the adaptive pattern
 * whose probe rows agree, the precompute's decision exactly) its two probes. */
static int probes_only(const ref_job *rj, unsigned x, unsigned y, double *rows)
{
    const unsigned W = rj->s->camera.width;
    if (!wl_aa_probe_pixel(&rj->aa, &rj->rays, x, y, W, NULL)) return 0;
    uint64_t rays = 0;
    for (unsigned k = 0; k < WL_AA_PROBES; k++) {
        double px, py;
        wl_surface h;
        wl_pixel_sample(x, y, W, rj->S, wl_aa_probe(&rj->aa, k), &px, &py);
        if (!wl_rays_camera(&rj->rays, px, py, &h, NULL)) return 0;
        wl_aa_sample_row(&rj->rays, &h, rj->centres, rj->N, rows + k * rj->N, &rays, NULL, NULL);
    }
    return !wl_aa_refine(&rj->aa, rows, rows + rj->N, rj->N);
}

static void ref_worker(void *shared, unsigned k)
{
    (void)k;
    ref_job *rj = shared;
    const unsigned W = rj->s->camera.width, H = rj->s->camera.height;
    double *rows = NULL;
    if (rj->aa.adaptive && !(rows = malloc(WL_AA_PROBES * rj->N * sizeof *rows))) {
        atomic_store(&rj->failed, 1);
        return;
    }
    for (;;) {
        unsigned y = atomic_fetch_add(&rj->next, 1);
        if (y >= H) break;
        for (unsigned x = 0; x < W; x++) {
            double acc[3] = {0, 0, 0};
            const int two = rows && probes_only(rj, x, y, rows);
            const unsigned taken = two ? WL_AA_PROBES : rj->L;
            for (unsigned i = 0; i < taken; i++) {
                const unsigned j = two ? wl_aa_probe(&rj->aa, i) : i;
                double px, py, dir[3], v[3];
                wl_surface h;
                wl_pixel_sample(x, y, W, rj->S, j, &px, &py);
                if (wl_rays_camera(&rj->rays, px, py, &h, dir))
                    shade_hit(rj, &h, v);
                else
                    wl_environment_eval(rj->env, dir, v);
                for (int c = 0; c < 3; c++) acc[c] += v[c];
            }
            float *o = rj->out + ((size_t)y * W + x) * 3;
            for (int c = 0; c < 3; c++) o[c] = (float)(acc[c] / taken);
        }
    }
    free(rows);
}

wl_result wl_reference_render(wl_scene scene, const wl_reference_options *opts, float *rgb_out)
{
    if (!scene) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_reference_render: scene is NULL");
    const struct wl_scene_t *s = scene;
    wl_context ctx = s->ctx;
    if (!opts || !rgb_out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_reference_render: opts or rgb_out is NULL");
    wl_reference_options o = WL_REFERENCE_OPTIONS_DEFAULT;
    WL_CHECK(wl_options_copy(ctx, "wl_reference_render: opts", "wl_reference_options", &o,
                             sizeof o, offsetof(wl_reference_options, aa_max), opts));
    WL_CHECK(wl_check_cube_size(ctx, o.cube));
    if (o.samples > WL_MAX_SAMPLES)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "samples %u is outside [1, %d] (0: adaptive)",
                       o.samples, WL_MAX_SAMPLES);
    if (o.samples == 0 && o.aa_max != 0 && (o.aa_max < 2 || o.aa_max > WL_MAX_SAMPLES))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "aa_max %u is outside [2, %d]", o.aa_max,
                       WL_MAX_SAMPLES);
    if (o.samples == 0 && !(o.aa_tolerance < 1e30))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "aa_tolerance %g is not a finite number",
                       o.aa_tolerance);
    if (o.lighting && wl_cubemap_size(o.lighting) != o.cube)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "the lighting cubemap is %u, not %u",
                       wl_cubemap_size(o.lighting), o.cube);
    ref_job rj;
    memset(&rj, 0, sizeof rj);
    rj.s = s;
    rj.n = o.cube;
    wl_aa_init(&rj.aa, o.samples, o.aa_max, o.aa_tolerance); /* checked above */
    rj.S = rj.aa.S;
    rj.L = rj.S * rj.S;
    rj.D = wl_aa_subcells(&rj.aa);
    rj.N = (size_t)6 * o.cube * o.cube;
    rj.out = rgb_out;
    if (rj.N * rj.D * rj.D > (size_t)1 << 24)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "reference: 6 n^2 S^2 = %zu sub-cells exceed its table limit of 2^24",
                       rj.N * rj.D * rj.D);
    wl_environment own_env = NULL;
    wl_cubemap own_cube = NULL;
    wl_result r = WL_OK;
    rj.env = o.env;
    if (!rj.env) r = wl_environment_from_scene(scene, NULL, &own_env), rj.env = own_env;
    if (r == WL_OK && !o.lighting) r = wl_environment_cubemap(rj.env, o.cube, &own_cube);
    if (r == WL_OK) r = wl_rays_create(s, &rj.rays);
    if (r == WL_OK) {
        rj.cube = wl_cubemap_data(o.lighting ? o.lighting : own_cube);
        rj.cells = malloc(rj.N * rj.D * rj.D * 4 * sizeof *rj.cells);
        rj.lit = malloc(rj.N);
        if (rj.aa.adaptive) rj.centres = wl_subcells_by_sample(rj.n, 1);
        if (!rj.cells || !rj.lit || (rj.aa.adaptive && !rj.centres))
            r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    if (r == WL_OK) {
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < rj.n; j++)
                for (unsigned i = 0; i < rj.n; i++) {
                    size_t t = ((size_t)f * rj.n + j) * rj.n + i;
                    const float *Lt = rj.cube + 3 * t;
                    rj.lit[t] = Lt[0] != 0 || Lt[1] != 0 || Lt[2] != 0;
                    for (unsigned q = 0; q < rj.D * rj.D; q++) {
                        double *c = rj.cells + (t * rj.D * rj.D + q) * 4;
                        wl_subcell_eval(rj.n, rj.D, f, i, j, q, c, &c[3]);
                    }
                }
        atomic_store(&rj.next, 0);
        wl_parallel_run(o.threads ? o.threads : wl_default_threads(), ref_worker, &rj);
        if (atomic_load(&rj.failed))
            r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for the probe rows");
    }
    wl_rays_destroy(&rj.rays);
    free(rj.cells);
    free(rj.centres);
    free(rj.lit);
    wl_cubemap_release(own_cube);
    wl_environment_release(own_env);
    return r;
}
