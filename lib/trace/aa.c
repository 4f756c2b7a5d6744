/* The adaptive pixel pattern (docs/PRECOMPUTE.md, "Adaptive pixel sampling"): a pixel gets the
 * base pattern unless its probes disagree, i.e. the camera rays of the refined pattern see
 * different coverage or albedo, or the coarse transport of four of them (V f Omega towards the
 * centres of a 6 x 8 x 8 cube) spreads by more than the tolerance; then it gets the max pattern. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "trace/aa.h"
#include "trace/sampling.h"
#include "scene/bsdf.h"

#define PROBE_DIRS (6u * WL_AA_PROBE_CUBE * WL_AA_PROBE_CUBE)

const char *wl_aa_init(wl_aa *aa, unsigned samples, unsigned aa_max, double aa_tolerance)
{
    memset(aa, 0, sizeof *aa);
    if (samples > WL_MAX_SAMPLES) return "samples is outside [0, WL_MAX_SAMPLES]";
    if (samples) {
        aa->base = samples;
        return NULL;
    }
    if (aa_max == 0) aa_max = WL_AA_DEFAULT_MAX;
    if (aa_max < 2 || aa_max > WL_MAX_SAMPLES) return "aa_max is outside [2, WL_MAX_SAMPLES]";
    if (aa_tolerance < 0) aa_tolerance = WL_AA_DEFAULT_TOLERANCE;
    if (!(aa_tolerance <= 1e30)) return "aa_tolerance is not a finite number";
    aa->base = 1;
    aa->max = aa_max;
    aa->tolerance = aa_tolerance;
    aa->probe_dirs = malloc((size_t)PROBE_DIRS * 4 * sizeof *aa->probe_dirs);
    if (!aa->probe_dirs) return "out of host memory";
    const unsigned n = WL_AA_PROBE_CUBE;
    for (unsigned f = 0, t = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++, t++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                for (int k = 0; k < 3; k++) aa->probe_dirs[4 * t + k] = (float)d[k];
                aa->probe_dirs[4 * t + 3] = (float)wl_cube_texel_solid_angle(n, i, j);
            }
    return NULL;
}

void wl_aa_free(wl_aa *aa)
{
    free(aa->probe_dirs);
    aa->probe_dirs = NULL;
}

unsigned wl_aa_max_samples(const wl_aa *aa) { return aa->max > aa->base ? aa->max : aa->base; }

unsigned wl_aa_subcells(const wl_aa *aa, unsigned S) { return aa->max ? 1 : S; }

/* c[t] = V f Omega towards probe direction t from the hit h (0 where f = 0). */
static void coarse_transport(const wl_aa *aa, const wl_rays *r, const wl_surface *h,
                             const wl_material *mat, double *c, uint64_t *rays)
{
    float above[3], below[3];
    wl_rays_origins(r, h, above, below);
    wl_packet pk;
    pk.count = 0;
    for (unsigned t = 0; t <= PROBE_DIRS; t++) {
        if (t < PROBE_DIRS) {
            const float *p = aa->probe_dirs + 4 * t;
            double d[3] = {p[0], p[1], p[2]};
            c[t] = 0;
            double f = wl_bsdf_eval_scalar(mat, h->ns, h->wi, d);
            if (!(f > 0.0)) continue;
            const float *o = d[0] * h->ng[0] + d[1] * h->ng[1] + d[2] * h->ng[2] >= 0 ? above : below;
            unsigned k = pk.count++;
            pk.ray.org_x[k] = o[0];
            pk.ray.org_y[k] = o[1];
            pk.ray.org_z[k] = o[2];
            pk.ray.dir_x[k] = p[0];
            pk.ray.dir_y[k] = p[1];
            pk.ray.dir_z[k] = p[2];
            pk.texel[k] = t;
            pk.weight[k] = (float)(f * p[3]);
        }
        if (pk.count == 16 || (t == PROBE_DIRS && pk.count)) {
            wl_packet_trace(r, &pk);
            for (unsigned k = 0; k < pk.count; k++)
                if (pk.ray.tfar[k] >= 0.0f) c[pk.texel[k]] = pk.weight[k];
            *rays += pk.count;
            pk.count = 0;
        }
    }
}

unsigned wl_aa_pixel_samples(const wl_aa *aa, const wl_rays *r, unsigned x, unsigned y,
                             unsigned width, uint64_t *camera_rays, uint64_t *occlusion_rays)
{
    if (aa->max <= aa->base) return aa->base;
    const unsigned M = aa->max, L = M * M;
    const struct wl_scene_t *s = r->s;
    wl_surface h[64];
    double albedo[64][3];
    unsigned hits = 0;
    uint64_t cam = 0, occ = 0;
    int differ = 0;
    /* Coverage and albedo: the camera rays of the refined pattern itself. */
    for (unsigned j = 0; j < L; j++) {
        double px, py;
        wl_pixel_sample(x, y, width, M, j, &px, &py);
        cam++;
        if (!wl_rays_camera(r, px, py, &h[j], NULL)) {
            h[j].material = UINT32_MAX;
            continue;
        }
        hits++;
        const double *wi = h[j].wi, *ns = h[j].ns;
        wl_bsdf_albedo(&s->materials[h[j].material].m, wi[0] * ns[0] + wi[1] * ns[1] + wi[2] * ns[2] < 0.0,
                       albedo[j]);
        if (j && (h[0].material == UINT32_MAX || memcmp(albedo[j], albedo[0], sizeof albedo[0])))
            differ = 1;
    }
    unsigned out = aa->base;
    if (hits && (hits < L || differ)) {
        out = M;
    } else if (hits) {
        /* Visibility and the BSDF across the footprint: the four corner strata's coarse rows. */
        const unsigned probe[4] = {0, M - 1, M * (M - 1), L - 1};
        double c[4][PROBE_DIRS], mean[PROBE_DIRS];
        for (unsigned k = 0; k < 4; k++)
            coarse_transport(aa, r, &h[probe[k]], &s->materials[h[probe[k]].material].m, c[k], &occ);
        double total = 0;
        for (unsigned t = 0; t < PROBE_DIRS; t++) {
            mean[t] = 0.25 * (c[0][t] + c[1][t] + c[2][t] + c[3][t]);
            total += mean[t];
        }
        double spread = 0;
        for (unsigned k = 0; k < 4; k++) {
            double d = 0;
            for (unsigned t = 0; t < PROBE_DIRS; t++) d += fabs(c[k][t] - mean[t]);
            if (d > spread) spread = d;
        }
        if (total > 0 && spread > aa->tolerance * total) out = M;
    }
    if (camera_rays) *camera_rays += cam;
    if (occlusion_rays) *occlusion_rays += occ;
    return out;
}
