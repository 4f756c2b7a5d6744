/* Shared by the numerical-stability tests (tests/test_stability_*.c, docs/STABILITY.md): the
 * rounding-error constants, the report line every bound prints, finiteness checks, hashes for the
 * bitwise comparison across work-group sizes, the hard-case environments, and a double-precision
 * Haar pyramid (forward, inverse, and the absolute sums the bounds are scaled by). */
#ifndef WL_TEST_STABILITY_H
#define WL_TEST_STABILITY_H

#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <stdint.h>
#include <string.h>

#include "wl_test.h"

/* Unit roundoff of IEEE single (round to nearest) and of double. */
#define STAB_U 0x1p-24
#define STAB_UD 0x1p-53
/* Half the smallest positive subnormal float: the absolute error one rounded float operation can
 * add through underflow. */
#define STAB_ETA 0x1p-150

/* gamma_m = m u / (1 - m u) (Higham, Accuracy and Stability, 3.1): a result that went through m
 * roundings of relative size <= u carries a factor (1 + theta), |theta| <= gamma_m. */
static inline double stab_gamma(double m)
{
    double mu = m * STAB_U;
    return mu < 1.0 ? mu / (1.0 - mu) : INFINITY;
}

static inline double stab_gamma_d(double m)
{
    double mu = m * STAB_UD;
    return mu < 1.0 ? mu / (1.0 - mu) : INFINITY;
}

static inline unsigned stab_log2(unsigned v)
{
    unsigned l = 0;
    while (v > 1) {
        v >>= 1;
        l++;
    }
    return l;
}

/* An exact requirement (a count that must be zero, bits that must agree). */
static inline void stab_exact(const char *what, size_t mismatches)
{
    printf("[stability] %-64s mismatches %zu  %s\n", what, mismatches, mismatches ? "FAIL" : "ok");
    if (mismatches) wl_test_failures++;
}

/* Element-wise bounds: keeps the element with the largest err / bound, and counts the elements
 * over their bound (NaN included). */
typedef struct stab_worst {
    double ratio, err, bound;
    size_t over, count;
} stab_worst;

static inline void stab_worst_add(stab_worst *w, double err, double bound)
{
    w->count++;
    if (!(err <= bound)) w->over++;
    double r = err == 0 ? 0 : bound > 0 ? err / bound : INFINITY;
    if (isnan(err)) r = INFINITY;
    if (r > w->ratio || w->count == 1) {
        w->ratio = r;
        w->err = err;
        w->bound = bound;
    }
}

/* Prints the worst element's error and bound and their ratio; fails if any element was over. */
static inline void stab_worst_report(const char *what, const stab_worst *w)
{
    printf("[stability] %-64s max err %10.3e  its bound %10.3e  (err/bound %.3g over %zu)  %s\n",
           what, w->err, w->bound, w->ratio, w->count, w->over ? "FAIL" : "ok");
    if (w->over) {
        fprintf(stderr, "%s: %zu of %zu values over their bound\n", what, w->over, w->count);
        wl_test_failures++;
    }
}

static inline size_t stab_nonfinite(const float *x, size_t count)
{
    size_t bad = 0;
    for (size_t i = 0; i < count; i++) bad += !isfinite(x[i]);
    return bad;
}

static inline const char *stab_method(void)
{
    const char *m = getenv("POCL_WORK_GROUP_METHOD");
    return m && *m ? m : "default";
}

/* FNV-1a over bytes: one digest per output, compared across work-group sizes. */
static inline uint64_t stab_hash(uint64_t h, const void *data, size_t bytes)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < bytes; i++) {
        h ^= p[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}
#define STAB_HASH0 0xcbf29ce484222325ULL

/* Group sizes the bitwise comparison runs under, besides the library's own choice. */
static const char *const stab_sizes[] = {"1", "7", "64"};
#define STAB_SIZES 3

/* A context whose launches use WAVELIGHT_LOCAL_SIZE = size (NULL: the library's choice). The
 * variable is set before the context is made and stays set while it is used (stab_use). */
static inline void stab_use(const char *size)
{
    if (size)
        setenv("WAVELIGHT_LOCAL_SIZE", size, 1);
    else
        unsetenv("WAVELIGHT_LOCAL_SIZE");
}

static inline wl_context stab_context(const char *size)
{
    stab_use(size);
    return wl_test_context();
}

/* ---- Hard-case environments (cubemaps set texel by texel) -------------------------------- */

enum {
    STAB_ENV_SUN_CENTRE, /* one texel of 1e6 at a face centre over a 1e-3 sky */
    STAB_ENV_SUN_EDGE,   /* the same texel on a cube edge */
    STAB_ENV_SUN_CORNER, /* the same texel at a cube corner */
    STAB_ENV_ZERO,       /* all zero */
    STAB_ENV_CONSTANT,   /* one constant */
    STAB_ENV_EDGES,      /* 1e4 on every texel along a cube edge, 1e6 on the corner texels */
    STAB_ENV_COUNT
};

static const char *const stab_env_names[STAB_ENV_COUNT] = {
    "sun 1e6 / sky 1e-3 (face centre)", "sun 1e6 / sky 1e-3 (cube edge)",
    "sun 1e6 / sky 1e-3 (cube corner)", "all zero", "constant 0.7", "edges 1e4, corners 1e6"};

static const float stab_sun[3] = {1.0e6f, 8.0e5f, 6.0e5f};
static const float stab_sky[3] = {1.0e-3f, 2.0e-3f, 4.0e-3f};

/* The texel index (face n^2 + j n + i) of the sun of case c. */
static inline size_t stab_sun_texel(int c, unsigned n)
{
    size_t nn = (size_t)n * n;
    if (c == STAB_ENV_SUN_CENTRE) return 4 * nn + (size_t)(n / 2) * n + n / 2; /* +Z */
    if (c == STAB_ENV_SUN_EDGE) return 2 * nn + (size_t)(n / 3) * n + (n - 1); /* +Y, i = n - 1 */
    return 0 * nn + 0;                                                         /* +X corner */
}

static inline void stab_fill_env(int c, unsigned n, float *rgb)
{
    size_t total = (size_t)6 * n * n;
    for (size_t t = 0; t < total; t++) {
        unsigned i = (unsigned)(t % n), j = (unsigned)(t / n % n);
        int edge_i = i == 0 || i == n - 1, edge_j = j == 0 || j == n - 1;
        for (int ch = 0; ch < 3; ch++) {
            float v = 0.0f;
            switch (c) {
            case STAB_ENV_ZERO: v = 0.0f; break;
            case STAB_ENV_CONSTANT: v = 0.7f; break;
            case STAB_ENV_EDGES:
                v = edge_i && edge_j ? stab_sun[ch] : edge_i || edge_j ? 1.0e4f : stab_sky[ch];
                break;
            default: v = stab_sky[ch];
            }
            rgb[3 * t + ch] = v;
        }
    }
    if (c <= STAB_ENV_SUN_CORNER) {
        size_t s = stab_sun_texel(c, n);
        for (int ch = 0; ch < 3; ch++) rgb[3 * s + ch] = stab_sun[ch];
    }
}

/* ---- Haar in double ------------------------------------------------------------------------ */
/* One signal of 6 n^2 values in the library's layout (face n^2 + y n + x, pyramid coefficients,
 * docs/CONVENTIONS.md). The float transform is a tree of additions and exact halvings: a
 * coefficient of support s x s (s = 2^l) is a sum of s^2 terms +-x_t / s through 2 l roundings,
 * so |c_float - c| <= gamma_{2l} A, A = sum over the support of |x_t| / s (Higham 4.2). */

/* c: coefficients; a (may be NULL): A of each coefficient; lev (may be NULL): its l. */
static inline void stab_haar_forward_d(unsigned n, const double *x, double *c, double *a,
                                       unsigned char *lev)
{
    size_t nn = (size_t)n * n;
    double *lo = malloc(nn * sizeof *lo), *alo = malloc(nn * sizeof *alo);
    for (unsigned f = 0; f < 6; f++) {
        const double *xf = x + f * nn;
        double *cf = c + f * nn, *af = a ? a + f * nn : NULL;
        unsigned char *lf = lev ? lev + f * nn : NULL;
        for (size_t t = 0; t < nn; t++) {
            lo[t] = xf[t];
            alo[t] = fabs(xf[t]);
        }
        unsigned l = 0;
        for (unsigned m = n; m > 1; m /= 2) {
            unsigned h = m / 2;
            l++;
            /* lo is m x m with row stride n; the h x h result goes to its top-left corner, which
             * the loop reads before it overwrites (block (by, bx) reads rows 2by, 2by+1). */
            for (unsigned by = 0; by < h; by++)
                for (unsigned bx = 0; bx < h; bx++) {
                    size_t p = (size_t)(2 * by) * n + 2 * bx;
                    double A = lo[p], B = lo[p + 1], C = lo[p + n], D = lo[p + n + 1];
                    double aA = alo[p], aB = alo[p + 1], aC = alo[p + n], aD = alo[p + n + 1];
                    double av = 0.5 * (aA + aB + aC + aD);
                    cf[(size_t)by * n + bx + h] = 0.5 * (A - B + C - D);
                    cf[(size_t)(by + h) * n + bx] = 0.5 * (A + B - C - D);
                    cf[(size_t)(by + h) * n + bx + h] = 0.5 * (A - B - C + D);
                    if (af) {
                        af[(size_t)by * n + bx + h] = av;
                        af[(size_t)(by + h) * n + bx] = av;
                        af[(size_t)(by + h) * n + bx + h] = av;
                    }
                    if (lf) {
                        lf[(size_t)by * n + bx + h] = (unsigned char)l;
                        lf[(size_t)(by + h) * n + bx] = (unsigned char)l;
                        lf[(size_t)(by + h) * n + bx + h] = (unsigned char)l;
                    }
                    /* Row 2 by >= by: (by, bx) is read only by blocks already done. */
                    lo[(size_t)by * n + bx] = 0.5 * (A + B + C + D);
                    alo[(size_t)by * n + bx] = av;
                }
        }
        cf[0] = lo[0];
        if (af) af[0] = alo[0];
        if (lf) lf[0] = (unsigned char)l;
    }
    free(lo);
    free(alo);
}

/* Inverse; with absolute != 0, the sum over coefficients of |c_i| |psi_i(t)| instead (the scale
 * of the inverse's rounding: |x_float - x| <= gamma_{2 log2 n} of it). */
static inline void stab_haar_inverse_d(unsigned n, const double *c, double *x, int absolute)
{
    size_t nn = (size_t)n * n;
    double *lo = malloc(nn * sizeof *lo), *tmp = malloc(nn * sizeof *tmp);
    for (unsigned f = 0; f < 6; f++) {
        const double *cf = c + f * nn;
        lo[0] = absolute ? fabs(cf[0]) : cf[0];
        for (unsigned h = 1; h < n; h *= 2) {
            /* lo: h x h (stride n) -> 2h x 2h */
            for (unsigned by = 0; by < h; by++)
                for (unsigned bx = 0; bx < h; bx++) {
                    double s = lo[(size_t)by * n + bx];
                    double hd = cf[(size_t)by * n + bx + h], vd = cf[(size_t)(by + h) * n + bx],
                           dd = cf[(size_t)(by + h) * n + bx + h];
                    size_t p = (size_t)(2 * by) * n + 2 * bx;
                    if (absolute) {
                        double v = 0.5 * (s + fabs(hd) + fabs(vd) + fabs(dd));
                        tmp[p] = tmp[p + 1] = tmp[p + n] = tmp[p + n + 1] = v;
                    } else {
                        tmp[p] = 0.5 * (s + hd + vd + dd);
                        tmp[p + 1] = 0.5 * (s - hd + vd - dd);
                        tmp[p + n] = 0.5 * (s + hd - vd - dd);
                        tmp[p + n + 1] = 0.5 * (s - hd - vd + dd);
                    }
                }
            for (unsigned y = 0; y < 2 * h; y++)
                memcpy(lo + (size_t)y * n, tmp + (size_t)y * n, 2 * h * sizeof *lo);
        }
        memcpy(x + f * nn, lo, nn * sizeof *lo);
    }
    free(lo);
    free(tmp);
}

#endif
