/* Vertex mode end to end (lib/double_product/vertex_view.c, lib/precompute/precompute.c's vertex rows): a convex sphere
 * under a constant sky renders and writes its albedo; vertex render against image render of the
 * same scene under a smooth sky; background pixels are the environment; the mesh comes back in
 * the file's vertex order (vertices a joining reader would merge stay apart); the header fields
 * (film size, constant environment) and the error cases. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "container_edit.h"
#include <sys/stat.h>

#include "test_capture.h"
#include "wl_test.h"
#include "formats/wlt.h"

static wl_context ctx;
static char e2e[1024], tmp[1024];

static const double ALBEDO[3] = {0.6, 0.5, 0.4}; /* the big sphere's, in both sphere scenes */

static wl_scene load(const char *name, const wl_define *defs, size_t ndefs)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/%s", e2e, name);
    wl_scene_options so = WL_SCENE_OPTIONS_DEFAULT;
    so.defines = defs;
    so.define_count = ndefs;
    wl_scene s = NULL;
    CHECK_OK(ctx, wl_scene_load(ctx, p, &so, &s));
    return s;
}

static void precompute(wl_scene s, int32_t mode, unsigned n, unsigned S, const char *out)
{
    wl_precompute_options o = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    o.mode = mode;
    o.cube = n;
    o.samples = S;
    CHECK_OK(ctx, wl_precompute(s, out, &o, NULL));
}

static wl_transport_info info_of(wl_transport t)
{
    wl_transport_info in;
    memset(&in, 0, sizeof in);
    in.size = sizeof in;
    CHECK_OK(ctx, wl_transport_get_info(t, &in));
    return in;
}

/* wl_relight with every lighting term: pixels or vertices, width x height x 3 (malloc'ed). */
static float *relight_all(wl_transport t, wl_environment env, const float *bg)
{
    wl_transport_info in = info_of(t);
    wl_cubemap cube = NULL;
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_environment_cubemap(env, in.n, &cube));
    CHECK_OK(ctx, wl_lighting_create(ctx, in.n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, cube));
    CHECK_OK(ctx, wl_lighting_select(l, 6 * (size_t)in.n * in.n, WL_SELECT_MAGNITUDE, NULL));
    float *out = malloc((size_t)in.width * in.height * 3 * sizeof *out);
    CHECK_OK(ctx, wl_relight(t, l, bg, out, NULL));
    wl_lighting_release(l);
    wl_cubemap_release(cube);
    return out;
}

/* Coverage of each pixel: the view rendered with white vertices and no environment. */
static float *coverage(wl_vertex_view v, size_t vertices)
{
    unsigned w, h;
    wl_vertex_view_size(v, &w, &h);
    float *ones = malloc(vertices * 3 * sizeof *ones), *cov = malloc((size_t)w * h * 3 * sizeof *cov);
    for (size_t k = 0; k < vertices * 3; k++) ones[k] = 1.0f;
    CHECK_OK(ctx, wl_vertex_view_render(v, ones, NULL, cov));
    free(ones);
    return cov;
}

static void write_all(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(b, 1, n, f) == n);
    if (f) fclose(f);
}

/* The vertex records of a binary PLY that wl_ply_write_colors wrote: where they start and their
 * size (position and normal floats, then the colour). */
static const uint8_t *ply_vertices(const uint8_t *b, size_t bytes, size_t *record)
{
    const char *end = b ? strstr((const char *)b, "end_header\n") : NULL;
    if (!end || (size_t)(end - (const char *)b) + 11 > bytes) return NULL;
    *record = strstr((const char *)b, "property float red") ? 36 : 27;
    return (const uint8_t *)end + 11;
}

/* ---- 1. A convex sphere under a constant sky ----------------------------------------------- */

/* Every vertex sees its whole upper hemisphere at radiance 1, so its colour is the albedo times
 * the discretized cosine integral (1 within the sub-cell midpoint rule) times the half-quantized
 * scaling coefficients (2^-11 relative at worst; detail coefficients do not meet a constant sky).
 * Covered pixels blend three such colours with weights summing to 1: the albedo again. */
static void test_uniform_sphere(void)
{
    const double tol = 1e-3; /* measured 2.8e-4 (n 16, S 2) */
    wl_scene s = load("vertex_sphere.xml", NULL, 0);
    char out[1200], ply[1300], mesh_out[1300];
    snprintf(out, sizeof out, "%s/sphere.wlt", tmp);
    snprintf(ply, sizeof ply, "%s.ply", out);
    precompute(s, WL_TRANSPORT_VERTEX, 16, 2, out);
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, out, &t));
    wl_transport_info in = info_of(t);
    wl_scene_info si;
    memset(&si, 0, sizeof si);
    si.size = sizeof si;
    CHECK_OK(ctx, wl_scene_get_info(s, &si));
    CHECK(in.mode == WL_TRANSPORT_VERTEX && in.width == si.vertex_count && in.height == 1);
    CHECK(in.film_width == 40 && in.film_height == 30);
    CHECK(in.has_constant == 1 && in.constant_radiance[0] == 1.0 && in.constant_radiance[2] == 1.0);
    CHECK_NEAR(in.fov_x_degrees, si.fov_x_degrees, 1e-12);

    wl_environment env = NULL;
    CHECK_OK(ctx, wl_environment_constant(ctx, in.constant_radiance, &env));
    float *rgb = relight_all(t, env, NULL);
    double worst_v = 0;
    for (size_t v = 0; v < in.width; v++)
        for (int c = 0; c < 3; c++) worst_v = fmax(worst_v, fabs(rgb[3 * v + c] / ALBEDO[c] - 1));

    wl_vertex_view view = NULL;
    CHECK_OK(ctx, wl_vertex_view_create(t, ply, 0, 0, 3, &view));
    unsigned w = 0, h = 0;
    wl_vertex_view_size(view, &w, &h);
    CHECK(w == 40 && h == 30);
    float *img = malloc((size_t)w * h * 3 * sizeof *img), *cov = coverage(view, in.width);
    CHECK_OK(ctx, wl_vertex_view_render(view, rgb, env, img));
    double worst_full = 0, worst_partial = 0;
    unsigned full = 0, partial = 0, empty = 0;
    for (size_t p = 0; p < (size_t)w * h; p++) {
        double a = cov[3 * p];
        CHECK(cov[3 * p + 1] == cov[3 * p] && a >= 0 && a <= 1 + 1e-6);
        if (a > 1 - 1e-6) full++;
        else if (a > 0) partial++;
        else empty++;
        for (int c = 0; c < 3; c++) {
            /* Coverage a of the albedo, 1 - a of the sky (radiance 1). */
            double want = a * ALBEDO[c] + (1 - a), e = fabs(img[3 * p + c] - want) / want;
            if (a > 1 - 1e-6) worst_full = fmax(worst_full, e);
            else worst_partial = fmax(worst_partial, e);
        }
    }
    printf("uniform sphere: %u vertices within %.3g of the albedo; %u full pixels within %.3g, "
           "%u partial and %u empty within %.3g\n", in.width, worst_v, full, worst_full, partial,
           empty, worst_partial);
    CHECK(full > 300 && partial > 40 && empty > 300);
    CHECK(worst_v < tol);
    CHECK(worst_full < tol);
    CHECK(worst_partial < tol);

    /* The PLY: the mesh's vertices in order, with the relit colours as float (bit for bit), or
     * as 8-bit sRGB of the same values. */
    snprintf(mesh_out, sizeof mesh_out, "%s/sphere-relit.ply", tmp);
    CHECK_OK(ctx, wl_vertex_mesh_write(t, ply, rgb, WL_PLY_FLOAT, 0.0f, mesh_out));
    size_t bytes = 0, rec = 0, mb = 0, mrec = 0;
    uint8_t *b = wl_test_read_file(mesh_out, &bytes), *m = wl_test_read_file(ply, &mb);
    const uint8_t *vb = ply_vertices(b, bytes, &rec), *vm = ply_vertices(m, mb, &mrec);
    CHECK(vb && rec == 36 && vm && mrec == 27);
    if (vb && vm && rec == 36 && mrec == 27 && (size_t)(vb - b) + in.width * rec <= bytes) {
        size_t same_pos = 0, same_rgb = 0;
        for (size_t v = 0; v < in.width; v++) {
            same_pos += memcmp(vb + v * rec, vm + v * mrec, 24) == 0;
            float c[3];
            memcpy(c, vb + v * rec + 24, 12);
            same_rgb += memcmp(c, rgb + 3 * v, 12) == 0;
        }
        CHECK(same_pos == in.width && same_rgb == in.width);
    }
    free(b);
    CHECK_OK(ctx, wl_vertex_mesh_write(t, ply, rgb, WL_PLY_SRGB8, 0.0f, mesh_out));
    b = wl_test_read_file(mesh_out, &bytes);
    vb = ply_vertices(b, bytes, &rec);
    CHECK(vb && rec == 27);
    if (vb && rec == 27 && (size_t)(vb - b) + in.width * rec <= bytes) {
        size_t ok = 0;
        for (size_t v = 0; v < in.width; v++) {
            int good = 1;
            for (int c = 0; c < 3; c++) {
                double x = fmin(1.0, fmax(0.0, rgb[3 * v + c]));
                double e = x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
                good &= vb[v * rec + 24 + c] == (uint8_t)lround(255.0 * e);
            }
            ok += good;
        }
        CHECK(ok == in.width);
    }
    free(b);
    free(m);
    free(img);
    free(cov);
    free(rgb);
    wl_vertex_view_release(view);
    wl_environment_release(env);
    wl_transport_release(t);
    wl_scene_release(s);
}

/* ---- 2 and 3. Vertex render against image render, and the background --------------------- */

/* A smooth sky: linear and quadratic in the direction, positive everywhere. */
static void write_smooth_sky(const char *path)
{
    enum { W = 128, H = 64 };
    static float img[W * H * 3];
    for (unsigned y = 0; y < H; y++)
        for (unsigned x = 0; x < W; x++) {
            double d[3];
            wl_latlong_to_dir((x + 0.5) / W, (y + 0.5) / H, d);
            float *o = img + 3 * (y * W + x);
            o[0] = (float)(1.2 + 0.8 * d[1] + 0.3 * d[0]);
            o[1] = (float)(1.0 + 0.5 * d[1] - 0.2 * d[2]);
            o[2] = (float)(0.8 + 0.6 * d[1] * d[1]);
        }
    CHECK_OK(ctx, wl_image_write(ctx, path, img, W, H, 0.0f));
}

static void test_vertex_vs_image(void)
{
    const unsigned n = 16, S = 2, R = 48;
    char sky[1200], vpath[1200], ipath[1200], vply[1300], miss[1300];
    snprintf(sky, sizeof sky, "%s/smooth-sky.exr", tmp);
    write_smooth_sky(sky);
    wl_define defs[] = {{"envfile", sky}};
    wl_scene s = load("vertex_spheres.xml", defs, 1);
    snprintf(vpath, sizeof vpath, "%s/spheres-vertex.wlt", tmp);
    snprintf(ipath, sizeof ipath, "%s/spheres-image.wlt", tmp);
    snprintf(vply, sizeof vply, "%s.ply", vpath);
    snprintf(miss, sizeof miss, "%s.miss", ipath);
    precompute(s, WL_TRANSPORT_VERTEX, n, S, vpath);
    precompute(s, WL_TRANSPORT_IMAGE, n, S, ipath);
    wl_transport tv = NULL, ti = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, vpath, &tv));
    CHECK_OK(ctx, wl_transport_load(ctx, ipath, &ti));
    wl_transport_info iv = info_of(tv), ii = info_of(ti);
    CHECK(iv.has_constant == 0 && ii.has_constant == 0 && ii.film_width == 0);
    wl_environment env = NULL;
    CHECK_OK(ctx, wl_environment_from_scene(s, NULL, &env));

    float *bg = malloc((size_t)R * R * 3 * sizeof *bg);
    CHECK_OK(ctx, wl_background_from_misses(env, miss, R, R, bg));
    float *image = relight_all(ti, env, bg), *rgb = relight_all(tv, env, NULL);
    wl_vertex_view view = NULL;
    CHECK_OK(ctx, wl_vertex_view_create(tv, vply, 0, 0, S, &view));
    float *vimg = malloc((size_t)R * R * 3 * sizeof *vimg), *cov = coverage(view, iv.width);
    CHECK_OK(ctx, wl_vertex_view_render(view, rgb, env, vimg));

    /* 2. Same camera rays, same mesh: the same samples hit, the same background. What differs
     * is the shading: image mode integrates at each hit point (with the renormalised interpolated
     * normal), one sub-cell per texel per sample at full pixels; vertex mode integrates over
     * every sub-cell at the vertices and blends the results linearly across each triangle
     * (~0.1 rad wide here). Against the reference (every sub-cell at every sample) these measured
     * 1.8e-4 (vertex: the interpolation) and 2.8e-4 (image: the stratification) rel L2, both
     * largest (0.6%, 0.7%) where the small sphere hides part of the sky from the big one and the
     * irradiance bends fastest. Measured vertex vs image: rel L2 3.1e-4, max 0.82%; bounds 2x. */
    double num = 0, den = 0, worst = 0;
    for (size_t k = 0; k < (size_t)R * R * 3; k++) {
        double d = (double)vimg[k] - image[k];
        num += d * d;
        den += (double)image[k] * image[k];
        worst = fmax(worst, fabs(d) / image[k]);
    }
    double rel = sqrt(num / den);
    printf("vertex vs image render (n %u, S %u, %ux%u): rel L2 %.3g, max rel %.3g\n", n, S, R, R, rel,
           worst);
    CHECK(rel < 6e-4);
    CHECK(worst < 1.6e-2);

    /* 3. Pixels that miss the mesh entirely show the environment along the camera rays of their
     * S^2 samples: as computed here from the scene's camera, and as image mode's background. */
    size_t empty = 0;
    double worst_bg = 0, worst_img = 0;
    for (unsigned y = 0; y < R; y++)
        for (unsigned x = 0; x < R; x++) {
            size_t p = (size_t)y * R + x;
            if (cov[3 * p] != 0.0f) continue;
            empty++;
            double want[3] = {0, 0, 0};
            for (unsigned j = 0; j < S * S; j++) {
                double px, py, o[3], d[3], v[3];
                wl_pixel_sample(x, y, R, S, j, &px, &py);
                CHECK_OK(ctx, wl_scene_camera_ray(s, px, py, o, d));
                wl_environment_eval(env, d, v);
                for (int c = 0; c < 3; c++) want[c] += v[c] / (S * S);
            }
            for (int c = 0; c < 3; c++) {
                worst_bg = fmax(worst_bg, fabs(vimg[3 * p + c] - want[c]) / want[c]);
                worst_img = fmax(worst_img, fabs(vimg[3 * p + c] - bg[3 * p + c]) / want[c]);
            }
        }
    printf("background: %zu empty pixels within %.3g of the environment, %.3g of image mode's\n",
           empty, worst_bg, worst_img);
    CHECK(empty > 200);
    CHECK(worst_bg < 1e-6 && worst_img < 1e-6);

    /* --size: another film keeps fov_x and the camera; its aspect follows the film. */
    wl_vertex_view wide = NULL;
    CHECK_OK(ctx, wl_vertex_view_create(tv, vply, 2 * R, R, 1, &wide));
    unsigned w = 0, h = 0;
    wl_vertex_view_size(wide, &w, &h);
    CHECK(w == 2 * R && h == R);
    wl_vertex_view_release(wide);

    free(bg);
    free(image);
    free(rgb);
    free(vimg);
    free(cov);
    wl_vertex_view_release(view);
    wl_environment_release(env);
    wl_transport_release(tv);
    wl_transport_release(ti);
    wl_scene_release(s);
}

/* ---- 4. Vertex order -------------------------------------------------------------------------- */

/* The red tile's two vertices on x = 0 equal the blue tile's there (position and normal): a
 * reader that joins identical vertices would give 6 vertices, or blend the colours across the
 * seam. The view reads all 8 in order: each covered pixel away from the seam is its tile's
 * albedo (both tiles see the whole sky: colour = albedo within the cosine discretization). */
static void test_vertex_order(void)
{
    const double red[3] = {0.8, 0.2, 0.2}, blue[3] = {0.2, 0.2, 0.8};
    const unsigned R = 24;
    wl_scene s = load("vertex_tiles.xml", NULL, 0);
    char out[1200], ply[1300];
    snprintf(out, sizeof out, "%s/tiles.wlt", tmp);
    snprintf(ply, sizeof ply, "%s.ply", out);
    precompute(s, WL_TRANSPORT_VERTEX, 8, 2, out);
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, out, &t));
    wl_transport_info in = info_of(t);
    CHECK(in.width == 8);
    wl_environment env = NULL;
    CHECK_OK(ctx, wl_environment_constant(ctx, in.constant_radiance, &env));
    float *rgb = relight_all(t, env, NULL);
    wl_vertex_view view = NULL;
    CHECK_OK(ctx, wl_vertex_view_create(t, ply, 0, 0, 2, &view));
    float *img = malloc((size_t)R * R * 3 * sizeof *img), *cov = coverage(view, in.width);
    CHECK_OK(ctx, wl_vertex_view_render(view, rgb, NULL, img));
    double worst = 0;
    unsigned checked = 0;
    for (unsigned y = 0; y < R; y++)
        for (unsigned x = 0; x < R; x++) {
            size_t p = (size_t)y * R + x;
            if (cov[3 * p] < 1 - 1e-6 || x == R / 2 - 1 || x == R / 2) continue;
            /* The camera looks down -Y with up -Z, so film left is world -X: the red tile. */
            const double *a = x < R / 2 ? red : blue;
            for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(img[3 * p + c] / a[c] - 1));
            checked++;
        }
    printf("vertex order: %u pixels within %.3g of their tile's albedo\n", checked, worst);
    CHECK(checked > 100);
    CHECK(worst < 4e-3); /* measured 1.3e-3 (n 8, S 2); a merged seam vertex would blend 0.6 */
    free(img);
    free(cov);
    free(rgb);
    wl_vertex_view_release(view);
    wl_environment_release(env);
    wl_transport_release(t);
    wl_scene_release(s);
}

/* ---- Header fields and errors ------------------------------------------------------------- */

/* Rewrites bytes [at, at + n) of the META section of path's file (lib/formats/wlt.c: M_*), then
 * its checksums, into out. */
static void patch_header(const char *path, const char *out, size_t at, const void *bytes, size_t n)
{
    size_t size = 0;
    uint8_t *b = wl_test_read_file(path, &size);
    size_t meta = b ? wl_test_section(b, size, "META", NULL) : WL_TEST_NO_SECTION;
    CHECK(b && meta != WL_TEST_NO_SECTION);
    if (!b || meta == WL_TEST_NO_SECTION) {
        free(b);
        return;
    }
    memcpy(b + meta + at, bytes, n);
    wl_test_reseal(b, size);
    write_all(out, b, size);
    free(b);
}

static void test_header_and_errors(void)
{
    char vpath[1200], vply[1300], ipath[1200], old[1200], bad[1200];
    snprintf(vpath, sizeof vpath, "%s/sphere.wlt", tmp); /* from test_uniform_sphere */
    snprintf(vply, sizeof vply, "%s.ply", vpath);
    snprintf(ipath, sizeof ipath, "%s/plane-const.wlt", tmp);
    snprintf(old, sizeof old, "%s/sphere-old.wlt", tmp);
    snprintf(bad, sizeof bad, "%s/sphere-bad.wlt", tmp);

    /* A constant emitter is recorded (radiance as float), and an envmap scene records none. */
    wl_define defs[] = {{"radiance", "0.7, 0.9, 1.3"}};
    wl_scene s = load("plane.xml", defs, 1);
    precompute(s, WL_TRANSPORT_IMAGE, 4, 1, ipath);
    wl_scene_release(s);
    wl_transport ti = NULL, tv = NULL, t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, ipath, &ti));
    wl_transport_info in = info_of(ti);
    CHECK(in.has_constant == 1 && in.constant_radiance[0] == (double)0.7f &&
          in.constant_radiance[1] == (double)0.9f && in.constant_radiance[2] == (double)1.3f);
    CHECK(in.film_width == 0 && in.film_height == 0);

    /* Vertex-mode calls refuse an image-mode transport, naming the mode. */
    wl_vertex_view v = NULL;
    CHECK_ERR(ctx, wl_vertex_view_create(ti, vply, 0, 0, 2, &v), WL_ERROR_INVALID_ARGUMENT);
    CHECK(v == NULL && strstr(wl_last_error_message(ctx), "image-mode") != NULL);
    float one[3] = {1, 1, 1};
    CHECK_ERR(ctx, wl_vertex_mesh_write(ti, vply, one, WL_PLY_FLOAT, 0, bad), WL_ERROR_INVALID_ARGUMENT);

    CHECK_OK(ctx, wl_transport_load(ctx, vpath, &tv));
    CHECK_ERR(ctx, wl_vertex_view_create(tv, vply, 0, 0, 0, &v), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_vertex_view_create(tv, vply, 0, 0, WL_MAX_SAMPLES + 1, &v), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_vertex_view_create(tv, vply, 16, 0, 1, &v), WL_ERROR_INVALID_ARGUMENT);
    /* Another mesh than the transport's: the vertex count says so. */
    char tiles[1300];
    snprintf(tiles, sizeof tiles, "%s/tiles.wlt.ply", tmp);
    CHECK_ERR(ctx, wl_vertex_view_create(tv, tiles, 0, 0, 1, &v), WL_ERROR_BAD_DATA);
    CHECK(strstr(wl_last_error_message(ctx), "8 vertices") != NULL);
    CHECK_ERR(ctx, wl_vertex_view_create(tv, ipath, 0, 0, 1, &v), WL_ERROR_BAD_DATA); /* not a mesh */
    CHECK_ERR(ctx, wl_ply_write_colors(ctx, bad, 1, one, NULL, one, 7, 0, 0, NULL),
              WL_ERROR_INVALID_ARGUMENT);

    /* A file without a film size or environment (zeros at META 44..67: the constant flag and
     * radiance, the film) loads; without a film size the view needs one. */
    const uint8_t zeros[24] = {0};
    patch_header(vpath, old, 44, zeros, sizeof zeros);
    CHECK_OK(ctx, wl_transport_load(ctx, old, &t));
    CHECK(info_of(t).film_width == 0 && info_of(t).has_constant == 0);
    CHECK_ERR(ctx, wl_vertex_view_create(t, vply, 0, 0, 1, &v), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "film size") != NULL);
    CHECK_OK(ctx, wl_vertex_view_create(t, vply, 20, 15, 1, &v));
    wl_vertex_view_release(v);
    v = NULL;
    wl_transport_release(t);
    t = NULL;

    /* The loader checks the new fields. */
    const uint32_t flag2 = 2, film_half[2] = {40, 0}, film_img[2] = {8, 8};
    const float neg[3] = {-1, 0, 0}, onef = 1.0f;
    char envmap_wlt[1200];
    snprintf(envmap_wlt, sizeof envmap_wlt, "%s/spheres-image.wlt", tmp); /* no constant */
    const double nan_offset = NAN;
    struct {
        const char *file;
        size_t at;
        const void *bytes;
        size_t n;
        const char *why;
    } cases[] = {
        {vpath, 44, &flag2, 4, "flag"},
        {vpath, 60, film_half, 8, "film size"},
        {ipath, 60, film_img, 8, "image mode with a film size"},
        {ipath, 48, neg, 12, "constant radiance"},
        {envmap_wlt, 48, &onef, 4, "without its flag"},
        {vpath, 264, &nan_offset, 8, "principal point"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        patch_header(cases[k].file, bad, cases[k].at, cases[k].bytes, cases[k].n);
        CHECK_ERR(ctx, wl_transport_load(ctx, bad, &t), WL_ERROR_BAD_DATA);
        CHECK(t == NULL && strstr(wl_last_error_message(ctx), cases[k].why) != NULL);
        if (t) wl_transport_release(t);
        t = NULL;
    }
    wl_transport_release(ti);
    wl_transport_release(tv);
}

int main(void)
{
    if (!wl_test_dirs(e2e, sizeof e2e, tmp, sizeof tmp, "vertex-tests")) return 1;
    ctx = wl_test_context();
    test_uniform_sphere();
    test_vertex_vs_image();
    test_vertex_order();
    test_header_and_errors();
    wl_context_release(ctx);
    return wl_test_finish("test_vertex");
}
