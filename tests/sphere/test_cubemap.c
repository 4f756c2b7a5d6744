/* Cube geometry and the cubemap object: OpenGL face orientation, Mitsuba's lat-long directions,
 * direction <-> texel round trips, exact solid angles against numeric integration, rel_l2,
 * and the nearest-texel lat-long export. */
#include <string.h>

#include "wl_test.h"

#define PI 3.14159265358979323846

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static void random_dir(unsigned long long *st, double d[3])
{
    double z = 2 * wl_test_rand(st) - 1, phi = 2 * PI * wl_test_rand(st), r = sqrt(1 - z * z);
    d[0] = r * cos(phi);
    d[1] = r * sin(phi);
    d[2] = z;
}

/* The OpenGL table, written out: face centres and where the top-left corner (i = j = 0) lies. */
static void test_face_orientation(void)
{
    static const double centre[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    static const double top_left[6][3] = {{1, 1, 1}, {-1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {-1, 1, 1}, {1, 1, -1}};
    static const double top_right[6][3] = {{1, 1, -1}, {-1, 1, 1}, {1, 1, -1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, -1}};
    for (unsigned f = 0; f < 6; f++) {
        double d[3];
        wl_cube_texel_dir(1, f, 0, 0, 0.5, 0.5, d);
        for (int c = 0; c < 3; c++) CHECK_NEAR(d[c], centre[f][c], 1e-15);
        wl_cube_texel_dir(4, f, 0, 0, 0, 0, d);
        for (int c = 0; c < 3; c++) CHECK_NEAR(d[c], top_left[f][c] / sqrt(3.0), 1e-15);
        wl_cube_texel_dir(4, f, 3, 0, 1, 0, d);
        for (int c = 0; c < 3; c++) CHECK_NEAR(d[c], top_right[f][c] / sqrt(3.0), 1e-15);
        float axis[3] = {(float)centre[f][0] * 2.5f, (float)centre[f][1] * 2.5f, (float)centre[f][2] * 2.5f};
        unsigned ff = 9, i = 9, j = 9;
        CHECK_OK(NULL, wl_cube_dir_to_texel(1, axis, &ff, &i, &j));
        CHECK(ff == f && i == 0 && j == 0);
        CHECK_OK(NULL, wl_cube_dir_to_texel(8, axis, &ff, &i, &j));
        CHECK(ff == f && i == 4 && j == 4);
    }
    /* A side face's top row looks up (+Y): OpenGL's t runs downwards on the side faces. */
    double d[3];
    for (unsigned f = 0; f < 6; f++) {
        if (f == 2 || f == 3) continue;
        wl_cube_texel_dir(16, f, 8, 0, 0.5, 0.5, d);
        CHECK(d[1] > 0.6);
        wl_cube_texel_dir(16, f, 8, 15, 0.5, 0.5, d);
        CHECK(d[1] < -0.6);
    }
}

static void test_latlong_directions(void)
{
    static const double uv[][2] = {{0, 0.5}, {0.25, 0.5}, {0.5, 0.5}, {0.75, 0.5}, {0.3, 0}, {0.8, 1}};
    static const double want[][3] = {{0, 0, -1}, {1, 0, 0}, {0, 0, 1}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
    for (unsigned k = 0; k < 6; k++) {
        double d[3];
        wl_latlong_to_dir(uv[k][0], uv[k][1], d);
        for (int c = 0; c < 3; c++) CHECK_NEAR(d[c], want[k][c], 1e-15);
    }
    double u, v;
    const double minus_z[3] = {0, 0, -3}, plus_x[3] = {2, 0, 0}, plus_y[3] = {0, 5, 0};
    wl_dir_to_latlong(minus_z, &u, &v);
    CHECK_NEAR(u, 0, 1e-15);
    CHECK_NEAR(v, 0.5, 1e-15);
    wl_dir_to_latlong(plus_x, &u, &v);
    CHECK_NEAR(u, 0.25, 1e-15);
    wl_dir_to_latlong(plus_y, &u, &v);
    CHECK_NEAR(v, 0, 1e-15);
    /* Just left of the seam wraps to u close to 1, never to 1 itself. */
    const double seam[3] = {-1e-18, 0, -1};
    wl_dir_to_latlong(seam, &u, &v);
    CHECK(u >= 0 && u < 1);
    unsigned long long st = 42;
    double worst = 0;
    for (int k = 0; k < 20000; k++) {
        double d[3], e[3];
        random_dir(&st, d);
        wl_dir_to_latlong(d, &u, &v);
        CHECK(u >= 0 && u < 1 && v >= 0 && v <= 1);
        wl_latlong_to_dir(u, v, e);
        for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(d[c] - e[c]));
    }
    CHECK_NEAR(worst, 0, 1e-14);
}

/* d lies in the spherical quad of texel (f, i, j): on the inner side of its four edge planes. */
static int texel_contains(unsigned n, unsigned f, unsigned i, unsigned j, const double d[3])
{
    double c[4][3], mid[3];
    wl_cube_texel_dir(n, f, i, j, 0, 0, c[0]);
    wl_cube_texel_dir(n, f, i, j, 1, 0, c[1]);
    wl_cube_texel_dir(n, f, i, j, 1, 1, c[2]);
    wl_cube_texel_dir(n, f, i, j, 0, 1, c[3]);
    wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, mid);
    for (int e = 0; e < 4; e++) {
        double nrm[3];
        cross3(c[e], c[(e + 1) % 4], nrm);
        double side = dot3(nrm, mid), s = dot3(nrm, d);
        if (side * s < 0 && fabs(s) > 1e-12 * sqrt(dot3(nrm, nrm))) return 0;
    }
    return 1;
}

static void test_round_trips(void)
{
    static const unsigned sizes[] = {1, 2, 8, 64, 512};
    unsigned long long st = 7;
    for (unsigned s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        unsigned n = sizes[s], bad = 0;
        for (int k = 0; k < 20000; k++) {
            double d[3];
            random_dir(&st, d);
            double len = 0.01 + 10 * wl_test_rand(&st);
            float fd[3] = {(float)(d[0] * len), (float)(d[1] * len), (float)(d[2] * len)};
            double dd[3] = {fd[0], fd[1], fd[2]};
            unsigned f, i, j;
            CHECK_OK(NULL, wl_cube_dir_to_texel(n, fd, &f, &i, &j));
            if (f > 5 || i >= n || j >= n || !texel_contains(n, f, i, j, dd)) bad++;
        }
        CHECK(bad == 0);
        /* Every texel centre (sampled at 512) maps back to its own texel. */
        unsigned step = n > 64 ? 37 : 1, wrong = 0;
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < n; j += step)
                for (unsigned i = 0; i < n; i += step) {
                    double d[3];
                    wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                    float fd[3] = {(float)d[0], (float)d[1], (float)d[2]};
                    unsigned ff, ii, jj;
                    wl_cube_dir_to_texel(n, fd, &ff, &ii, &jj);
                    wrong += ff != f || ii != i || jj != j;
                }
        CHECK(wrong == 0);
    }
    unsigned f, i, j;
    const float zero[3] = {0, 0, 0}, nan3[3] = {NAN, 0, 1}, inf3[3] = {0, INFINITY, 0};
    CHECK_ERR(NULL, wl_cube_dir_to_texel(4, zero, &f, &i, &j), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_cube_dir_to_texel(4, nan3, &f, &i, &j), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_cube_dir_to_texel(4, inf3, &f, &i, &j), WL_ERROR_INVALID_ARGUMENT);
    const float x[3] = {1, 0, 0};
    CHECK_ERR(NULL, wl_cube_dir_to_texel(6, x, &f, &i, &j), WL_ERROR_INVALID_ARGUMENT);
}

/* Composite 8-point Gauss-Legendre of dOmega = dA / (1 + x^2 + y^2)^(3/2) over the texel. */
static double numeric_solid_angle(unsigned n, unsigned i, unsigned j)
{
    static const double gx[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
    static const double gw[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
    const int sub = 16;
    double x0 = 2.0 * i / n - 1, y0 = 2.0 * j / n - 1, h = 2.0 / n / sub, sum = 0;
    for (int sy = 0; sy < sub; sy++)
        for (int sx = 0; sx < sub; sx++)
            for (int a = 0; a < 8; a++)
                for (int b = 0; b < 8; b++) {
                    double ta = a < 4 ? -gx[3 - a] : gx[a - 4], wa = a < 4 ? gw[3 - a] : gw[a - 4];
                    double tb = b < 4 ? -gx[3 - b] : gx[b - 4], wb = b < 4 ? gw[3 - b] : gw[b - 4];
                    double x = x0 + h * (sx + 0.5 + 0.5 * ta), y = y0 + h * (sy + 0.5 + 0.5 * tb);
                    double r2 = 1 + x * x + y * y;
                    sum += wa * wb * 0.25 * h * h / (r2 * sqrt(r2));
                }
    return sum;
}

static void test_solid_angles(void)
{
    for (unsigned n = 1; n <= 512; n *= 2) {
        double sum = 0;
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) sum += wl_cube_texel_solid_angle(n, i, j);
        CHECK_NEAR(6 * sum, 4 * PI, 1e-12);
        CHECK_NEAR(wl_cube_texel_solid_angle(n, 0, n - 1), wl_cube_texel_solid_angle(n, n - 1, 0), 1e-17);
    }
    CHECK_NEAR(wl_cube_texel_solid_angle(1, 0, 0), 4 * PI / 6, 1e-15);
    unsigned long long st = 3;
    static const unsigned sizes[] = {1, 2, 4, 8, 512};
    double worst = 0;
    for (unsigned s = 0; s < 5; s++) {
        unsigned n = sizes[s];
        for (int k = 0; k < 12; k++) {
            unsigned i = (unsigned)(wl_test_rand(&st) * n), j = (unsigned)(wl_test_rand(&st) * n);
            if (k == 0) i = j = 0; /* the most oblique texel */
            double exact = wl_cube_texel_solid_angle(n, i, j), num = numeric_solid_angle(n, i, j);
            worst = fmax(worst, fabs(exact - num) / num);
            /* The rectangle closed form F(x,y) = atan2(xy, sqrt(x^2+y^2+1)), up to its
             * cancellation (~n^2 ulps). */
            double x0 = 2.0 * i / n - 1, x1 = 2.0 * (i + 1.0) / n - 1, y0 = 2.0 * j / n - 1, y1 = 2.0 * (j + 1.0) / n - 1;
#define F(x, y) atan2((x) * (y), sqrt((x) * (x) + (y) * (y) + 1))
            double closed = F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0);
#undef F
            CHECK_NEAR(closed / exact, 1, 1e-10);
        }
    }
    CHECK_NEAR(worst, 0, 1e-13);
}

static void test_cubemap_object(wl_context ctx)
{
    wl_cubemap c = (wl_cubemap)1;
    CHECK_ERR(ctx, wl_cubemap_create(ctx, 0, &c), WL_ERROR_INVALID_ARGUMENT);
    CHECK(c == NULL);
    CHECK_ERR(ctx, wl_cubemap_create(ctx, 12, &c), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "12") != NULL);
    CHECK_ERR(ctx, wl_cubemap_create(ctx, 1024, &c), WL_ERROR_INVALID_ARGUMENT);
    CHECK_OK(ctx, wl_cubemap_create(ctx, 8, &c));
    CHECK(wl_cubemap_size(c) == 8 && wl_cubemap_texel_count(c) == 384);
    float *d = wl_cubemap_data(c);
    int nonzero = 0;
    for (size_t k = 0; k < 384 * 3; k++) nonzero += d[k] != 0;
    CHECK(nonzero == 0);
    /* The cube keeps its context alive: releasing ours first must not break it. */
    wl_context ctx2 = wl_test_context();
    wl_cubemap c2;
    CHECK_OK(ctx2, wl_cubemap_create(ctx2, 4, &c2));
    wl_context_release(ctx2);
    CHECK_ERR(NULL, wl_cubemap_to_latlong(c2, 3, d), WL_ERROR_INVALID_ARGUMENT);
    wl_cubemap_release(c2);
    wl_cubemap_release(c);
    wl_cubemap_release(NULL);
    CHECK(wl_cubemap_size(NULL) == 0 && wl_cubemap_data(NULL) == NULL && wl_cubemap_texel_count(NULL) == 0);
}

static void fill(wl_cubemap c, float v)
{
    float *d = wl_cubemap_data(c);
    for (size_t k = 0; k < wl_cubemap_texel_count(c) * 3; k++) d[k] = v;
}

static void test_rel_l2(wl_context ctx)
{
    const unsigned n = 16;
    wl_cubemap e, a, z, small;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &e));
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &a));
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &z));
    CHECK_OK(ctx, wl_cubemap_create(ctx, 8, &small));
    unsigned long long st = 11;
    float *de = wl_cubemap_data(e), *da = wl_cubemap_data(a);
    size_t count = wl_cubemap_texel_count(e) * 3;
    for (size_t k = 0; k < count; k++) de[k] = (float)wl_test_rand(&st);
    double r = -1;
    memcpy(da, de, count * sizeof(float));
    CHECK_OK(ctx, wl_cubemap_rel_l2(e, a, &r));
    CHECK(r == 0);
    CHECK_OK(ctx, wl_cubemap_rel_l2(e, z, &r));
    CHECK_NEAR(r, 1, 1e-15);
    for (size_t k = 0; k < count; k++) da[k] = 3 * de[k];
    CHECK_OK(ctx, wl_cubemap_rel_l2(e, a, &r));
    CHECK_NEAR(r, 2, 1e-6);
    CHECK_OK(ctx, wl_cubemap_rel_l2(z, z, &r));
    CHECK(r == 0);
    CHECK_OK(ctx, wl_cubemap_rel_l2(z, e, &r));
    CHECK(isinf(r));
    /* The weight is the texel's solid angle: one corner texel of face 3, green, off by 0.5. */
    fill(e, 1.0f);
    fill(a, 1.0f);
    da[(((size_t)3 * n + 0) * n + 0) * 3 + 1] += 0.5f;
    CHECK_OK(ctx, wl_cubemap_rel_l2(e, a, &r));
    CHECK_NEAR(r, sqrt(wl_cube_texel_solid_angle(n, 0, 0) * 0.25 / (3 * 4 * PI)), 1e-12);
    CHECK_ERR(ctx, wl_cubemap_rel_l2(e, small, &r), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "16") && strstr(wl_last_error_message(ctx), "8"));
    CHECK_ERR(ctx, wl_cubemap_rel_l2(e, NULL, &r), WL_ERROR_INVALID_ARGUMENT);
    wl_cubemap_release(e);
    wl_cubemap_release(a);
    wl_cubemap_release(z);
    wl_cubemap_release(small);
}

/* Texel (f, i, j) holds (f, i, j); each pixel must show the texel under its Mitsuba position. */
static void test_to_latlong(wl_context ctx)
{
    const unsigned n = 8, w = 64, h = 32;
    wl_cubemap c;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &c));
    float *d = wl_cubemap_data(c);
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                float *t = d + (((size_t)f * n + j) * n + i) * 3;
                t[0] = (float)f;
                t[1] = (float)i;
                t[2] = (float)j;
            }
    float *img = malloc((size_t)w * h * 3 * sizeof(float));
    CHECK_OK(ctx, wl_cubemap_to_latlong(c, w, img));
    unsigned wrong = 0;
    for (unsigned r = 0; r < h; r++)
        for (unsigned col = 0; col < w; col++) {
            double dir[3];
            wl_latlong_to_dir((col + 0.5) / w, (double)r / (h - 1), dir);
            const float *p = img + ((size_t)r * w + col) * 3;
            if (!texel_contains(n, (unsigned)p[0], (unsigned)p[1], (unsigned)p[2], dir)) wrong++;
        }
    CHECK(wrong == 0);
    CHECK(img[0] == 2.0f);                              /* row 0 is the +Y pole */
    CHECK(img[((size_t)(h - 1) * w) * 3] == 3.0f);      /* the last row is -Y */
    CHECK(img[((size_t)15 * w + w / 4) * 3] == 0.0f);   /* u = 0.25 near the equator: +X */
    CHECK(img[((size_t)15 * w + 0) * 3] == 5.0f);       /* u = 0: -Z */
    CHECK(img[((size_t)15 * w + w / 2) * 3] == 4.0f);   /* u = 0.5: +Z */
    CHECK_ERR(ctx, wl_cubemap_to_latlong(c, 63, img), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_cubemap_to_latlong(c, 2, img), WL_ERROR_INVALID_ARGUMENT);
    free(img);
    wl_cubemap_release(c);
}

int main(void)
{
    test_face_orientation();
    test_latlong_directions();
    test_round_trips();
    test_solid_angles();
    wl_context ctx = wl_test_context();
    test_cubemap_object(ctx);
    test_rel_l2(ctx);
    test_to_latlong(ctx);
    wl_context_release(ctx);
    return wl_test_finish("test_cubemap");
}
