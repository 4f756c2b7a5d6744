/* The Haar tripling coefficients (lib/triple_product/tripling.c) against brute force: the basis
 * functions as the library's own transform defines them (wl_haar_forward of unit texels), every
 * triple summed over the texels at n = 2, 4, 8, random triples at n = 16, 32, 64, the list of
 * non-zero triples, and the quadtree keys' preorder. */
#include <float.h>

#include "triple_test.h"

static wl_context ctx;

/* psi[i * 6n^2 + t]: basis function i on texel t, from the device's forward transform of each
 * unit texel (orthonormal: the forward matrix's row i is psi_i). Exact in float: every value is
 * a power of two. */
static float *device_basis(unsigned n)
{
    size_t len = (size_t)6 * n * n;
    float *sig = calloc(len * len, sizeof *sig);
    for (size_t t = 0; t < len; t++) sig[t * len + t] = 1.0f;
    CHECK_OK(ctx, wl_haar_forward(ctx, n, len, sig));
    float *psi = malloc(len * len * sizeof *psi);
    for (size_t t = 0; t < len; t++)
        for (size_t i = 0; i < len; i++) psi[i * len + t] = sig[t * len + i];
    free(sig);
    return psi;
}

/* wl_haar_fn_value equals the device's basis, texel by texel, and the test's own double Haar. */
static void check_basis_values(unsigned n, const float *psi)
{
    size_t len = (size_t)6 * n * n, bad = 0;
    double *e = malloc(len * sizeof *e);
    for (size_t t = 0; t < len; t++) {
        memset(e, 0, len * sizeof *e);
        e[t] = 1.0;
        tt_forward(n, e);
        unsigned f = (unsigned)(t / ((size_t)n * n)), row = (unsigned)(t % ((size_t)n * n)) / n,
                 col = (unsigned)(t % n);
        for (size_t i = 0; i < len; i++) {
            double v = wl_haar_fn_value(n, (uint32_t)i, f, row, col);
            if (v != (double)psi[i * len + t] || v != e[i]) bad++;
        }
    }
    free(e);
    if (bad) fprintf(stderr, "n = %u: %zu basis values differ\n", n, bad);
    CHECK(bad == 0);
}

/* At larger n, a sample of texels: the device forward of their unit vectors against
 * wl_haar_fn_value for every index. */
static void check_basis_sample(unsigned n, unsigned samples, unsigned long long *rng)
{
    size_t len = (size_t)6 * n * n, bad = 0;
    float *sig = calloc(len * samples, sizeof *sig);
    size_t *tex = malloc(samples * sizeof *tex);
    for (unsigned s = 0; s < samples; s++) {
        tex[s] = (size_t)(wl_test_rand(rng) * (double)len) % len;
        sig[s * len + tex[s]] = 1.0f;
    }
    CHECK_OK(ctx, wl_haar_forward(ctx, n, samples, sig));
    for (unsigned s = 0; s < samples; s++) {
        size_t t = tex[s];
        unsigned f = (unsigned)(t / ((size_t)n * n)), row = (unsigned)(t % ((size_t)n * n)) / n,
                 col = (unsigned)(t % n);
        for (size_t i = 0; i < len; i++)
            if (wl_haar_fn_value(n, (uint32_t)i, f, row, col) != (double)sig[s * len + i]) bad++;
    }
    free(sig);
    free(tex);
    CHECK(bad == 0);
}

static int agrees(double c, double brute)
{
    if (brute == 0.0) return c == 0.0;
    return fabs(c - brute) <= 0.5 * FLT_EPSILON * fabs(brute);
}

/* Every triple at n = 2, 4, 8 (cross-face triples all of them at n <= 4, a million at n = 8:
 * their supports are disjoint, which check_basis_values shows); returns the non-zero unordered
 * triples found. */
static size_t check_every_triple(unsigned n, const float *psi, unsigned long long *rng)
{
    size_t nn = (size_t)n * n, len = 6 * nn, bad = 0, nonzero = 0;
    for (unsigned f = 0; f < 6; f++)
        for (size_t i = 0; i < nn; i++)
            for (size_t j = 0; j < nn; j++)
                for (size_t k = 0; k < nn; k++) {
                    uint32_t a = (uint32_t)(f * nn + i), b = (uint32_t)(f * nn + j),
                             c = (uint32_t)(f * nn + k);
                    double brute = 0.0;
                    for (size_t t = f * nn; t < (f + 1) * nn; t++)
                        brute += (double)psi[a * len + t] * psi[b * len + t] * psi[c * len + t];
                    double v = wl_tripling_coefficient(n, a, b, c);
                    if (!agrees(v, brute)) {
                        if (bad < 5)
                            fprintf(stderr, "n = %u C(%u, %u, %u) = %g, brute force %g\n", n, a,
                                    b, c, v, brute);
                        bad++;
                    }
                    if (brute != 0.0 && i <= j && j <= k) nonzero++;
                }
    if (n <= 4) {
        for (uint32_t a = 0; a < len; a++)
            for (uint32_t b = 0; b < len; b++)
                for (uint32_t c = 0; c < len; c++)
                    if ((a / nn != b / nn || a / nn != c / nn) &&
                        wl_tripling_coefficient(n, a, b, c) != 0.0)
                        bad++;
    } else {
        for (unsigned s = 0; s < 1000000; s++) {
            uint32_t a = (uint32_t)(wl_test_rand(rng) * len), b = (uint32_t)(wl_test_rand(rng) * len),
                     c = (uint32_t)(wl_test_rand(rng) * len);
            if ((a / nn != b / nn || a / nn != c / nn) && wl_tripling_coefficient(n, a, b, c) != 0.0)
                bad++;
        }
    }
    if (bad) fprintf(stderr, "n = %u: %zu triples wrong\n", n, bad);
    CHECK(bad == 0);
    return nonzero;
}

/* sum over texels of the three functions' product; only over the smallest support among them
 * (the product is 0 off it: every function is 0 off its square, check_basis_sample). */
static double brute_face(unsigned n, uint32_t a, uint32_t b, uint32_t c)
{
    uint32_t t[3] = {a, b, c};
    wl_haar_fn f[3];
    unsigned small = 0;
    for (int q = 0; q < 3; q++) {
        wl_haar_fn_decode(n, t[q], &f[q]);
        if (f[q].side < f[small].side) small = (unsigned)q;
    }
    if (f[0].face != f[1].face || f[0].face != f[2].face) return 0.0;
    unsigned side = f[small].side, r0 = f[small].y * side, c0 = f[small].x * side;
    double s = 0.0;
    for (unsigned row = r0; row < r0 + side; row++)
        for (unsigned col = c0; col < c0 + side; col++)
            s += wl_haar_fn_value(n, a, f[0].face, row, col) *
                 wl_haar_fn_value(n, b, f[0].face, row, col) *
                 wl_haar_fn_value(n, c, f[0].face, row, col);
    return s;
}

/* Random triples at n = 16 .. 64: a third uniform in one face, a third non-zero ones from the
 * list in a random order, a third of those with one index moved to a random index of the face. */
static void check_random_triples(unsigned n, unsigned count, unsigned long long *rng)
{
    size_t nn = (size_t)n * n, total = wl_tripling_enumerate(n, NULL, 0), bad = 0, nz = 0;
    wl_triple_entry *e = malloc(total * sizeof *e);
    CHECK(wl_tripling_enumerate(n, e, total) == total);
    for (unsigned s = 0; s < count; s++) {
        uint32_t t[3];
        unsigned kind = s % 3;
        if (kind == 0) {
            uint32_t f = (uint32_t)(wl_test_rand(rng) * 6) % 6;
            for (int q = 0; q < 3; q++)
                t[q] = f * (uint32_t)nn + (uint32_t)(wl_test_rand(rng) * nn) % (uint32_t)nn;
        } else {
            const wl_triple_entry *x = &e[(size_t)(wl_test_rand(rng) * total) % total];
            t[0] = x->i;
            t[1] = x->j;
            t[2] = x->k;
            for (int q = 2; q > 0; q--) { /* shuffle */
                int r = (int)(wl_test_rand(rng) * (q + 1)) % (q + 1);
                uint32_t u = t[q]; t[q] = t[r]; t[r] = u;
            }
            if (kind == 2) {
                uint32_t f = t[0] / (uint32_t)nn;
                t[(int)(wl_test_rand(rng) * 3) % 3] =
                    f * (uint32_t)nn + (uint32_t)(wl_test_rand(rng) * nn) % (uint32_t)nn;
            }
        }
        double brute = brute_face(n, t[0], t[1], t[2]);
        nz += brute != 0.0;
        if (!agrees(wl_tripling_coefficient(n, t[0], t[1], t[2]), brute)) bad++;
    }
    free(e);
    printf("n = %u: %u random triples (%zu non-zero) against brute force, %zu wrong\n", n, count,
           nz, bad);
    CHECK(bad == 0);
    CHECK(nz >= count / 3); /* the sample reaches the non-zero cases */
}

static int cmp_entry(const void *pa, const void *pb)
{
    const wl_triple_entry *x = pa, *y = pb;
    if (x->i != y->i) return x->i < y->i ? -1 : 1;
    if (x->j != y->j) return x->j < y->j ? -1 : 1;
    return x->k < y->k ? -1 : x->k > y->k;
}

/* The list: every entry's value is C of all its orders, no multiset twice, and (n <= 8) as many
 * as brute force found. */
static void check_enumeration(unsigned n, size_t expect_nonzero)
{
    size_t total = wl_tripling_enumerate(n, NULL, 0), bad = 0;
    wl_triple_entry *e = malloc(total * sizeof *e);
    CHECK(wl_tripling_enumerate(n, e, total) == total);
    for (size_t a = 0; a < total; a++) {
        uint32_t i = e[a].i, j = e[a].j, k = e[a].k;
        if (!(i <= j && j <= k) || e[a].c == 0.0) bad++;
        uint32_t p[6][3] = {{i, j, k}, {i, k, j}, {j, i, k}, {j, k, i}, {k, i, j}, {k, j, i}};
        for (int q = 0; q < 6; q++)
            if (wl_tripling_coefficient(n, p[q][0], p[q][1], p[q][2]) != e[a].c) bad++;
    }
    qsort(e, total, sizeof *e, cmp_entry); /* distinct: sorted by (i, j, k) */
    for (size_t a = 1; a < total; a++)
        if (e[a].i == e[a - 1].i && e[a].j == e[a - 1].j && e[a].k == e[a - 1].k) bad++;
    if (expect_nonzero) CHECK(total == expect_nonzero);
    printf("n = %u: %zu non-zero unordered triples\n", n, total);
    CHECK(bad == 0);
    free(e);
}

/* Keys: a bijection onto the indices, every ancestor's key below its descendants', and each
 * square's descendants a contiguous run of keys right after the square (preorder). */
static void check_keys(unsigned n)
{
    size_t nn = (size_t)n * n, len = 6 * nn, bad = 0;
    for (uint32_t i = 0; i < len; i++)
        if (wl_triple_key_index(n, wl_triple_key(n, i)) != i) bad++;
    if (n <= 8) {
        for (uint32_t a = 0; a < len; a++) {
            wl_haar_fn fa;
            wl_haar_fn_decode(n, a, &fa);
            uint32_t ka = wl_triple_key(n, a);
            for (uint32_t b = 0; b < len; b++) {
                if (a == b) continue;
                wl_haar_fn fb;
                wl_haar_fn_decode(n, b, &fb);
                uint32_t kb = wl_triple_key(n, b);
                if (ka == kb) bad++;
                int desc = fb.face == fa.face && fb.h > fa.h &&
                           (fa.h == 0 || ((fb.y * fb.side) / fa.side == fa.y &&
                                          (fb.x * fb.side) / fa.side == fa.x));
                if (desc && kb < ka) bad++;
                /* contiguity: a key between a and a descendant of a is a's node or a descendant */
                if (desc)
                    for (uint32_t c = 0; c < len; c++) {
                        uint32_t kc = wl_triple_key(n, c);
                        if (kc <= ka || kc >= kb) continue;
                        wl_haar_fn fc;
                        wl_haar_fn_decode(n, c, &fc);
                        int same = (kc >> 2) == (ka >> 2);
                        int cdesc = fc.face == fa.face && fc.h > fa.h &&
                                    (fa.h == 0 || ((fc.y * fc.side) / fa.side == fa.y &&
                                                   (fc.x * fc.side) / fa.side == fa.x));
                        if (!same && !cdesc) bad++;
                    }
            }
        }
    }
    if (bad) fprintf(stderr, "n = %u: %zu key checks failed\n", n, bad);
    CHECK(bad == 0);
}

int main(void)
{
    ctx = wl_test_context();
    unsigned long long rng = 0x7219a1bcd3ULL;
    /* The decode of n = 1: the six scaling functions alone. */
    CHECK(wl_tripling_coefficient(1, 0, 0, 0) == 1.0);
    CHECK(wl_tripling_enumerate(1, NULL, 0) == 6);
    for (unsigned n = 2; n <= 8; n *= 2) {
        float *psi = device_basis(n);
        check_basis_values(n, psi);
        size_t nz = check_every_triple(n, psi, &rng);
        check_enumeration(n, nz);
        free(psi);
    }
    for (unsigned n = 16; n <= 64; n *= 2) {
        check_basis_sample(n, 32, &rng);
        check_enumeration(n, 0);
        check_random_triples(n, 30000, &rng);
    }
    for (unsigned n = 1; n <= 512; n *= 2) check_keys(n);
    wl_context_release(ctx);
    return wl_test_finish("test_tripling");
}
