/* Real spherical harmonics as a linear lighting baseline (Sloan, Kautz, Snyder 2002): the host
 * evaluator in double, and the wl_sh_basis object that keeps a cube size's basis table on the
 * device and projects and reconstructs RGB lighting with kernels/sphere/sh.cl. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sphere/sh.h"
#include "core/wl_internal.h"

struct wl_sh_basis_t {
    wl_context ctx; /* retained */
    unsigned n, L;
    size_t K, kpad, T; /* L^2, K rounded up to WL_SH_BLOCK, 6 n^2 */
    cl_mem dirs;       /* 3 T floats: unit texel-centre directions */
    cl_mem omega;      /* n^2 floats: texel solid angles, the same on every face */
    cl_mem rec;        /* L (L + 1) / 2 float2: recurrence coefficients */
    cl_mem texels;     /* 3 T floats: the lighting in, or the reconstruction out */
    cl_mem coef;       /* 3 kpad floats */
    cl_mem table;      /* kpad T floats, built by the first projection */
};

void wl_sh_recurrence(unsigned l, unsigned m, double *a, double *b)
{
    double dl = l, dm = m;
    *b = 0.0;
    if (l == m) {
        /* Q_m^m / Q_{m-1}^{m-1} = sqrt((2m + 1) / 2m); the first step also carries the sqrt 2
         * of the m > 0 functions, which then flows through the linear recurrence in l. */
        *a = m == 0 ? 1.0 / sqrt(4.0 * WL_PI) : m == 1 ? sqrt(3.0) : sqrt((2.0 * dm + 1.0) / (2.0 * dm));
    } else if (l == m + 1) {
        *a = sqrt(2.0 * dm + 3.0);
    } else {
        *a = sqrt((4.0 * dl * dl - 1.0) / (dl * dl - dm * dm));
        *b = sqrt(((dl - 1.0) * (dl - 1.0) - dm * dm) / (4.0 * (dl - 1.0) * (dl - 1.0) - 1.0));
    }
}

void wl_sh_eval_unit(unsigned L, const double dir[3], double *out)
{
    /* SH frame (x', y', z') = world (z, x, y): the pole is world +Y, as kernels/sphere/sh.cl. */
    double x = dir[2], y = dir[0], z = dir[1];
    double c = 1.0, s = 0.0, qmm = 1.0;
    for (unsigned m = 0; m < L; m++) {
        if (m > 0) {
            double c1 = x * c - y * s;
            s = x * s + y * c;
            c = c1;
        }
        double a, b;
        wl_sh_recurrence(m, m, &a, &b);
        qmm *= a;
        double q1 = qmm, q2 = 0.0;
        for (unsigned l = m; l < L; l++) {
            if (l > m) {
                wl_sh_recurrence(l, m, &a, &b);
                double q = a * (z * q1 - b * q2);
                q2 = q1;
                q1 = q;
            }
            unsigned i0 = l * l + l;
            if (m == 0) {
                out[i0] = q1;
            } else {
                out[i0 + m] = q1 * c;
                out[i0 - m] = q1 * s;
            }
        }
    }
}

wl_result wl_sh_eval(unsigned L, const double dir[3], double *out)
{
    if (!dir || !out) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_sh_eval: NULL argument");
    if (L < 1 || L > WL_SH_MAX_ORDER)
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_sh_eval: order L = %u is not in [1, %d]",
                       L, WL_SH_MAX_ORDER);
    double d[3];
    if (!wl_unit_vector(dir, d))
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_sh_eval: direction (%g, %g, %g) is zero or not finite", dir[0], dir[1],
                       dir[2]);
    wl_sh_eval_unit(L, d, out);
    return WL_OK;
}

/* K = L^2 with 1 <= L <= WL_SH_MAX_ORDER, else an error that names the neighbouring squares. */
static wl_result sh_order(wl_context ctx, const char *fn, size_t K, unsigned *L)
{
    size_t l = (size_t)sqrt((double)K);
    while (l * l > K) l--;
    while ((l + 1) * (l + 1) <= K) l++;
    if (l * l != K || l < 1 || l > WL_SH_MAX_ORDER) {
        if (l * l == K || K == 0)
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "%s: K = %zu spherical-harmonic terms; K must be L^2 with 1 <= L <= %d",
                           fn, K, WL_SH_MAX_ORDER);
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: K = %zu is not a perfect square (L^2 terms for order L: %zu or %zu)", fn,
                       K, l * l, (l + 1) * (l + 1));
    }
    *L = (unsigned)l;
    return WL_OK;
}

void wl_sh_basis_release(wl_sh_basis b)
{
    if (!b) return;
    cl_mem mems[] = {b->dirs, b->omega, b->rec, b->texels, b->coef, b->table};
    for (size_t i = 0; i < sizeof mems / sizeof mems[0]; i++) wl_mem_free(mems[i]);
    wl_context_release(b->ctx);
    free(b);
}

static wl_result upload_geometry(wl_sh_basis b)
{
    wl_context ctx = b->ctx;
    unsigned n = b->n, L = b->L;
    size_t nrec = (size_t)L * (L + 1) / 2;
    float *dirs = malloc(3 * b->T * sizeof *dirs), *omega = malloc((size_t)n * n * sizeof *omega);
    float *rec = malloc(2 * nrec * sizeof *rec);
    wl_result r = WL_OK;
    if (!dirs || !omega || !rec) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    if (r == WL_OK) {
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < n; j++)
                for (unsigned i = 0; i < n; i++) {
                    double d[3];
                    wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                    size_t t = ((size_t)f * n + j) * n + i;
                    for (int c = 0; c < 3; c++) dirs[3 * t + c] = (float)d[c];
                }
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++)
                omega[(size_t)j * n + i] = (float)wl_cube_texel_solid_angle(n, i, j);
        for (unsigned l = 0; l < L; l++)
            for (unsigned m = 0; m <= l; m++) {
                double a, bb;
                wl_sh_recurrence(l, m, &a, &bb);
                size_t p = (size_t)l * (l + 1) / 2 + m;
                rec[2 * p] = (float)a;
                rec[2 * p + 1] = (float)bb;
            }
        r = wl_mem_write(ctx, b->dirs, 0, 3 * b->T * sizeof *dirs, dirs);
    }
    if (r == WL_OK) r = wl_mem_write(ctx, b->omega, 0, (size_t)n * n * sizeof *omega, omega);
    if (r == WL_OK) r = wl_mem_write(ctx, b->rec, 0, 2 * nrec * sizeof *rec, rec);
    free(dirs);
    free(omega);
    free(rec);
    return r;
}

wl_result wl_sh_basis_create(wl_context ctx, unsigned n, size_t K, wl_sh_basis *out)
{
    static const char fn[] = "wl_sh_basis_create";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    WL_CHECK(wl_check_cube_size(ctx, n));
    unsigned L = 0;
    WL_CHECK(sh_order(ctx, fn, K, &L));
    wl_sh_basis b = calloc(1, sizeof *b);
    if (!b) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_context_retain(ctx);
    b->ctx = ctx;
    b->n = n;
    b->L = L;
    b->K = K;
    b->kpad = (K + WL_SH_BLOCK - 1) / WL_SH_BLOCK * WL_SH_BLOCK;
    b->T = (size_t)6 * n * n;
    size_t nrec = (size_t)L * (L + 1) / 2;
    wl_result r = wl_mem_alloc(ctx, 3 * b->T * sizeof(float), &b->dirs);
    if (r == WL_OK) r = wl_mem_alloc(ctx, (size_t)n * n * sizeof(float), &b->omega);
    if (r == WL_OK) r = wl_mem_alloc(ctx, 2 * nrec * sizeof(float), &b->rec);
    if (r == WL_OK) r = wl_mem_alloc(ctx, 3 * b->T * sizeof(float), &b->texels);
    if (r == WL_OK) r = wl_mem_alloc(ctx, 3 * b->kpad * sizeof(float), &b->coef);
    if (r == WL_OK) r = upload_geometry(b);
    if (r != WL_OK) {
        wl_sh_basis_release(b);
        return r;
    }
    *out = b;
    return WL_OK;
}

size_t wl_sh_basis_table_bytes(wl_sh_basis b) { return b ? b->kpad * b->T * sizeof(float) : 0; }

/* A CPU runs a group in one thread: one work-item walks all the leaves without barriers between
 * them. Tests force other sizes through WAVELIGHT_LOCAL_SIZE; results never depend on it. */
static size_t project_local(wl_context ctx, cl_kernel k)
{
    if (ctx->desc.is_cpu && !getenv("WAVELIGHT_LOCAL_SIZE")) return 1;
    size_t local = wl_kernel_group_size(ctx, k);
    return local < WL_SH_MAX_LOCAL ? local : WL_SH_MAX_LOCAL;
}

static wl_result build_table(wl_sh_basis b)
{
    wl_context ctx = b->ctx;
    size_t bytes = b->kpad * b->T * sizeof(float);
    cl_ulong max_alloc = 0;
    clGetDeviceInfo(ctx->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof max_alloc, &max_alloc, NULL);
    if (max_alloc && bytes > max_alloc)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "the spherical-harmonic table for K = %zu at cube %u needs %zu bytes; the "
                       "device allocates at most %llu in one buffer",
                       b->K, b->n, bytes, (unsigned long long)max_alloc);
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "sh", "wl_sh_table", &k));
    cl_mem table = NULL;
    WL_CHECK(wl_mem_alloc(ctx, bytes, &table));
    float zero = 0.0f;
    cl_int err = clEnqueueFillBuffer(ctx->queue, table, &zero, sizeof zero, 0, bytes, 0, NULL, NULL);
    wl_result r = err == CL_SUCCESS ? WL_OK : wl_cl_fail(ctx, err, "clEnqueueFillBuffer");
    cl_uint n = b->n, T = (cl_uint)b->T, L = b->L;
    if (r == WL_OK)
        r = wl_set_args(ctx, k, "wl_sh_table", 7, sizeof(cl_mem), &b->dirs, sizeof(cl_mem),
                        &b->omega, sizeof n, &n, sizeof T, &T, sizeof L, &L, sizeof(cl_mem),
                        &b->rec, sizeof(cl_mem), &table);
    if (r == WL_OK) r = wl_launch_1d(ctx, k, b->T, 0);
    if (r != WL_OK) {
        wl_mem_free(table);
        return r;
    }
    b->table = table;
    return WL_OK;
}

static wl_result check_env(wl_sh_basis b, const char *fn, wl_cubemap env)
{
    if (!env || !wl_cubemap_data(env))
        return wl_fail(b->ctx, WL_ERROR_INVALID_ARGUMENT, "%s: env is NULL", fn);
    if (wl_cubemap_size(env) != b->n)
        return wl_fail(b->ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: the cubemap is %u^2 but the basis was created for %u^2", fn,
                       wl_cubemap_size(env), b->n);
    return WL_OK;
}

wl_result wl_sh_basis_project(wl_sh_basis b, wl_cubemap env, float *coeffs_rgb)
{
    static const char fn[] = "wl_sh_basis_project";
    if (!b) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: basis is NULL", fn);
    wl_context ctx = b->ctx;
    WL_CHECK(check_env(b, fn, env));
    if (!coeffs_rgb) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: coeffs_rgb is NULL", fn);
    if (!b->table) WL_CHECK(build_table(b));
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "sh", "wl_sh_project", &k));
    WL_CHECK(wl_mem_write(ctx, b->texels, 0, 3 * b->T * sizeof(float), wl_cubemap_data(env)));
    cl_uint T = (cl_uint)b->T;
    WL_CHECK(wl_set_args(ctx, k, "wl_sh_project", 4, sizeof(cl_mem), &b->table, sizeof(cl_mem),
                         &b->texels, sizeof T, &T, sizeof(cl_mem), &b->coef));
    size_t local = project_local(ctx, k);
    WL_CHECK(wl_launch_1d(ctx, k, b->kpad / WL_SH_BLOCK * local, local));
    /* The padding coefficients are zero by construction; the caller gets exactly K. */
    return wl_mem_read(ctx, b->coef, 0, 3 * b->K * sizeof(float), coeffs_rgb);
}

wl_result wl_sh_basis_reconstruct(wl_sh_basis b, const float *coeffs_rgb, wl_cubemap *out)
{
    static const char fn[] = "wl_sh_basis_reconstruct";
    if (!out) return wl_fail(b ? b->ctx : NULL, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (!b) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: basis is NULL", fn);
    wl_context ctx = b->ctx;
    if (!coeffs_rgb) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: coeffs_rgb is NULL", fn);
    for (size_t i = 0; i < 3 * b->K; i++)
        if (!isfinite(coeffs_rgb[i]))
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: coeffs_rgb[%zu] = %g is not finite",
                           fn, i, (double)coeffs_rgb[i]);
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "sh", "wl_sh_reconstruct", &k));
    wl_cubemap cube = NULL;
    WL_CHECK(wl_cubemap_create(ctx, b->n, &cube));
    cl_uint T = (cl_uint)b->T, L = b->L;
    wl_result r = wl_mem_write(ctx, b->coef, 0, 3 * b->K * sizeof(float), coeffs_rgb);
    if (r == WL_OK)
        r = wl_set_args(ctx, k, "wl_sh_reconstruct", 6, sizeof(cl_mem), &b->dirs, sizeof T, &T,
                        sizeof L, &L, sizeof(cl_mem), &b->rec, sizeof(cl_mem), &b->coef,
                        sizeof(cl_mem), &b->texels);
    if (r == WL_OK) r = wl_launch_1d(ctx, k, b->T, 0);
    if (r == WL_OK) r = wl_mem_read(ctx, b->texels, 0, 3 * b->T * sizeof(float), wl_cubemap_data(cube));
    if (r != WL_OK) {
        wl_cubemap_release(cube);
        return r;
    }
    *out = cube;
    return WL_OK;
}

wl_result wl_sh_project(wl_context ctx, wl_cubemap env, size_t K, float *coeffs_rgb)
{
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_sh_project: ctx is NULL");
    if (!env) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_sh_project: env is NULL");
    wl_sh_basis b = NULL;
    WL_CHECK(wl_sh_basis_create(ctx, wl_cubemap_size(env), K, &b));
    wl_result r = wl_sh_basis_project(b, env, coeffs_rgb);
    wl_sh_basis_release(b);
    return r;
}

wl_result wl_sh_reconstruct(wl_context ctx, const float *coeffs_rgb, size_t K, unsigned n,
                            wl_cubemap *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_sh_reconstruct: out is NULL");
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_sh_reconstruct: ctx is NULL");
    wl_sh_basis b = NULL;
    WL_CHECK(wl_sh_basis_create(ctx, n, K, &b));
    wl_result r = wl_sh_basis_reconstruct(b, coeffs_rgb, out);
    wl_sh_basis_release(b);
    return r;
}
