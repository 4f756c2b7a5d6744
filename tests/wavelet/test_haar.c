/* The Haar transform against a double-precision reference that projects each face onto the
 * explicit orthonormal basis functions: exactness on known signals, accuracy, round trips,
 * batching, the buffer and host APIs, argument errors and work-group-size independence. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "wl_test.h"

static wl_context ctx;

/* Reference: coefficient = <face, basis function>. A basis function of band size h spans
 * s = n / h texels per side with values +-1/s (the scaling function: +1/n over the face). */
static void ref_forward_face(unsigned n, const double *x, double *c)
{
    double sum = 0;
    for (unsigned i = 0; i < n * n; i++) sum += x[i];
    c[0] = sum / n;
    for (unsigned h = 1; h < n; h *= 2) {
        unsigned s = n / h, half = s / 2;
        for (unsigned by = 0; by < h; by++)
            for (unsigned bx = 0; bx < h; bx++) {
                double hs = 0, vs = 0, ds = 0;
                for (unsigned v = 0; v < s; v++)
                    for (unsigned u = 0; u < s; u++) {
                        double t = x[(by * s + v) * n + bx * s + u];
                        double sx = u < half ? 1 : -1, sy = v < half ? 1 : -1;
                        hs += sx * t;
                        vs += sy * t;
                        ds += sx * sy * t;
                    }
                c[by * n + bx + h] = hs / s;
                c[(by + h) * n + bx] = vs / s;
                c[(by + h) * n + bx + h] = ds / s;
            }
    }
}

static void ref_forward(unsigned n, size_t count, const float *x, double *c)
{
    size_t nn = (size_t)n * n;
    double *face = malloc(nn * sizeof *face);
    for (size_t f = 0; f < count * 6; f++) {
        for (size_t i = 0; i < nn; i++) face[i] = x[f * nn + i];
        ref_forward_face(n, face, c + f * nn);
    }
    free(face);
}

static float *random_signals(unsigned n, size_t count, unsigned long long seed)
{
    size_t total = count * 6 * n * n;
    float *x = malloc(total * sizeof *x);
    unsigned long long st = seed;
    for (size_t i = 0; i < total; i++) x[i] = (float)(4.0 * wl_test_rand(&st) - 1.0);
    return x;
}

static double norm_sq(const float *x, size_t len)
{
    double s = 0;
    for (size_t i = 0; i < len; i++) s += (double)x[i] * x[i];
    return s;
}

/* Worst, over the signals, of ||a - b|| / ||b||. */
static double worst_rel_err_d(unsigned n, size_t count, const float *a, const double *b)
{
    size_t len = 6 * (size_t)n * n;
    double worst = 0;
    for (size_t s = 0; s < count; s++) {
        double e = 0, r = 0;
        for (size_t i = 0; i < len; i++) {
            double d = a[s * len + i] - b[s * len + i];
            e += d * d;
            r += b[s * len + i] * b[s * len + i];
        }
        double rel = r > 0 ? sqrt(e / r) : sqrt(e);
        if (rel > worst) worst = rel;
    }
    return worst;
}

static double worst_rel_err_f(unsigned n, size_t count, const float *a, const float *b)
{
    size_t len = count * 6 * (size_t)n * n;
    double *bd = malloc(len * sizeof *bd);
    for (size_t i = 0; i < len; i++) bd[i] = b[i];
    double w = worst_rel_err_d(n, count, a, bd);
    free(bd);
    return w;
}

/* Forward through the buffer API (the path benchmarks use). */
static void forward_buffer(wl_context c, unsigned n, size_t count, const float *x, float *out)
{
    size_t bytes = count * 6 * (size_t)n * n * sizeof(float);
    wl_buffer in, o;
    CHECK_OK(c, wl_buffer_create(c, bytes, &in));
    CHECK_OK(c, wl_buffer_create(c, bytes, &o));
    CHECK_OK(c, wl_buffer_write(in, 0, bytes, x));
    CHECK_OK(c, wl_haar_forward_buffer(c, n, count, in, o));
    CHECK_OK(c, wl_buffer_read(o, 0, bytes, out));
    wl_buffer_release(in);
    wl_buffer_release(o);
}

/* Accuracy against the reference, round trip and Parseval for one size and batch. */
static void check_accuracy(unsigned n, size_t count, unsigned long long seed)
{
    size_t len = count * 6 * (size_t)n * n;
    float *x = random_signals(n, count, seed);
    float *c = malloc(len * sizeof *c);
    double *ref = malloc(len * sizeof *ref);
    forward_buffer(ctx, n, count, x, c);
    ref_forward(n, count, x, ref);
    double fe = worst_rel_err_d(n, count, c, ref);
    if (fe > 1e-6) fprintf(stderr, "forward n=%u count=%zu: rel err %.3g\n", n, count, fe);
    CHECK(fe <= 1e-6);

    size_t sl = 6 * (size_t)n * n;
    for (size_t s = 0; s < count; s++) {
        double ex = norm_sq(x + s * sl, sl), ec = norm_sq(c + s * sl, sl);
        CHECK(fabs(ec - ex) <= 2e-6 * ex); /* Parseval: the basis is orthonormal */
    }

    /* In-place host API round trip. */
    float *y = malloc(len * sizeof *y);
    memcpy(y, c, len * sizeof *y);
    CHECK_OK(ctx, wl_haar_inverse(ctx, n, count, y));
    double re = worst_rel_err_f(n, count, y, x);
    if (re > 1e-6) fprintf(stderr, "round trip n=%u count=%zu: rel err %.3g\n", n, count, re);
    CHECK(re <= 1e-6);

    /* The inverse alone, from exact coefficients. */
    for (size_t i = 0; i < len; i++) y[i] = (float)ref[i];
    CHECK_OK(ctx, wl_haar_inverse(ctx, n, count, y));
    CHECK(worst_rel_err_f(n, count, y, x) <= 1e-6);

    /* The host forward agrees bit for bit with the buffer forward. */
    memcpy(y, x, len * sizeof *y);
    CHECK_OK(ctx, wl_haar_forward(ctx, n, count, y));
    CHECK(memcmp(y, c, len * sizeof *y) == 0);
    free(x);
    free(c);
    free(ref);
    free(y);
}

/* A lit texel touches exactly one coefficient per band and the scaling coefficient, with
 * values +-1/s (s the support side), all exact in float. */
static void test_single_texel(unsigned n, unsigned face, unsigned ty, unsigned tx)
{
    size_t nn = (size_t)n * n, len = 6 * nn;
    float *x = calloc(len, sizeof *x);
    x[face * nn + ty * n + tx] = 1.0f;
    CHECK_OK(ctx, wl_haar_forward(ctx, n, 1, x));
    float *want = calloc(len, sizeof *want);
    float *wf = want + face * nn;
    wf[0] = 1.0f / n;
    for (unsigned h = 1; h < n; h *= 2) {
        unsigned s = n / h, by = ty / s, bx = tx / s;
        float sx = (tx % s) < s / 2 ? 1.0f : -1.0f, sy = (ty % s) < s / 2 ? 1.0f : -1.0f;
        wf[by * n + bx + h] = sx / s;
        wf[(by + h) * n + bx] = sy / s;
        wf[(by + h) * n + bx + h] = sx * sy / s;
    }
    size_t nonzero = 0, wrong = 0;
    for (size_t i = 0; i < len; i++) {
        nonzero += x[i] != 0.0f;
        wrong += x[i] != want[i];
    }
    unsigned levels = 0;
    for (unsigned v = n; v > 1; v >>= 1) levels++;
    CHECK(nonzero == 3 * levels + 1);
    CHECK(wrong == 0);
    free(x);
    free(want);
}

/* Face f filled with the constant f + 1: only the scaling coefficients, equal to value * n. */
static void test_constant(unsigned n)
{
    size_t nn = (size_t)n * n, len = 6 * nn;
    float *x = malloc(len * sizeof *x);
    for (size_t i = 0; i < len; i++) x[i] = (float)(i / nn + 1);
    CHECK_OK(ctx, wl_haar_forward(ctx, n, 1, x));
    size_t wrong = 0;
    for (size_t i = 0; i < len; i++) {
        float want = i % nn == 0 ? (float)((i / nn + 1) * n) : 0.0f;
        wrong += x[i] != want;
    }
    CHECK(wrong == 0);
    free(x);
}

/* The finest checkerboard +-v lives only in the finest diagonal band, as 2 v. */
static void test_checkerboard(unsigned n)
{
    size_t nn = (size_t)n * n, len = 6 * nn;
    float *x = malloc(len * sizeof *x);
    for (size_t i = 0; i < len; i++) {
        unsigned y = (unsigned)(i % nn / n), xx = (unsigned)(i % n);
        x[i] = ((xx + y) & 1) ? -0.75f : 0.75f;
    }
    CHECK_OK(ctx, wl_haar_forward(ctx, n, 1, x));
    size_t wrong = 0, h = n / 2;
    for (size_t i = 0; i < len; i++) {
        size_t y = i % nn / n, xx = i % n;
        float want = (y >= h && xx >= h) ? 1.5f : 0.0f;
        wrong += x[i] != want;
    }
    CHECK(wrong == 0);
    free(x);
}

static void test_n1(void)
{
    float x[12];
    for (int i = 0; i < 12; i++) x[i] = (float)i - 3.5f;
    float y[12];
    memcpy(y, x, sizeof y);
    CHECK_OK(ctx, wl_haar_forward(ctx, 1, 2, y));
    CHECK(memcmp(x, y, sizeof x) == 0); /* one texel per face: its own scaling coefficient */
    CHECK_OK(ctx, wl_haar_inverse(ctx, 1, 2, y));
    CHECK(memcmp(x, y, sizeof x) == 0);
}

static void test_buffer_api(void)
{
    const unsigned n = 16;
    const size_t count = 5, len = count * 6 * n * n, bytes = len * sizeof(float);
    float *x = random_signals(n, count, 77);
    float *c = malloc(bytes), *y = malloc(bytes), *again = malloc(bytes);
    wl_buffer a, b, d;
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &a));
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &b));
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes, &d));
    CHECK_OK(ctx, wl_buffer_write(a, 0, bytes, x));
    CHECK_OK(ctx, wl_haar_forward_buffer(ctx, n, count, a, b));
    CHECK_OK(ctx, wl_haar_inverse_buffer(ctx, n, count, b, d));
    CHECK_OK(ctx, wl_finish(ctx));
    CHECK_OK(ctx, wl_buffer_read(a, 0, bytes, again));
    CHECK(memcmp(again, x, bytes) == 0); /* out of place: the input is left unchanged */
    CHECK_OK(ctx, wl_buffer_read(b, 0, bytes, c));
    CHECK_OK(ctx, wl_buffer_read(d, 0, bytes, y));
    CHECK(worst_rel_err_f(n, count, y, x) <= 1e-6);
    memcpy(y, x, bytes);
    CHECK_OK(ctx, wl_haar_forward(ctx, n, count, y));
    CHECK(memcmp(y, c, bytes) == 0);

    /* A buffer bigger than needed, and fewer signals than it holds: only count are touched. */
    float sentinel = 12345.0f;
    wl_buffer big;
    CHECK_OK(ctx, wl_buffer_create(ctx, bytes + 6 * n * n * sizeof(float), &big));
    CHECK_OK(ctx, wl_buffer_write(big, bytes, sizeof sentinel, &sentinel));
    CHECK_OK(ctx, wl_haar_forward_buffer(ctx, n, count, a, big));
    float got = 0;
    CHECK_OK(ctx, wl_buffer_read(big, bytes, sizeof got, &got));
    CHECK(got == sentinel);
    CHECK_OK(ctx, wl_buffer_read(big, 0, bytes, again));
    CHECK(memcmp(again, c, bytes) == 0);
    wl_buffer_release(big);

    /* Errors. */
    CHECK_ERR(ctx, wl_haar_forward_buffer(ctx, n, count + 1, a, b), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "bytes") != NULL);
    CHECK_ERR(ctx, wl_haar_inverse_buffer(ctx, 32, count, a, b), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_buffer(ctx, n, count, a, a), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_buffer(ctx, n, count, NULL, b), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward_buffer(ctx, 12, count, a, b), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "12") != NULL);
    CHECK_ERR(ctx, wl_haar_forward_buffer(NULL, n, count, a, b), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_haar_forward_buffer(ctx, n, 0, a, b)); /* nothing to do */
    CHECK_OK(ctx, wl_buffer_read(b, 0, bytes, again));
    CHECK(memcmp(again, c, bytes) == 0);

    /* A buffer of another context. */
    wl_context other = wl_test_context();
    wl_buffer foreign;
    CHECK_OK(other, wl_buffer_create(other, bytes, &foreign));
    CHECK_ERR(ctx, wl_haar_forward_buffer(ctx, n, count, foreign, b), WL_ERROR_INVALID_ARGUMENT);
    wl_buffer_release(foreign);
    wl_context_release(other);

    wl_buffer_release(a);
    wl_buffer_release(b);
    wl_buffer_release(d);
    free(x);
    free(c);
    free(y);
    free(again);
}

static void test_host_errors(void)
{
    float x[6 * 4];
    memset(x, 0, sizeof x);
    CHECK_ERR(ctx, wl_haar_forward(ctx, 0, 1, x), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward(ctx, 3, 1, x), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward(ctx, 1024, 1, x), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_inverse(ctx, 6, 1, x), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward(ctx, 2, 1, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_haar_forward(NULL, 2, 1, x), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_haar_forward(ctx, 2, 0, NULL));
    CHECK_ERR(ctx, wl_haar_forward(ctx, 0, 0, NULL), WL_ERROR_INVALID_ARGUMENT);
}

/* The same bits whatever the work-group size (each tile is one work-item's). */
static void test_group_size_independence(void)
{
    static const char *sizes[] = {"1", "7", "64"};
    const unsigned ns[] = {2, 8, 32, 128};
    for (unsigned t = 0; t < sizeof ns / sizeof ns[0]; t++) {
        unsigned n = ns[t];
        size_t count = n >= 128 ? 3 : 13, len = count * 6 * (size_t)n * n;
        float *x = random_signals(n, count, 1000 + n);
        float *base = malloc(len * sizeof *base), *got = malloc(len * sizeof *got);
        float *ibase = malloc(len * sizeof *ibase), *igot = malloc(len * sizeof *igot);
        unsetenv("WAVELIGHT_LOCAL_SIZE");
        forward_buffer(ctx, n, count, x, base);
        memcpy(ibase, x, len * sizeof *ibase);
        CHECK_OK(ctx, wl_haar_inverse(ctx, n, count, ibase));
        for (unsigned i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
            setenv("WAVELIGHT_LOCAL_SIZE", sizes[i], 1);
            wl_context c = wl_test_context();
            forward_buffer(c, n, count, x, got);
            memcpy(igot, x, len * sizeof *igot);
            CHECK_OK(c, wl_haar_inverse(c, n, count, igot));
            if (memcmp(got, base, len * sizeof *got) != 0 ||
                memcmp(igot, ibase, len * sizeof *igot) != 0) {
                fprintf(stderr, "n=%u: results differ with WAVELIGHT_LOCAL_SIZE=%s\n", n, sizes[i]);
                wl_test_failures++;
            }
            wl_context_release(c);
        }
        unsetenv("WAVELIGHT_LOCAL_SIZE");
        free(x);
        free(base);
        free(got);
        free(ibase);
        free(igot);
    }
}

static void test_support_area(void)
{
    CHECK(wl_haar_support_area(64, 0) == 1.0);
    CHECK(wl_haar_support_area(64, 3 * 64 * 64) == 1.0); /* scaling coefficient of face 3 */
    CHECK(wl_haar_support_area(64, 1) == 1.0);           /* band h = 1 spans the face */
    CHECK(wl_haar_support_area(64, 64) == 1.0);
    CHECK(wl_haar_support_area(64, 65) == 1.0);
    CHECK(wl_haar_support_area(64, 2) == 0.25);          /* h = 2 */
    CHECK(wl_haar_support_area(64, 3 * 64 + 2) == 0.25);
    CHECK(wl_haar_support_area(64, 63 * 64 + 63) == 1.0 / (32.0 * 32.0)); /* finest: 2x2 texels */
    CHECK(wl_haar_support_area(64, 5 * 64 * 64 + 40 * 64 + 3) == 1.0 / (32.0 * 32.0));
    CHECK(wl_haar_support_area(64, 20 * 64 + 9) == 1.0 / 256.0); /* h = 16 */
    CHECK(wl_haar_support_area(1, 5) == 1.0);
    /* Areas times texel counts add up: each band of size h covers the face h^2 times, thrice. */
    unsigned n = 32;
    double total = 0;
    for (uint32_t i = 0; i < n * n; i++) total += wl_haar_support_area(n, i);
    CHECK_NEAR(total, 1.0 + 3.0 * 5, 1e-12);
    CHECK(wl_haar_support_area(64, 6 * 64 * 64) == 0.0); /* out of range */
    CHECK(wl_haar_support_area(48, 0) == 0.0);           /* not a cube size */
}

int main(void)
{
    ctx = wl_test_context();
    test_support_area();
    test_n1();
    for (unsigned n = 2; n <= 64; n *= 2) {
        test_single_texel(n, 2, n - 1, n / 3);
        test_constant(n);
        test_checkerboard(n);
    }
    test_single_texel(512, 4, 301, 77);
    test_constant(256);
    test_checkerboard(512);
    for (unsigned n = 1; n <= 256; n *= 2) check_accuracy(n, n <= 32 ? 7 : 3, 100 + n);
    check_accuracy(512, 2, 9);
    check_accuracy(16, 501, 5);  /* a large, odd batch */
    check_accuracy(32, 129, 6);
    check_accuracy(128, 1, 8);   /* three passes, one signal */
    test_buffer_api();
    test_host_errors();
    test_group_size_independence();
    wl_context_release(ctx);
    return wl_test_finish("test_haar");
}
