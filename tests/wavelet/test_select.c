/* Non-linear lighting selection against a scalar reference: the exact kept set (ties to the lower
 * index) and bitwise values for the three schemes, independence of the work-group size,
 * reconstruction (Parseval), and argument errors. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "wl_test.h"

static wl_context ctx;

/* Texels: random, or quantized to a few levels so that many priorities tie exactly. */
static wl_cubemap make_env(unsigned n, int quantized, unsigned long long seed)
{
    wl_cubemap env = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &env));
    float *d = wl_cubemap_data(env);
    size_t m = wl_cubemap_texel_count(env) * 3;
    unsigned long long st = seed;
    for (size_t i = 0; i < m; i++) {
        double u = wl_test_rand(&st);
        d[i] = quantized ? (float)floor(u * 4.0) : (float)(u * u * 10.0);
    }
    return env;
}

/* The float coefficients the device ranks: planar [3][N], through the public forward Haar. */
static float *coefficients(wl_cubemap env)
{
    unsigned n = wl_cubemap_size(env);
    size_t total = (size_t)6 * n * n;
    float *c = malloc(3 * total * sizeof *c);
    const float *d = wl_cubemap_data(env);
    for (size_t e = 0; e < total; e++)
        for (int ch = 0; ch < 3; ch++) c[ch * total + e] = d[3 * e + ch];
    CHECK_OK(ctx, wl_haar_forward(ctx, n, 3, c));
    return c;
}

typedef struct ranked {
    float p;
    uint32_t i;
} ranked;

static int by_priority(const void *a, const void *b)
{
    const ranked *x = a, *y = b;
    if (x->p != y->p) return x->p > y->p ? -1 : 1;
    return (x->i > y->i) - (x->i < y->i);
}

static int by_index(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

/* The priority key the library documents: the squared priority |c|^2 w^2 (same order as |c| w,
 * no square root), as ((r r + g g) + b b) * (w w) in IEEE single with one rounding per operation
 * (volatile keeps the compiler from fusing); -0 and NaN rank as 0, as on the device. */
static float priority(const float *c, size_t total, unsigned n, size_t i, wl_select_scheme s,
                      const float *w)
{
    volatile float r2 = c[i] * c[i];
    volatile float g2 = c[total + i] * c[total + i];
    volatile float b2 = c[2 * total + i] * c[2 * total + i];
    volatile float q = r2 + g2;
    q = q + b2;
    if (s == WL_SELECT_TRANSPORT) {
        volatile float w2 = w[i] * w[i];
        q = q * w2;
    }
    if (s == WL_SELECT_AREA) {
        double a = wl_haar_support_area(n, (uint32_t)i);
        q = q * (float)(a * a);
    }
    return q > 0.0f ? q : 0.0f;
}

/* Reference selection: full sort by (priority desc, index asc), the first k, by index. */
static size_t reference(const float *c, unsigned n, size_t k, wl_select_scheme s, const float *w,
                        uint32_t *idx_out)
{
    size_t total = (size_t)6 * n * n;
    ranked *r = malloc(total * sizeof *r);
    for (size_t i = 0; i < total; i++) {
        r[i].p = priority(c, total, n, i, s, w);
        r[i].i = (uint32_t)i;
    }
    qsort(r, total, sizeof *r, by_priority);
    size_t m = k < total ? k : total;
    for (size_t j = 0; j < m; j++) idx_out[j] = r[j].i;
    qsort(idx_out, m, sizeof *idx_out, by_index);
    free(r);
    return m;
}

/* Checks the kept set and its values bitwise against the reference; returns 0 if they differ. */
static int matches(const wl_sparse_light *got, const float *c, unsigned n, size_t k,
                   wl_select_scheme s, const float *w, const char *what)
{
    size_t total = (size_t)6 * n * n;
    uint32_t *want = malloc((total + 1) * sizeof *want);
    size_t m = reference(c, n, k, s, w, want);
    int ok = got->count == m;
    for (size_t j = 0; ok && j < m; j++) {
        ok = got->index[j] == want[j];
        for (int ch = 0; ok && ch < 3; ch++)
            ok = memcmp(&got->rgb[3 * j + ch], &c[ch * total + want[j]], sizeof(float)) == 0;
        if (!ok)
            fprintf(stderr, "%s: n %u k %zu %s: entry %zu is index %u, reference %u\n", what, n,
                    k, wl_select_scheme_name(s), j, (unsigned)got->index[j], (unsigned)want[j]);
    }
    if (got->count != m)
        fprintf(stderr, "%s: n %u k %zu %s: kept %zu, reference %zu\n", what, n, k,
                wl_select_scheme_name(s), got->count, m);
    free(want);
    return ok;
}

/* Random weights quantized to a few values (ties across coefficients), including zeros. */
static float *make_weights(size_t total, unsigned long long seed)
{
    float *w = malloc(total * sizeof *w);
    unsigned long long st = seed;
    for (size_t i = 0; i < total; i++) w[i] = (float)floor(wl_test_rand(&st) * 4.0) * 0.25f;
    return w;
}

/* The kept set equals the reference's for every scheme and the edge values of k, on random and
 * on tie-heavy (quantized) cubemaps. */
static void test_matches_reference(unsigned n, int quantized, const size_t *ks, size_t nk)
{
    wl_cubemap env = make_env(n, quantized, 1234567ULL + n * 7 + (unsigned)quantized);
    float *c = coefficients(env);
    size_t total = (size_t)6 * n * n;
    float *w = make_weights(total, 99 + n);
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    for (int s = 0; s <= WL_SELECT_AREA; s++) {
        for (size_t j = 0; j < nk; j++) {
            size_t k = ks[j] == (size_t)-1 ? total - 1 : ks[j] == (size_t)-2 ? total
                     : ks[j] == (size_t)-3 ? total + 5 : ks[j];
            /* Weights are uploaded on first use and then reused from the device. */
            const float *pw = (s == WL_SELECT_TRANSPORT && j == 0) ? w : NULL;
            wl_sparse_light got;
            CHECK_OK(ctx, wl_lighting_select(l, k, (wl_select_scheme)s, pw));
            CHECK_OK(ctx, wl_lighting_get(l, &got));
            CHECK(matches(&got, c, n, k, (wl_select_scheme)s, w,
                          quantized ? "quantized" : "random"));
            wl_sparse_light_free(&got);
        }
    }
    /* The one-shot entry point agrees with the object. */
    wl_sparse_light got;
    CHECK_OK(ctx, wl_light_select(ctx, env, 17, WL_SELECT_TRANSPORT, w, &got));
    CHECK(matches(&got, c, n, 17, WL_SELECT_TRANSPORT, w, "one-shot"));
    wl_sparse_light_free(&got);
    wl_lighting_release(l);
    free(w);
    free(c);
    wl_cubemap_release(env);
}

/* All priorities tie, so the k lowest indices are kept, with their (zero) values. */
static void test_all_zero(void)
{
    wl_cubemap env = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, 8, &env));
    size_t total = 6 * 8 * 8;
    float *w = make_weights(total, 5);
    size_t ks[] = {1, 5, 17, 300};
    for (int s = 0; s <= WL_SELECT_AREA; s++)
        for (size_t j = 0; j < 4; j++) {
            wl_sparse_light got;
            CHECK_OK(ctx, wl_light_select(ctx, env, ks[j], (wl_select_scheme)s,
                                          s == WL_SELECT_TRANSPORT ? w : NULL, &got));
            CHECK(got.count == ks[j]);
            int ok = 1;
            for (size_t i = 0; i < got.count; i++)
                ok &= got.index[i] == i && got.rgb[3 * i] == 0.0f && got.rgb[3 * i + 1] == 0.0f &&
                      got.rgb[3 * i + 2] == 0.0f;
            CHECK(ok);
            wl_sparse_light_free(&got);
        }
    free(w);
    wl_cubemap_release(env);
}

/* Priorities that differ only in the last bit of |c|^2, the larger at the higher index: ranking
 * by the documented key keeps the larger, while a device that rounded differently (a square root,
 * a fused multiply-add) would see ties and keep the lower index. For n = 1 the transform is the
 * identity, so the coefficients are exactly the texels. */
static void test_near_ties(void)
{
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, 1, &l));
    wl_cubemap env = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, 1, &env));
    float *d = wl_cubemap_data(env);
    unsigned long long st = 2024;
    int bad = 0;
    for (int t = 0; t < 300; t++) {
        float v = (float)(1.0 + wl_test_rand(&st) * 3.0);
        volatile float v2 = v * v;
        float ulp = nextafterf(v2, INFINITY) - v2;
        /* Odd trials add near half an ulp instead, so that the rounding of b b decides the
         * sum: a fused multiply-add would round it differently. */
        for (int j = 0; j < 6; j++) {
            d[3 * j] = v;
            d[3 * j + 1] = t % 2 == 0 && j ? sqrtf((float)j * ulp) : 0.0f;
            d[3 * j + 2] = t % 2 == 1 ? sqrtf(((float)j + 0.5f) * ulp) : 0.0f;
        }
        CHECK_OK(ctx, wl_lighting_set_env(l, env));
        float *c = coefficients(env);
        for (size_t k = 1; k < 6; k++) {
            wl_sparse_light got;
            CHECK_OK(ctx, wl_lighting_select(l, k, WL_SELECT_MAGNITUDE, NULL));
            CHECK_OK(ctx, wl_lighting_get(l, &got));
            bad += !matches(&got, c, 1, k, WL_SELECT_MAGNITUDE, NULL, "near ties");
            wl_sparse_light_free(&got);
        }
        free(c);
    }
    CHECK(bad == 0);
    wl_cubemap_release(env);
    wl_lighting_release(l);
}

/* The same selection, bit for bit, whatever the work-group size. */
static void test_group_size_independent(void)
{
    const char *sizes[] = {"1", "7", "64"};
    unsigned n = 64;
    wl_sparse_light first[3] = {{0, NULL, NULL}};
    size_t total = (size_t)6 * n * n;
    float *w = make_weights(total, 77);
    for (int z = 0; z < 3; z++) {
        setenv("WAVELIGHT_LOCAL_SIZE", sizes[z], 1);
        wl_context c2 = wl_test_context();
        wl_cubemap env = NULL;
        CHECK_OK(c2, wl_cubemap_create(c2, n, &env));
        wl_cubemap src = make_env(n, 1, 4242);
        memcpy(wl_cubemap_data(env), wl_cubemap_data(src), total * 3 * sizeof(float));
        wl_cubemap_release(src);
        for (int s = 0; s <= WL_SELECT_AREA; s++) {
            wl_sparse_light got;
            CHECK_OK(c2, wl_light_select(c2, env, 1000, (wl_select_scheme)s,
                                         s == WL_SELECT_TRANSPORT ? w : NULL, &got));
            if (z == 0) {
                first[s] = got;
                continue;
            }
            int same = got.count == first[s].count &&
                       memcmp(got.index, first[s].index, got.count * sizeof *got.index) == 0 &&
                       memcmp(got.rgb, first[s].rgb, 3 * got.count * sizeof *got.rgb) == 0;
            if (!same)
                fprintf(stderr, "local size %s changes the %s selection\n", sizes[z],
                        wl_select_scheme_name((wl_select_scheme)s));
            CHECK(same);
            wl_sparse_light_free(&got);
        }
        wl_cubemap_release(env);
        wl_context_release(c2);
    }
    unsetenv("WAVELIGHT_LOCAL_SIZE");
    for (int s = 0; s < 3; s++) wl_sparse_light_free(&first[s]);
    free(w);
}

static double rel_l2(wl_cubemap exact, wl_cubemap approx)
{
    const float *e = wl_cubemap_data(exact), *a = wl_cubemap_data(approx);
    size_t m = wl_cubemap_texel_count(exact) * 3;
    double num = 0, den = 0;
    for (size_t i = 0; i < m; i++) {
        num += ((double)a[i] - e[i]) * ((double)a[i] - e[i]);
        den += (double)e[i] * e[i];
    }
    return sqrt(num / den);
}

/* Keeping everything gives the cubemap back; with magnitude selection the error falls as k grows
 * and, the basis being orthonormal, equals the energy of the dropped coefficients. */
static void test_reconstruct(void)
{
    unsigned n = 16;
    size_t total = (size_t)6 * n * n;
    wl_cubemap env = make_env(n, 0, 31337);
    float *c = coefficients(env);
    double energy = 0;
    for (size_t i = 0; i < 3 * total; i++) energy += (double)c[i] * c[i];
    size_t ks[] = {0, 1, 2, 10, 100, 500, 1000, 1535, 1536};
    double prev = INFINITY;
    for (size_t j = 0; j < sizeof ks / sizeof ks[0]; j++) {
        wl_sparse_light s;
        CHECK_OK(ctx, wl_light_select(ctx, env, ks[j], WL_SELECT_MAGNITUDE, NULL, &s));
        wl_cubemap back = NULL;
        CHECK_OK(ctx, wl_light_reconstruct(ctx, &s, n, &back));
        double err = rel_l2(env, back);
        double kept = 0;
        for (size_t i = 0; i < 3 * s.count; i++) kept += (double)s.rgb[i] * s.rgb[i];
        double predicted = sqrt(fmax(energy - kept, 0.0) / energy);
        CHECK_NEAR(err, predicted, 1e-5);
        CHECK(err <= prev * (1 + 1e-6) + 1e-7);
        if (ks[j] == total) CHECK(err <= 1e-5);
        prev = err;
        wl_cubemap_release(back);
        wl_sparse_light_free(&s);
    }
    free(c);
    wl_cubemap_release(env);
}

static void test_errors(void)
{
    wl_select_scheme sch;
    CHECK_OK(NULL, wl_select_scheme_parse("area", &sch));
    CHECK(sch == WL_SELECT_AREA);
    for (int s = 0; s <= WL_SELECT_AREA; s++) {
        CHECK_OK(NULL, wl_select_scheme_parse(wl_select_scheme_name((wl_select_scheme)s), &sch));
        CHECK(sch == (wl_select_scheme)s);
    }
    CHECK_ERR(NULL, wl_select_scheme_parse("largest", &sch), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(NULL), "largest") != NULL);
    CHECK_ERR(NULL, wl_select_scheme_parse(NULL, &sch), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strcmp(wl_select_scheme_name((wl_select_scheme)9), "unknown") == 0);

    unsigned n = 4;
    size_t total = 6 * 4 * 4;
    wl_cubemap env = make_env(n, 0, 8), other = make_env(8, 0, 9);
    float *w = make_weights(total, 3);
    wl_sparse_light s = {7, (uint32_t *)&s, NULL};
    CHECK_ERR(NULL, wl_light_select(NULL, env, 3, WL_SELECT_MAGNITUDE, NULL, &s),
              WL_ERROR_INVALID_ARGUMENT);
    CHECK(s.count == 0 && s.index == NULL); /* the output is cleared even on failure */
    CHECK_ERR(ctx, wl_light_select(ctx, NULL, 3, WL_SELECT_MAGNITUDE, NULL, &s),
              WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, WL_SELECT_MAGNITUDE, NULL, NULL),
              WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, (wl_select_scheme)(WL_SELECT_LINEAR + 1), NULL, &s),
              WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, WL_SELECT_TRANSPORT, NULL, &s),
              WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "weights") != NULL);
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, WL_SELECT_AREA, w, &s), WL_ERROR_INVALID_ARGUMENT);
    w[5] = -1.0f;
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, WL_SELECT_TRANSPORT, w, &s),
              WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "weights[5]") != NULL);
    w[5] = NAN;
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, WL_SELECT_TRANSPORT, w, &s),
              WL_ERROR_INVALID_ARGUMENT);
    w[5] = INFINITY;
    CHECK_ERR(ctx, wl_light_select(ctx, env, 3, WL_SELECT_TRANSPORT, w, &s),
              WL_ERROR_INVALID_ARGUMENT);
    w[5] = 0.5f;

    wl_lighting l = NULL;
    CHECK_ERR(ctx, wl_lighting_create(ctx, 3, &l), WL_ERROR_INVALID_ARGUMENT);
    CHECK(l == NULL);
    CHECK_ERR(ctx, wl_lighting_create(ctx, 4, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
    CHECK_ERR(ctx, wl_lighting_select(l, 3, WL_SELECT_MAGNITUDE, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_lighting_set_env(l, other), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_lighting_set_env(l, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_lighting_set_env(NULL, env), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    CHECK_ERR(ctx, wl_lighting_get(l, &s), WL_ERROR_INVALID_ARGUMENT); /* nothing selected */
    CHECK_ERR(ctx, wl_lighting_get(l, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_lighting_select(NULL, 3, WL_SELECT_MAGNITUDE, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_lighting_select(l, 3, WL_SELECT_TRANSPORT, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_lighting_select(l, 0, WL_SELECT_MAGNITUDE, NULL));
    CHECK_OK(ctx, wl_lighting_get(l, &s));
    CHECK(s.count == 0 && s.index == NULL && s.rgb == NULL);
    wl_lighting_release(l);
    wl_lighting_release(NULL);
    wl_sparse_light_free(NULL);

    /* Reconstruction refuses what no selection produces. */
    wl_cubemap back = NULL;
    uint32_t idx[3] = {4, 2, 9};
    float rgb[9] = {0};
    wl_sparse_light bad = {3, idx, rgb};
    CHECK_ERR(ctx, wl_light_reconstruct(ctx, &bad, n, &back), WL_ERROR_INVALID_ARGUMENT);
    CHECK(back == NULL);
    idx[1] = 5;
    idx[2] = (uint32_t)total;
    CHECK_ERR(ctx, wl_light_reconstruct(ctx, &bad, n, &back), WL_ERROR_INVALID_ARGUMENT);
    idx[2] = 9;
    CHECK_ERR(ctx, wl_light_reconstruct(ctx, &bad, 5, &back), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_light_reconstruct(ctx, NULL, n, &back), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_light_reconstruct(NULL, &bad, n, &back), WL_ERROR_INVALID_ARGUMENT);
    bad.rgb = NULL;
    CHECK_ERR(ctx, wl_light_reconstruct(ctx, &bad, n, &back), WL_ERROR_INVALID_ARGUMENT);
    bad.rgb = rgb;
    rgb[3] = 2.0f;
    CHECK_OK(ctx, wl_light_reconstruct(ctx, &bad, n, &back));
    CHECK(back != NULL && wl_cubemap_size(back) == n);
    wl_cubemap_release(back);

    free(w);
    wl_cubemap_release(env);
    wl_cubemap_release(other);
}

int main(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    ctx = wl_test_context();
    /* -1, -2, -3 stand for N - 1, N and N + 5. */
    const size_t ks[] = {0, 1, 17, (size_t)-1, (size_t)-2, (size_t)-3};
    const size_t ks_big[] = {17, 100000, (size_t)-1};
    test_errors();
    test_all_zero();
    test_near_ties();
    test_matches_reference(1, 0, ks, 6);
    test_matches_reference(2, 1, ks, 6);
    test_matches_reference(64, 0, ks, 6);
    test_matches_reference(64, 1, ks, 6);
    test_matches_reference(512, 1, ks_big, 3);
    test_group_size_independent();
    test_reconstruct();
    wl_context_release(ctx);
    return wl_test_finish("test_select");
}
