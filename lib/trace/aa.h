/* Private to the library: the pixel patterns of the precompute and the reference, and the one
 * rule that decides, per pixel, which samples the adaptive pattern takes (docs/PRECOMPUTE.md,
 * "Adaptive pixel sampling"). Both call it, so they cannot disagree on any pixel. */
#ifndef WL_AA_H
#define WL_AA_H

#include <stddef.h>
#include <stdint.h>

#include "trace/rays.h"
#include "trace/sampling.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WL_AA_DEFAULT_MAX 4          /* M: the refined pixel's M x M samples */
#define WL_AA_DEFAULT_TOLERANCE 0.05 /* relative L1 spread of the two probe rows */

/* The pattern: fixed (S x S samples, S x S sub-cells per texel) or adaptive (the samples of the
 * M x M grid, every one lit through the texel centres). */
typedef struct wl_aa {
    unsigned S;          /* the grid's samples per pixel edge: the fixed S, or M */
    int adaptive;
    double tolerance;    /* adaptive: refine when the probe rows' spread exceeds it */
} wl_aa;

/* Sets up the pattern: fixed when samples > 0 (aa_max and aa_tolerance are ignored), else
 * adaptive with M = aa_max (0: WL_AA_DEFAULT_MAX) and aa_tolerance (< 0: the default). Returns
 * NULL, or a static message for an option out of range. */
const char *wl_aa_init(wl_aa *aa, unsigned samples, unsigned aa_max, double aa_tolerance);
/* Sub-cells per texel edge: S for the fixed pattern, 1 (the texel centre) for the adaptive. */
unsigned wl_aa_subcells(const wl_aa *aa);

/* The samples a pixel of the adaptive pattern starts with: the two corners of its grid. */
#define WL_AA_PROBES 2
static inline unsigned wl_aa_probe(const wl_aa *aa, unsigned k) { return k ? aa->S * aa->S - 1 : 0; }

/* Whether a pixel of the adaptive pattern is a probe pixel: all S^2 camera rays of its grid hit
 * one albedo (the side seen). A probe pixel takes its two probes and, when their rows disagree
 * (wl_aa_refine), every sample of the grid; any other pixel takes every sample at once. camera_rays
 * (may be NULL) counts the rays traced. */
int wl_aa_probe_pixel(const wl_aa *aa, const wl_rays *r, unsigned x, unsigned y, unsigned width,
                      uint64_t *camera_rays);

/* Sample j's row at the texel centres (cube n, `centres` its 6 n^2 sub-cells of
 * wl_subcells_by_sample(n, 1)): row[t] = V f_scalar Omega_t from the hit h, in double, traced in
 * packets of 16; the one computation the decision reads. rays counts the occlusion rays; seen
 * (may be NULL) sees every packet before it is traced (the ray benchmark's recorder). */
typedef void (*wl_packet_fn)(void *user, const wl_packet *pk);
void wl_aa_sample_row(const wl_rays *r, const wl_surface *h, const wl_subcell *centres, size_t N,
                      double *row, uint64_t *rays, wl_packet_fn seen, void *user);
/* 1 when the probe rows a and b spread by more than the tolerance:
 * sum |a - b| > tolerance sum (a + b). */
int wl_aa_refine(const wl_aa *aa, const double *a, const double *b, size_t N);

#ifdef __cplusplus
}
#endif

#endif
