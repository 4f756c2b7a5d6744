/* BSDF evaluation (lib/scene/bsdf.c) against independent double-precision formulas: textbook GGX and
 * Smith forms, the complex-arithmetic Fresnel equations, quadrature for energy and normalisation,
 * reciprocity, one-sidedness, two-sided mirroring and the albedo x scalar split. */
#include <complex.h>
#include <math.h>
#include <string.h>

#include "scene/bsdf.h"
#include "wl_test.h"

#define PI 3.14159265358979323846

static double dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void random_dir(unsigned long long *st, double d[3])
{
    double z = 2 * wl_test_rand(st) - 1, phi = 2 * PI * wl_test_rand(st), r = sqrt(1 - z * z);
    d[0] = r * cos(phi);
    d[1] = r * sin(phi);
    d[2] = z;
}

static wl_lobe diffuse(double r, double g, double b)
{
    wl_lobe l;
    memset(&l, 0, sizeof l);
    l.type = WL_LOBE_DIFFUSE;
    l.reflectance[0] = r;
    l.reflectance[1] = g;
    l.reflectance[2] = b;
    return l;
}

static wl_lobe conductor(wl_microfacet d, double alpha, const double eta[3], const double k[3],
                         const double spec[3])
{
    wl_lobe l;
    memset(&l, 0, sizeof l);
    l.type = WL_LOBE_ROUGHCONDUCTOR;
    l.distribution = d;
    l.alpha = alpha;
    for (int c = 0; c < 3; c++) {
        l.eta[c] = eta ? eta[c] : 0.0;
        l.k[c] = k ? k[c] : 1.0;
        l.specular_reflectance[c] = spec ? spec[c] : 1.0;
    }
    return l;
}

static wl_material one_sided(wl_lobe l)
{
    wl_material m;
    m.twosided = 0;
    m.front = m.back = l;
    return m;
}

/* Textbook forms, written differently from Mitsuba's on purpose. */
static double ref_ggx_d(double a, double c)
{
    double t = c * c * (a * a - 1) + 1;
    return c > 0 ? a * a / (PI * t * t) : 0;
}
static double ref_ggx_g1(double a, double c) /* Walter et al. 2007, eq. 34, for v.m > 0 */
{
    return 2 * c / (c + sqrt(a * a + (1 - a * a) * c * c));
}
static double ref_fresnel(double cos_i, double eta, double k)
{
    double complex n = eta + k * I, n2 = n * n;
    double s2 = 1 - cos_i * cos_i;
    double complex root = csqrt(n2 - s2);
    double complex rs = (cos_i - root) / (cos_i + root);
    double complex rp = (n2 * cos_i - root) / (n2 * cos_i + root);
    return 0.5 * (creal(rs * conj(rs)) + creal(rp * conj(rp)));
}
static double ref_beckmann_g1_exact(double a, double c)
{
    double tan_t = sqrt(1 - c * c) / c, x = 1 / (a * tan_t);
    return 2 / (1 + erf(x) + exp(-x * x) / (x * sqrt(PI)));
}

static void test_against_reference(void)
{
    unsigned long long st = 12345;
    const double eta[3] = {0.2, 0.9, 1.1}, k[3] = {3.9, 2.4, 2.2}, spec[3] = {0.9, 0.8, 0.7};
    const double n[3] = {0, 0, 1};
    double worst = 0;
    for (int trial = 0; trial < 20000; trial++) {
        double a = 0.05 + 0.95 * wl_test_rand(&st), wi[3], wo[3], rgb[3];
        random_dir(&st, wi);
        random_dir(&st, wo);
        wi[2] = fabs(wi[2]);
        wo[2] = fabs(wo[2]);
        wl_material m = one_sided(conductor(WL_MICROFACET_GGX, a, eta, k, spec));
        wl_bsdf_eval(&m, n, wi, wo, rgb);
        double h[3] = {wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]}, hl = sqrt(dot(h, h));
        for (int c = 0; c < 3; c++) h[c] /= hl;
        double D = ref_ggx_d(a, h[2]), G = ref_ggx_g1(a, wi[2]) * ref_ggx_g1(a, wo[2]);
        for (int c = 0; c < 3; c++) {
            double want = spec[c] * ref_fresnel(dot(wi, h), eta[c], k[c]) * D * G / (4 * wi[2]);
            if (D * h[2] <= 1e-20) want = 0; /* Mitsuba's cut-off */
            double err = fabs(rgb[c] - want) / fmax(want, 1e-300);
            if (want == 0) err = fabs(rgb[c]);
            if (err > worst) worst = err;
        }
    }
    printf("GGX roughconductor vs textbook forms: worst relative error %.3g\n", worst);
    CHECK(worst < 1e-9);

    /* Fresnel alone, over angles and IORs, including k = 0 (a dielectric from outside). */
    double fw = 0;
    for (int i = 0; i <= 100; i++) {
        double c = i / 100.0;
        static const double etas[4][2] = {{0.2, 3.9}, {1.5, 0.0}, {0.0, 1.0}, {2.5, 0.3}};
        for (int j = 0; j < 4; j++) {
            double e = fabs(wl_fresnel_conductor(c, etas[j][0], etas[j][1]) -
                            ref_fresnel(c, etas[j][0], etas[j][1]));
            if (e > fw) fw = e;
        }
        CHECK_NEAR(wl_fresnel_conductor(c, 0.0, 1.0), 1.0, 1e-15); /* material="none" */
    }
    CHECK(fw < 1e-12);

    /* Beckmann: Mitsuba's rational G1 is within its stated 0.35% of the exact one. */
    double bw = 0;
    for (int i = 1; i < 200; i++) {
        double c = i / 200.0;
        for (double a = 0.05; a < 1.0; a += 0.1) {
            double e = fabs(wl_microfacet_g1(WL_MICROFACET_BECKMANN, a, c, 1.0) /
                                ref_beckmann_g1_exact(a, c) - 1);
            if (e > bw) bw = e;
        }
    }
    CHECK(bw < 0.0035);
    /* Beckmann D closed form. */
    CHECK_NEAR(wl_microfacet_d(WL_MICROFACET_BECKMANN, 0.3, 0.8),
               exp(-(0.36 / 0.64) / 0.09) / (PI * 0.09 * pow(0.8, 4)), 1e-12);
    /* G1 is zero when the microfacet faces away from v. */
    CHECK(wl_microfacet_g1(WL_MICROFACET_GGX, 0.5, 0.5, -0.1) == 0);
}

/* 2 pi int_0^1 D(mu) mu dmu, by the midpoint rule in t = tan^2 theta mapped to [0, 1). */
static double d_normalisation(wl_microfacet type, double a)
{
    const int N = 400000;
    double sum = 0;
    for (int i = 0; i < N; i++) {
        double u = (i + 0.5) / N;          /* t = a^2 u / (1 - u): resolves the peak */
        double t = a * a * u / (1 - u), dt = a * a / ((1 - u) * (1 - u)) / N;
        double mu = 1 / sqrt(1 + t);       /* dmu = -mu^3 / 2 dt */
        sum += wl_microfacet_d(type, a, mu) * mu * (0.5 * mu * mu * mu) * dt;
    }
    return 2 * PI * sum;
}

/* The hemispherical integral of eval over wo (eval holds the cosine already). */
static void albedo_integral(const wl_material *m, const double wi[3], double out[3])
{
    const int NT = 600, NP = 600;
    const double n[3] = {0, 0, 1};
    out[0] = out[1] = out[2] = 0;
    for (int i = 0; i < NT; i++) {
        double th = (i + 0.5) * (PI / 2) / NT;
        for (int j = 0; j < NP; j++) {
            double ph = (j + 0.5) * 2 * PI / NP, rgb[3];
            double wo[3] = {sin(th) * cos(ph), sin(th) * sin(ph), cos(th)};
            wl_bsdf_eval(m, n, wi, wo, rgb);
            double w = sin(th) * (PI / 2 / NT) * (2 * PI / NP);
            for (int c = 0; c < 3; c++) out[c] += rgb[c] * w;
        }
    }
}

static void test_energy(void)
{
    for (int t = 0; t < 2; t++) {
        wl_microfacet type = t ? WL_MICROFACET_GGX : WL_MICROFACET_BECKMANN;
        static const double alphas[4] = {0.05, 0.2, 0.5, 1.0};
        for (int i = 0; i < 4; i++) CHECK_NEAR(d_normalisation(type, alphas[i]), 1.0, 1e-6);
    }
    wl_material d = one_sided(diffuse(0.2, 0.5, 0.8));
    double wi[3] = {0.6, 0, 0.8}, alb[3];
    albedo_integral(&d, wi, alb);
    CHECK_NEAR(alb[0], 0.2, 1e-5);
    CHECK_NEAR(alb[1], 0.5, 1e-5);
    CHECK_NEAR(alb[2], 0.8, 1e-5);
    /* A white GGX mirror loses energy to single-scattering shadowing only: below 1, close to it
     * when smooth. At alpha 0.5 and 36.87 degrees Mitsuba 3.9.1 (scalar_rgb, BSDF::eval on a
     * 200 x 200 midpoint grid) integrates to 0.679645. */
    wl_material g = one_sided(conductor(WL_MICROFACET_GGX, 0.5, NULL, NULL, NULL));
    albedo_integral(&g, wi, alb);
    printf("GGX alpha 0.5 white furnace at 36.87 degrees: %.6f\n", alb[0]);
    CHECK_NEAR(alb[0], 0.679645, 2e-4);
    g.front.alpha = 0.1;
    albedo_integral(&g, wi, alb);
    CHECK(alb[0] < 1.0 && alb[0] > 0.97);
}

static void test_symmetry_and_sides(void)
{
    unsigned long long st = 99;
    const double n[3] = {0, 0, 1};
    wl_material g = one_sided(conductor(WL_MICROFACET_GGX, 0.5, NULL, NULL, NULL));
    wl_material d = one_sided(diffuse(0.5, 0.5, 0.5));
    double worst = 0;
    for (int trial = 0; trial < 5000; trial++) {
        double wi[3], wo[3], a[3], b[3];
        random_dir(&st, wi);
        random_dir(&st, wo);
        wi[2] = fabs(wi[2]) + 1e-3;
        wo[2] = fabs(wo[2]) + 1e-3;
        double li = sqrt(dot(wi, wi)), lo = sqrt(dot(wo, wo));
        for (int c = 0; c < 3; c++) {
            wi[c] /= li;
            wo[c] /= lo;
        }
        /* Reciprocity of f = eval / cos(theta_o). */
        wl_bsdf_eval(&g, n, wi, wo, a);
        wl_bsdf_eval(&g, n, wo, wi, b);
        double fa = a[0] / wo[2], fb = b[0] / wi[2];
        if (fa > 0) {
            double e = fabs(fa - fb) / fa;
            if (e > worst) worst = e;
        }
        /* One-sided: black with the viewer or the light below. */
        double wi_b[3] = {wi[0], wi[1], -wi[2]}, wo_b[3] = {wo[0], wo[1], -wo[2]};
        wl_bsdf_eval(&g, n, wi_b, wo, a);
        CHECK(a[0] == 0 && a[1] == 0 && a[2] == 0);
        wl_bsdf_eval(&g, n, wi, wo_b, a);
        CHECK(a[0] == 0);
        wl_bsdf_eval(&d, n, wi_b, wo_b, a);
        CHECK(a[0] == 0);
        CHECK(wl_bsdf_eval_scalar(&d, n, wi_b, wo_b) == 0);
        /* Two-sided: the back is the front lobe with both directions mirrored. */
        wl_material ts = g;
        ts.twosided = 1;
        wl_bsdf_eval(&ts, n, wi_b, wo_b, a);
        wl_bsdf_eval(&g, n, wi, wo, b);
        CHECK_NEAR(a[0], b[0], 1e-12 * fmax(1, b[0]));
        /* ...and a separate back lobe is used there. */
        ts.back = diffuse(0.1, 0.2, 0.3);
        wl_bsdf_eval(&ts, n, wi_b, wo_b, a);
        CHECK_NEAR(a[2], 0.3 * wo[2] / PI, 1e-12);
        /* Viewer in front but light behind: black even when two-sided (no transmission). */
        wl_bsdf_eval(&ts, n, wi, wo_b, a);
        CHECK(a[0] == 0);
    }
    printf("GGX alpha 0.5 reciprocity: worst relative error %.3g\n", worst);
    CHECK(worst < 1e-10);
    /* Grazing viewer exactly in the tangent plane: black, like Mitsuba (cos_i > 0 required). */
    double rgb[3], wi[3] = {1, 0, 0}, wo[3] = {0, 0, 1};
    wl_material ts = d;
    ts.twosided = 1;
    wl_bsdf_eval(&ts, n, wi, wo, rgb);
    CHECK(rgb[0] == 0);
}

static void test_factoring(void)
{
    unsigned long long st = 7;
    const double n[3] = {0.0, 0.6, 0.8}, spec[3] = {0.9, 0.5, 0.2};
    const double grey_eta[3] = {1.5, 1.5, 1.5}, grey_k[3] = {2, 2, 2};
    const double rgb_eta[3] = {0.2, 0.9, 1.1}, rgb_k[3] = {3.9, 2.4, 2.2};
    wl_material mats[4] = {one_sided(diffuse(0.3, 0.6, 0.9)),
                           one_sided(conductor(WL_MICROFACET_GGX, 0.3, NULL, NULL, spec)),
                           one_sided(conductor(WL_MICROFACET_BECKMANN, 0.2, grey_eta, grey_k, spec)),
                           one_sided(conductor(WL_MICROFACET_GGX, 0.3, rgb_eta, rgb_k, spec))};
    mats[0].twosided = 1;
    mats[0].back = diffuse(0.1, 0.1, 0.1);
    const char *why = NULL;
    for (int i = 0; i < 3; i++) CHECK(wl_bsdf_factorable(&mats[i], &why) && *why == 0);
    CHECK(!wl_bsdf_factorable(&mats[3], &why) && strstr(why, "RGB"));
    for (int i = 0; i < 3; i++)
        for (int trial = 0; trial < 2000; trial++) {
            double wi[3], wo[3], rgb[3], alb[3];
            random_dir(&st, wi);
            random_dir(&st, wo);
            wl_bsdf_eval(&mats[i], n, wi, wo, rgb);
            wl_bsdf_albedo(&mats[i], dot(wi, n) < 0, alb);
            double s = wl_bsdf_eval_scalar(&mats[i], n, wi, wo);
            for (int c = 0; c < 3; c++) CHECK_NEAR(rgb[c], alb[c] * s, 1e-12 * fmax(1, rgb[c]));
        }
    double alb[3];
    wl_bsdf_albedo(&mats[1], 1, alb); /* one-sided: nothing on the back */
    CHECK(alb[0] == 0 && alb[1] == 0);
    wl_bsdf_albedo(&mats[0], 1, alb);
    CHECK(alb[0] == 0.1);
}

int main(void)
{
    test_against_reference();
    test_energy();
    test_symmetry_and_sides();
    test_factoring();
    return wl_test_finish("test_bsdf");
}
