/* The adaptive pixel pattern (docs/PRECOMPUTE.md, "Adaptive pixel sampling"): the camera rays of
 * the M x M grid decide whether a pixel is a probe pixel (all hit, one albedo); a probe pixel
 * traces the rows of its two corner samples and takes every sample of the grid only where those
 * rows disagree. Shared by the precompute and the reference. */
#include <math.h>
#include <string.h>

#include "trace/aa.h"
#include "trace/sampling.h"
#include "scene/bsdf.h"

const char *wl_aa_init(wl_aa *aa, unsigned samples, unsigned aa_max, double aa_tolerance)
{
    memset(aa, 0, sizeof *aa);
    if (samples > WL_MAX_SAMPLES) return "samples is outside [0, WL_MAX_SAMPLES]";
    if (samples) {
        aa->S = samples;
        return NULL;
    }
    if (aa_max == 0) aa_max = WL_AA_DEFAULT_MAX;
    if (aa_max < 2 || aa_max > WL_MAX_SAMPLES) return "aa_max is outside [2, WL_MAX_SAMPLES]";
    if (aa_tolerance < 0) aa_tolerance = WL_AA_DEFAULT_TOLERANCE;
    if (!(aa_tolerance < 1e30)) return "aa_tolerance is not a finite number";
    aa->S = aa_max;
    aa->adaptive = 1;
    aa->tolerance = aa_tolerance;
    return NULL;
}

unsigned wl_aa_subcells(const wl_aa *aa) { return aa->adaptive ? 1 : aa->S; }

int wl_aa_probe_pixel(const wl_aa *aa, const wl_rays *r, unsigned x, unsigned y, unsigned width,
                      uint64_t *camera_rays)
{
    if (!aa->adaptive) return 0;
    const unsigned L = aa->S * aa->S;
    const struct wl_scene_t *s = r->s;
    double first[3];
    for (unsigned j = 0; j < L; j++) {
        double px, py, a[3];
        wl_surface h;
        wl_pixel_sample(x, y, width, aa->S, j, &px, &py);
        if (camera_rays) ++*camera_rays;
        if (!wl_rays_camera(r, px, py, &h, NULL)) return 0;
        const double *wi = h.wi, *ns = h.ns;
        wl_bsdf_albedo(&s->materials[h.material].m, wi[0] * ns[0] + wi[1] * ns[1] + wi[2] * ns[2] < 0.0, a);
        if (j == 0) memcpy(first, a, sizeof a);
        else if (memcmp(first, a, sizeof a)) return 0;
    }
    return 1;
}

void wl_aa_sample_row(const wl_rays *r, const wl_surface *h, const wl_subcell *cells, size_t N,
                      double *row, uint64_t *rays, wl_packet_fn seen, void *user)
{
    const wl_material *mat = &r->s->materials[h->material].m;
    float above[3], below[3];
    wl_rays_origins(r, h, above, below);
    wl_packet pk;
    pk.count = 0;
    for (size_t t = 0; t <= N; t++) {
        if (t < N) {
            const wl_subcell *c = &cells[t];
            double d[3] = {c->d[0], c->d[1], c->d[2]};
            row[t] = 0;
            double f = wl_bsdf_eval_scalar(mat, h->ns, h->wi, d);
            if (!(f > 0.0)) continue;
            const float *o = d[0] * h->ng[0] + d[1] * h->ng[1] + d[2] * h->ng[2] >= 0 ? above : below;
            unsigned k = pk.count++;
            pk.ray.org_x[k] = o[0];
            pk.ray.org_y[k] = o[1];
            pk.ray.org_z[k] = o[2];
            pk.ray.dir_x[k] = c->d[0];
            pk.ray.dir_y[k] = c->d[1];
            pk.ray.dir_z[k] = c->d[2];
            pk.texel[k] = (uint32_t)t;
            pk.weight[k] = (float)(f * c->omega);
        }
        if (pk.count == 16 || (t == N && pk.count)) {
            if (seen) seen(user, &pk);
            wl_packet_trace(r, &pk);
            for (unsigned k = 0; k < pk.count; k++)
                if (pk.ray.tfar[k] >= 0.0f) row[pk.texel[k]] = pk.weight[k];
            *rays += pk.count;
            pk.count = 0;
        }
    }
}

int wl_aa_refine(const wl_aa *aa, const double *a, const double *b, size_t N)
{
    double diff = 0, sum = 0;
    for (size_t t = 0; t < N; t++) {
        diff += fabs(a[t] - b[t]);
        sum += a[t] + b[t];
    }
    return diff > aa->tolerance * sum;
}
