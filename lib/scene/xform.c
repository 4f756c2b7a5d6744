/* 4x4 matrices as Mitsuba uses them (row-major, acting on column vectors): products, inversion,
 * and the transforms a scene file names (translate, scale, rotate, look_at). Pure maths, no
 * context, so the environment (lib/sphere/environment.c) can use it without the XML reader. */
#include <math.h>
#include <string.h>

#include "scene/scene.h"
#include "core/wl_internal.h"

/* ---- 4x4 matrices ---------------------------------------------------------------------------- */

void wl_mat4_identity(double m[16])
{
    for (int i = 0; i < 16; i++) m[i] = (i % 5 == 0) ? 1.0 : 0.0;
}

void wl_mat4_mul(const double a[16], const double b[16], double out[16])
{
    double t[16];
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += a[4 * r + k] * b[4 * k + c];
            t[4 * r + c] = s;
        }
    memcpy(out, t, sizeof t);
}

int wl_mat4_invert(const double m[16], double out[16])
{
    /* Gauss-Jordan with partial pivoting. */
    double a[4][8];
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 8; c++) a[r][c] = c < 4 ? m[4 * r + c] : (c - 4 == r);
    for (int c = 0; c < 4; c++) {
        int p = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(a[r][c]) > fabs(a[p][c])) p = r;
        if (a[p][c] == 0.0) return 0;
        for (int k = 0; k < 8; k++) {
            double t = a[c][k];
            a[c][k] = a[p][k];
            a[p][k] = t;
        }
        double inv = 1.0 / a[c][c];
        for (int k = 0; k < 8; k++) a[c][k] *= inv;
        for (int r = 0; r < 4; r++) {
            if (r == c || a[r][c] == 0.0) continue;
            double f = a[r][c];
            for (int k = 0; k < 8; k++) a[r][k] -= f * a[c][k];
        }
    }
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) out[4 * r + c] = a[r][c + 4];
    return 1;
}

/* ---- Transforms ------------------------------------------------------------------------------- */

void wl_mat4_translate(const double v[3], double m[16])
{
    wl_mat4_identity(m);
    m[3] = v[0];
    m[7] = v[1];
    m[11] = v[2];
}

void wl_mat4_scale(const double v[3], double m[16])
{
    wl_mat4_identity(m);
    m[0] = v[0];
    m[5] = v[1];
    m[10] = v[2];
}

/* drjit's rotate(axis, angle): Rodrigues' formula with the axis used as given (not normalised). */
void wl_mat4_rotate(const double a[3], double degrees, double m[16])
{
    double th = degrees * (WL_PI / 180.0), s = sin(th), c = cos(th), cm = 1.0 - c;
    double x = a[0], y = a[1], z = a[2];
    wl_mat4_identity(m);
    m[0] = x * x * cm + c;
    m[1] = x * y * cm - z * s;
    m[2] = x * z * cm + y * s;
    m[4] = y * x * cm + z * s;
    m[5] = y * y * cm + c;
    m[6] = y * z * cm - x * s;
    m[8] = z * x * cm - y * s;
    m[9] = z * y * cm + x * s;
    m[10] = z * z * cm + c;
}

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
}

static void cross3(const double a[3], const double b[3], double o[3])
{
    double t[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    memcpy(o, t, sizeof t);
}

/* Mitsuba's coordinate_system (Duff et al. 2017): the first tangent, used when lookat has no up. */
static void coordinate_s(const double n[3], double s[3])
{
    double sign = copysign(1.0, n[2]), a = -1.0 / (sign + n[2]), b = n[0] * n[1] * a;
    s[0] = copysign(1.0, n[2]) * n[0] * n[0] * a + 1.0;
    s[1] = copysign(1.0, n[2]) * b;
    s[2] = -copysign(1.0, n[2]) * n[0];
}

/* Transform4f::look_at: columns left = normalize(up x dir), new_up = dir x left, dir, origin. */
int wl_mat4_lookat(const double o[3], const double t[3], const double up_in[3], double m[16])
{
    double dir[3] = {t[0] - o[0], t[1] - o[1], t[2] - o[2]}, up[3], left[3], nup[3];
    normalize3(dir);
    memcpy(up, up_in, sizeof up);
    if (up[0] == 0 && up[1] == 0 && up[2] == 0) coordinate_s(dir, up);
    cross3(up, dir, left);
    normalize3(left);
    cross3(dir, left, nup);
    wl_mat4_identity(m);
    for (int r = 0; r < 3; r++) {
        m[4 * r + 0] = left[r];
        m[4 * r + 1] = nup[r];
        m[4 * r + 2] = dir[r];
        m[4 * r + 3] = o[r];
    }
    for (int i = 0; i < 16; i++)
        if (!isfinite(m[i])) return 0;
    return 1;
}

