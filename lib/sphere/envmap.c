/* Lat-long environments: Mitsuba 3's envmap mapping and interpolation, area-correct filtering
 * of a lat-long image into a cubemap, the reverse lookup, and loading/saving lat-long files
 * (checks for shape, NaN/Inf and negatives; pixels themselves come from lib/formats/image_io.cpp). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/wl_internal.h"

/* Finest stratification of a face edge during filtering: bounds the work at 6 * 2048^2 samples. */
#define WL_FILTER_MAX_SUBCELLS 2048
#define WL_FILTER_MAX_THREADS 16

void wl_latlong_to_dir(double u, double v, double dir[3])
{
    double theta = v * WL_PI, phi = u * (2.0 * WL_PI);
    double st = sin(theta);
    dir[0] = sin(phi) * st;
    dir[1] = cos(theta);
    dir[2] = -cos(phi) * st;
}

void wl_dir_to_latlong(const double dir[3], double *u, double *v)
{
    double x = dir[0], y = dir[1], z = dir[2];
    double uu = atan2(x, -z) * (0.5 / WL_PI);
    if (uu < 0) uu += 1.0;
    if (uu >= 1.0) uu = 0.0; /* -tiny + 1 rounds to 1 */
    *u = uu;
    /* atan2 instead of acos(y / |d|): accurate near the poles and needs no normalisation. */
    *v = atan2(sqrt(x * x + z * z), y) * (1.0 / WL_PI);
}

/* ---- The continuous environment, as Mitsuba interpolates it ---------------------------------- */

typedef struct latlong {
    const float *rgb;
    unsigned w, h;
} latlong;

/* Bilinear in (u, v) with column c at u = (c + 0.5) / W (periodic across the seam) and row r at
 * v = r / (H - 1) (rows are samples from pole to pole, clamped): Mitsuba 3's eval_spectrum. */
void wl_latlong_eval(const float *rgb, unsigned w, unsigned h, double u, double v, double out[3])
{
    double x = u * w - 0.5, fx = floor(x), t = x - fx;
    long c0 = (long)fx;
    if (c0 < 0) c0 += (long)w;
    if (c0 >= (long)w) c0 -= (long)w;
    long c1 = c0 + 1 == (long)w ? 0 : c0 + 1;
    double y = v * (h - 1);
    if (!(y > 0)) y = 0;
    if (y > h - 1) y = h - 1;
    unsigned r0 = (unsigned)y;
    if (r0 > h - 2) r0 = h - 2;
    double s = y - r0;
    const float *p00 = rgb + ((size_t)r0 * w + (size_t)c0) * 3;
    const float *p10 = rgb + ((size_t)r0 * w + (size_t)c1) * 3;
    const float *p01 = p00 + (size_t)w * 3, *p11 = p10 + (size_t)w * 3;
    for (int c = 0; c < 3; c++) {
        double top = (1 - t) * p00[c] + t * p10[c], bot = (1 - t) * p01[c] + t * p11[c];
        out[c] = (1 - s) * top + s * bot;
    }
}

/* ---- Filtering into a cubemap ------------------------------------------------------------ */

/* Sub-cells per texel edge: at most a quarter of the lat-long pixel spacing (pi / H) at a face
 * centre, where texels are largest (2 / n radians). Midpoint sampling of the bilinear tents then
 * errs by well under 1% even on a lone one-pixel spike (docs/CONVENTIONS.md). */
static unsigned filter_subcells(unsigned n, unsigned h)
{
    double m = ceil(8.0 * h / (WL_PI * n));
    if (m < 1) m = 1;
    double cap = WL_FILTER_MAX_SUBCELLS / n;
    if (m > cap) m = cap;
    return (unsigned)m;
}

typedef struct filter_job {
    const latlong *img;
    unsigned n, m;
    float *out;
    unsigned first, stride; /* texel rows first, first + stride, ... */
    int failed;
} filter_job;

static double rect_f(double x, double y) { return atan2(x * y, sqrt(x * x + y * y + 1.0)); }

static double wrap01(double u) { return u - floor(u); }

/* Texel rows of all six faces together: the point (a, b) of every face has the same sub-cell
 * solid angle, and its (u, v) on the four side faces differ by quarter turns of u (and share
 * v), on the two polar faces by a reflection, so 3 arctangents serve 6 samples. */
static void *filter_rows(void *arg)
{
    filter_job *job = arg;
    const unsigned n = job->n, m = job->m, nm = n * m;
    const double inv2pi = 0.5 / WL_PI, invpi = 1.0 / WL_PI;
    double *grid = malloc((size_t)(nm + 1) * sizeof(double));
    double *alpha = malloc((size_t)nm * sizeof(double));
    double *fr0 = malloc((size_t)(nm + 1) * sizeof(double));
    double *fr1 = malloc((size_t)(nm + 1) * sizeof(double));
    double *acc = malloc((size_t)6 * n * 3 * sizeof(double));
    double *wsum = malloc((size_t)n * sizeof(double));
    if (!grid || !alpha || !fr0 || !fr1 || !acc || !wsum) {
        job->failed = 1;
        goto done;
    }
    for (unsigned l = 0; l <= nm; l++) grid[l] = 2.0 * l / nm - 1.0;
    for (unsigned l = 0; l < nm; l++) alpha[l] = atan(0.5 * (grid[l] + grid[l + 1])) * inv2pi;
    for (unsigned j = job->first; j < n; j += job->stride) {
        memset(acc, 0, (size_t)6 * n * 3 * sizeof(double));
        memset(wsum, 0, (size_t)n * sizeof(double));
        for (unsigned l = 0; l <= nm; l++) fr0[l] = rect_f(grid[l], grid[j * m]);
        for (unsigned k = 0; k < m; k++) {
            unsigned K = j * m + k;
            double b = 0.5 * (grid[K] + grid[K + 1]);
            for (unsigned l = 0; l <= nm; l++) fr1[l] = rect_f(grid[l], grid[K + 1]);
            for (unsigned L = 0; L < nm; L++) {
                /* Sub-cell solid angles are ~1e-7 sr at most; the corner form's cancellation
                 * costs ~1e-10 of that, and the texel mean divides by the same sums. */
                double w = fr1[L + 1] - fr0[L + 1] - fr1[L] + fr0[L];
                double a = 0.5 * (grid[L] + grid[L + 1]), al = alpha[L];
                double v_side = atan2(sqrt(a * a + 1.0), -b) * invpi;
                double u_top = wrap01(atan2(a, -b) * inv2pi);
                double v_top = atan2(sqrt(a * a + b * b), 1.0) * invpi;
                double uv[6][2] = {
                    {wrap01(0.25 - al), v_side}, /* +X */
                    {wrap01(0.75 - al), v_side}, /* -X */
                    {u_top, v_top},              /* +Y */
                    {wrap01(0.5 - u_top), 1.0 - v_top}, /* -Y */
                    {wrap01(0.5 - al), v_side},  /* +Z */
                    {wrap01(-al), v_side},       /* -Z */
                };
                unsigned i = L / m;
                wsum[i] += w;
                for (unsigned f = 0; f < 6; f++) {
                    double val[3];
                    wl_latlong_eval(job->img->rgb, job->img->w, job->img->h, uv[f][0], uv[f][1], val);
                    double *o = acc + ((size_t)f * n + i) * 3;
                    o[0] += w * val[0];
                    o[1] += w * val[1];
                    o[2] += w * val[2];
                }
            }
            double *tmp = fr0;
            fr0 = fr1;
            fr1 = tmp;
        }
        for (unsigned f = 0; f < 6; f++)
            for (unsigned i = 0; i < n; i++)
                for (unsigned c = 0; c < 3; c++)
                    job->out[(((size_t)f * n + j) * n + i) * 3 + c] =
                        (float)(acc[((size_t)f * n + i) * 3 + c] / wsum[i]);
    }
done:
    free(grid);
    free(alpha);
    free(fr0);
    free(fr1);
    free(acc);
    free(wsum);
    return NULL;
}

static unsigned worker_count(unsigned n)
{
    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    unsigned t = cpus > 0 ? (unsigned)cpus : 1;
    if (t > WL_FILTER_MAX_THREADS) t = WL_FILTER_MAX_THREADS;
    return t > n ? n : t;
}

static wl_result check_latlong_shape(wl_context ctx, wl_result code, const char *what,
                                     unsigned width, unsigned height)
{
    if (height < 2 || width != 2 * height)
        return wl_fail(ctx, code,
                       "%s is %ux%u; a lat-long image must be 2:1 (width = 2 x height) and at "
                       "least 4x2",
                       what, width, height);
    return WL_OK;
}

wl_result wl_cubemap_from_latlong(wl_context ctx, const float *rgb, unsigned width,
                                  unsigned height, unsigned n, wl_cubemap *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_from_latlong: out is NULL");
    *out = NULL;
    if (!ctx || !rgb)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_from_latlong: NULL argument");
    WL_CHECK(check_latlong_shape(ctx, WL_ERROR_INVALID_ARGUMENT, "the image", width, height));
    WL_CHECK(wl_check_cube_size(ctx, n));
    wl_cubemap cube;
    WL_CHECK(wl_cubemap_create(ctx, n, &cube));

    latlong img = {rgb, width, height};
    unsigned threads = worker_count(n), m = filter_subcells(n, height);
    filter_job jobs[WL_FILTER_MAX_THREADS];
    pthread_t tid[WL_FILTER_MAX_THREADS];
    int started[WL_FILTER_MAX_THREADS] = {0};
    for (unsigned t = 0; t < threads; t++) {
        jobs[t] = (filter_job){&img, n, m, cube->data, t, threads, 0};
        if (t > 0) started[t] = pthread_create(&tid[t], NULL, filter_rows, &jobs[t]) == 0;
    }
    filter_rows(&jobs[0]);
    int failed = jobs[0].failed;
    for (unsigned t = 1; t < threads; t++) {
        if (started[t])
            pthread_join(tid[t], NULL);
        else
            filter_rows(&jobs[t]); /* no thread to be had: do its rows here */
        failed |= jobs[t].failed;
    }
    if (failed) {
        wl_cubemap_release(cube);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory while filtering");
    }
    *out = cube;
    return WL_OK;
}

/* ---- Back to lat-long ------------------------------------------------------------------------ */

wl_result wl_cubemap_to_latlong(wl_cubemap cube, unsigned width, float *rgb_out)
{
    wl_context ctx = cube ? cube->ctx : NULL;
    if (!cube || !rgb_out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_to_latlong: NULL argument");
    if (width < 4 || width % 2)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "lat-long width %u must be even and at least 4", width);
    unsigned h = width / 2, n = cube->n;
    for (unsigned r = 0; r < h; r++)
        for (unsigned c = 0; c < width; c++) {
            /* Where Mitsuba reproduces the pixel's value exactly (see wl_latlong_eval). */
            double d[3];
            wl_latlong_to_dir((c + 0.5) / width, (double)r / (h - 1), d);
            float fd[3] = {(float)d[0], (float)d[1], (float)d[2]};
            unsigned f = 0, i = 0, j = 0;
            wl_cube_dir_to_texel(n, fd, &f, &i, &j);
            memcpy(rgb_out + ((size_t)r * width + c) * 3,
                   cube->data + (((size_t)f * n + j) * n + i) * 3, 3 * sizeof(float));
        }
    return WL_OK;
}

wl_result wl_cubemap_save_latlong(wl_cubemap cube, const char *path, unsigned width)
{
    wl_context ctx = cube ? cube->ctx : NULL;
    if (!cube || !path)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_save_latlong: NULL argument");
    if (width < 4 || width % 2)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "lat-long width %u must be even and at least 4", width);
    float *rgb = malloc((size_t)width * (width / 2) * 3 * sizeof(float));
    if (!rgb) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for %s", path);
    wl_result r = wl_cubemap_to_latlong(cube, width, rgb);
    if (r == WL_OK) r = wl_image_write(ctx, path, rgb, width, width / 2, 0.0f);
    free(rgb);
    return r;
}

/* ---- Loading ----------------------------------------------------------------------------- */

wl_result wl_cubemap_load_latlong(wl_context ctx, const char *path, unsigned n,
                                  const wl_env_options *opts, wl_cubemap *out,
                                  wl_env_report *report)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_load_latlong: out is NULL");
    *out = NULL;
    if (!ctx || !path)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_cubemap_load_latlong: NULL argument");
    wl_env_options o = WL_ENV_OPTIONS_DEFAULT;
    WL_CHECK(wl_options_copy(ctx, "wl_cubemap_load_latlong: opts", "wl_env_options", &o, sizeof o,
                             sizeof o, opts));
    int clamp = o.clamp != 0;
    if (report)
        WL_CHECK(wl_options_check(ctx, "wl_cubemap_load_latlong: report", "wl_env_report", report,
                                  sizeof(wl_env_report), sizeof(wl_env_report)));
    WL_CHECK(wl_check_cube_size(ctx, n));

    wl_env_report rep;
    memset(&rep, 0, sizeof rep);
    rep.size = sizeof rep;
    float *rgb = NULL;
    wl_image_color color;
    WL_CHECK(wl_image_read_color(ctx, path, &rgb, &rep.width, &rep.height, &rep.channels, &color));
    rep.transfer = color.transfer;
    rep.color_conversion = color.conversion;
    rep.has_chromaticities = color.has_chromaticities;
    memcpy(rep.chromaticities, color.chromaticities, sizeof rep.chromaticities);
    memcpy(rep.color_matrix, color.matrix, sizeof rep.color_matrix);
    wl_result r = check_latlong_shape(ctx, WL_ERROR_BAD_DATA, path, rep.width, rep.height);
    if (r != WL_OK) {
        free(rgb);
        return r;
    }

    size_t count = (size_t)rep.width * rep.height * 3, first = 0;
    float maxv = 0.0f;
    for (size_t k = 0; k < count; k++) {
        float x = rgb[k];
        if (!isfinite(x)) {
            if (rep.nonfinite_clamped++ == 0) first = k;
        } else if (x > maxv) {
            maxv = x;
        }
    }
    if (rep.nonfinite_clamped && !clamp) {
        size_t px = first / 3;
        wl_fail(ctx, WL_ERROR_BAD_DATA,
                "%s: %zu pixel values are NaN or infinite, the first at pixel (x %zu, y %zu) "
                "channel %zu; enable clamping (relight env --clamp) to replace them",
                path, rep.nonfinite_clamped, px % rep.width, px / rep.width, first % 3);
        free(rgb);
        return WL_ERROR_BAD_DATA;
    }
    for (size_t k = 0; k < count; k++) {
        float x = rgb[k];
        if (isnan(x))
            rgb[k] = 0.0f;
        else if (isinf(x))
            rgb[k] = x > 0 ? maxv : 0.0f; /* the image's own peak, not FLT_MAX: keeps flux finite */
        else if (x < 0) {
            rgb[k] = 0.0f;
            rep.negative_clamped++;
        }
    }
    rep.max_value = maxv;

    r = wl_cubemap_from_latlong(ctx, rgb, rep.width, rep.height, n, out);
    free(rgb);
    if (r == WL_OK && report) wl_options_store(report, &rep);
    return r;
}
