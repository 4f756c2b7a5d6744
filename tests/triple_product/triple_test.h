/* Shared helpers of the triple product tests: a double-precision Haar of one cube written from
 * docs/CONVENTIONS.md's block rule (a b / c d -> average and three details, level by level; it
 * shares no code with the library's decode), and random sparse functions. */
#ifndef WL_TRIPLE_TEST_H
#define WL_TRIPLE_TEST_H

#include <stdlib.h>
#include <string.h>

#include "triple_product/triple.h"
#include "wl_test.h"

/* Forward Haar of one face (n x n texels, row-major) in double, in place. */
static inline void tt_forward_face(unsigned n, double *x)
{
    double *tmp = malloc((size_t)n * n * sizeof *tmp);
    for (unsigned m = n; m > 1; m /= 2) {
        unsigned h = m / 2;
        for (unsigned y = 0; y < h; y++)
            for (unsigned xx = 0; xx < h; xx++) {
                double a = x[(2 * y) * n + 2 * xx], b = x[(2 * y) * n + 2 * xx + 1];
                double c = x[(2 * y + 1) * n + 2 * xx], d = x[(2 * y + 1) * n + 2 * xx + 1];
                tmp[y * n + xx] = (a + b + c + d) / 2;
                tmp[y * n + xx + h] = (a - b + c - d) / 2;
                tmp[(y + h) * n + xx] = (a + b - c - d) / 2;
                tmp[(y + h) * n + xx + h] = (a - b - c + d) / 2;
            }
        for (unsigned y = 0; y < m; y++)
            for (unsigned xx = 0; xx < m; xx++) x[y * n + xx] = tmp[y * n + xx];
    }
    free(tmp);
}

/* Its inverse, in place. */
static inline void tt_inverse_face(unsigned n, double *x)
{
    double *tmp = malloc((size_t)n * n * sizeof *tmp);
    for (unsigned m = 2; m <= n; m *= 2) {
        unsigned h = m / 2;
        for (unsigned y = 0; y < h; y++)
            for (unsigned xx = 0; xx < h; xx++) {
                double s = x[y * n + xx], hd = x[y * n + xx + h], vd = x[(y + h) * n + xx],
                       dd = x[(y + h) * n + xx + h];
                tmp[(2 * y) * n + 2 * xx] = (s + hd + vd + dd) / 2;
                tmp[(2 * y) * n + 2 * xx + 1] = (s - hd + vd - dd) / 2;
                tmp[(2 * y + 1) * n + 2 * xx] = (s + hd - vd - dd) / 2;
                tmp[(2 * y + 1) * n + 2 * xx + 1] = (s - hd - vd + dd) / 2;
            }
        for (unsigned y = 0; y < m; y++)
            for (unsigned xx = 0; xx < m; xx++) x[y * n + xx] = tmp[y * n + xx];
    }
    free(tmp);
}

static inline void tt_forward(unsigned n, double *cube)
{
    for (unsigned f = 0; f < 6; f++) tt_forward_face(n, cube + (size_t)f * n * n);
}

static inline void tt_inverse(unsigned n, double *cube)
{
    for (unsigned f = 0; f < 6; f++) tt_inverse_face(n, cube + (size_t)f * n * n);
}

/* A sparse function: dense coefficients (6 n^2) with `terms` non-zero at distinct random
 * indices (values uniform in [-1, 1], optionally rounded to float), and its key-sorted list. */
typedef struct tt_sparse {
    size_t count;
    uint32_t *key;
    double *value;
    double *dense;
} tt_sparse;

static inline void tt_sparse_random(unsigned n, size_t terms, int round_to_float,
                                    unsigned long long *rng, tt_sparse *s)
{
    size_t len = (size_t)6 * n * n;
    if (terms > len) terms = len;
    s->dense = calloc(len, sizeof *s->dense);
    s->key = malloc((terms ? terms : 1) * sizeof *s->key);
    s->value = malloc((terms ? terms : 1) * sizeof *s->value);
    s->count = 0;
    while (s->count < terms) {
        uint32_t i = (uint32_t)(wl_test_rand(rng) * (double)len);
        if (i >= len || s->dense[i] != 0.0) continue;
        double v = 2.0 * wl_test_rand(rng) - 1.0;
        if (round_to_float) v = (float)v;
        if (v == 0.0) continue;
        s->dense[i] = v;
        s->key[s->count] = wl_triple_key(n, i);
        s->value[s->count] = v;
        s->count++;
    }
    wl_triple_sort(s->count, s->key, s->value);
}

/* The list of a dense coefficient vector's non-zero terms. */
static inline void tt_sparse_from_dense(unsigned n, double *dense, tt_sparse *s)
{
    size_t len = (size_t)6 * n * n, c = 0;
    for (size_t i = 0; i < len; i++) c += dense[i] != 0.0;
    s->dense = dense;
    s->key = malloc((c ? c : 1) * sizeof *s->key);
    s->value = malloc((c ? c : 1) * sizeof *s->value);
    s->count = 0;
    for (size_t i = 0; i < len; i++)
        if (dense[i] != 0.0) {
            s->key[s->count] = wl_triple_key(n, (uint32_t)i);
            s->value[s->count] = dense[i];
            s->count++;
        }
    wl_triple_sort(s->count, s->key, s->value);
}

static inline wl_triple_sparse tt_view(const tt_sparse *s)
{
    wl_triple_sparse v = {s->count, s->key, s->value};
    return v;
}

static inline void tt_sparse_free(tt_sparse *s)
{
    free(s->key);
    free(s->value);
    free(s->dense);
    memset(s, 0, sizeof *s);
}

#endif
