/* The Haar tripling coefficients of the cube's per-face non-standard Haar basis (docs/TRIPLE.md):
 * decoding a coefficient index into its square and type, C_ijk by the tripling theorem, the list
 * of every non-zero triple, and the quadtree keys the linear-time product walks. */
#include <stdlib.h>

#include "triple_product/triple.h"

/* The highest power of two <= v (v >= 1). */
static unsigned floor_pow2(unsigned v)
{
    unsigned p = 1;
    while (p <= v / 2) p <<= 1;
    return p;
}

void wl_haar_fn_decode(unsigned n, uint32_t index, wl_haar_fn *out)
{
    size_t nn = (size_t)n * n;
    unsigned face = (unsigned)(index / nn);
    unsigned rest = (unsigned)(index % nn);
    unsigned row = rest / n, col = rest % n;
    out->face = face;
    if (row == 0 && col == 0) {
        out->h = 0;
        out->type = 0;
        out->y = out->x = 0;
        out->side = n;
        return;
    }
    unsigned h = floor_pow2(row > col ? row : col);
    out->h = h;
    out->side = n / h;
    if (row < h) { /* horizontal detail, stored at (y, x + h) */
        out->type = WL_TRIPLE_H;
        out->y = row;
        out->x = col - h;
    } else if (col < h) { /* vertical, at (y + h, x) */
        out->type = WL_TRIPLE_V;
        out->y = row - h;
        out->x = col;
    } else { /* diagonal, at (y + h, x + h) */
        out->type = WL_TRIPLE_D;
        out->y = row - h;
        out->x = col - h;
    }
}

/* The index of the wavelet (face, h, type, y, x). */
static uint32_t wavelet_index(unsigned n, unsigned face, unsigned h, unsigned type, unsigned y,
                              unsigned x)
{
    unsigned row = type == WL_TRIPLE_H ? y : y + h;
    unsigned col = type == WL_TRIPLE_V ? x : x + h;
    return (uint32_t)((size_t)face * n * n + (size_t)row * n + col);
}

static double fn_value(unsigned n, const wl_haar_fn *f, unsigned face, unsigned row, unsigned col)
{
    if (face != f->face) return 0.0;
    if (f->h == 0) return 1.0 / n;
    unsigned s = f->side;
    if (row / s != f->y || col / s != f->x) return 0.0;
    unsigned qy = (row % s) >= s / 2, qx = (col % s) >= s / 2;
    return wl_triple_quadrant_sign(f->type, qy, qx) / (double)s;
}

double wl_haar_fn_value(unsigned n, uint32_t index, unsigned face, unsigned row, unsigned col)
{
    wl_haar_fn f;
    wl_haar_fn_decode(n, index, &f);
    return fn_value(n, &f, face, row, col);
}

/* Whether the support of f (a wavelet) lies in the support of the wavelet g, g strictly coarser. */
static int inside(const wl_haar_fn *f, const wl_haar_fn *g)
{
    return g->h < f->h && (f->y * f->side) / g->side == g->y && (f->x * f->side) / g->side == g->x;
}

double wl_tripling_coefficient(unsigned n, uint32_t i, uint32_t j, uint32_t k)
{
    wl_haar_fn a, b, c;
    wl_haar_fn_decode(n, i, &a);
    wl_haar_fn_decode(n, j, &b);
    wl_haar_fn_decode(n, k, &c);
    if (a.face != b.face || a.face != c.face) return 0.0; /* disjoint supports */
    /* Bring an identical pair, if any, to (a, b). */
    uint32_t ia = i, ib = j, ic = k;
    if (ia != ib) {
        if (ia == ic) { /* (a, c) identical: swap b and c */
            wl_haar_fn t = b; b = c; c = t;
            uint32_t u = ib; ib = ic; ic = u;
        } else if (ib == ic) { /* (b, c) identical: swap a and c */
            wl_haar_fn t = a; a = c; c = t;
            uint32_t u = ia; ia = ic; ic = u;
        }
    }
    if (ia == ib) {
        if (ic == ia) return a.h == 0 ? 1.0 / n : 0.0; /* (a): psi^3; a wavelet's sums to 0 */
        if (a.h == 0) return 0.0;                    /* scaling^2 x wavelet: the wavelet's mean */
        if (c.h == 0) return 1.0 / n;                /* (c) under the scaling function */
        if (!inside(&a, &c)) return 0.0;             /* finer, or disjoint */
        /* (c): psi_a^2 = 1/side^2 on side^2 texels, psi_c constant there. */
        return fn_value(n, &c, a.face, a.y * a.side, a.x * a.side);
    }
    /* Three distinct functions: non-zero only as the three wavelets of one square (b). */
    if (a.h == 0 || b.h == 0 || c.h == 0) return 0.0;
    if (a.h != b.h || a.h != c.h || a.y != b.y || a.y != c.y || a.x != b.x || a.x != c.x)
        return 0.0;
    return 1.0 / a.side; /* H V D = (H V)^2 = 1/side^2 ... times 1/side on side^2 texels */
}

static size_t put(wl_triple_entry *out, size_t cap, size_t at, uint32_t i, uint32_t j,
                  uint32_t k, double c)
{
    if (at < cap) {
        /* sort i <= j <= k */
        if (i > j) { uint32_t t = i; i = j; j = t; }
        if (j > k) { uint32_t t = j; j = k; k = t; }
        if (i > j) { uint32_t t = i; i = j; j = t; }
        out[at].i = i;
        out[at].j = j;
        out[at].k = k;
        out[at].c = c;
    }
    return at + 1;
}

size_t wl_tripling_enumerate(unsigned n, wl_triple_entry *out, size_t cap)
{
    size_t at = 0;
    for (unsigned f = 0; f < WL_FACES; f++) {
        uint32_t s = (uint32_t)((size_t)f * n * n);
        at = put(out, cap, at, s, s, s, 1.0 / n); /* (a) */
        for (unsigned h = 1; h < n; h <<= 1) {
            unsigned side = n / h;
            for (unsigned y = 0; y < h; y++)
                for (unsigned x = 0; x < h; x++) {
                    uint32_t w[3];
                    for (unsigned t = 0; t < 3; t++) w[t] = wavelet_index(n, f, h, t, y, x);
                    at = put(out, cap, at, w[0], w[1], w[2], 1.0 / side); /* (b) */
                    for (unsigned t = 0; t < 3; t++) {
                        at = put(out, cap, at, w[t], w[t], s, 1.0 / n); /* (c), scaling */
                        /* (c) under each strictly coarser square containing this one */
                        for (unsigned g = 1; g < h; g <<= 1) {
                            unsigned gside = n / g;
                            unsigned gy = (y * side) / gside, gx = (x * side) / gside;
                            unsigned qy = (y * side) % gside >= gside / 2;
                            unsigned qx = (x * side) % gside >= gside / 2;
                            for (unsigned u = 0; u < 3; u++)
                                at = put(out, cap, at, w[t], w[t],
                                         wavelet_index(n, f, g, u, gy, gx),
                                         wl_triple_quadrant_sign(u, qy, qx) / (double)gside);
                        }
                    }
                }
        }
    }
    return at;
}

static uint32_t morton(unsigned row, unsigned col, unsigned bits)
{
    uint32_t m = 0;
    for (unsigned b = 0; b < bits; b++)
        m |= (((uint32_t)(col >> b) & 1u) << (2 * b)) | (((uint32_t)(row >> b) & 1u) << (2 * b + 1));
    return m;
}

uint32_t wl_triple_key(unsigned n, uint32_t index)
{
    wl_haar_fn f;
    wl_haar_fn_decode(n, index, &f);
    unsigned depth = f.h == 0 ? 0 : wl_log2u(f.h) + 1;
    uint32_t m = morton(f.y * f.side, f.x * f.side, wl_log2u(n));
    return ((uint32_t)f.face << WL_TRIPLE_KEY_FACE_SHIFT) | (m << WL_TRIPLE_KEY_MORTON_SHIFT) |
           ((uint32_t)depth << WL_TRIPLE_KEY_NODE_SHIFT) | f.type;
}

uint32_t wl_triple_key_index(unsigned n, uint32_t key)
{
    unsigned face = key >> WL_TRIPLE_KEY_FACE_SHIFT;
    uint32_t m = (key >> WL_TRIPLE_KEY_MORTON_SHIFT) & WL_TRIPLE_KEY_MORTON_MASK;
    unsigned depth = (key >> WL_TRIPLE_KEY_NODE_SHIFT) & WL_TRIPLE_KEY_DEPTH_MASK,
             type = key & WL_TRIPLE_KEY_TYPE_MASK;
    if (depth == 0) return (uint32_t)((size_t)face * n * n);
    unsigned row, col;
    wl_triple_morton_split(m, 9, &row, &col);
    unsigned h = 1u << (depth - 1), side = n / h;
    return wavelet_index(n, face, h, type, row / side, col / side);
}

typedef struct key_value {
    uint32_t key;
    double value;
} key_value;

static int cmp_key(const void *a, const void *b)
{
    uint32_t x = ((const key_value *)a)->key, y = ((const key_value *)b)->key;
    return x < y ? -1 : x > y;
}

void wl_triple_sort(size_t count, uint32_t *key, double *value)
{
    if (count < 2) return;
    key_value *kv = malloc(count * sizeof *kv);
    if (!kv) { /* insertion sort: no allocation, still correct */
        for (size_t a = 1; a < count; a++)
            for (size_t b = a; b > 0 && key[b - 1] > key[b]; b--) {
                uint32_t t = key[b]; key[b] = key[b - 1]; key[b - 1] = t;
                double u = value[b]; value[b] = value[b - 1]; value[b - 1] = u;
            }
        return;
    }
    for (size_t a = 0; a < count; a++) kv[a] = (key_value){key[a], value[a]};
    qsort(kv, count, sizeof *kv, cmp_key);
    for (size_t a = 0; a < count; a++) {
        key[a] = kv[a].key;
        value[a] = kv[a].value;
    }
    free(kv);
}
