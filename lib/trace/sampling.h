/* Private to the library: the deterministic sample patterns of the precompute, the reference and
 * the background (pixel samples, texel sub-cells, their assignment), documented in
 * docs/PRECOMPUTE.md. Pure math: no context. */
#ifndef WL_SAMPLING_H
#define WL_SAMPLING_H

#include <stddef.h>
#include <stdint.h>

#include "wavelight.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One sub-cell of a texel: unit direction through its centre and its exact solid angle. */
typedef struct wl_subcell {
    float d[3];
    float omega;
} wl_subcell;

/* The directions the precompute traces, indexed [j][texel] (j the pixel sample): entry
 * j * 6 n^2 + t is the sub-cell wl_texel_stratum(t, S, j) of texel t. S^2 * 6 n^2 entries,
 * malloc'ed; NULL when out of memory. */
wl_subcell *wl_subcells_by_sample(unsigned n, unsigned S);

/* Sub-cell s (row-major in the texel) of texel (face, i, j): direction and solid angle in double,
 * for the reference. */
void wl_subcell_eval(unsigned n, unsigned S, unsigned face, unsigned i, unsigned j, unsigned s,
                     double dir[3], double *omega);

/* 64-bit hash (splitmix64's finaliser), the root of every pattern. */
uint64_t wl_hash64(uint64_t x);

#ifdef __cplusplus
}
#endif

#endif
