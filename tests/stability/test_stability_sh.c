/* Numerical stability of the spherical-harmonic lighting projection and reconstruction (lib/sphere/sh.c,
 * kernels/sphere/sh.cl) on hard cases, cube sizes 1 to 512 (docs/STABILITY.md). The device's float basis
 * table is rebuilt on the host with the same float operations (and checked bit for bit through
 * single-texel projections), so the double reference sums exactly the table the device sums and
 * the difference is the accumulation alone, bounded by gamma of the summation depth. Repeated
 * with other work-group sizes: the same bits.
 * Usage: test_stability_sh [HDRI_DIR]  (with HDRI_DIR: the Blender HDRIs; exit 77 if absent) */
#include "test_stability.h"

#include "sphere/sh.h" /* wl_sh_recurrence, wl_sh_eval_unit, WL_SH_CHUNKS */
#include "core/wl_internal.h"

static wl_context ctx;
static wl_context size_ctx[STAB_SIZES];

/* Y_i(d_t) at one texel as the device evaluates it (WL_SH_FOREACH in kernels/sphere/sh.cl): float
 * operations in the same order, one rounding each (C11 evaluates float in float, no contraction). */
static void device_values(unsigned L, const float *rec, float px, float py, float pz, float *v)
{
    float c = 1.0f, s = 0.0f, qmm = 1.0f;
    for (unsigned m = 0; m < L; m++) {
        if (m > 0) {
            float c1 = px * c - py * s;
            s = px * s + py * c;
            c = c1;
        }
        qmm = rec[2 * (m * (m + 1) / 2 + m)] * qmm;
        float q1 = qmm, q2 = 0.0f;
        for (unsigned l = m; l < L; l++) {
            if (l > m) {
                const float *ab = rec + 2 * (l * (l + 1) / 2 + m);
                float q = ab[0] * (pz * q1 - ab[1] * q2);
                q2 = q1;
                q1 = q;
            }
            unsigned i0 = l * l + l;
            if (m == 0) {
                v[i0] = q1;
            } else {
                v[i0 + m] = q1 * c;
                v[i0 - m] = q1 * s;
            }
        }
    }
}

typedef struct basis {
    unsigned n, L;
    size_t K, T;
    float *val;   /* T x K: Y_i(d_t) as the device evaluates it */
    float *table; /* T x K: val * Omega_t in float, the projection's table */
    double *exact;/* T x K: Y_i(d_t) Omega_t in double (the quadrature itself) */
} basis;

static void basis_make(basis *b, unsigned n, unsigned L)
{
    b->n = n;
    b->L = L;
    b->K = (size_t)L * L;
    b->T = (size_t)6 * n * n;
    size_t nrec = (size_t)L * (L + 1) / 2;
    float *rec = malloc(2 * nrec * sizeof *rec);
    for (unsigned l = 0; l < L; l++)
        for (unsigned m = 0; m <= l; m++) {
            double a, bb;
            wl_sh_recurrence(l, m, &a, &bb);
            rec[2 * (l * (l + 1) / 2 + m)] = (float)a;
            rec[2 * (l * (l + 1) / 2 + m) + 1] = (float)bb;
        }
    b->val = malloc(b->T * b->K * sizeof *b->val);
    b->table = malloc(b->T * b->K * sizeof *b->table);
    b->exact = malloc(b->T * b->K * sizeof *b->exact);
    double *y = malloc(b->K * sizeof *y);
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                size_t t = ((size_t)f * n + j) * n + i;
                double d[3], om = wl_cube_texel_solid_angle(n, i, j);
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                float fd[3] = {(float)d[0], (float)d[1], (float)d[2]}, w = (float)om;
                float *v = b->val + t * b->K;
                device_values(L, rec, fd[2], fd[0], fd[1], v);
                for (size_t k = 0; k < b->K; k++) b->table[t * b->K + k] = v[k] * w;
                wl_sh_eval_unit(L, d, y);
                for (size_t k = 0; k < b->K; k++) b->exact[t * b->K + k] = y[k] * om;
            }
    free(y);
    free(rec);
}

static void basis_free(basis *b)
{
    free(b->val);
    free(b->table);
    free(b->exact);
}

/* Projecting a single texel of value 1 returns that texel's table column exactly (every other
 * term is +0): the host table must equal the device's bit for bit, texel by texel. */
static size_t check_table(wl_sh_basis sb, const basis *b, const size_t *texels, size_t count)
{
    wl_cubemap e = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, b->n, &e));
    float *d = wl_cubemap_data(e), *c = malloc(3 * b->K * sizeof *c);
    size_t bad = 0;
    for (size_t q = 0; q < count; q++) {
        size_t t = texels[q];
        memset(d, 0, 3 * b->T * sizeof *d);
        d[3 * t] = d[3 * t + 1] = d[3 * t + 2] = 1.0f;
        CHECK_OK(ctx, wl_sh_basis_project(sb, e, c));
        for (size_t k = 0; k < b->K; k++)
            for (int ch = 0; ch < 3; ch++)
                /* == : the sums turn a -0 entry into +0 */
                if (!(c[3 * k + ch] == b->table[t * b->K + k])) {
                    if (bad++ < 6)
                        fprintf(stderr, "sh table n=%u K=%zu texel %zu coefficient %zu: device %.9g, "
                                "host %.9g\n", b->n, b->K, t, k, (double)c[3 * k + ch],
                                (double)b->table[t * b->K + k]);
                }
    }
    free(c);
    wl_cubemap_release(e);
    return bad;
}

/* Projection (and reconstruction) of one environment on context c; with verify, against double:
 *   projection: each of 128 leaves holds chunk = ceil(T / 128) texels, summed in runs of 16 in
 *   order (a product and an addition per term), the runs by a pairwise cascade (2 ceil(log2 runs)
 *   additions at most: merges, then the final sum of the partial sums), then 7 levels of a
 *   pairwise tree: |c_float - c| <= gamma_{16 + 2 cascade + 7} sum_t |Y~_i(d_t) Omega_t L_t|,
 *   Y~ Omega the float table;
 *   reconstruction: K terms c_i Y~_i(d_t) in order: |L_float - L| <= gamma_K sum_i |c_i Y~_i|. */
static void run_sh(wl_context c, unsigned n, unsigned L, const float *rgb, const basis *b,
                   int verify, const char *label, uint64_t *h)
{
    size_t K = (size_t)L * L, T = (size_t)6 * n * n;
    wl_sh_basis sb = NULL;
    CHECK_OK(c, wl_sh_basis_create(c, n, K, &sb));
    wl_cubemap env = NULL;
    CHECK_OK(c, wl_cubemap_create(c, n, &env));
    memcpy(wl_cubemap_data(env), rgb, 3 * T * sizeof(float));
    float *coef = malloc(3 * K * sizeof *coef);
    CHECK_OK(c, wl_sh_basis_project(sb, env, coef));
    *h = stab_hash(*h, coef, 3 * K * sizeof *coef);
    wl_cubemap back = NULL;
    CHECK_OK(c, wl_sh_basis_reconstruct(sb, coef, &back));
    const float *bd = wl_cubemap_data(back);
    *h = stab_hash(*h, bd, 3 * T * sizeof *bd);
    if (verify) {
        size_t chunk = (T + WL_SH_CHUNKS - 1) / WL_SH_CHUNKS, runs = (chunk + WL_SH_RUN - 1) / WL_SH_RUN;
        unsigned tree = stab_log2(WL_SH_CHUNKS), cascade = 0;
        while (((size_t)1 << cascade) < runs) cascade++;
        size_t depth = (chunk < WL_SH_RUN ? chunk : WL_SH_RUN) + 2 * cascade + tree;
        double gp = stab_gamma((double)depth), gpd = stab_gamma_d((double)T + 2);
        stab_worst proj = {0}, rec = {0};
        double quad = 0; /* the float result against the double quadrature (table in double) */
        double rel = 0;  /* the accumulation error over sum |terms| */
        for (size_t k = 0; k < K; k++)
            for (int ch = 0; ch < 3; ch++) {
                double s = 0, a = 0, e = 0;
                for (size_t t = 0; t < T; t++) {
                    double p = (double)b->table[t * K + k] * rgb[3 * t + ch];
                    s += p;
                    a += fabs(p);
                    e += b->exact[t * K + k] * rgb[3 * t + ch];
                }
                double got = coef[3 * k + ch];
                stab_worst_add(&proj, fabs(got - s), (gp + gpd) * a + depth * STAB_ETA);
                if (a > 0) quad = fmax(quad, fabs(got - e) / a);
                if (a > 0) rel = fmax(rel, fabs(got - s) / a);
            }
        double gr = stab_gamma((double)K), grd = stab_gamma_d((double)K + 2);
        for (size_t t = 0; t < T; t++)
            for (int ch = 0; ch < 3; ch++) {
                double s = 0, a = 0;
                for (size_t k = 0; k < K; k++) {
                    double p = (double)coef[3 * k + ch] * b->val[t * K + k];
                    s += p;
                    a += fabs(p);
                }
                stab_worst_add(&rec, fabs(bd[3 * t + ch] - s), (gr + grd) * a + K * STAB_ETA);
            }
        char what[512];
        snprintf(what, sizeof what, "sh project K=%zu (depth %zu: run %d, 2 x %u, tree %u) %s", K, depth,
                 WL_SH_RUN, cascade, tree, label);
        stab_worst_report(what, &proj);
        printf("[info] sh project K=%zu %s: accumulation error %.3g of sum |terms| (gamma %.3g); "
               "vs the double quadrature (double Y, Omega) %.3g\n", K, label, rel, gp, quad);
        snprintf(what, sizeof what, "sh reconstruct K=%zu %s", K, label);
        stab_worst_report(what, &rec);
        snprintf(what, sizeof what, "sh no NaN/Inf K=%zu %s", K, label);
        stab_exact(what, stab_nonfinite(coef, 3 * K) + stab_nonfinite(bd, 3 * T));
        /* The table itself, at the texels that matter (the brightest) and a few others. */
        size_t brightest = 0;
        for (size_t t = 0; t < T; t++)
            if (rgb[3 * t] > rgb[3 * brightest]) brightest = t;
        size_t probe[4] = {brightest, 0, T - 1, T / 2};
        snprintf(what, sizeof what, "sh table = host float evaluation K=%zu %s", K, label);
        stab_exact(what, check_table(sb, b, probe, 4));
    }
    free(coef);
    wl_cubemap_release(back);
    wl_cubemap_release(env);
    wl_sh_basis_release(sb);
}

static void run_case(unsigned n, unsigned L, const float *rgb, const basis *b, const char *label)
{
    uint64_t h0 = STAB_HASH0;
    stab_use(NULL);
    run_sh(ctx, n, L, rgb, b, 1, label, &h0);
    size_t differ = 0;
    for (int z = 0; z < STAB_SIZES; z++) {
        uint64_t h = STAB_HASH0;
        stab_use(stab_sizes[z]);
        run_sh(size_ctx[z], n, L, rgb, b, 0, label, &h);
        differ += h != h0;
    }
    stab_use(NULL);
    char what[512];
    snprintf(what, sizeof what, "sh same bits, local sizes 1/7/64 K=%u %s", L * L, label);
    stab_exact(what, differ);
}

static void test_synthetic(void)
{
    for (unsigned n = 1; n <= WL_CUBE_MAX; n *= 2) {
        static const unsigned orders[] = {1, 3, 10, 32};
        for (size_t o = 0; o < 4; o++) {
            unsigned L = orders[o];
            /* K = 1024 only where the table is small; K = 100 up to n = 64. */
            if ((L == 32 && n > 8) || (L == 10 && n > 64) || (L == 1 && n > 64)) continue;
            basis b;
            basis_make(&b, n, L);
            for (int c = 0; c < STAB_ENV_COUNT; c++) {
                if (n > 64 && c != STAB_ENV_SUN_CENTRE && c != STAB_ENV_SUN_CORNER) continue;
                float *rgb = malloc(3 * b.T * sizeof *rgb);
                stab_fill_env(c, n, rgb);
                char label[160];
                snprintf(label, sizeof label, "[%s, n=%u]", stab_env_names[c], n);
                run_case(n, L, rgb, &b, label);
                free(rgb);
            }
            basis_free(&b);
        }
    }
}

static int test_real(const char *dir)
{
    static const char *names[] = {"city", "courtyard", "forest", "interior",
                                  "night", "studio", "sunrise", "sunset"};
    const unsigned n = 64, L = 10;
    basis b;
    int found = 0;
    for (size_t q = 0; q < sizeof names / sizeof names[0]; q++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s.exr", dir, names[q]);
        FILE *f = fopen(path, "rb");
        if (!f) continue;
        fclose(f);
        if (!found++) basis_make(&b, n, L);
        wl_cubemap cube = NULL;
        wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
        CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path, n, &opts, &cube, NULL));
        char label[160];
        snprintf(label, sizeof label, "[%s, n=%u]", names[q], n);
        run_case(n, L, wl_cubemap_data(cube), &b, label);
        wl_cubemap_release(cube);
    }
    if (found) basis_free(&b);
    return found;
}

int main(int argc, char **argv)
{
    printf("[stability] POCL_WORK_GROUP_METHOD=%s\n", stab_method());
    for (int z = 0; z < STAB_SIZES; z++) size_ctx[z] = stab_context(stab_sizes[z]);
    ctx = stab_context(NULL);
    int rc = 0;
    if (argc > 1) {
        if (!test_real(argv[1])) {
            printf("no HDRIs in %s (data/fetch.sh): skipped\n", argv[1]);
            rc = 77;
        }
    } else {
        test_synthetic();
    }
    for (int z = 0; z < STAB_SIZES; z++) wl_context_release(size_ctx[z]);
    wl_context_release(ctx);
    return rc ? rc : wl_test_finish("test_stability_sh");
}
