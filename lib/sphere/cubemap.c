/* Cubemaps in host memory: the object, the face geometry (OpenGL orientation, see
 * docs/CONVENTIONS.md), exact texel solid angles, and the solid-angle weighted relative error. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/wl_internal.h"

wl_result wl_cubemap_create(wl_context ctx, unsigned n, wl_cubemap *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_create: out is NULL");
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_create: ctx is NULL");
    WL_CHECK(wl_check_cube_size(ctx, n));
    wl_cubemap c = calloc(1, sizeof *c);
    float *data = calloc((size_t)6 * n * n * 3, sizeof(float));
    if (!c || !data) {
        free(c);
        free(data);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for a %u^2 cubemap", n);
    }
    wl_context_retain(ctx);
    c->ctx = ctx;
    c->n = n;
    c->data = data;
    *out = c;
    return WL_OK;
}

void wl_cubemap_release(wl_cubemap cube)
{
    if (!cube) return;
    wl_context ctx = cube->ctx;
    free(cube->data);
    free(cube);
    wl_context_release(ctx);
}

unsigned wl_cubemap_size(wl_cubemap cube) { return cube ? cube->n : 0; }
float *wl_cubemap_data(wl_cubemap cube) { return cube ? cube->data : NULL; }
size_t wl_cubemap_texel_count(wl_cubemap cube) { return cube ? (size_t)6 * cube->n * cube->n : 0; }

int wl_unit_vector(const double v[3], double out[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    if (!isfinite(v[0]) || !isfinite(v[1]) || !isfinite(v[2]) || !(m > 0)) return 0;
    double a = v[0] / m, b = v[1] / m, c = v[2] / m, len = sqrt(a * a + b * b + c * c);
    out[0] = a / len;
    out[1] = b / len;
    out[2] = c / len;
    return 1;
}

/* The inverse of the OpenGL major-axis table (sc = a, tc = b, |ma| = 1). */
void wl_cube_face_point(unsigned face, double a, double b, double d[3])
{
    switch (face) {
    case 0: d[0] = 1; d[1] = -b; d[2] = -a; break;  /* +X */
    case 1: d[0] = -1; d[1] = -b; d[2] = a; break;  /* -X */
    case 2: d[0] = a; d[1] = 1; d[2] = b; break;    /* +Y */
    case 3: d[0] = a; d[1] = -1; d[2] = -b; break;  /* -Y */
    case 4: d[0] = a; d[1] = -b; d[2] = 1; break;   /* +Z */
    default: d[0] = -a; d[1] = -b; d[2] = -1; break; /* -Z */
    }
}

static unsigned texel_index(double coord, unsigned n)
{
    /* coord in [-1, 1]; the far edge belongs to the last texel. */
    double x = (coord + 1.0) * 0.5 * n;
    if (!(x > 0)) return 0;
    unsigned k = (unsigned)x;
    return k >= n ? n - 1 : k;
}

wl_result wl_cube_dir_to_texel(unsigned n, const float dir[3], unsigned *face, unsigned *i,
                               unsigned *j)
{
    if (!dir || !face || !i || !j)
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_cube_dir_to_texel: NULL argument");
    WL_CHECK(wl_check_cube_size(NULL, n));
    double x = dir[0], y = dir[1], z = dir[2];
    if (!isfinite(x) || !isfinite(y) || !isfinite(z) || (x == 0 && y == 0 && z == 0))
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_cube_dir_to_texel: direction (%g, %g, %g) is zero or not finite", x, y,
                       z);
    double ax = fabs(x), ay = fabs(y), az = fabs(z), sc, tc, ma;
    unsigned f;
    /* Ties (directions on a cube edge) go to X, then Y: either texel contains the direction. */
    if (ax >= ay && ax >= az) {
        f = x > 0 ? 0 : 1;
        sc = x > 0 ? -z : z;
        tc = -y;
        ma = ax;
    } else if (ay >= az) {
        f = y > 0 ? 2 : 3;
        sc = x;
        tc = y > 0 ? z : -z;
        ma = ay;
    } else {
        f = z > 0 ? 4 : 5;
        sc = z > 0 ? x : -x;
        tc = -y;
        ma = az;
    }
    *face = f;
    *i = texel_index(sc / ma, n);
    *j = texel_index(tc / ma, n);
    return WL_OK;
}

void wl_cube_texel_dir(unsigned n, unsigned face, unsigned i, unsigned j, double s, double t,
                       double dir[3])
{
    double a = 2.0 * (i + s) / n - 1.0, b = 2.0 * (j + t) / n - 1.0;
    wl_cube_face_point(face, a, b, dir);
    double len = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    dir[0] /= len;
    dir[1] /= len;
    dir[2] /= len;
}

/* Solid angle of the triangle a, b, c on the plane z = 1 whose edges b - a and c - a span
 * dx * dy (Van Oosterom and Strackee). The same value as the rectangle closed form
 * F(x, y) = atan2(xy, sqrt(x^2 + y^2 + 1)) summed over the corners, but without its
 * cancellation: that loses ~n^2 ulps (3e-11 relative at n = 512), this keeps a few. */
static double plane_triangle(const double a[2], const double b[2], const double c[2], double dxdy)
{
    double la = sqrt(a[0] * a[0] + a[1] * a[1] + 1), lb = sqrt(b[0] * b[0] + b[1] * b[1] + 1),
           lc = sqrt(c[0] * c[0] + c[1] * c[1] + 1);
    double ab = a[0] * b[0] + a[1] * b[1] + 1, ac = a[0] * c[0] + a[1] * c[1] + 1,
           bc = b[0] * c[0] + b[1] * c[1] + 1;
    return 2.0 * atan2(dxdy, la * lb * lc + ab * lc + ac * lb + bc * la);
}

double wl_cube_texel_solid_angle(unsigned n, unsigned i, unsigned j)
{
    double x0 = 2.0 * i / n - 1.0, x1 = 2.0 * (i + 1.0) / n - 1.0;
    double y0 = 2.0 * j / n - 1.0, y1 = 2.0 * (j + 1.0) / n - 1.0;
    double p00[2] = {x0, y0}, p10[2] = {x1, y0}, p11[2] = {x1, y1}, p01[2] = {x0, y1};
    double area = (x1 - x0) * (y1 - y0); /* exact: n is a power of two */
    return plane_triangle(p00, p10, p11, area) + plane_triangle(p00, p11, p01, area);
}

wl_result wl_cubemap_rel_l2(wl_cubemap exact, wl_cubemap approx, double *out)
{
    wl_context ctx = exact ? exact->ctx : approx ? approx->ctx : NULL;
    if (!exact || !approx || !out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_rel_l2: NULL argument");
    if (exact->n != approx->n)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "wl_cubemap_rel_l2: cube sizes differ (%u and %u)", exact->n, approx->n);
    unsigned n = exact->n;
    double num = 0, den = 0;
    for (unsigned j = 0; j < n; j++)
        for (unsigned i = 0; i < n; i++) {
            double w = wl_cube_texel_solid_angle(n, i, j), e2 = 0, d2 = 0;
            for (unsigned f = 0; f < 6; f++) {
                size_t o = (((size_t)f * n + j) * n + i) * 3;
                for (unsigned c = 0; c < 3; c++) {
                    double e = exact->data[o + c], d = (double)approx->data[o + c] - e;
                    e2 += e * e;
                    d2 += d * d;
                }
            }
            num += w * d2;
            den += w * e2;
        }
    /* An exact map of zeros has no scale to be relative to: any difference is infinite error. */
    *out = den > 0 ? sqrt(num / den) : (num > 0 ? INFINITY : 0.0);
    return WL_OK;
}
