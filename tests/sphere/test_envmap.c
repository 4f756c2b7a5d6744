/* Area-correct filtering of lat-long images into cubemaps, checked against analytic answers:
 * constants stay exact, per-texel means of x, y, z (Arvo's polygon formula) under Mitsuba's
 * pixel placement, total flux of the bilinear interpolant; and the procedural sky. */
#include <string.h>
#include <time.h>

#include "wl_test.h"

#define PI 3.14159265358979323846

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* Integral of the direction over a texel, exact: half the sum over its great-circle edges of
 * the edge angle times the edge plane's unit normal, vertices counter-clockwise from outside. */
static void texel_vector_integral(unsigned n, unsigned f, unsigned i, unsigned j, double out[3])
{
    double v[4][3], mid[3], e1[3], e2[3], nrm[3];
    wl_cube_texel_dir(n, f, i, j, 0, 0, v[0]);
    wl_cube_texel_dir(n, f, i, j, 1, 0, v[1]);
    wl_cube_texel_dir(n, f, i, j, 1, 1, v[2]);
    wl_cube_texel_dir(n, f, i, j, 0, 1, v[3]);
    wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, mid);
    for (int c = 0; c < 3; c++) {
        e1[c] = v[1][c] - v[0][c];
        e2[c] = v[2][c] - v[0][c];
    }
    cross3(e1, e2, nrm);
    int reverse = dot3(nrm, mid) < 0;
    out[0] = out[1] = out[2] = 0;
    for (int e = 0; e < 4; e++) {
        const double *a = v[reverse ? 3 - e : e], *b = v[reverse ? (3 - e + 3) % 4 : (e + 1) % 4];
        double cr[3];
        cross3(a, b, cr);
        double len = sqrt(dot3(cr, cr)), angle = atan2(len, dot3(a, b));
        for (int c = 0; c < 3; c++) out[c] += 0.5 * angle * cr[c] / len;
    }
}

/* Exact flux of Mitsuba's bilinear interpolant: columns average out over the period, and each
 * row interval integrates the linear blend against sin(theta) in closed form. */
static void latlong_flux(const float *rgb, unsigned w, unsigned h, double out[3])
{
    out[0] = out[1] = out[2] = 0;
    double *g = calloc((size_t)h * 3, sizeof(double));
    for (unsigned r = 0; r < h; r++)
        for (unsigned c = 0; c < w; c++)
            for (int k = 0; k < 3; k++) g[r * 3 + k] += rgb[((size_t)r * w + c) * 3 + k] / (double)w;
    double dt = PI / (h - 1);
    for (unsigned r = 0; r + 1 < h; r++) {
        double t0 = r * dt, t1 = (r + 1) * dt;
        double a = cos(t0) - cos(t1), b = (-dt * cos(t1) + sin(t1) - sin(t0)) / dt;
        for (int k = 0; k < 3; k++) out[k] += 2 * PI * (g[r * 3 + k] * (a - b) + g[(r + 1) * 3 + k] * b);
    }
    free(g);
}

static void cube_flux(wl_cubemap c, double out[3])
{
    unsigned n = wl_cubemap_size(c);
    const float *d = wl_cubemap_data(c);
    out[0] = out[1] = out[2] = 0;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double w = wl_cube_texel_solid_angle(n, i, j);
                for (int k = 0; k < 3; k++) out[k] += w * d[(((size_t)f * n + j) * n + i) * 3 + k];
            }
}

static void test_constant(wl_context ctx)
{
    static const unsigned dims[][2] = {{64, 1}, {64, 4}, {512, 32}, {16, 8}};
    for (unsigned t = 0; t < 4; t++) {
        unsigned w = dims[t][0], h = w / 2, n = dims[t][1];
        float *img = malloc((size_t)w * h * 3 * sizeof(float));
        for (size_t k = 0; k < (size_t)w * h; k++) {
            img[k * 3] = 0.37f;
            img[k * 3 + 1] = 1.0f;
            img[k * 3 + 2] = 1234.5f;
        }
        wl_cubemap c;
        CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img, w, h, n, &c));
        const float *d = wl_cubemap_data(c);
        size_t off = 0;
        for (size_t k = 0; k < wl_cubemap_texel_count(c); k++)
            off += d[k * 3] != 0.37f || d[k * 3 + 1] != 1.0f || d[k * 3 + 2] != 1234.5f;
        CHECK(off == 0);
        wl_cubemap_release(c);
        free(img);
    }
}

/* R, G, B = x, y, z of each pixel's direction as Mitsuba places it. A half-pixel slip in u or
 * a pixel-centre reading of v moves the means by ~6e-3, far above the tolerance. */
static void test_analytic_directions(wl_context ctx)
{
    const unsigned w = 512, h = 256;
    float *img = malloc((size_t)w * h * 3 * sizeof(float));
    for (unsigned r = 0; r < h; r++)
        for (unsigned c = 0; c < w; c++) {
            double d[3];
            wl_latlong_to_dir((c + 0.5) / w, (double)r / (h - 1), d);
            for (int k = 0; k < 3; k++) img[((size_t)r * w + c) * 3 + k] = (float)d[k];
        }
    static const unsigned sizes[] = {1, 16, 64};
    for (unsigned s = 0; s < 3; s++) {
        unsigned n = sizes[s];
        wl_cubemap c;
        CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img, w, h, n, &c));
        const float *d = wl_cubemap_data(c);
        double worst = 0;
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < n; j++)
                for (unsigned i = 0; i < n; i++) {
                    double vi[3], om = wl_cube_texel_solid_angle(n, i, j);
                    texel_vector_integral(n, f, i, j, vi);
                    for (int k = 0; k < 3; k++)
                        worst = fmax(worst, fabs(d[(((size_t)f * n + j) * n + i) * 3 + k] - vi[k] / om));
                }
        printf("analytic x,y,z means, %ux%u -> n=%u: worst texel error %.3g\n", w, h, n, worst);
        CHECK(worst < 1e-4);
        wl_cubemap_release(c);
    }
    free(img);
}

static void test_flux(wl_context ctx)
{
    const unsigned w = 256, h = 128;
    float *img = malloc((size_t)w * h * 3 * sizeof(float));
    unsigned long long st = 5;
    for (size_t k = 0; k < (size_t)w * h * 3; k++) img[k] = (float)wl_test_rand(&st);
    /* A few very bright pixels, as a sun would be. */
    for (int k = 0; k < 4; k++) img[((size_t)(20 + 30 * k) * w + (size_t)(17 + 50 * k)) * 3 + 1] = 5000.0f;
    double want[3];
    latlong_flux(img, w, h, want);
    static const unsigned sizes[] = {1, 8, 32, 128, 512};
    for (unsigned s = 0; s < 5; s++) {
        wl_cubemap c;
        CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img, w, h, sizes[s], &c));
        double got[3], worst = 0;
        cube_flux(c, got);
        for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(got[k] - want[k]) / want[k]);
        printf("flux, random %ux%u with 4 hot pixels -> n=%u: relative error %.3g\n", w, h, sizes[s], worst);
        CHECK(worst < 2e-3);
        wl_cubemap_release(c);
    }
    free(img);
}

static void test_filter_errors(wl_context ctx)
{
    float img[8 * 4 * 3] = {0};
    wl_cubemap c = (wl_cubemap)1;
    CHECK_ERR(ctx, wl_cubemap_from_latlong(ctx, img, 8, 3, 4, &c), WL_ERROR_INVALID_ARGUMENT);
    CHECK(c == NULL);
    CHECK(strstr(wl_last_error_message(ctx), "8x3") != NULL);
    CHECK_ERR(ctx, wl_cubemap_from_latlong(ctx, img, 2, 1, 4, &c), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_cubemap_from_latlong(ctx, img, 8, 4, 5, &c), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_cubemap_from_latlong(ctx, NULL, 8, 4, 4, &c), WL_ERROR_INVALID_ARGUMENT);
}

static void test_timing(wl_context ctx)
{
    const unsigned w = 1024, h = 512;
    float *img = malloc((size_t)w * h * 3 * sizeof(float));
    wl_procedural_sky(w, img);
    static const unsigned sizes[] = {64, 512};
    for (int s = 0; s < 2; s++) {
        wl_cubemap c;
        struct timespec t0, t1;
        timespec_get(&t0, TIME_UTC);
        CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img, w, h, sizes[s], &c));
        timespec_get(&t1, TIME_UTC);
        printf("timing: %ux%u -> n=%u filtered in %.3f s\n", w, h, sizes[s],
               (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
        wl_cubemap_release(c);
    }
    free(img);
}

static void test_sky(wl_context ctx)
{
    const unsigned w = 2048, h = 1024;
    float *a = malloc((size_t)w * h * 3 * sizeof(float)), *b = malloc((size_t)w * h * 3 * sizeof(float));
    CHECK_OK(NULL, wl_procedural_sky(w, a));
    CHECK_OK(NULL, wl_procedural_sky(w, b));
    CHECK(memcmp(a, b, (size_t)w * h * 3 * sizeof(float)) == 0);
    size_t bad = 0, peak = 0;
    for (size_t k = 0; k < (size_t)w * h * 3; k++) {
        bad += !(isfinite(a[k]) && a[k] > 0);
        if (k % 3 == 1 && a[k] > a[peak * 3 + 1]) peak = k / 3;
    }
    CHECK(bad == 0);
    /* The sun: near 35 degrees elevation, ~1e4 x the sky, 0.5 degrees in radius. */
    double d[3];
    unsigned pr = (unsigned)(peak / w), pc = (unsigned)(peak % w);
    wl_latlong_to_dir((pc + 0.5) / w, (double)pr / (h - 1), d);
    double elevation = asin(d[1]) * 180 / PI;
    CHECK_NEAR(elevation, 35, 1.0);
    double sky_mean = 0, sky_w = 0;
    for (unsigned r = 0; r < h / 2; r += 8) {
        double wt = sin(PI * r / (h - 1));
        sky_mean += wt * a[((size_t)r * w + (pc + w / 2) % w) * 3 + 1];
        sky_w += wt;
    }
    sky_mean /= sky_w;
    double local = a[((size_t)pr * w + (pc + 40) % w) * 3 + 1], sun = a[peak * 3 + 1] - local;
    printf("sky: sun at %.2f deg elevation, sun/sky radiance %.3g\n", elevation, sun / sky_mean);
    CHECK(sun / sky_mean > 3e3 && sun / sky_mean < 3e4);
    double flux = 0;
    size_t partial = 0;
    for (unsigned r = pr - 12; r <= pr + 12; r++) {
        double dom = 2 * PI / w * (cos(PI * (r - 0.5) / (h - 1)) - cos(PI * (r + 0.5) / (h - 1)));
        for (unsigned c = pc - 12; c <= pc + 12; c++) {
            double frac = (a[((size_t)r * w + c) * 3 + 1] - local) / sun;
            flux += frac * dom;
            partial += frac > 0.05 && frac < 0.95;
        }
    }
    double disk = 2 * PI * (1 - cos(0.5 * PI / 180));
    printf("sky: sun solid angle %.4g sr (disk of 0.5 deg: %.4g), %zu partly covered pixels\n", flux,
           disk, partial);
    CHECK_NEAR(flux / disk, 1, 0.03);
    CHECK(partial >= 8);
    /* Blue above, darker ground below. */
    const float *zen = a, *nadir = a + ((size_t)(h - 1) * w) * 3, *mid = a + ((size_t)(h / 3) * w) * 3;
    CHECK(zen[2] > zen[0]);
    CHECK(nadir[1] < 0.3 * mid[1]);

    /* The filtered sky keeps its flux, sun included. */
    wl_cubemap c;
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, a, w, h, 64, &c));
    double want[3], got[3];
    latlong_flux(a, w, h, want);
    cube_flux(c, got);
    for (int k = 0; k < 3; k++) CHECK_NEAR(got[k] / want[k], 1, 2e-3);
    wl_cubemap_release(c);

    CHECK_ERR(NULL, wl_procedural_sky(5, a), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_procedural_sky(2, a), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_procedural_sky(64, NULL), WL_ERROR_INVALID_ARGUMENT);
    free(a);
    free(b);
}

int main(void)
{
    wl_context ctx = wl_test_context();
    test_constant(ctx);
    test_analytic_directions(ctx);
    test_flux(ctx);
    test_filter_errors(ctx);
    test_sky(ctx);
    test_timing(ctx);
    wl_context_release(ctx);
    return wl_test_finish("test_envmap");
}
