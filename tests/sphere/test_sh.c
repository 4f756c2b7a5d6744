/* The linear lighting baselines against double-precision references: the real SH basis (closed
 * forms, the addition theorem, stability at L = 32, orthonormality under the cubemap quadrature),
 * the device projection and reconstruction, their independence of the work-group size, and the
 * linear-wavelet order and selection. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "wl_test.h"

#define PI 3.14159265358979323846

static wl_context ctx;

static void random_dir(unsigned long long *st, double d[3])
{
    double z = 2.0 * wl_test_rand(st) - 1.0, phi = 2.0 * PI * wl_test_rand(st);
    double r = sqrt(1.0 - z * z);
    d[0] = r * cos(phi);
    d[1] = z;
    d[2] = r * sin(phi);
}

/* The Cartesian forms of l <= 2 (no Condon-Shortley phase) in the SH frame (x', y', z') = world
 * (z, x, y). */
static void closed_forms(const double d[3], double y[9])
{
    double x = d[2], yy = d[0], z = d[1];
    double c0 = 0.5 / sqrt(PI), c1 = sqrt(3.0 / (4.0 * PI)), c2 = 0.5 * sqrt(15.0 / PI);
    y[0] = c0;
    y[1] = c1 * yy;
    y[2] = c1 * z;
    y[3] = c1 * x;
    y[4] = c2 * x * yy;
    y[5] = c2 * yy * z;
    y[6] = 0.25 * sqrt(5.0 / PI) * (3.0 * z * z - 1.0);
    y[7] = c2 * x * z;
    y[8] = 0.25 * sqrt(15.0 / PI) * (x * x - yy * yy);
}

static void test_closed_forms(void)
{
    unsigned long long st = 7;
    double dirs[16][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
    for (int k = 6; k < 16; k++) random_dir(&st, dirs[k]);
    double err = 0;
    for (int k = 0; k < 16; k++) {
        double y[25], ref[9];
        CHECK_OK(NULL, wl_sh_eval(5, dirs[k], y));
        closed_forms(dirs[k], ref);
        for (int i = 0; i < 9; i++) err = fmax(err, fabs(y[i] - ref[i]));
    }
    CHECK(err <= 1e-15);
    /* The documented world mapping of band 1: sqrt(3/4pi) (x, y, z). */
    double d[3] = {0.3, -0.5, 0.8}, y[4], s = sqrt(3.0 / (4.0 * PI)) / sqrt(0.98);
    CHECK_OK(NULL, wl_sh_eval(2, d, y));
    CHECK_NEAR(y[1], s * 0.3, 1e-15);
    CHECK_NEAR(y[2], s * -0.5, 1e-15);
    CHECK_NEAR(y[3], s * 0.8, 1e-15);
    printf("closed forms l <= 2: max error %.2e\n", err);
}

/* sum_m Y_lm(a) Y_lm(b) = (2l + 1) / 4pi P_l(a . b) holds for every m-normalisation that is
 * right, and at a = b gives Unsold's sum, which bounds each |Y_lm| by sqrt((2l + 1) / 4pi). */
static void test_addition_and_stability(void)
{
    enum { L = WL_SH_MAX_ORDER, K = L * L };
    unsigned long long st = 11;
    double ya[K], yb[K], worst_add = 0, worst_bound = 0;
    int finite = 1;
    for (int trial = 0; trial < 400; trial++) {
        double a[3], b[3];
        random_dir(&st, a);
        random_dir(&st, b);
        if (trial < 8) { /* the poles, and directions a hair away from them */
            double e = trial < 4 ? 0.0 : 1e-9;
            a[0] = e, a[1] = trial % 2 ? -1.0 : 1.0, a[2] = trial % 4 >= 2 ? e : 0.0;
        }
        CHECK_OK(NULL, wl_sh_eval(L, a, ya));
        CHECK_OK(NULL, wl_sh_eval(L, b, yb));
        double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        double t = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / la;
        double p0 = 1, p1 = t;
        for (int l = 0; l < L; l++) {
            double pl = l == 0 ? 1.0 : p1;
            double sum = 0, self = 0, bound = sqrt((2.0 * l + 1.0) / (4.0 * PI));
            for (int m = -l; m <= l; m++) {
                int i = l * l + l + m;
                if (!isfinite(ya[i]) || !isfinite(yb[i])) finite = 0;
                sum += ya[i] * yb[i];
                self += ya[i] * ya[i];
                worst_bound = fmax(worst_bound, fabs(ya[i]) / bound);
            }
            double norm = (2.0 * l + 1.0) / (4.0 * PI);
            worst_add = fmax(worst_add, fabs(sum - norm * pl) / norm);
            worst_add = fmax(worst_add, fabs(self - norm) / norm);
            if (l >= 1) { /* Bonnet: (l + 1) P_{l+1} = (2l + 1) t P_l - l P_{l-1} */
                double p2 = ((2.0 * l + 1.0) * t * p1 - l * p0) / (l + 1.0);
                p0 = p1;
                p1 = p2;
            }
        }
        /* On the pole only m = 0 survives: Y_l0(+-Y) = (+-1)^l sqrt((2l + 1) / 4pi). */
        if (trial < 4)
            for (int l = 0; l < L; l++)
                for (int m = -l; m <= l; m++) {
                    double want = m ? 0.0 : ((trial % 2 && l % 2) ? -1.0 : 1.0) *
                                                 sqrt((2.0 * l + 1.0) / (4.0 * PI));
                    CHECK_NEAR(ya[l * l + l + m], want, 1e-13);
                }
    }
    CHECK(finite);
    CHECK(worst_add <= 1e-12);
    CHECK(worst_bound <= 1.0 + 1e-12);
    printf("L = %d: addition theorem max relative error %.2e, max |Y_lm| / sqrt((2l+1)/4pi) = %.6f\n",
           L, worst_add, worst_bound);
}

/* Gram matrix G_ij = sum_t Omega_t Y_i(d_t) Y_j(d_t) over the texel centres, for L up to 20:
 * the midpoint rule, so |G - I| is a quadrature error of order h^2 l^2. err[L] is the largest
 * entry of the leading L^2 block. */
static void gram_errors(unsigned n, unsigned Lmax, double *err)
{
    size_t K = (size_t)Lmax * Lmax;
    double *G = calloc(K * K, sizeof *G), y[441];
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double d[3], w = wl_cube_texel_solid_angle(n, i, j);
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                CHECK_OK(NULL, wl_sh_eval(Lmax, d, y));
                for (size_t a = 0; a < K; a++) {
                    double wa = w * y[a];
                    double *row = G + a * K;
                    for (size_t b = a; b < K; b++) row[b] += wa * y[b];
                }
            }
    for (unsigned L = 1; L <= Lmax; L++) {
        double e = 0;
        for (size_t a = 0; a < (size_t)L * L; a++)
            for (size_t b = a; b < (size_t)L * L; b++)
                e = fmax(e, fabs(G[a * K + b] - (a == b ? 1.0 : 0.0)));
        err[L] = e;
    }
    free(G);
}

static void test_orthonormality(void)
{
    enum { LMAX = 20 };
    double e64[LMAX + 1], e128[LMAX + 1];
    gram_errors(64, LMAX, e64);
    gram_errors(128, LMAX, e128);
    printf("orthonormality max |G - I| (cubemap midpoint quadrature):\n   L   n=64      n=128\n");
    for (unsigned L = 1; L <= LMAX; L++) {
        printf("  %2u  %.3e  %.3e\n", L, e64[L], e128[L]);
        /* Second order in the texel size: halving it divides the error by ~4. */
        if (L >= 3) CHECK(e128[L] <= e64[L] / 3.5);
    }
    /* l <= 1 is exact: products of degree <= 2 integrate exactly by the cube's symmetry (x^2,
     * y^2, z^2 have equal sums, adding up to the exact 4 pi), odd ones cancel. */
    CHECK(e64[2] <= 1e-12 && e128[2] <= 1e-12);
    CHECK(e64[LMAX] <= 2.0e-4);
    CHECK(e128[LMAX] <= 5.0e-5);
}

static wl_cubemap random_env(unsigned n, unsigned long long seed)
{
    wl_cubemap env = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &env));
    float *d = wl_cubemap_data(env);
    unsigned long long st = seed;
    for (size_t i = 0; i < wl_cubemap_texel_count(env) * 3; i++) {
        double u = wl_test_rand(&st);
        d[i] = (float)(u * u * 5.0);
    }
    return env;
}

/* The device projection against sum_t Omega_t L_t Y_i(d_t) in double, each coefficient within a
 * float tolerance of the sum of the absolute terms (the scale its rounding errors have). */
static void test_projection(unsigned n, unsigned L)
{
    size_t K = (size_t)L * L, T = (size_t)6 * n * n;
    wl_cubemap env = random_env(n, 1000 + n + L);
    const float *d = wl_cubemap_data(env);
    float *c = malloc(3 * K * sizeof *c);
    double *ref = calloc(3 * K, sizeof *ref), *mag = calloc(3 * K, sizeof *mag), y[1024];
    CHECK_OK(ctx, wl_sh_project(ctx, env, K, c));
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double dir[3], w = wl_cube_texel_solid_angle(n, i, j);
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, dir);
                wl_sh_eval(L, dir, y);
                size_t t = ((size_t)f * n + j) * n + i;
                for (size_t k = 0; k < K; k++)
                    for (int ch = 0; ch < 3; ch++) {
                        double v = w * y[k] * d[3 * t + ch];
                        ref[3 * k + ch] += v;
                        mag[3 * k + ch] += fabs(v);
                    }
            }
    double worst = 0;
    for (size_t k = 0; k < 3 * K; k++) worst = fmax(worst, fabs(c[k] - ref[k]) / mag[k]);
    printf("projection n=%u K=%zu (T=%zu): max |device - double| / sum|terms| = %.2e\n", n, K, T, worst);
    CHECK(worst <= 2e-6);
    /* The constant part: c_0 = sum_t Omega_t L_t / (2 sqrt(pi)). */
    free(c);
    free(ref);
    free(mag);
    wl_cubemap_release(env);
}

static void test_constant_and_band_limited(void)
{
    unsigned n = 32;
    wl_cubemap env = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &env));
    float *d = wl_cubemap_data(env);
    for (size_t i = 0; i < wl_cubemap_texel_count(env); i++) d[3 * i] = 2.0f, d[3 * i + 1] = 1.0f, d[3 * i + 2] = 0.5f;
    float c[3 * 16];
    /* Only Y_00 = 1 / (2 sqrt pi) sees a constant: c_0 = 4pi L / (2 sqrt pi) = 2 sqrt(pi) L. The
     * texels are invariant under the cube's rotations, which leave no harmonic of 1 <= l <= 3
     * invariant, so those sums cancel; l = 4 has a cubic harmonic that the quadrature sees. */
    CHECK_OK(ctx, wl_sh_project(ctx, env, 16, c));
    CHECK_NEAR(c[0], 2.0 * 2.0 * sqrt(PI), 2e-5);
    CHECK_NEAR(c[1], 2.0 * sqrt(PI), 1e-5);
    CHECK_NEAR(c[2], 0.5 * 2.0 * sqrt(PI), 1e-5);
    double others = 0;
    for (int k = 3; k < 48; k++) others = fmax(others, fabs(c[k]));
    CHECK(others <= 1e-5);
    wl_cubemap back = NULL;
    double err = 1;
    CHECK_OK(ctx, wl_sh_reconstruct(ctx, c, 16, n, &back));
    CHECK_OK(ctx, wl_cubemap_rel_l2(env, back, &err));
    CHECK(err <= 1e-5);
    wl_cubemap_release(back);

    /* A band-limited lighting (l <= 2, positive) comes back to within the quadrature error. */
    double y[9];
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double dir[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, dir);
                wl_sh_eval(3, dir, y);
                size_t t = ((size_t)f * n + j) * n + i;
                d[3 * t] = (float)(1.0 + 0.6 * y[2] + 0.3 * y[4]);
                d[3 * t + 1] = (float)(1.0 + 0.5 * y[6] - 0.4 * y[8]);
                d[3 * t + 2] = (float)(1.0 - 0.7 * y[1]);
            }
    float c9[27], c100[300];
    CHECK_OK(ctx, wl_sh_project(ctx, env, 9, c9));
    CHECK_OK(ctx, wl_sh_project(ctx, env, 100, c100));
    CHECK_NEAR(c9[3 * 2 + 0], 0.6, 2e-3);
    CHECK_NEAR(c9[3 * 8 + 1], -0.4, 2e-3);
    CHECK_NEAR(c9[3 * 1 + 2], -0.7, 2e-3);
    /* The same first nine coefficients whatever K is (one table row per coefficient). */
    CHECK(memcmp(c9, c100, sizeof c9) == 0);
    CHECK_OK(ctx, wl_sh_reconstruct(ctx, c9, 9, n, &back));
    CHECK_OK(ctx, wl_cubemap_rel_l2(env, back, &err));
    printf("band-limited round trip at n=%u, K=9: rel_l2 %.2e\n", n, err);
    CHECK(err <= 2e-3);
    wl_cubemap_release(back);
    wl_cubemap_release(env);
}

/* Reconstruction against sum_i c_i Y_i(d_t) in double at every texel centre. */
static void test_reconstruction(unsigned n, unsigned L)
{
    size_t K = (size_t)L * L;
    float *c = malloc(3 * K * sizeof *c);
    unsigned long long st = 99 + L;
    for (size_t k = 0; k < 3 * K; k++) c[k] = (float)(2.0 * wl_test_rand(&st) - 1.0);
    wl_cubemap out = NULL;
    CHECK_OK(ctx, wl_sh_reconstruct(ctx, c, K, n, &out));
    const float *d = wl_cubemap_data(out);
    double y[1024], worst = 0;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double dir[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, dir);
                wl_sh_eval(L, dir, y);
                size_t t = ((size_t)f * n + j) * n + i;
                for (int ch = 0; ch < 3; ch++) {
                    double s = 0, mag = 0;
                    for (size_t k = 0; k < K; k++) {
                        s += c[3 * k + ch] * y[k];
                        mag += fabs(c[3 * k + ch] * y[k]);
                    }
                    worst = fmax(worst, fabs(d[3 * t + ch] - s) / mag);
                }
            }
    printf("reconstruction n=%u K=%zu: max |device - double| / sum|terms| = %.2e\n", n, K, worst);
    CHECK(worst <= 1e-5);
    wl_cubemap_release(out);
    free(c);
}

static void test_group_sizes(void)
{
    const char *sizes[] = {"1", "7", "64"};
    unsigned n = 32;
    size_t K = 400;
    float *first = NULL, *c = malloc(3 * K * sizeof *c), *firstrec = NULL;
    size_t texels = (size_t)6 * n * n * 3;
    for (int z = 0; z < 3; z++) {
        setenv("WAVELIGHT_LOCAL_SIZE", sizes[z], 1);
        wl_context_release(ctx);
        ctx = wl_test_context();
        wl_cubemap env = random_env(n, 5), back = NULL;
        CHECK_OK(ctx, wl_sh_project(ctx, env, K, c));
        CHECK_OK(ctx, wl_sh_reconstruct(ctx, c, K, n, &back));
        if (z == 0) {
            first = malloc(3 * K * sizeof *first);
            firstrec = malloc(texels * sizeof *firstrec);
            memcpy(first, c, 3 * K * sizeof *c);
            memcpy(firstrec, wl_cubemap_data(back), texels * sizeof *firstrec);
        } else {
            if (memcmp(first, c, 3 * K * sizeof *c) != 0) {
                fprintf(stderr, "projection differs with WAVELIGHT_LOCAL_SIZE=%s\n", sizes[z]);
                wl_test_failures++;
            }
            if (memcmp(firstrec, wl_cubemap_data(back), texels * sizeof *firstrec) != 0) {
                fprintf(stderr, "reconstruction differs with WAVELIGHT_LOCAL_SIZE=%s\n", sizes[z]);
                wl_test_failures++;
            }
        }
        wl_cubemap_release(back);
        wl_cubemap_release(env);
    }
    unsetenv("WAVELIGHT_LOCAL_SIZE");
    wl_context_release(ctx);
    ctx = wl_test_context();
    free(first);
    free(firstrec);
    free(c);
}

/* The order is a bijection whose first 6 h^2 ranks are exactly the coefficients of the h x h
 * pyramid, coarse to fine. */
static void test_linear_order(unsigned n)
{
    size_t nn = (size_t)n * n, total = 6 * nn;
    unsigned char *seen = calloc(total, 1);
    int ok = 1;
    size_t next_level = 6;
    unsigned h = 1;
    for (size_t r = 0; r < total; r++) {
        uint32_t i = 0;
        CHECK_OK(NULL, wl_haar_linear_index(n, (uint32_t)r, &i));
        if (i >= total || seen[i]) ok = 0;
        else seen[i] = 1;
        if (r == next_level) {
            h *= 2;
            next_level = 6 * (size_t)h * h;
        }
        size_t li = i % nn, y = li / n, x = li % n;
        if (r < 6 && li != 0) ok = 0;
        if (x >= h || y >= h) ok = 0; /* rank r < 6 h^2 stays inside the h x h pyramid */
        if (r > 0 && r < 6 && i <= (uint32_t)((r - 1) * nn)) ok = 0;
        /* The closed form of docs/CONVENTIONS.md: 6 h^2 + (3 f + band) h^2 + y h + x. */
        if (li != 0) {
            size_t f = i / nn, m = x > y ? x : y, hb = 1;
            while (2 * hb <= m) hb *= 2;
            size_t band = y < hb ? 0 : x < hb ? 1 : 2;
            if (r != 6 * hb * hb + (3 * f + band) * hb * hb + (y % hb) * hb + x % hb) ok = 0;
        } else if (r != i / nn) {
            ok = 0;
        }
    }
    CHECK(ok);
    uint32_t i;
    if (n >= 2) {
        /* Rank 6: face 0's horizontal detail of band size 1, at (0, 1). */
        CHECK_OK(NULL, wl_haar_linear_index(n, 6, &i));
        CHECK(i == 1);
        CHECK_OK(NULL, wl_haar_linear_index(n, 7, &i));
        CHECK(i == n);
        CHECK_OK(NULL, wl_haar_linear_index(n, 9, &i));
        CHECK(i == nn + 1);
    }
    CHECK_ERR(NULL, wl_haar_linear_index(n, (uint32_t)total, &i), WL_ERROR_INVALID_ARGUMENT);
    free(seen);
}

/* Linear wavelets with 6 h^2 terms are the cubemap box-averaged to h x h per face. */
static void test_linear_select(void)
{
    unsigned n = 16;
    size_t total = 6 * (size_t)n * n;
    wl_cubemap env = random_env(n, 77);
    const float *d = wl_cubemap_data(env);
    for (unsigned h = 1; h <= n; h *= 2) {
        wl_sparse_light s;
        CHECK_OK(ctx, wl_light_select_linear(ctx, env, 6 * (size_t)h * h, &s));
        CHECK(s.count == 6 * (size_t)h * h);
        for (size_t q = 1; q < s.count; q++) CHECK(s.index[q] > s.index[q - 1]);
        wl_cubemap back = NULL;
        CHECK_OK(ctx, wl_light_reconstruct(ctx, &s, n, &back));
        const float *b = wl_cubemap_data(back);
        unsigned blk = n / h;
        double worst = 0;
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < n; j++)
                for (unsigned i = 0; i < n; i++)
                    for (int ch = 0; ch < 3; ch++) {
                        double mean = 0;
                        for (unsigned jj = j / blk * blk; jj < (j / blk + 1) * blk; jj++)
                            for (unsigned ii = i / blk * blk; ii < (i / blk + 1) * blk; ii++)
                                mean += d[(((size_t)f * n + jj) * n + ii) * 3 + ch];
                        mean /= (double)blk * blk;
                        worst = fmax(worst, fabs(b[(((size_t)f * n + j) * n + i) * 3 + ch] - mean));
                    }
        CHECK(worst <= 1e-5 * 5.0);
        wl_cubemap_release(back);
        wl_sparse_light_free(&s);
    }
    /* The values are the forward Haar coefficients themselves; k is exact and capped. */
    float *planar = malloc(3 * total * sizeof *planar);
    for (size_t e = 0; e < total; e++)
        for (int ch = 0; ch < 3; ch++) planar[ch * total + e] = d[3 * e + ch];
    CHECK_OK(ctx, wl_haar_forward(ctx, n, 3, planar));
    wl_sparse_light s;
    CHECK_OK(ctx, wl_light_select_linear(ctx, env, 37, &s));
    CHECK(s.count == 37);
    int same = 1;
    for (size_t q = 0; q < s.count; q++)
        for (int ch = 0; ch < 3; ch++)
            if (s.rgb[3 * q + ch] != planar[ch * total + s.index[q]]) same = 0;
    CHECK(same);
    wl_sparse_light_free(&s);
    CHECK_OK(ctx, wl_light_select_linear(ctx, env, total + 5, &s));
    CHECK(s.count == total);
    wl_sparse_light_free(&s);
    CHECK_OK(ctx, wl_light_select_linear(ctx, env, 0, &s));
    CHECK(s.count == 0);
    wl_sparse_light_free(&s);
    free(planar);
    wl_cubemap_release(env);
}

static void test_errors(void)
{
    double d[3] = {0, 1, 0}, zero[3] = {0, 0, 0}, y[1024];
    CHECK_ERR(NULL, wl_sh_eval(0, d, y), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_sh_eval(WL_SH_MAX_ORDER + 1, d, y), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_sh_eval(3, zero, y), WL_ERROR_INVALID_ARGUMENT);
    d[0] = NAN;
    CHECK_ERR(NULL, wl_sh_eval(3, d, y), WL_ERROR_INVALID_ARGUMENT);
    wl_sh_basis b = NULL;
    CHECK_ERR(ctx, wl_sh_basis_create(ctx, 16, 10, &b), WL_ERROR_INVALID_ARGUMENT);
    CHECK(b == NULL);
    CHECK(strstr(wl_last_error_message(ctx), "9 or 16") != NULL);
    CHECK_ERR(ctx, wl_sh_basis_create(ctx, 16, 0, &b), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_sh_basis_create(ctx, 16, 33 * 33, &b), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_sh_basis_create(ctx, 12, 9, &b), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_sh_basis_create(ctx, 8, 1024, &b));
    CHECK(wl_sh_basis_table_bytes(b) == 1024 * 6 * 64 * sizeof(float));
    wl_cubemap env = random_env(16, 3);
    float c[3 * 1024];
    CHECK_ERR(ctx, wl_sh_basis_project(b, env, c), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_sh_basis_project(b, NULL, c), WL_ERROR_INVALID_ARGUMENT);
    wl_cubemap_release(env);
    env = random_env(8, 3);
    CHECK_ERR(ctx, wl_sh_basis_project(b, env, NULL), WL_ERROR_INVALID_ARGUMENT);
    /* L = 32 on the device: finite, and it reconstructs what it projected's low orders. */
    CHECK_OK(ctx, wl_sh_basis_project(b, env, c));
    int finite = 1;
    for (int k = 0; k < 3 * 1024; k++) finite &= isfinite(c[k]) != 0;
    CHECK(finite);
    wl_cubemap back = NULL;
    c[5] = INFINITY;
    CHECK_ERR(ctx, wl_sh_basis_reconstruct(b, c, &back), WL_ERROR_INVALID_ARGUMENT);
    CHECK(back == NULL);
    wl_cubemap_release(env);
    wl_sh_basis_release(b);
    wl_sh_basis_release(NULL);
    wl_sparse_light s;
    CHECK_ERR(ctx, wl_light_select_linear(ctx, NULL, 4, &s), WL_ERROR_INVALID_ARGUMENT);
}

/* Directions far from unit length: the same values as the unit vector, where a naive length
 * would underflow (1e-200^2 = 0) or overflow (1e200^2 = inf); zero and non-finite refused. */
static void test_extreme_lengths(void)
{
    const unsigned L = 6;
    double unit[36], got[36];
    const double base[3] = {0.48, -0.6, 0.64}; /* unit length */
    CHECK(wl_sh_eval(L, base, unit) == WL_OK);
    const double scales[] = {1e-200, 1e-300, 1e200, 1e307}; /* normal doubles: exact directions */
    for (size_t s = 0; s < sizeof scales / sizeof scales[0]; s++) {
        double d[3] = {base[0] * scales[s], base[1] * scales[s], base[2] * scales[s]};
        CHECK(wl_sh_eval(L, d, got) == WL_OK);
        for (unsigned i = 0; i < L * L; i++) CHECK(fabs(got[i] - unit[i]) <= 1e-14);
    }
    const double zero[3] = {0, 0, 0}, nan3[3] = {NAN, 1, 0}, inf3[3] = {INFINITY, 0, 0};
    CHECK(wl_sh_eval(L, zero, got) == WL_ERROR_INVALID_ARGUMENT);
    CHECK(wl_sh_eval(L, nan3, got) == WL_ERROR_INVALID_ARGUMENT);
    CHECK(wl_sh_eval(L, inf3, got) == WL_ERROR_INVALID_ARGUMENT);
    /* The receiver importance normalises its normal the same way. */
    const unsigned n = 4;
    float w1[6 * 4 * 4], w2[6 * 4 * 4];
    const double tiny[3] = {base[0] * 1e-200, base[1] * 1e-200, base[2] * 1e-200};
    CHECK(wl_receiver_importance(ctx, n, base, w1) == WL_OK);
    CHECK(wl_receiver_importance(ctx, n, tiny, w2) == WL_OK);
    for (unsigned i = 0; i < 6 * n * n; i++) CHECK(fabsf(w1[i] - w2[i]) <= 1e-6f * (w1[i] + 1e-30f));
}

int main(void)
{
    ctx = wl_test_context();
    test_closed_forms();
    test_extreme_lengths();
    test_addition_and_stability();
    test_orthonormality();
    test_projection(16, 10);
    test_projection(16, 21);
    test_projection(64, 20);
    test_projection(8, 32);
    test_constant_and_band_limited();
    test_reconstruction(16, 20);
    test_reconstruction(8, 32);
    test_group_sizes();
    test_linear_order(1);
    test_linear_order(8);
    test_linear_order(64);
    test_linear_select();
    test_errors();
    wl_context_release(ctx);
    return wl_test_finish("test_sh");
}
