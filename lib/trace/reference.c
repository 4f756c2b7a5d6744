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
    unsigned n;
    size_t N;
    wl_aa aa;             /* the pixel pattern: the precompute's rule (lib/trace/aa.c) */
    double *cells[WL_MAX_SAMPLES + 1]; /* per D sub-cells per texel edge a pixel uses
                                          (wl_aa_subcells): [texel][sub-cell] x {dir, omega} */
    unsigned char *lit;   /* texels with nonzero lighting */
    float *out;
    atomic_uint next;     /* pixel row */
} ref_job;

/* One pixel sample that hit: sum over every texel and sub-cell of V f Omega L, full RGB BSDF. */
static void shade_hit(const ref_job *rj, unsigned D, const wl_surface *h, double out[3])
{
    const unsigned L = D * D;
    const wl_material *mat = &rj->s->materials[h->material].m;
    float above[3], below[3];
    wl_rays_origins(&rj->rays, h, above, below);
    out[0] = out[1] = out[2] = 0;
    for (size_t t = 0; t < rj->N; t++) {
        if (!rj->lit[t]) continue; /* V f Omega 0 = 0: no ray needed */
        const float *Lt = rj->cube + 3 * t;
        double sum[3] = {0, 0, 0};
        for (unsigned s = 0; s < L; s++) {
            const double *c = rj->cells[D] + ((size_t)t * L + s) * 4;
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

static void ref_worker(void *shared, unsigned k)
{
    (void)k;
    ref_job *rj = shared;
    const unsigned W = rj->s->camera.width, H = rj->s->camera.height;
    for (;;) {
        unsigned y = atomic_fetch_add(&rj->next, 1);
        if (y >= H) break;
        for (unsigned x = 0; x < W; x++) {
            double acc[3] = {0, 0, 0};
            const unsigned S = wl_aa_pixel_samples(&rj->aa, &rj->rays, x, y, W, NULL, NULL);
            const unsigned L = S * S;
            for (unsigned j = 0; j < L; j++) {
                double px, py, dir[3], v[3];
                wl_surface h;
                wl_pixel_sample(x, y, W, S, j, &px, &py);
                if (wl_rays_camera(&rj->rays, px, py, &h, dir))
                    shade_hit(rj, wl_aa_subcells(&rj->aa, S), &h, v);
                else
                    wl_environment_eval(rj->env, dir, v);
                for (int c = 0; c < 3; c++) acc[c] += v[c];
            }
            float *o = rj->out + ((size_t)y * W + x) * 3;
            for (int c = 0; c < 3; c++) o[c] = (float)(acc[c] / L);
        }
    }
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
    if (o.lighting && wl_cubemap_size(o.lighting) != o.cube)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "the lighting cubemap is %u, not %u",
                       wl_cubemap_size(o.lighting), o.cube);
    ref_job rj;
    memset(&rj, 0, sizeof rj);
    rj.s = s;
    rj.n = o.cube;
    rj.N = (size_t)6 * o.cube * o.cube;
    rj.out = rgb_out;
    const char *why = wl_aa_init(&rj.aa, o.samples, o.aa_max, o.aa_tolerance);
    if (why) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "reference: pixel pattern: %s", why);
    const unsigned Dmax = wl_aa_subcells(&rj.aa, wl_aa_max_samples(&rj.aa));
    if (rj.N * Dmax * Dmax > (size_t)1 << 24) {
        wl_aa_free(&rj.aa);
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "reference: 6 n^2 S^2 = %zu sub-cells exceed its table limit of 2^24",
                       rj.N * Dmax * Dmax);
    }
    wl_environment own_env = NULL;
    wl_cubemap own_cube = NULL;
    wl_result r = WL_OK;
    rj.env = o.env;
    if (!rj.env) r = wl_environment_from_scene(scene, NULL, &own_env), rj.env = own_env;
    if (r == WL_OK && !o.lighting) r = wl_environment_cubemap(rj.env, o.cube, &own_cube);
    if (r == WL_OK) r = wl_rays_create(s, &rj.rays);
    if (r == WL_OK) {
        rj.cube = wl_cubemap_data(o.lighting ? o.lighting : own_cube);
        const unsigned used[2] = {wl_aa_subcells(&rj.aa, rj.aa.base),
                                  rj.aa.max ? wl_aa_subcells(&rj.aa, rj.aa.max) : 0};
        for (int k = 0; k < 2; k++)
            if (used[k] && !rj.cells[used[k]])
                rj.cells[used[k]] = malloc(rj.N * used[k] * used[k] * 4 * sizeof(double));
        rj.lit = malloc(rj.N);
        if (!rj.cells[used[0]] || (used[1] && !rj.cells[used[1]]) || !rj.lit)
            r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    if (r == WL_OK) {
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < rj.n; j++)
                for (unsigned i = 0; i < rj.n; i++) {
                    size_t t = ((size_t)f * rj.n + j) * rj.n + i;
                    const float *Lt = rj.cube + 3 * t;
                    rj.lit[t] = Lt[0] != 0 || Lt[1] != 0 || Lt[2] != 0;
                    for (unsigned S = 1; S <= WL_MAX_SAMPLES; S++)
                        for (unsigned q = 0; rj.cells[S] && q < S * S; q++) {
                            double *c = rj.cells[S] + (t * S * S + q) * 4;
                            wl_subcell_eval(rj.n, S, f, i, j, q, c, &c[3]);
                        }
                }
        atomic_store(&rj.next, 0);
        wl_parallel_run(o.threads ? o.threads : wl_default_threads(), ref_worker, &rj);
    }
    wl_rays_destroy(&rj.rays);
    for (unsigned S = 0; S <= WL_MAX_SAMPLES; S++) free(rj.cells[S]);
    wl_aa_free(&rj.aa);
    free(rj.lit);
    wl_cubemap_release(own_cube);
    wl_environment_release(own_env);
    return r;
}
