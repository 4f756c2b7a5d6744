/* Minimal test helpers: CHECK macros that report file:line and keep going, a shared context,
 * and double-precision helpers. Each test program returns nonzero if any check failed. */
#ifndef WL_TEST_H
#define WL_TEST_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "wavelight.h"

static int wl_test_failures = 0;

#define CHECK(cond)                                                                      \
    do {                                                                                 \
        if (!(cond)) {                                                                   \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);     \
            wl_test_failures++;                                                          \
        }                                                                                \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                            \
    do {                                                                                 \
        double wl_a_ = (a), wl_b_ = (b);                                                 \
        if (!(fabs(wl_a_ - wl_b_) <= (tol))) {                                           \
            fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.9g, %s = %.9g, tol %.3g\n", \
                    __FILE__, __LINE__, #a, wl_a_, #b, wl_b_, (double)(tol));            \
            wl_test_failures++;                                                          \
        }                                                                                \
    } while (0)

/* A call that must succeed; on failure prints the context's message and aborts the test. */
#define CHECK_OK(ctx, call)                                                              \
    do {                                                                                 \
        wl_result wl_r_ = (call);                                                        \
        if (wl_r_ != WL_OK) {                                                            \
            fprintf(stderr, "%s:%d: %s returned %s: %s\n", __FILE__, __LINE__, #call,    \
                    wl_result_name(wl_r_), wl_last_error_message(ctx));                  \
            exit(1);                                                                     \
        }                                                                                \
    } while (0)

#define CHECK_ERR(ctx, call, code)                                                       \
    do {                                                                                 \
        wl_result wl_r_ = (call);                                                        \
        if (wl_r_ != (code)) {                                                           \
            fprintf(stderr, "%s:%d: %s returned %s, expected %s (%s)\n", __FILE__,        \
                    __LINE__, #call, wl_result_name(wl_r_), wl_result_name(code),        \
                    wl_last_error_message(ctx));                                         \
            wl_test_failures++;                                                          \
        }                                                                                \
    } while (0)

static inline wl_context wl_test_context(void)
{
    wl_context ctx = NULL;
    if (wl_context_create(NULL, &ctx) != WL_OK) {
        fprintf(stderr, "cannot create a context: %s\n", wl_last_error_message(NULL));
        exit(1);
    }
    return ctx;
}

static inline int wl_test_finish(const char *name)
{
    if (wl_test_failures)
        fprintf(stderr, "%s: %d check(s) failed\n", name, wl_test_failures);
    else
        printf("%s: all checks passed\n", name);
    return wl_test_failures ? 1 : 0;
}

/* Deterministic pseudo-random numbers in [0, 1) (xorshift64*), the same on every platform. */
static inline double wl_test_rand(unsigned long long *state)
{
    unsigned long long x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return (double)((x * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}

/* A transport row shaped like a real one, already times the texel solid angle: a receiver with
 * unit normal nrm, clamped cosine / pi plus gloss x cos^24, cut by a disc occluder of the texels
 * whose direction d has d . occ > occ_cos (a sharp visibility edge). Written as doubles to row_d
 * or, rounded once, as floats to row_f (the other NULL). */
static inline void wl_test_lobe_row(unsigned n, const double nrm[3], const double occ[3],
                                    double occ_cos, double gloss, double *row_d, float *row_f)
{
    size_t t = 0;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++, t++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                double c = d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2];
                double o = d[0] * occ[0] + d[1] * occ[1] + d[2] * occ[2];
                double lobe = c > 0 ? c / 3.14159265358979323846 + gloss * pow(c, 24.0) : 0.0;
                double v = o > occ_cos ? 0.0 : lobe * wl_cube_texel_solid_angle(n, i, j);
                if (row_d) row_d[t] = v;
                else row_f[t] = (float)v;
            }
}

/* The whole file at path (free() it), *size its length; NULL and *size = 0 when it cannot be
 * opened or read whole. */
static inline uint8_t *wl_test_read_file(const char *path, size_t *size)
{
    *size = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    long n = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    uint8_t *b = n >= 0 && fseek(f, 0, SEEK_SET) == 0 ? (uint8_t *)malloc(n > 0 ? (size_t)n : 1) : NULL;
    if (b && fread(b, 1, (size_t)n, f) != (size_t)n) {
        free(b);
        b = NULL;
    }
    fclose(f);
    if (b) *size = (size_t)n;
    return b;
}

#endif
