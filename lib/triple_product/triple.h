/* Triple product wavelet integrals (Ng, Ramamoorthi, Hanrahan 2004) in the library's Haar basis
 * (docs/TRIPLE.md): the tripling coefficients C_ijk = sum over texels of psi_i psi_j psi_k, the
 * quadtree keys the linear-time product walks, the double-precision host product (the scalar
 * reference of kernels/triple_product/triple.cl) and its device entry point. Internal: not in
 * include/wavelight.h yet. */
#ifndef WL_TRIPLE_PRODUCT_TRIPLE_H
#define WL_TRIPLE_PRODUCT_TRIPLE_H

#include <stddef.h>
#include <stdint.h>

#include "core/wl_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One basis function of a 6 x n x n cubemap's Haar basis (docs/CONVENTIONS.md, "Haar wavelets"),
 * decoded from its coefficient index f n^2 + row n + col: the face's scaling function (h = 0) or
 * the wavelet of band size h (1, 2, ..., n/2), type WL_TRIPLE_H / _V / _D, at square (y, x) of
 * [0, h)^2, whose support is the side = n / h texels from texel row y side, column x side. */
typedef struct wl_haar_fn {
    unsigned face, h, type, y, x, side;
} wl_haar_fn;

/* The wavelet types, in the order of the keys below (horizontal, vertical, diagonal detail). */
enum { WL_TRIPLE_H = 0, WL_TRIPLE_V = 1, WL_TRIPLE_D = 2 };

/* Decodes coefficient index (< 6 n^2) of a cube of size n (a power of two <= WL_CUBE_MAX). */
void wl_haar_fn_decode(unsigned n, uint32_t index, wl_haar_fn *out);
/* The value of basis function `index` on texel (row, col) of its face (0 off its support):
 * +-1/side for a wavelet, 1/n for the scaling function. Exact in float and double. */
double wl_haar_fn_value(unsigned n, uint32_t index, unsigned face, unsigned row, unsigned col);

/* C_ijk = sum over the 6 n^2 texels of psi_i psi_j psi_k (texel measure: every texel has area 1,
 * the measure under which the basis is orthonormal; dw is folded into one of the three factors,
 * docs/TRIPLE.md). Non-zero only for the three cases of the Haar tripling theorem. */
double wl_tripling_coefficient(unsigned n, uint32_t i, uint32_t j, uint32_t k);

/* A non-zero tripling coefficient of an unordered triple, i <= j <= k. */
typedef struct wl_triple_entry {
    uint32_t i, j, k;
    double c;
} wl_triple_entry;
/* Every non-zero C of cube size n as unordered triples (each multiset once): writes at most cap
 * entries into out (NULL with cap 0 to count) and returns how many there are. */
size_t wl_tripling_enumerate(unsigned n, wl_triple_entry *out, size_t cap);

/* Quadtree keys: a coefficient's position in the preorder of its face's quadtree, so that a
 * square's ancestors sort before it and its descendants right after it. Bits (kernels/
 * wl_contract.h, WL_TRIPLE_KEY_*): face << 24 | Morton code of the support's top-left texel (row
 * bit above column bit) << 6 | depth << 2 | type, depth 0 for the scaling function and
 * log2 h + 1 for a wavelet of band size h. */
uint32_t wl_triple_key(unsigned n, uint32_t index);
uint32_t wl_triple_key_index(unsigned n, uint32_t key);

/* The texel row and column of the low `bits` bit pairs of a key's Morton code. */
static inline void wl_triple_morton_split(uint32_t m, unsigned bits, unsigned *row, unsigned *col)
{
    unsigned r = 0, c = 0;
    for (unsigned b = 0; b < bits; b++) {
        c |= ((m >> (2 * b)) & 1u) << b;
        r |= ((m >> (2 * b + 1)) & 1u) << b;
    }
    *row = r;
    *col = c;
}

/* The sign (+1 or -1) of a wavelet of type t on the quadrant (qy, qx) of its square, qy = 1 the
 * lower half (larger rows), qx = 1 the right half: horizontal detail (a - b + c - d) / 2 is + on
 * the left column, vertical (a + b - c - d) / 2 on the top row, diagonal on a and d. */
static inline int wl_triple_quadrant_sign(unsigned type, unsigned qy, unsigned qx)
{
    switch (type) {
    case WL_TRIPLE_H: return qx ? -1 : 1;
    case WL_TRIPLE_V: return qy ? -1 : 1;
    default: return qx == qy ? 1 : -1;
    }
}

/* A sparse function in the Haar basis: count terms, keys strictly ascending (wl_triple_key). */
typedef struct wl_triple_sparse {
    size_t count;
    const uint32_t *key;
    const double *value;
} wl_triple_sparse;

/* Sorts count (key, value) pairs by key in place (keys must be distinct). */
void wl_triple_sort(size_t count, uint32_t *key, double *value);

/* Multiplies each of the 6 n^2 texels (face-major, row-major) by its solid angle: where dw is
 * folded. B = sum over texels of L V rho~ Omega_t, and the Omega_t goes into the BRDF factor
 * (rho~ = f max(0, n.w) Omega_t, once per slice at precompute), so L stays radiance and V a
 * visibility in [0, 1] (docs/TRIPLE.md). */
void wl_triple_fold_solid_angle(unsigned n, double *texels);

/* What the linear walk did: nodes (quadtree squares with a term in any function), terms read,
 * stack pops, and abs_sum, the sum of |each product term| with every parent sum replaced by the
 * same sum of |coefficients| (the scale of the float kernel's rounding error). */
typedef struct wl_triple_stats {
    uint64_t nodes, terms, pops;
    uint64_t updates; /* wl_triple_weights_ref: the ancestors' shares written; the walk: 0 */
    double abs_sum;
} wl_triple_stats;

/* B = sum_ijk C_ijk L_i V_j R_k of three sparse functions of a cube of size n, in time linear in
 * their terms: one merge of the three key-sorted lists in quadtree preorder, the parent sums of
 * all three carried on a stack of at most log2 n + 1 ancestors (docs/TRIPLE.md). stats may be
 * NULL. The scalar reference of kernels/triple_product/triple.cl. */
double wl_triple_product_ref(unsigned n, const wl_triple_sparse *l, const wl_triple_sparse *v,
                             const wl_triple_sparse *r, wl_triple_stats *stats);

/* The visibility weights of a lighting and a BRDF slice: W_j = sum_ik C_ijk L_i R_k, the Haar
 * coefficients of the texel product L R, so that B = sum_j V_j W_j for every vertex of the
 * slice's group (B is linear in V). Built in time linear in |L| + |R| plus log2 n per square
 * where both have terms (its ancestors all get a share): the same preorder merge of L and R with
 * their parent sums. w is dense, 6 n^2 doubles, overwritten; stats (may be NULL) counts nodes,
 * terms, pops and updates (abs_sum 0). */
void wl_triple_weights_ref(unsigned n, const wl_triple_sparse *l, const wl_triple_sparse *r,
                           double *w, wl_triple_stats *stats);

/* Device buffers of one call of the triple product kernel (all cl_mem of the context):
 *   light_key, light_value: the frame's lighting, light_count terms (uint keys ascending, float);
 *   slice_offset (slices + 1 uint), slice_key, slice_value: the BRDF slices, slice s's terms at
 *     [slice_offset[s], slice_offset[s + 1]);
 *   vis_offset (vertices + 1 uint), vis_key, vis_value: each vertex's visibility likewise;
 *   vertex_slice (vertices uint): the slice each vertex uses; vertices that share a slice should be
 *     consecutive (a group), so that a work-group reads one slice;
 *   out (vertices float): B per vertex. */
typedef struct wl_triple_device_args {
    unsigned n;
    size_t vertices, slices, light_count;
    cl_mem light_key, light_value;
    cl_mem slice_offset, slice_key, slice_value;
    cl_mem vis_offset, vis_key, vis_value;
    cl_mem vertex_slice;
    cl_mem out;
    int vis_indexed; /* the dot form only: vis_key holds coefficient indices, not keys */
} wl_triple_device_args;

/* Enqueues the per-vertex triple product (kernels/triple_product/triple.cl) on ctx's queue.
 * Validates sizes and buffer lengths; the keys' order and range are the caller's contract (the
 * kernel bounds every index it reads but does not re-sort). */
wl_result wl_triple_product_mem(wl_context ctx, const wl_triple_device_args *a);

/* Enqueues the dot form (wl_triple_dot in kernels/triple_product/triple.cl): B per vertex =
 * sum_j V_j W_j, weights holding each slice's W (slices x 6 n^2 floats, index order, as
 * wl_triple_weights_ref writes them). Uses a's n, vertices, slices, vis_*, vertex_slice and out;
 * the light and slice lists are not read. */
wl_result wl_triple_dot_mem(wl_context ctx, const wl_triple_device_args *a, cl_mem weights);

#ifdef __cplusplus
}
#endif

#endif
