/* Numerical stability of the lighting pipeline on hard cases (docs/STABILITY.md): lat-long
 * filtering, forward and inverse Haar, selection under every scheme with k = 0, 1, 1% and N,
 * reconstruction, the lighting error and the receiver importance, for cube sizes 1 to 512. Each
 * float result is compared with a double-precision reference and a bound derived from the
 * algorithm; each run is repeated with other work-group sizes and must give the same bits.
 * Usage: test_stability_lighting            synthetic cases
 *        test_stability_lighting HDRI_DIR   the Blender HDRIs (exit 77, skipped, if absent) */
#include "test_stability.h"

#include "core/wl_internal.h" /* wl_image_read_rgb: the raw pixels of a real HDRI */

static wl_context ctx;
static wl_context size_ctx[STAB_SIZES];

/* ---- Lat-long filter ------------------------------------------------------------------------ */

/* Mitsuba's bilinear lookup (docs/CONVENTIONS.md), written again here, and G: a bound on
 * |dL/du| + |dL/dv| over the sample's cell, the scale at which an error in (u, v) moves L. */
static void bilinear(const float *rgb, unsigned w, unsigned h, double u, double v, double out[3],
                     double g[3])
{
    double x = u * w - 0.5, fx = floor(x), t = x - fx;
    long c0 = (long)fx;
    c0 = ((c0 % (long)w) + (long)w) % (long)w;
    long c1 = (c0 + 1) % (long)w;
    double y = v * (h - 1);
    if (!(y > 0)) y = 0;
    if (y > h - 1) y = h - 1;
    unsigned r0 = (unsigned)y;
    if (r0 > h - 2) r0 = h - 2;
    double s = y - r0;
    const float *p00 = rgb + ((size_t)r0 * w + (size_t)c0) * 3, *p10 = rgb + ((size_t)r0 * w + (size_t)c1) * 3;
    const float *p01 = p00 + (size_t)w * 3, *p11 = p10 + (size_t)w * 3;
    for (int c = 0; c < 3; c++) {
        double top = (1 - t) * p00[c] + t * p10[c], bot = (1 - t) * p01[c] + t * p11[c];
        out[c] = (1 - s) * top + s * bot;
        g[c] = w * fmax(fabs((double)p10[c] - p00[c]), fabs((double)p11[c] - p01[c])) +
               (h - 1) * fmax(fabs((double)p01[c] - p00[c]), fabs((double)p11[c] - p10[c]));
    }
}

/* The filter's sub-cells per texel edge (lib/sphere/envmap.c, docs/CONVENTIONS.md). */
static unsigned subcells(unsigned n, unsigned h)
{
    double m = ceil(8.0 * h / (3.14159265358979323846 * n));
    if (m < 1) m = 1;
    if (m > 2048 / n) m = 2048 / n;
    return (unsigned)m;
}

/* The filter in double, by its definition: per texel, the mean over m x m sub-cells (centre
 * direction, exact solid angle) of the bilinear image. The library computes the same sums in
 * double by other formulas and rounds once to float, so texel by texel
 *   |L_float - L_ref| <= u |L_ref| + 2 e_w |L_ref| + delta Gbar,
 * u the final rounding, e_w = 4 (n m)^2 2^-52 the relative error of the library's corner-form
 * sub-cell weights (mean = sum w L / sum w moves by <= 2 e_w mean for L >= 0), and delta Gbar the
 * image's slope (weighted mean of G over the sub-cells) times delta = 32 x 2^-53, the difference
 * of two double evaluations of (u, v) (~16 roundings of values <= 1 in each). Near a 1e9
 * contrast, that last term dominates: the problem itself is that sensitive to the sample
 * positions. */
static void check_filter(const char *name, const float *rgb, unsigned w, unsigned h, unsigned n,
                         unsigned stride)
{
    wl_cubemap cube = NULL;
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, rgb, w, h, n, &cube));
    const float *got = wl_cubemap_data(cube);
    size_t total = (size_t)6 * n * n;
    unsigned m = subcells(n, h), nm = n * m;
    double ew = 4.0 * (double)nm * nm * 0x1p-52, delta = 32 * STAB_UD;
    stab_worst worst = {0};
    size_t bad = stab_nonfinite(got, 3 * total), negative = 0;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                size_t t = ((size_t)f * n + j) * n + i;
                if (t % stride) continue; /* a subset, where each texel costs m^2 samples */
                double acc[3] = {0, 0, 0}, gacc[3] = {0, 0, 0}, wsum = 0;
                for (unsigned b = 0; b < m; b++)
                    for (unsigned a = 0; a < m; a++) {
                        double d[3], u, v, val[3], g[3];
                        wl_cube_texel_dir(nm, f, i * m + a, j * m + b, 0.5, 0.5, d);
                        wl_dir_to_latlong(d, &u, &v);
                        double om = wl_cube_texel_solid_angle(nm, i * m + a, j * m + b);
                        bilinear(rgb, w, h, u, v, val, g);
                        for (int c = 0; c < 3; c++) {
                            acc[c] += om * val[c];
                            gacc[c] += om * g[c];
                        }
                        wsum += om;
                    }
                for (int c = 0; c < 3; c++) {
                    double ref = acc[c] / wsum, gbar = gacc[c] / wsum;
                    double bound = STAB_U * fabs(ref) +
                                   (1 + STAB_U) * ((2 * ew + stab_gamma_d(2.0 * m * m)) * fabs(ref) +
                                                   delta * gbar);
                    stab_worst_add(&worst, fabs(got[3 * t + c] - ref), bound);
                    negative += got[3 * t + c] < 0;
                }
            }
    char what[512];
    snprintf(what, sizeof what, "filter %s n=%u (m=%u): no NaN/Inf, none < 0", name, n, m);
    stab_exact(what, bad + negative);
    snprintf(what, sizeof what, "filter %s n=%u vs double (every %u. texel)", name, n, stride);
    stab_worst_report(what, &worst);
    wl_cubemap_release(cube);
}

/* A 256 x 128 lat-long sky of 1e-3 with one pixel of 1e6 whose direction is dir (a face centre,
 * a cube edge, a cube corner): the lone spike straddles faces at the edge and corner. */
static float *spike_image(unsigned w, unsigned h, const double dir[3])
{
    float *img = malloc((size_t)w * h * 3 * sizeof *img);
    for (size_t p = 0; p < (size_t)w * h; p++)
        for (int c = 0; c < 3; c++) img[3 * p + c] = stab_sky[c];
    double u, v;
    wl_dir_to_latlong(dir, &u, &v);
    unsigned col = (unsigned)floor(u * w) % w, row = (unsigned)lround(v * (h - 1));
    for (int c = 0; c < 3; c++) img[((size_t)row * w + col) * 3 + c] = stab_sun[c];
    return img;
}

static void test_filter(void)
{
    const unsigned w = 256, h = 128;
    static const double dirs[3][3] = {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}};
    static const char *names[3] = {"spike 1e6/1e-3 at face centre", "spike at cube edge",
                                   "spike at cube corner"};
    for (int s = 0; s < 3; s++) {
        float *img = spike_image(w, h, dirs[s]);
        for (unsigned n = 1; n <= WL_CUBE_MAX; n *= 2)
            if (s == 0 || n <= 64) check_filter(names[s], img, w, h, n, 1);
        free(img);
    }
    /* Zero and constant images: exact (the mean of equal values, rounded once). */
    float *img = malloc((size_t)w * h * 3 * sizeof *img);
    for (int k = 0; k < 2; k++) {
        for (size_t i = 0; i < (size_t)w * h * 3; i++) img[i] = k ? stab_sky[i % 3] : 0.0f;
        for (unsigned n = 1; n <= WL_CUBE_MAX; n *= 2) {
            wl_cubemap cube = NULL;
            CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img, w, h, n, &cube));
            const float *d = wl_cubemap_data(cube);
            size_t off = 0;
            for (size_t t = 0; t < 3 * wl_cubemap_texel_count(cube); t++) off += d[t] != img[t % 3];
            char what[512];
            snprintf(what, sizeof what, "filter %s n=%u: every texel exact", k ? "constant" : "zero",
                     n);
            stab_exact(what, off);
            wl_cubemap_release(cube);
        }
    }
    free(img);
}

/* ---- Haar, selection, reconstruction ------------------------------------------------------ */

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

/* The documented key ((r r + g g) + b b)(w w) in IEEE single, one rounding per operation. */
static float key(const float *c, size_t N, unsigned n, size_t i, int scheme, const float *w)
{
    volatile float r2 = c[i] * c[i], g2 = c[N + i] * c[N + i], b2 = c[2 * N + i] * c[2 * N + i];
    volatile float q = r2 + g2;
    q = q + b2;
    if (scheme == WL_SELECT_TRANSPORT) {
        volatile float w2 = w[i] * w[i];
        q = q * w2;
    } else if (scheme == WL_SELECT_AREA) {
        double a = wl_haar_support_area(n, (uint32_t)i);
        q = q * (float)(a * a);
    }
    return q > 0.0f ? q : 0.0f;
}

/* The rank of every index under a scheme: order[r] is the index of rank r. */
static uint32_t *reference_order(const float *c, unsigned n, int scheme, const float *w)
{
    size_t N = (size_t)6 * n * n;
    ranked *r = malloc(N * sizeof *r);
    for (size_t i = 0; i < N; i++) {
        r[i].p = key(c, N, n, i, scheme, w);
        r[i].i = (uint32_t)i;
    }
    qsort(r, N, sizeof *r, by_priority);
    uint32_t *order = malloc(N * sizeof *order);
    for (size_t i = 0; i < N; i++) order[i] = r[i].i;
    free(r);
    return order;
}

/* The weights of the transport scheme: a white diffuse receiver whose normal grazes the sun
 * (89.99 degrees from it), as wl_receiver_importance computes them, checked against double:
 * each texel weight max(0, n.d) Omega / pi is rounded to float once, then the float Haar, so
 * |w_float - |c|| <= gamma_{2l + 1} A (A of the double row). */
static float *grazing_weights(wl_context c, unsigned n, const double sun[3], int verify,
                              const char *label)
{
    size_t N = (size_t)6 * n * n;
    /* A unit vector perpendicular to the sun, tilted 1e-4 rad towards it. */
    double p[3] = {sun[1] - sun[2], sun[2] - sun[0], sun[0] - sun[1]};
    if (fabs(p[0]) + fabs(p[1]) + fabs(p[2]) < 1e-9) p[0] = 1, p[1] = -1, p[2] = 0;
    double lp = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    double nrm[3];
    for (int k = 0; k < 3; k++) nrm[k] = p[k] / lp + 1e-4 * sun[k];
    float *w = malloc(N * sizeof *w);
    CHECK_OK(c, wl_receiver_importance(c, n, nrm, w));
    if (!verify) return w;
    double *row = malloc(N * sizeof *row), *co = malloc(N * sizeof *co), *a = malloc(N * sizeof *a);
    unsigned char *lev = malloc(N);
    double len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                double cs = (d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2]) / len;
                row[((size_t)f * n + j) * n + i] =
                    (cs > 0 ? cs : 0) * wl_cube_texel_solid_angle(n, i, j) / 3.14159265358979323846;
            }
    stab_haar_forward_d(n, row, co, a, lev);
    stab_worst worst = {0};
    for (size_t i = 0; i < N; i++) {
        double bound = (stab_gamma(2.0 * lev[i] + 1) + stab_gamma_d(2.0 * lev[i] + 8)) * a[i] +
                       (2.0 * lev[i] + 1) * STAB_ETA;
        stab_worst_add(&worst, fabs(w[i] - fabs(co[i])), bound);
    }
    char what[512];
    snprintf(what, sizeof what, "importance, normal 89.99 deg from the sun, %s", label);
    stab_worst_report(what, &worst);
    snprintf(what, sizeof what, "importance %s: no NaN/Inf, none < 0", label);
    size_t bad = stab_nonfinite(w, N);
    for (size_t i = 0; i < N; i++) bad += w[i] < 0;
    stab_exact(what, bad);
    free(row);
    free(co);
    free(a);
    free(lev);
    return w;
}

typedef struct bounds_acc {
    stab_worst fwd, inv, err, trip;
    size_t select_bad, nonfinite, zero_exact;
} bounds_acc;

/* Everything one environment goes through, on context c. With verify, every output is checked
 * against its reference; always, every output is hashed into *h (for the other group sizes). */
static void run_lighting(wl_context c, unsigned n, const float *rgb, const double sun_dir[3],
                         int verify, const char *label, uint64_t *h)
{
    size_t N = (size_t)6 * n * n;
    unsigned L = stab_log2(n);
    wl_cubemap env = NULL;
    CHECK_OK(c, wl_cubemap_create(c, n, &env));
    memcpy(wl_cubemap_data(env), rgb, 3 * N * sizeof(float));
    float *w = grazing_weights(c, n, sun_dir, verify, label);
    *h = stab_hash(*h, w, N * sizeof *w);
    wl_lighting l = NULL;
    CHECK_OK(c, wl_lighting_create(c, n, &l));
    CHECK_OK(c, wl_lighting_set_env(l, env));

    /* All N coefficients, as the pipeline holds them. */
    wl_sparse_light all;
    CHECK_OK(c, wl_lighting_select(l, N, WL_SELECT_MAGNITUDE, NULL));
    CHECK_OK(c, wl_lighting_get(l, &all));
    CHECK(all.count == N);
    float *coef = malloc(3 * N * sizeof *coef);
    for (size_t i = 0; i < N; i++)
        for (int ch = 0; ch < 3; ch++) coef[ch * N + all.index[i]] = all.rgb[3 * i + ch];
    *h = stab_hash(*h, coef, 3 * N * sizeof *coef);

    bounds_acc acc;
    memset(&acc, 0, sizeof acc);
    double *x = NULL, *cd = NULL, *A = NULL, *dense = NULL, *xr = NULL, *sr = NULL, *sa = NULL;
    unsigned char *lev = NULL;
    double gam = stab_gamma(2.0 * L), gamd = stab_gamma_d(2.0 * L + 4);
    double env_norm2 = 0, trip_rel = 0;
    if (verify) {
        acc.nonfinite += stab_nonfinite(coef, 3 * N);
        x = malloc(3 * N * sizeof *x);
        cd = malloc(3 * N * sizeof *cd);
        A = malloc(3 * N * sizeof *A);
        lev = malloc(N);
        dense = malloc(N * sizeof *dense);
        xr = malloc(3 * N * sizeof *xr);
        sr = malloc(3 * N * sizeof *sr);
        sa = malloc(3 * N * sizeof *sa);
        for (int ch = 0; ch < 3; ch++) {
            for (size_t t = 0; t < N; t++) x[ch * N + t] = rgb[3 * t + ch];
            stab_haar_forward_d(n, x + ch * N, cd + ch * N, A + ch * N, lev);
            for (size_t i = 0; i < N; i++) {
                double bound = (stab_gamma(2.0 * lev[i]) + gamd) * A[ch * N + i] + 2.0 * L * STAB_ETA;
                stab_worst_add(&acc.fwd, fabs(coef[ch * N + i] - cd[ch * N + i]), bound);
            }
            /* The scale of the round trip's forward part at each texel: sum_i |psi_i(t)| A_i. */
            stab_haar_inverse_d(n, A + ch * N, sa + ch * N, 1);
        }
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double om = wl_cube_texel_solid_angle(n, i, j);
                for (unsigned f = 0; f < 6; f++)
                    for (int ch = 0; ch < 3; ch++) {
                        double v = rgb[3 * ((((size_t)f * n) + j) * n + i) + ch];
                        env_norm2 += om * v * v;
                    }
            }
    }

    size_t ks[4] = {0, 1, N / 100 ? N / 100 : 2, N};
    for (int s = 0; s <= WL_SELECT_AREA; s++) {
        uint32_t *order = verify ? reference_order(coef, n, s, w) : NULL;
        for (int q = 0; q < 4; q++) {
            size_t k = ks[q];
            wl_sparse_light sl;
            CHECK_OK(c, wl_lighting_select(l, k, (wl_select_scheme)s, s == WL_SELECT_TRANSPORT ? w : NULL));
            CHECK_OK(c, wl_lighting_get(l, &sl));
            *h = stab_hash(*h, sl.index, sl.count * sizeof *sl.index);
            *h = stab_hash(*h, sl.rgb, 3 * sl.count * sizeof *sl.rgb);
            wl_cubemap back = NULL;
            CHECK_OK(c, wl_light_reconstruct(c, &sl, n, &back));
            const float *bd = wl_cubemap_data(back);
            *h = stab_hash(*h, bd, 3 * N * sizeof *bd);
            double e_lib = -1;
            CHECK_OK(c, wl_cubemap_rel_l2(env, back, &e_lib));
            *h = stab_hash(*h, &e_lib, sizeof e_lib);
            if (verify) {
                /* The kept set: exactly the reference's first min(k, N) ranks, by index, values
                 * bitwise those of the forward transform. */
                size_t m = k < N ? k : N, bad = sl.count != m;
                char *want = calloc(N, 1);
                for (size_t r = 0; r < m; r++) want[order[r]] = 1;
                for (size_t r = 0; !bad && r < m; r++) {
                    uint32_t i = sl.index[r];
                    bad += i >= N || !want[i] || (r && i <= sl.index[r - 1]);
                    for (int ch = 0; ch < 3 && i < N; ch++)
                        bad += memcmp(&sl.rgb[3 * r + ch], &coef[ch * N + i], sizeof(float)) != 0;
                }
                free(want);
                acc.select_bad += bad;
                acc.nonfinite += stab_nonfinite(bd, 3 * N);
                /* The reconstruction against the double inverse of the same float coefficients:
                 * |x_float - x| <= gamma_{2L} sum_i |c_i psi_i(t)|, and the lighting error against
                 * its double value: |e_lib - e_ref| <= ||bound||_Omega / ||env||_Omega. */
                double num = 0, bnum = 0;
                for (int ch = 0; ch < 3; ch++) {
                    memset(dense, 0, N * sizeof *dense);
                    for (size_t r = 0; r < sl.count; r++) dense[sl.index[r]] = sl.rgb[3 * r + ch];
                    stab_haar_inverse_d(n, dense, xr + ch * N, 0);
                    stab_haar_inverse_d(n, dense, sr + ch * N, 1);
                }
                for (unsigned f = 0; f < 6; f++)
                    for (unsigned j = 0; j < n; j++)
                        for (unsigned i = 0; i < n; i++) {
                            size_t t = ((size_t)f * n + j) * n + i;
                            double om = wl_cube_texel_solid_angle(n, i, j);
                            for (int ch = 0; ch < 3; ch++) {
                                double bound = (gam + gamd) * sr[ch * N + t] + 2.0 * L * STAB_ETA;
                                stab_worst_add(&acc.inv, fabs(bd[3 * t + ch] - xr[ch * N + t]), bound);
                                if (sl.count == 0) acc.zero_exact += bd[3 * t + ch] != 0.0f;
                                double e = xr[ch * N + t] - rgb[3 * t + ch];
                                num += om * e * e;
                                bnum += om * bound * bound;
                                if (k == N && s == WL_SELECT_MAGNITUDE && rgb[3 * t + ch] > 0)
                                    trip_rel = fmax(trip_rel, fabs(bd[3 * t + ch] - rgb[3 * t + ch]) /
                                                                  rgb[3 * t + ch]);
                                if (k == N && s == WL_SELECT_MAGNITUDE) {
                                    /* Round trip: both transforms' bounds. */
                                    double tb = (gam + gamd) * (sr[ch * N + t] + sa[ch * N + t]) +
                                                4.0 * L * STAB_ETA;
                                    stab_worst_add(&acc.trip, fabs(bd[3 * t + ch] - rgb[3 * t + ch]), tb);
                                }
                            }
                        }
                if (env_norm2 > 0) {
                    double e_ref = sqrt(num / env_norm2), eb = sqrt(bnum / env_norm2);
                    stab_worst_add(&acc.err, fabs(e_lib - e_ref), eb + 2 * stab_gamma_d((double)N + 16) * e_ref);
                    if (k == 0) acc.zero_exact += e_lib != 1.0;
                } else {
                    /* An all-zero environment: the error is 0 whatever is kept. */
                    acc.zero_exact += e_lib != 0.0;
                }
            }
            wl_cubemap_release(back);
            wl_sparse_light_free(&sl);
        }
        free(order);
    }
    if (verify) {
        char what[512];
        snprintf(what, sizeof what, "haar forward %s", label);
        stab_worst_report(what, &acc.fwd);
        snprintf(what, sizeof what, "reconstruct (12 selections) %s", label);
        stab_worst_report(what, &acc.inv);
        snprintf(what, sizeof what, "lighting rel. L2 vs double %s", label);
        stab_worst_report(what, &acc.err);
        snprintf(what, sizeof what, "round trip k=N %s", label);
        stab_worst_report(what, &acc.trip);
        printf("[info] round trip k=N %s: worst texel relative error %.3g\n", label, trip_rel);
        snprintf(what, sizeof what, "selection = reference, k=0,1,1%%,N x 3 schemes %s", label);
        stab_exact(what, acc.select_bad);
        snprintf(what, sizeof what, "no NaN/Inf; k=0 exactly zero %s", label);
        stab_exact(what, acc.nonfinite + acc.zero_exact);
    }
    free(x);
    free(cd);
    free(A);
    free(lev);
    free(dense);
    free(xr);
    free(sr);
    free(sa);
    free(coef);
    free(w);
    wl_sparse_light_free(&all);
    wl_lighting_release(l);
    wl_cubemap_release(env);
}

/* The pipeline on the default context with the references, then again with each group size on
 * its own context: every output must have the same bits. */
static void run_case(unsigned n, const float *rgb, const double sun_dir[3], const char *label)
{
    uint64_t h0 = STAB_HASH0;
    stab_use(NULL);
    run_lighting(ctx, n, rgb, sun_dir, 1, label, &h0);
    size_t differ = 0;
    for (int z = 0; z < STAB_SIZES; z++) {
        uint64_t h = STAB_HASH0;
        stab_use(stab_sizes[z]);
        run_lighting(size_ctx[z], n, rgb, sun_dir, 0, label, &h);
        if (h != h0) {
            fprintf(stderr, "%s: outputs differ with WAVELIGHT_LOCAL_SIZE=%s\n", label, stab_sizes[z]);
            differ++;
        }
    }
    stab_use(NULL);
    char what[512];
    snprintf(what, sizeof what, "same bits, local sizes 1/7/64 %s", label);
    stab_exact(what, differ);
}

static void sun_direction(int c, unsigned n, double d[3])
{
    size_t s = stab_sun_texel(c <= STAB_ENV_SUN_CORNER ? c : STAB_ENV_SUN_CENTRE, n);
    size_t nn = (size_t)n * n;
    wl_cube_texel_dir(n, (unsigned)(s / nn), (unsigned)(s % n), (unsigned)(s % nn / n), 0.5, 0.5, d);
}

static void test_synthetic(void)
{
    for (int c = 0; c < STAB_ENV_COUNT; c++)
        for (unsigned n = 1; n <= WL_CUBE_MAX; n *= 2) {
            /* Above 128 (~3 s at 256, ~10 s at 512 per case), the centre sun and, at 256, the
             * zero map (all keys tie). */
            if (n == WL_CUBE_MAX && c != STAB_ENV_SUN_CENTRE) continue;
            if (n == 256 && c != STAB_ENV_SUN_CENTRE && c != STAB_ENV_ZERO) continue;
            size_t N = (size_t)6 * n * n;
            float *rgb = malloc(3 * N * sizeof *rgb);
            stab_fill_env(c, n, rgb);
            double d[3];
            sun_direction(c, n, d);
            char label[160];
            snprintf(label, sizeof label, "[%s, n=%u]", stab_env_names[c], n);
            run_case(n, rgb, d, label);
            free(rgb);
        }
}

/* ---- Real HDRIs ---------------------------------------------------------------------------- */

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

static int test_real(const char *dir)
{
    static const char *names[] = {"city", "courtyard", "forest", "interior",
                                  "night", "studio", "sunrise", "sunset"};
    int found = 0;
    for (size_t q = 0; q < sizeof names / sizeof names[0]; q++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s.exr", dir, names[q]);
        FILE *f = fopen(path, "rb");
        if (!f) continue;
        fclose(f);
        found++;
        float *rgb = NULL;
        unsigned w = 0, h = 0, ch = 0;
        CHECK_OK(ctx, wl_image_read_rgb(ctx, path, &rgb, &w, &h, &ch));
        /* As wl_cubemap_load_latlong: negatives (lossy codecs) to 0. */
        double lo = INFINITY, hi = 0;
        size_t nonfinite = 0;
        for (size_t i = 0; i < (size_t)w * h * 3; i++) {
            nonfinite += !isfinite(rgb[i]);
            if (rgb[i] < 0) rgb[i] = 0;
            if (rgb[i] > 0) lo = fmin(lo, rgb[i]);
            hi = fmax(hi, rgb[i]);
        }
        /* The brightest pixel against the median (the "1e5" a photographer means) and against
         * the smallest positive value. */
        size_t np = (size_t)w * h;
        float *lum = malloc(np * sizeof *lum);
        for (size_t i = 0; i < np; i++) lum[i] = rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2];
        qsort(lum, np, sizeof *lum, cmp_float);
        printf("[stability] %s: %ux%u, values %.3g .. %.3g; brightest / median pixel %.3g, "
               "largest / smallest positive value %.3g\n", names[q], w, h, lo, hi,
               lum[np - 1] / lum[np / 2], hi / lo);
        free(lum);
        CHECK(nonfinite == 0);
        char label[160];
        snprintf(label, sizeof label, "%s", names[q]);
        check_filter(label, rgb, w, h, 8, 5);
        const unsigned n = 64;
        wl_cubemap cube = NULL, loaded = NULL;
        CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, rgb, w, h, n, &cube));
        wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
        CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path, n, &opts, &loaded, NULL));
        snprintf(label, sizeof label, "%s: load = filter of the clamped pixels, n=64", names[q]);
        stab_exact(label, memcmp(wl_cubemap_data(cube), wl_cubemap_data(loaded),
                                 3 * wl_cubemap_texel_count(cube) * sizeof(float)) != 0);
        /* The brightest texel stands in for the sun of the grazing receiver. */
        const float *d = wl_cubemap_data(cube);
        size_t N = wl_cubemap_texel_count(cube), best = 0;
        for (size_t t = 0; t < N; t++)
            if (d[3 * t] + d[3 * t + 1] + d[3 * t + 2] > d[3 * best] + d[3 * best + 1] + d[3 * best + 2])
                best = t;
        double sd[3];
        size_t nn = (size_t)n * n;
        wl_cube_texel_dir(n, (unsigned)(best / nn), (unsigned)(best % n), (unsigned)(best % nn / n),
                          0.5, 0.5, sd);
        snprintf(label, sizeof label, "[%s, n=%u]", names[q], n);
        run_case(n, d, sd, label);
        wl_cubemap_release(cube);
        wl_cubemap_release(loaded);
        free(rgb);
    }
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
        test_filter();
        test_synthetic();
    }
    for (int z = 0; z < STAB_SIZES; z++) wl_context_release(size_ctx[z]);
    wl_context_release(ctx);
    return rc ? rc : wl_test_finish("test_stability_lighting");
}
