/* The transport precompute and the brute-force reference (lib/precompute/precompute.c, lib/trace/reference.c)
 * against closed forms: a diffuse plane under a constant sky, single lit texels (cosine law), a
 * closed box, silhouette coverage, vertex = image rows, resume = one-shot bytewise, bounded
 * memory, the rotated environment filter, and the error cases. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "container_edit.h"
#include "test_capture.h"
#include "wl_test.h"
#include "formats/miss.h"
#include "formats/wlt.h"

#define PI 3.14159265358979323846

static wl_context ctx;
static char e2e[1024], tmp[1024];

/* ---- Helpers ---------------------------------------------------------------------------- */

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

static void tmp_path(char *out, size_t cap, const char *name)
{
    snprintf(out, cap, "%s/%s", tmp, name);
}

static wl_precompute_options opts(int32_t mode, unsigned n, unsigned S, capture *c)
{
    wl_precompute_options o = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    o.mode = mode;
    o.cube = n;
    o.samples = S;
    if (c) capture_attach(c, n, &o);
    return o;
}

/* The discretized cosine integral of each texel for an unoccluded diffuse receiver with normal
 * nrm: sum over the texel's S^2 sub-cells of max(0, n.w) / pi Omega, from the cube's own
 * geometry in double (the definition the precompute implements with its own tables). */
static double *cosine_row(unsigned n, unsigned S, const double nrm[3])
{
    size_t N = (size_t)6 * n * n;
    double *row = calloc(N, sizeof *row);
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double sum = 0;
                for (unsigned sj = 0; sj < S; sj++)
                    for (unsigned si = 0; si < S; si++) {
                        double d[3];
                        wl_cube_texel_dir(n * S, f, i * S + si, j * S + sj, 0.5, 0.5, d);
                        double c = d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2];
                        if (c > 0)
                            sum += c / PI * wl_cube_texel_solid_angle(n * S, i * S + si, j * S + sj);
                    }
                row[((size_t)f * n + j) * n + i] = sum;
            }
    return row;
}

static double row_error(const float *got, const double *want, size_t N)
{
    double e = 0;
    for (size_t t = 0; t < N; t++) e = fmax(e, fabs(got[t] - want[t]));
    return e;
}

static int file_exists(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0;
}

/* ---- Patterns ------------------------------------------------------------------------------ */

static void test_patterns(void)
{
    for (unsigned S = 1; S <= WL_MAX_SAMPLES; S++) {
        unsigned L = S * S;
        int distinct = 0;
        unsigned first[64];
        for (uint32_t t = 0; t < 200; t++) {
            unsigned seen[64] = {0};
            for (unsigned j = 0; j < L; j++) {
                unsigned s = wl_texel_stratum(t * 977u, S, j);
                CHECK(s < L);
                if (s < L) seen[s]++;
                if (t == 0) first[j] = s;
                else if (s != first[j]) distinct = 1;
            }
            for (unsigned s = 0; s < L; s++) CHECK(seen[s] == 1); /* every sub-cell once */
        }
        if (S > 1) CHECK(distinct); /* texels do not all share one order */
        for (unsigned j = 0; j < L; j++) {
            double px, py;
            wl_pixel_sample(5, 3, 17, S, j, &px, &py);
            /* Inside its stratum of pixel (5, 3). */
            CHECK(px >= 5 + (double)(j % S) / S && px < 5 + (double)(j % S + 1) / S);
            CHECK(py >= 3 + (double)(j / S) / S && py < 3 + (double)(j / S + 1) / S);
        }
    }
    double a, b, c, d;
    wl_pixel_sample(1, 1, 8, 2, 0, &a, &b);
    wl_pixel_sample(2, 1, 8, 2, 0, &c, &d);
    CHECK(fabs((c - 2) - (a - 1)) > 1e-9 || fabs(d - b) > 1e-9); /* jitter differs per pixel */
}

/* ---- Closed forms -------------------------------------------------------------------------- */

/* White diffuse plane, constant sky of radiance 1: every pixel is one full-coverage row equal to
 * the discretized cosine integral; the image is the albedo within the discretization; and the
 * reference shows albedo x that sum. */
static void test_constant_plane(void)
{
    const unsigned n = 8, S = 2;
    const size_t N = 6ull * n * n;
    double omega = 0;
    for (unsigned j = 0; j < n; j++)
        for (unsigned i = 0; i < n; i++) omega += 6 * wl_cube_texel_solid_angle(n, i, j);
    CHECK_NEAR(omega, 4 * PI, 1e-12);

    wl_scene s = load("plane.xml", NULL, 0);
    capture c;
    wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, n, S, &c);
    char out[1200];
    tmp_path(out, sizeof out, "plane.wlt");
    wl_precompute_stats st = {sizeof st, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    CHECK_OK(ctx, wl_precompute(s, out, &o, &st));
    CHECK(c.rows == 64 && st.rows == 64);
    CHECK(st.occlusion_rays == 64ull * 4 * N / 2); /* the upper hemisphere: half of the sub-cells */
    const double up[3] = {0, 1, 0};
    double *want = cosine_row(n, S, up), sum = 0;
    for (size_t t = 0; t < N; t++) sum += want[t];
    CHECK(fabs(sum - 1) < 3e-3); /* the cosine-weighted hemisphere is pi: (1/pi) pi = 1 */
    for (size_t r = 0; r < c.rows; r++) {
        CHECK(c.info[r].coverage == 1.0f);
        CHECK(c.info[r].albedo[0] == 0.8f && c.info[r].albedo[2] == 0.8f);
        CHECK(row_error(c.texels + r * N, want, N) < 1e-7);
        double got = 0;
        for (size_t t = 0; t < N; t++) got += c.texels[r * N + t];
        CHECK_NEAR(got, sum, 1e-6);
    }
    /* The file holds the same rows (pixel, albedo, coverage) and parses. */
    size_t bytes = 0;
    uint8_t *file = wl_test_read_file(out, &bytes);
    wl_wlt_view v;
    wl_io_error err = {0, ""};
    CHECK(file && wl_wlt_parse(file, bytes, &v, &err) == WL_OK);
    if (file && err.code == WL_OK) {
        CHECK(v.rows == 64 && v.meta.n == n && v.meta.width == 8 && v.meta.mode == WL_TRANSPORT_IMAGE);
        /* 8 bits by default, each face's 4 x 4 corner in halves */
        CHECK(v.quantization == WL_WLT_QUANT_BYTE && v.meta.half_band == 4);
        for (size_t r = 0; r < v.rows; r++) {
            float cov, alb;
            uint32_t pix;
            memcpy(&pix, v.rows_data + 24 * r, 4);
            memcpy(&alb, v.rows_data + 24 * r + 4, 4);
            memcpy(&cov, v.rows_data + 24 * r + 16, 4);
            CHECK(pix == c.info[r].pixel && alb == 0.8f && cov == 1.0f);
        }
    } else {
        fprintf(stderr, "parse: %s\n", err.message);
    }
    free(file);
    /* --bits 16: halves only, the same rows and coefficients' positions; other widths refused */
    {
        char out16[1300];
        tmp_path(out16, sizeof out16, "plane16.wlt");
        capture c16;
        wl_precompute_options o16 = opts(WL_TRANSPORT_IMAGE, n, S, &c16);
        o16.bits = 16;
        CHECK_OK(ctx, wl_precompute(s, out16, &o16, NULL));
        uint8_t *f16 = wl_test_read_file(out16, &bytes);
        wl_wlt_view v16;
        CHECK(f16 && wl_wlt_parse(f16, bytes, &v16, &err) == WL_OK);
        if (f16 && err.code == WL_OK)
            CHECK(v16.quantization == WL_WLT_QUANT_HALF && v16.meta.half_band == 0 && v16.rows == 64);
        free(f16);
        capture_free(&c16);
        o16.bits = 7;
        CHECK_ERR(ctx, wl_precompute(s, out16, &o16, NULL), WL_ERROR_INVALID_ARGUMENT);
        CHECK(strstr(wl_last_error_message(ctx), "bits 7") != NULL);
    }

    float img[64 * 3];
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = n;
    ro.samples = S;
    CHECK_OK(ctx, wl_reference_render(s, &ro, img));
    for (int k = 0; k < 64 * 3; k++) CHECK_NEAR(img[k], 0.8 * sum, 1e-6);
    free(want);
    capture_free(&c);
    wl_scene_release(s);
}

/* One lit texel at a time: the plane's value is albedo/pi cos(theta) Omega summed over the
 * texel's sub-cells (the cosine law), through the reference's lighting cubemap. */
static void test_cosine_law(void)
{
    const unsigned n = 4, S = 3;
    wl_scene s = load("plane.xml", NULL, 0);
    const double up[3] = {0, 1, 0};
    double *want = cosine_row(n, S, up);
    const unsigned texels[] = {2 * 16 + 5, 4 * 16 + 1, 4 * 16 + 14, 0 * 16 + 6, 3 * 16 + 9};
    for (size_t k = 0; k < sizeof texels / sizeof texels[0]; k++) {
        wl_cubemap cube = NULL;
        CHECK_OK(ctx, wl_cubemap_create(ctx, n, &cube));
        float *d = wl_cubemap_data(cube);
        unsigned t = texels[k];
        d[3 * t] = 2.0f;
        d[3 * t + 1] = 1.0f;
        d[3 * t + 2] = 0.5f;
        wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
        ro.cube = n;
        ro.samples = S;
        ro.lighting = cube;
        float img[64 * 3];
        CHECK_OK(ctx, wl_reference_render(s, &ro, img));
        for (int p = 0; p < 64; p++) {
            CHECK_NEAR(img[3 * p], 0.8 * want[t] * 2.0, 1e-6 * fmax(1, want[t]));
            CHECK_NEAR(img[3 * p + 2], 0.8 * want[t] * 0.5, 1e-6 * fmax(1, want[t]));
        }
        wl_cubemap_release(cube);
    }
    CHECK(want[3 * 16 + 9] == 0.0);  /* -Y: below the horizon */
    CHECK(want[2 * 16 + 5] > 0.05);   /* +Y, near the zenith */
    free(want);
    wl_scene_release(s);
}

/* Inside a closed cube nothing of the sky is visible: all-zero rows, black reference. */
static void test_closed_box(void)
{
    const unsigned n = 8;
    const size_t N = 6ull * n * n;
    wl_scene s = load("closed_box.xml", NULL, 0);
    capture c;
    wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, n, 2, &c);
    wl_precompute_stats st = {sizeof st, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    CHECK_OK(ctx, wl_precompute(s, NULL, &o, &st));
    CHECK(c.rows == 24);
    CHECK(st.occlusion_rays > 0);
    size_t nonzero = 0;
    for (size_t k = 0; k < c.rows * N; k++) nonzero += c.texels[k] != 0.0f;
    CHECK(nonzero == 0);
    for (size_t r = 0; r < c.rows; r++) CHECK(c.info[r].albedo[1] == 0.5f && c.info[r].coverage == 1.0f);
    float img[24 * 3];
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = n;
    ro.samples = 2;
    CHECK_OK(ctx, wl_reference_render(s, &ro, img));
    for (int k = 0; k < 24 * 3; k++) CHECK(img[k] == 0.0f);
    capture_free(&c);
    wl_scene_release(s);
}

/* A small plane whose edges cross pixels: each row's coverage is (samples that hit) / S^2, the
 * ".miss" file names exactly the samples that missed, and reference = rows + background. */
/* A .miss whose checksum is right but whose content is not (docs/RELIABILITY.md): each refused
 * naming the file and the field, before any ray is made from it. A corruption that the checksums
 * see is the corrupt-every-byte test's (tests/formats/test_formats.c). */
static void miss_refusals(wl_environment env, const char *miss, unsigned W)
{
    size_t size;
    uint8_t *good = wl_test_read_file(miss, &size), *m = malloc(size);
    char bad[1400];
    snprintf(bad, sizeof bad, "%s.bad", miss);
    /* offsets in META (lib/formats/miss.c): u32 width, height, S at 8; the camera from 24 */
    const size_t meta = wl_test_section(good, size, "META", NULL),
                 mask = wl_test_section(good, size, "MASK", NULL);
    CHECK(meta != WL_TEST_NO_SECTION && mask != WL_TEST_NO_SECTION);
    static const struct { size_t at; double v; const char *words; } cases[] = {
        {24, NAN, "camera-to-world entry 0 is not finite"},   /* to_world[0] */
        {24 + 8 * 3, 1e300, "camera position"},               /* to_world[3]: translation x */
        {24 + 8 * 16, 4.0, "field of view 4 rad"},            /* fov_x */
        {24 + 8 * 17, -1.0, "near_clip -1"},                  /* near_clip */
        {24 + 8 * 19, INFINITY, "principal point offset x"},  /* principal offset x */
    };
    float img[64 * 3];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0] + 2; i++) {
        memcpy(m, good, size);
        const char *words;
        if (i < sizeof cases / sizeof cases[0]) {
            memcpy(m + meta + cases[i].at, &cases[i].v, 8);
            words = cases[i].words;
        } else if (i == sizeof cases / sizeof cases[0]) {
            uint32_t S = 9;
            memcpy(m + meta + 8, &S, 4);
            words = "9 samples per pixel edge";
        } else {
            m[mask + 7] = 0x80; /* pixel 0, sample 63 of S^2 */
            words = "a miss bit past the";
        }
        wl_test_reseal(m, size);
        FILE *f = fopen(bad, "wb");
        CHECK(f && fwrite(m, 1, size, f) == size);
        if (f) fclose(f);
        CHECK_ERR(ctx, wl_background_from_misses(env, bad, W, W, img), WL_ERROR_BAD_DATA);
        const char *msg = wl_last_error_message(ctx);
        if (!strstr(msg, bad) || !strstr(msg, words)) {
            fprintf(stderr, "miss case %zu: \"%s\" lacks the path or \"%s\"\n", i, msg, words);
            wl_test_failures++;
        }
    }
    remove(bad);
    free(m);
    free(good);
}

static void test_silhouette(void)
{
    const unsigned n = 4, S = 4, W = 8;
    const size_t N = 6ull * n * n;
    wl_define defs[] = {{"size", "1"}, {"ox", "0.3"}, {"radiance", "0.7, 0.9, 1.3"}};
    wl_scene s = load("plane.xml", defs, 3);
    capture c;
    wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, n, S, &c);
    char out[1200], miss[1300];
    tmp_path(out, sizeof out, "edge.wlt");
    snprintf(miss, sizeof miss, "%s.miss", out);
    CHECK_OK(ctx, wl_precompute(s, out, &o, NULL));
    size_t mbytes = 0;
    uint8_t *mf = wl_test_read_file(miss, &mbytes);
    wl_miss_view mv;
    wl_io_error me;
    CHECK(mf && wl_miss_parse(mf, mbytes, &mv, &me) == WL_OK && mv.width == W && mv.height == W &&
          mv.S == S);
    unsigned partial = 0, empty = 0;
    size_t r = 0;
    for (unsigned y = 0; y < W; y++)
        for (unsigned x = 0; x < W; x++) {
            unsigned hits = 0;
            uint64_t mask = 0;
            for (unsigned j = 0; j < S * S; j++) {
                double px, py, org[3], dir[3];
                wl_pixel_sample(x, y, W, S, j, &px, &py);
                CHECK_OK(ctx, wl_scene_camera_ray(s, px, py, org, dir));
                double t = -org[1] / dir[1], hx = org[0] + t * dir[0], hz = org[2] + t * dir[2];
                if (t > 0 && fabs(hx) < 1 && fabs(hz) < 1)
                    hits++;
                else
                    mask |= 1ull << j;
            }
            uint64_t got = 0;
            if (mf && mv.masks) memcpy(&got, mv.masks + 8 * (y * W + x), 8);
            CHECK(got == mask);
            uint32_t p = y * W + x;
            /* Rows come in 16 x 16 blocks; an 8 x 8 film is one block, so row-major. */
            if (hits == 0) {
                empty++;
                CHECK(r >= c.rows || c.info[r].pixel != p);
                continue;
            }
            if (hits < S * S) partial++;
            CHECK(r < c.rows && c.info[r].pixel == p);
            if (r < c.rows) CHECK(c.info[r].coverage == (float)hits / (S * S));
            r++;
        }
    CHECK(r == c.rows);
    CHECK(partial >= 8 && empty >= 4); /* the test sees a real silhouette */

    /* Relight the rows with the constant sky and add the background the file describes. */
    wl_environment env = NULL;
    CHECK_OK(ctx, wl_environment_from_scene(s, NULL, &env));
    float bg[64 * 3], ref[64 * 3], mine[64 * 3] = {0};
    CHECK_OK(ctx, wl_background_from_misses(env, miss, W, W, bg));
    miss_refusals(env, miss, W);
    double cov[64] = {0};
    const double rad[3] = {0.7, 0.9, 1.3};
    for (size_t k = 0; k < c.rows; k++) {
        double dot = 0;
        for (size_t t = 0; t < N; t++) dot += c.texels[k * N + t];
        for (int ch = 0; ch < 3; ch++) mine[3 * c.info[k].pixel + ch] += (float)(c.info[k].albedo[ch] * dot * rad[ch]);
        cov[c.info[k].pixel] += c.info[k].coverage;
    }
    for (int p = 0; p < 64; p++)
        for (int ch = 0; ch < 3; ch++) {
            CHECK_NEAR(bg[3 * p + ch], rad[ch], 1e-6);
            mine[3 * p + ch] += (float)((1 - cov[p]) * bg[3 * p + ch]);
        }
    /* Full and empty pixels: the reference exactly; partial ones too, since each of their
     * samples takes every sub-cell at weight 1 / S^2, as the reference does. What is left is float
     * rounding: the weights, the rows and the image are float (2^-24 relative each), the
     * directions float (cos/pi moves by ~1e-7 relative), summed in double over the samples.
     * Measured 1.1e-7 (S = 4, n = 4); the bound is 8 float ulps. */
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = n;
    ro.samples = S;
    CHECK_OK(ctx, wl_reference_render(s, &ro, ref));
    double e_full = 0, e_partial = 0;
    for (int k = 0; k < 64 * 3; k++) {
        double d = fabs(ref[k] - mine[k]);
        if (cov[k / 3] == 0 || cov[k / 3] == 1)
            e_full = fmax(e_full, d);
        else
            e_partial = fmax(e_partial, d / ref[k]);
    }
    printf("silhouette: full pixels within %.3g of the reference, partial ones within %.3g "
           "(relative)\n", e_full, e_partial);
    CHECK(e_full < 2e-6);
    CHECK(e_partial < 5e-7);

    /* A partial row is exactly the precompute's rule: each hitting sample adds every sub-cell of
     * every texel at weight 1 / S^2 (here all from one point of view: the plane is flat and
     * unoccluded, so the row is hits / S^2 times the full cosine row). */
    const double up[3] = {0, 1, 0};
    double *full = cosine_row(n, S, up), worst = 0;
    for (size_t k = 0; k < c.rows; k++) {
        if (c.info[k].coverage == 1.0f) continue;
        uint32_t p = c.info[k].pixel;
        uint64_t mask = 0;
        if (mf && mv.masks) memcpy(&mask, mv.masks + 8 * p, 8);
        unsigned hits = 0;
        for (unsigned j = 0; j < S * S; j++) hits += !(mask >> j & 1);
        for (size_t t = 0; t < N; t++)
            worst = fmax(worst, fabs(c.texels[k * N + t] - (double)hits / (S * S) * full[t]));
    }
    CHECK(worst < 1e-7);
    free(full);
    wl_environment_release(env);
    free(mf);
    capture_free(&c);
    wl_scene_release(s);
}

/* Vertex mode: one row per vertex, equal to the image row of a plane point (both unoccluded,
 * both with normal +Y); the mesh goes along as a PLY. */
static void test_vertex_mode(void)
{
    const unsigned n = 8, S = 2;
    const size_t N = 6ull * n * n;
    wl_scene s = load("plane.xml", NULL, 0);
    capture cv, ci;
    wl_precompute_options ov = opts(WL_TRANSPORT_VERTEX, n, S, &cv);
    char out[1200], ply[1300];
    tmp_path(out, sizeof out, "vertex.wlt");
    snprintf(ply, sizeof ply, "%s.ply", out);
    CHECK_OK(ctx, wl_precompute(s, out, &ov, NULL));
    wl_precompute_options oi = opts(WL_TRANSPORT_IMAGE, n, S, &ci);
    CHECK_OK(ctx, wl_precompute(s, NULL, &oi, NULL));
    CHECK(cv.rows == 4 && ci.rows == 64);
    for (size_t r = 0; r < cv.rows; r++) {
        CHECK(cv.info[r].pixel == r && cv.info[r].coverage == 1.0f && cv.info[r].albedo[0] == 0.8f);
        double e = 0;
        for (size_t t = 0; t < N; t++)
            e = fmax(e, fabs((double)cv.texels[r * N + t] - ci.texels[7 * N + t]));
        CHECK(e < 1e-7);
    }
    size_t bytes = 0;
    uint8_t *b = wl_test_read_file(ply, &bytes);
    const char *hdr = "ply\nformat binary_little_endian 1.0\n";
    CHECK(b && bytes > 40 && memcmp(b, hdr, strlen(hdr)) == 0);
    if (b) {
        const char *end = strstr((const char *)b, "end_header\n");
        CHECK(end && bytes == (size_t)(end - (const char *)b) + 11 + 4 * 27 + 2 * 13);
    }
    free(b);
    capture_free(&cv);
    capture_free(&ci);
    wl_scene_release(s);
}

/* ---- Resume and memory ------------------------------------------------------------------- */

typedef struct stopper {
    uint64_t stop_at;
} stopper;

static int stop_progress(void *user, uint64_t done, uint64_t total)
{
    (void)total;
    return done >= ((stopper *)user)->stop_at;
}

/* S = 2 as well: its silhouette pixels take every sub-cell per sample. */
static void test_resume(unsigned S)
{
    wl_define defs[] = {{"res", "16"}, {"size", "1.2"}};
    wl_scene s = load("plane.xml", defs, 2);
    char a[1200], b[1200], part[1300];
    tmp_path(a, sizeof a, "oneshot.wlt");
    tmp_path(b, sizeof b, "resumed.wlt");
    snprintf(part, sizeof part, "%s.partial", b);
    remove(b);
    wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, 8, S, NULL);
    o.chunk_rows = 32;
    wl_precompute_stats st = {sizeof st, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    CHECK_OK(ctx, wl_precompute(s, a, &o, &st));
    uint64_t rows = st.rows;
    /* The silhouette leaves some pixels without rows (adaptive: every pixel has one of its 16
     * samples on the plane) */
    CHECK(rows > 100 && (rows < 256 || (S == 0 && rows == 256)));
    if (S == 0) {
        /* Adaptive: the flat unoccluded plane looks the same from every point, so no probe pixel
         * refines; the pixels with rows are probe pixels or edge pixels. */
        CHECK(st.refined_pixels == 0 && st.edge_pixels > 0 && st.probe_pixels > 0);
        CHECK(st.probe_pixels + st.edge_pixels == rows); /* one albedo: one row per pixel */
    }

    /* "Killed" after three chunks: the journal keeps them. */
    stopper stop = {96};
    o.progress = stop_progress;
    o.progress_user = &stop;
    CHECK_ERR(ctx, wl_precompute(s, b, &o, NULL), WL_ERROR_CANCELLED);
    CHECK(!file_exists(b) && file_exists(part));

    if (S == 0) { /* the tolerance is part of the job: its journal is not another's */
        wl_precompute_options o3 = opts(WL_TRANSPORT_IMAGE, 8, S, NULL);
        o3.chunk_rows = 32;
        o3.resume = 1;
        o3.aa_tolerance = 0.5;
        CHECK_ERR(ctx, wl_precompute(s, b, &o3, NULL), WL_ERROR_BAD_DATA);
        CHECK(strstr(wl_last_error_message(ctx), "another job") != NULL);
    }
    capture c;
    wl_precompute_options o2 = opts(WL_TRANSPORT_IMAGE, 8, S, &c);
    o2.chunk_rows = 32;
    o2.resume = 1;
    o2.threads = 1; /* a different thread count must not change a byte */
    CHECK_OK(ctx, wl_precompute(s, b, &o2, &st));
    CHECK(st.rows_resumed == 96 && st.rows == rows);
    CHECK(c.first_seen == 96 && c.rows == rows - 96);
    size_t na = 0, nb = 0;
    uint8_t *fa = wl_test_read_file(a, &na), *fb = wl_test_read_file(b, &nb);
    CHECK(fa && fb && na == nb && memcmp(fa, fb, na) == 0);
    free(fa);
    free(fb);
    char ma[1300], mb[1300];
    snprintf(ma, sizeof ma, "%s.miss", a);
    snprintf(mb, sizeof mb, "%s.miss", b);
    fa = wl_test_read_file(ma, &na);
    fb = wl_test_read_file(mb, &nb);
    CHECK(fa && fb && na == nb && memcmp(fa, fb, na) == 0);
    free(fa);
    free(fb);
    CHECK(!file_exists(part));
    capture_free(&c);
    wl_scene_release(s);
}

/* The adaptive pattern under a floating square's shadow: a pixel refines only where its two
 * probe rows differ by more than the tolerance, so the count falls as the tolerance grows, from
 * every probe pixel whose rows differ at all (tolerance 0) to none (a tolerance above 1, since
 * sum |a - b| <= sum (a + b)); the rows of every pattern keep the image's integral (a pixel of
 * the plane far from the square sees the whole sky: albedo x 1, checked through the reference). */
static void test_adaptive(void)
{
    wl_scene s = load("aa_shadow.xml", NULL, 0);
    const double tol[4] = {0.0, 0.05, 0.3, 1.0};
    uint64_t refined[4], probe = 0;
    for (int k = 0; k < 4; k++) {
        wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, 8, 0, NULL);
        o.aa_tolerance = tol[k];
        wl_precompute_stats st = {sizeof st, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
        CHECK_OK(ctx, wl_precompute(s, NULL, &o, &st));
        refined[k] = st.refined_pixels;
        if (k == 0) probe = st.probe_pixels;
        CHECK(st.probe_pixels == probe && st.edge_pixels > 0); /* the square's outline */
        /* a probe pixel has one row, an edge pixel one or two (plane and square) */
        CHECK(st.rows >= st.probe_pixels + st.edge_pixels &&
              st.rows <= st.probe_pixels + 2 * st.edge_pixels);
    }
    printf("adaptive: %llu probe pixels; refined at tolerance 0, 0.05, 0.3, 1: %llu %llu %llu %llu\n",
           (unsigned long long)probe, (unsigned long long)refined[0], (unsigned long long)refined[1],
           (unsigned long long)refined[2], (unsigned long long)refined[3]);
    CHECK(refined[0] > refined[1] && refined[1] > refined[2] && refined[2] >= refined[3]);
    CHECK(refined[1] > 0 && refined[1] < probe && refined[3] == 0);
    /* The reference follows the same pixels: a corner pixel of the plane sees nearly all of the
     * sky, a pixel of the square's top the whole upper hemisphere: albedo x (1 - occlusion). */
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = 8;
    float img[16 * 16 * 3];
    CHECK_OK(ctx, wl_reference_render(s, &ro, img));
    /* measured 0.5026 and 0.8041: the cosine's midpoint rule over cube 8's texel centres */
    CHECK(fabs(img[(8 * 16 + 8) * 3] - 0.5) < 5e-3);          /* the square's top, unoccluded */
    CHECK(img[0] > 0.75 && img[0] < 0.81);                    /* a corner of the plane */
    wl_scene_release(s);
}

static long peak_rss_kb(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss;
}

/* 96 x 96 pixels x 6 x 32^2 texels: the dense matrix would be 226 MB; chunks keep it to a few. */
static void test_memory_bound(void)
{
    wl_define defs[] = {{"res", "96"}};
    wl_scene s = load("plane.xml", defs, 1);
    char out[1200];
    tmp_path(out, sizeof out, "big.wlt");
    wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, 32, 1, NULL);
    long before = peak_rss_kb();
    wl_precompute_stats st = {sizeof st, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    CHECK_OK(ctx, wl_precompute(s, out, &o, &st));
    long grew_mb = (peak_rss_kb() - before) / 1024;
    double dense_mb = 96.0 * 96 * 6 * 32 * 32 * 4 / (1 << 20);
    printf("memory: peak RSS grew %ld MB for a %.0f MB dense matrix; %.3g occlusion rays/s\n",
           grew_mb, dense_mb, st.occlusion_rays / st.trace_s);
    CHECK(st.rows == 96 * 96);
#if defined(__SANITIZE_ADDRESS__)
    /* ASan keeps up to 256 MB of freed memory in quarantine, so RSS says little there; the
     * release suite holds the real bound. */
    CHECK(grew_mb < 400);
#else
    CHECK(grew_mb < 80);
#endif
    wl_scene_release(s);
}

/* ---- Environments ------------------------------------------------------------------------- */

/* A quarter turn about Y maps cube texels onto cube texels, so the rotated world-frame cube must
 * be the unrotated one with its texels moved: L_world(d) = L_local(R^-1 d). */
static void test_rotated_environment(void)
{
    char sky[1200];
    tmp_path(sky, sizeof sky, "sky.exr");
    static float img[256 * 128 * 3];
    CHECK_OK(ctx, wl_procedural_sky(256, img));
    for (size_t k = 0; k < 256 * 128 * 3; k++) img[k] = fminf(img[k], 50.0f); /* the sun: keeps float error small */
    CHECK_OK(ctx, wl_image_write(ctx, sky, img, 256, 128, 0.0f));
    const unsigned n = 8;
    double rot[16] = {0, 0, 1, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 0, 1}; /* +90 degrees about Y */
    wl_environment e0 = NULL, e1 = NULL;
    CHECK_OK(ctx, wl_environment_load(ctx, sky, 1.0, NULL, &e0));
    CHECK_OK(ctx, wl_environment_load(ctx, sky, 2.0, rot, &e1));
    wl_cubemap c0 = NULL, c1 = NULL, cl = NULL;
    CHECK_OK(ctx, wl_environment_cubemap(e0, n, &c0));
    CHECK_OK(ctx, wl_environment_cubemap(e1, n, &c1));
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, sky, n, NULL, &cl, NULL));
    const float *d0 = wl_cubemap_data(c0), *d1 = wl_cubemap_data(c1), *dl = wl_cubemap_data(cl);
    CHECK(memcmp(d0, dl, 6 * n * n * 3 * sizeof(float)) == 0); /* unrotated: the same filter */
    double worst = 0, scale = 0;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                /* R^-1 d for R = rotation by +90 degrees about Y. */
                float l[3] = {(float)-d[2], (float)d[1], (float)d[0]};
                unsigned lf, li, lj;
                CHECK_OK(ctx, wl_cube_dir_to_texel(n, l, &lf, &li, &lj));
                for (int ch = 0; ch < 3; ch++) {
                    double a = d1[(((size_t)f * n + j) * n + i) * 3 + ch];
                    double b = 2.0 * d0[(((size_t)lf * n + lj) * n + li) * 3 + ch];
                    worst = fmax(worst, fabs(a - b));
                    scale = fmax(scale, fabs(b));
                }
                double v0[3], v1[3];
                double ld[3] = {l[0], l[1], l[2]};
                wl_environment_eval(e1, d, v1);
                wl_environment_eval(e0, ld, v0);
                CHECK_NEAR(v1[1], 2 * v0[1], 1e-5 * fmax(1, v0[1]));
            }
    CHECK(worst <= 1e-5 * scale);
    wl_cubemap_release(c0);
    wl_cubemap_release(c1);
    wl_cubemap_release(cl);
    wl_environment_release(e0);
    wl_environment_release(e1);
}

/* ---- Errors ------------------------------------------------------------------------------ */

static void test_errors(void)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/no_shapes.xml", e2e);
    wl_scene s = NULL;
    CHECK_ERR(ctx, wl_scene_load(ctx, p, NULL, &s), WL_ERROR_BAD_DATA);
    CHECK(strstr(wl_last_error_message(ctx), "shape") != NULL);

    s = load("gold_rgb.xml", NULL, 0);
    wl_precompute_options o = opts(WL_TRANSPORT_IMAGE, 4, 1, NULL);
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_UNSUPPORTED);
    CHECK(strstr(wl_last_error_message(ctx), "\"gold\"") != NULL);
    o.mode = WL_TRANSPORT_VERTEX;
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_UNSUPPORTED);
    CHECK(strstr(wl_last_error_message(ctx), "diffuse") != NULL);
    wl_scene_release(s);

    s = load("plane.xml", NULL, 0);
    o = opts(WL_TRANSPORT_IMAGE, 3, 1, NULL);
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    o = opts(WL_TRANSPORT_IMAGE, 4, WL_MAX_SAMPLES + 1, NULL);
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    o = opts(7, 4, 1, NULL);
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    o = opts(WL_TRANSPORT_IMAGE, 4, 0, NULL);
    o.aa_max = 1;
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "aa_max 1") != NULL);
    o.aa_max = WL_MAX_SAMPLES + 1;
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    o.aa_max = 0;
    o.aa_tolerance = INFINITY;
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = 6;
    float img[64 * 3];
    CHECK_ERR(ctx, wl_reference_render(s, &ro, img), WL_ERROR_INVALID_ARGUMENT);
    ro.cube = 4;
    ro.aa_max = WL_MAX_SAMPLES + 1;
    CHECK_ERR(ctx, wl_reference_render(s, &ro, img), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "aa_max") != NULL);
    ro.aa_max = 0;
    wl_environment env = NULL;
    CHECK_OK(ctx, wl_environment_from_scene(s, NULL, &env));
    CHECK_ERR(ctx, wl_background_from_misses(env, p, 8, 8, img), WL_ERROR_BAD_DATA); /* an XML file */
    wl_environment_release(env);
    wl_scene_release(s);
}

int main(void)
{
    if (!wl_test_dirs(e2e, sizeof e2e, tmp, sizeof tmp, "precompute-tests")) return 1;
    ctx = wl_test_context();
    test_patterns();
    test_constant_plane();
    test_cosine_law();
    test_closed_box();
    test_silhouette();
    test_vertex_mode();
    test_resume(1);
    test_resume(2);
    test_resume(0);
    test_adaptive();
    test_rotated_environment();
    test_errors();
    test_memory_bound();
    wl_context_release(ctx);
    return wl_test_finish("test_precompute");
}
