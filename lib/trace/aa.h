/* Private to the library: the adaptive pixel pattern, the one rule that decides how many samples
 * S_p x S_p each pixel gets (docs/PRECOMPUTE.md, "Adaptive pixel sampling"). The precompute and
 * the reference both call it, so they cannot disagree on any pixel's pattern. */
#ifndef WL_AA_H
#define WL_AA_H

#include <stddef.h>
#include <stdint.h>

#include "trace/rays.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WL_AA_DEFAULT_MAX 4          /* S_p of a refined pixel */
#define WL_AA_DEFAULT_TOLERANCE 0.25 /* relative L1 spread of the probes' coarse transport */
#define WL_AA_PROBE_CUBE 8           /* the coarse cube of the transport probe: 6 x 8 x 8 centres */

/* The pattern: fixed (max = 0: every pixel S = base) or adaptive (S_p = base or max). */
typedef struct wl_aa {
    unsigned base, max;  /* S of an unrefined and of a refined pixel; max 0: fixed pattern */
    double tolerance;    /* refine when the probes' spread exceeds it */
    float *probe_dirs;   /* 6 WL_AA_PROBE_CUBE^2 x {dir[3], omega}, for an adaptive pattern */
} wl_aa;

/* Sets up the pattern: fixed when samples > 0 (aa_max and aa_tolerance are ignored), else
 * adaptive with base 1, max aa_max (0: WL_AA_DEFAULT_MAX) and aa_tolerance (< 0: the default).
 * Returns 0, or a static message for an option out of range or a failed allocation. */
const char *wl_aa_init(wl_aa *aa, unsigned samples, unsigned aa_max, double aa_tolerance);
void wl_aa_free(wl_aa *aa);
/* The largest S any pixel can get. */
unsigned wl_aa_max_samples(const wl_aa *aa);
/* The sub-cells per texel edge of a pixel with S x S samples: S for the fixed pattern (each
 * sample one sub-cell of S x S), 1 for the adaptive one (every sample the texel centres, so a
 * refined pixel costs S^2 rays per texel whether or not the scene covers it fully). */
unsigned wl_aa_subcells(const wl_aa *aa, unsigned S);

/* S_p of pixel (x, y) of a film `width` wide: deterministic, from the probes' rays only. rays
 * (may be NULL) gets the camera and occlusion rays the probes traced. */
unsigned wl_aa_pixel_samples(const wl_aa *aa, const wl_rays *r, unsigned x, unsigned y,
                             unsigned width, uint64_t *camera_rays, uint64_t *occlusion_rays);

#ifdef __cplusplus
}
#endif

#endif
