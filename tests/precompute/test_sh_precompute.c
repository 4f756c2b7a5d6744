/* The SH baseline end to end (wl_precompute with sh_terms, wl_sh_transport_load, wl_relight_sh):
 * the ".sh" holds the projection of exactly the rows the precompute traced (double reference);
 * --resume gives byte-identical files without recomputing the rows the .wlt journal kept (and
 * recomputes only for the .sh the rows its own journal lost); a white diffuse plane under a
 * constant sky shows its albedo; under a smooth environment K = 400 approaches the wavelet
 * product with all terms; a .sh beside another job's .wlt is refused. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "test_capture.h"
#include "wl_test.h"
#include "formats/sht.h"
#include "formats/wlt.h"

#define U (1.0 / 16777216.0) /* 2^-24 */

static wl_context ctx;
static char e2e[1024], tmp[1024];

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

static void tmp_path(char *out, size_t cap, const char *name) { snprintf(out, cap, "%s/%s", tmp, name); }

static int file_exists(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0;
}

static int same_file(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    uint8_t *fa = wl_test_read_file(a, &na), *fb = wl_test_read_file(b, &nb);
    int same = fa && fb && na == nb && memcmp(fa, fb, na) == 0;
    free(fa);
    free(fb);
    return same;
}

static wl_precompute_options opts(unsigned n, unsigned S, unsigned K, capture *c)
{
    wl_precompute_options o = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    o.cube = n;
    o.samples = S;
    o.sh_terms = K;
    if (c) capture_attach(c, n, &o);
    return o;
}

/* The coefficients through the format's own parser (lib/formats/sht.c, no device). */
static const float *sh_coefficients(const uint8_t *b, size_t size, uint64_t *rows, uint32_t *K,
                                    const float **albedo)
{
    wl_sht_view v;
    wl_io_error e;
    if (wl_sht_parse(b, size, &v, &e) != WL_OK) return NULL;
    *rows = v.meta.rows;
    *K = v.meta.K;
    if (albedo) *albedo = v.albedo;
    return v.coef;
}

/* ---- The file holds the projection of the traced rows ------------------------------------- */

static void test_projection_of_traced_rows(void)
{
    const unsigned n = 8, S = 2, K = 49;
    wl_define defs[] = {{"res", "6"}, {"size", "1.5"}}; /* the plane's edge in view */
    wl_scene s = load("plane.xml", defs, 2);
    capture c;
    wl_precompute_options o = opts(n, S, K, &c);
    char out[1200], shp[1300];
    tmp_path(out, sizeof out, "traced.wlt");
    snprintf(shp, sizeof shp, "%s.sh", out);
    CHECK_OK(ctx, wl_precompute(s, out, &o, NULL));
    size_t size = 0;
    uint8_t *b = wl_test_read_file(shp, &size);
    uint64_t rows = 0;
    uint32_t k = 0;
    const float *alb = NULL;
    const float *got = b ? sh_coefficients(b, size, &rows, &k, &alb) : NULL;
    CHECK(got && rows == c.rows && k == K && c.rows > 0);
    if (got && rows == c.rows) {
        const size_t N = c.N;
        double *y = malloc(N * K * sizeof *y);
        for (unsigned f = 0; f < 6; f++)
            for (unsigned j = 0; j < n; j++)
                for (unsigned i = 0; i < n; i++) {
                    double d[3];
                    wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                    CHECK_OK(NULL, wl_sh_eval(7, d, y + (((size_t)f * n + j) * n + i) * K));
                }
        int bad = 0, albedo_ok = 1;
        double worst = 0;
        for (size_t r = 0; r < rows; r++) {
            for (int ch = 0; ch < 3; ch++) albedo_ok &= alb[3 * r + ch] == c.info[r].albedo[ch];
            for (unsigned i = 0; i < K; i++) {
                double ref = 0, mag = 0;
                for (size_t t = 0; t < N; t++) {
                    double v = (double)c.texels[r * N + t] * y[t * K + i];
                    ref += v;
                    mag += fabs(v);
                }
                double e = fabs(got[r * K + i] - ref);
                if (mag > 0) worst = fmax(worst, e / mag);
                bad += !(e <= (N + 3) * U * mag + 1e-37);
            }
        }
        CHECK(bad == 0 && albedo_ok);
        printf("precompute --sh %u: %llu rows, worst |error| / sum |T Y| = %.2e\n", K,
               (unsigned long long)rows, worst);
        free(y);
    }
    free(b);
    capture_free(&c);

    /* Without sh_terms no .sh is written; nothing at all without an output path. */
    char plain[1200], plain_sh[1300];
    tmp_path(plain, sizeof plain, "plain.wlt");
    snprintf(plain_sh, sizeof plain_sh, "%s.sh", plain);
    remove(plain_sh);
    o = opts(n, 1, 0, NULL);
    CHECK_OK(ctx, wl_precompute(s, plain, &o, NULL));
    CHECK(file_exists(plain) && !file_exists(plain_sh));
    o = opts(n, 1, 9, NULL);
    CHECK_OK(ctx, wl_precompute(s, NULL, &o, NULL));
    o = opts(n, 1, 10, NULL);
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "sh_terms 10") != NULL);
    o = opts(n, 1, 33 * 33, NULL);
    CHECK_ERR(ctx, wl_precompute(s, NULL, &o, NULL), WL_ERROR_INVALID_ARGUMENT);

    /* This .sh beside another job's .wlt (plain.wlt: other samples) is refused, naming both. */
    size_t nb = 0;
    b = wl_test_read_file(shp, &nb);
    FILE *f = fopen(plain_sh, "wb");
    CHECK(b && f && fwrite(b, 1, nb, f) == nb);
    if (f) fclose(f);
    free(b);
    wl_sh_transport st = NULL;
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, plain_sh, &st), WL_ERROR_BAD_DATA);
    char both[2700];
    snprintf(both, sizeof both, "%s does not belong to %s", plain_sh, plain);
    CHECK(strstr(wl_last_error_message(ctx), both) != NULL);
    remove(plain_sh);
    wl_scene_release(s);
}

/* ---- Resume ------------------------------------------------------------------------------ */

typedef struct stopper {
    uint64_t stop_at;
} stopper;

static int stop_progress(void *user, uint64_t done, uint64_t total)
{
    (void)total;
    return done >= ((stopper *)user)->stop_at;
}

/* Cuts a .wlt journal after its first `keep` records ({"WLJR", u32 rows, u64 payload bytes, u32,
 * u32} + payload, after the journal's header; lib/io/journal.c, docs/FORMATS.md). */
static void cut_wlt_journal(const char *part, int keep)
{
    size_t size = 0;
    uint8_t *b = wl_test_read_file(part, &size);
    size_t at = WL_JOURNAL_HEADER_BYTES(WL_WLT_META_BYTES);
    for (int k = 0; b && k < keep && at + 24 <= size; k++) {
        uint64_t bytes;
        memcpy(&bytes, b + at + 8, 8);
        at += 24 + (size_t)bytes;
    }
    CHECK(b && at <= size && truncate(part, (off_t)at) == 0);
    free(b);
}

/* Interrupted after three chunks of 32 rows, then resumed in the ways a journal pair can be
 * left: both journals whole; the .sh journal lost; the .wlt journal one chunk behind the .sh's
 * (killed between the two appends); a first run without sh_terms. Every resumed pair equals the
 * one-shot pair byte for byte, and the rows callback shows which rows were traced again. */
static void test_resume(void)
{
    wl_define defs[] = {{"res", "16"}, {"size", "1.2"}};
    wl_scene s = load("plane.xml", defs, 2);
    char a[1200], a_sh[1300];
    tmp_path(a, sizeof a, "oneshot.wlt");
    snprintf(a_sh, sizeof a_sh, "%s.sh", a);
    wl_precompute_options o = opts(8, 1, 9, NULL);
    o.chunk_rows = 32;
    wl_precompute_stats st;
    memset(&st, 0, sizeof st);
    st.size = sizeof st;
    CHECK_OK(ctx, wl_precompute(s, a, &o, &st));
    uint64_t rows = st.rows;
    CHECK(rows > 100 && rows < 256 && file_exists(a_sh));

    enum { WHOLE, SH_LOST, WLT_BEHIND, FIRST_WITHOUT_SH };
    const char *names[] = {"whole", "sh-lost", "wlt-behind", "first-without-sh"};
    const uint64_t expect_resumed[] = {96, 96, 64, 96}, expect_first[] = {96, 0, 64, 0};
    for (int mode = 0; mode < 4; mode++) {
        char b[1200], b_sh[1300], part[1300], sh_part[1300];
        snprintf(b, sizeof b, "%s/resumed-%s.wlt", tmp, names[mode]);
        snprintf(b_sh, sizeof b_sh, "%s.sh", b);
        snprintf(part, sizeof part, "%s.partial", b);
        snprintf(sh_part, sizeof sh_part, "%s.sh.partial", b);
        remove(b);
        remove(b_sh);
        remove(sh_part);
        stopper stop = {96};
        wl_precompute_options o1 = opts(8, 1, mode == FIRST_WITHOUT_SH ? 0 : 9, NULL);
        o1.chunk_rows = 32;
        o1.progress = stop_progress;
        o1.progress_user = &stop;
        CHECK_ERR(ctx, wl_precompute(s, b, &o1, NULL), WL_ERROR_CANCELLED);
        CHECK(!file_exists(b) && !file_exists(b_sh) && file_exists(part));
        CHECK(file_exists(sh_part) == (mode != FIRST_WITHOUT_SH));
        if (mode == SH_LOST) remove(sh_part);
        if (mode == WLT_BEHIND) cut_wlt_journal(part, 2);
        capture c;
        wl_precompute_options o2 = opts(8, 1, 9, &c);
        o2.chunk_rows = 32;
        o2.resume = 1;
        o2.threads = 1; /* a different thread count must not change a byte */
        CHECK_OK(ctx, wl_precompute(s, b, &o2, &st));
        CHECK(st.rows == rows && st.rows_resumed == expect_resumed[mode]);
        CHECK(c.first_seen == expect_first[mode] && c.rows == rows - expect_first[mode]);
        CHECK(same_file(a, b));
        CHECK(same_file(a_sh, b_sh));
        CHECK(!file_exists(part) && !file_exists(sh_part));
        if (wl_test_failures) fprintf(stderr, "resume case %s\n", names[mode]);
        capture_free(&c);
    }
    /* A journal of another K is not resumed. */
    char b[1200], part[1300];
    tmp_path(b, sizeof b, "otherk.wlt");
    snprintf(part, sizeof part, "%s.sh.partial", b);
    stopper stop = {64};
    wl_precompute_options o1 = opts(8, 1, 9, NULL);
    o1.chunk_rows = 32;
    o1.progress = stop_progress;
    o1.progress_user = &stop;
    CHECK_ERR(ctx, wl_precompute(s, b, &o1, NULL), WL_ERROR_CANCELLED);
    wl_precompute_options o2 = opts(8, 1, 16, NULL);
    o2.chunk_rows = 32;
    o2.resume = 1;
    CHECK_ERR(ctx, wl_precompute(s, b, &o2, NULL), WL_ERROR_BAD_DATA);
    CHECK(strstr(wl_last_error_message(ctx), "belongs to another job") != NULL);
    remove(part);
    wl_scene_release(s);
}

/* ---- Relighting end to end ------------------------------------------------------------- */

static double rel_l2(const float *a, const float *ref, size_t count)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < count; i++) {
        num += ((double)a[i] - ref[i]) * ((double)a[i] - ref[i]);
        den += (double)ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

/* The wavelet product with all 6 n^2 terms of cube, and wl_relight_sh with the first K of its
 * projection, for each K in Ks; returns the largest K's image error against the wavelet image. */
typedef struct pair {
    wl_transport t;
    wl_sh_transport s;
    wl_transport_info info;
    size_t vals;
} pair;

static void pair_open(pair *p, const char *wlt)
{
    char shp[1300];
    snprintf(shp, sizeof shp, "%s.sh", wlt);
    CHECK_OK(ctx, wl_transport_load(ctx, wlt, &p->t));
    CHECK_OK(ctx, wl_sh_transport_load(ctx, shp, &p->s));
    memset(&p->info, 0, sizeof p->info);
    p->info.size = sizeof p->info;
    CHECK_OK(ctx, wl_transport_get_info(p->t, &p->info));
    p->vals = 3 * p->info.pixels;
}

static void pair_close(pair *p)
{
    wl_sh_transport_release(p->s);
    wl_transport_release(p->t);
}

static float *wavelet_all(const pair *p, wl_cubemap cube)
{
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, p->info.n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, cube));
    CHECK_OK(ctx, wl_lighting_select(l, 6ull * p->info.n * p->info.n, WL_SELECT_MAGNITUDE, NULL));
    float *img = malloc(p->vals * sizeof *img);
    CHECK_OK(ctx, wl_relight(p->t, l, NULL, img, NULL));
    wl_lighting_release(l);
    return img;
}

/* A white (0.8) diffuse plane under radiance 1: every pixel is 0.8 x the discretized cosine
 * integral sum_t T(t) (1 within 3e-3 at n = 8, S = 2; tests/precompute/test_precompute.c). A constant is
 * exact in SH: Y_00 alone gives it, and the cube's symmetry keeps the coefficients of l = 1, 2
 * at float rounding; higher bands pick up the midpoint rule's error on the texels. */
static void test_constant_plane(void)
{
    const unsigned n = 8, S = 2, K = 400;
    wl_scene s = load("plane.xml", NULL, 0);
    capture c;
    wl_precompute_options o = opts(n, S, K, &c);
    char out[1200];
    tmp_path(out, sizeof out, "const.wlt");
    CHECK_OK(ctx, wl_precompute(s, out, &o, NULL));
    double sumT = 0;
    for (size_t t = 0; t < c.N; t++) sumT += c.texels[t];
    pair p;
    pair_open(&p, out);
    wl_environment env = NULL;
    wl_cubemap cube = NULL;
    CHECK_OK(ctx, wl_environment_from_scene(s, NULL, &env));
    CHECK_OK(ctx, wl_environment_cubemap(env, n, &cube));
    float *wav = wavelet_all(&p, cube), *img = malloc(p.vals * sizeof *img);
    float coef[3 * 400];
    wl_sh_basis b = NULL;
    CHECK_OK(ctx, wl_sh_basis_create(ctx, n, K, &b));
    CHECK_OK(ctx, wl_sh_basis_project(b, cube, coef));
    const size_t Ks[] = {1, 4, 9, 25, 100, 400};
    for (size_t q = 0; q < sizeof Ks / sizeof Ks[0]; q++) {
        CHECK_OK(ctx, wl_relight_sh(p.t, p.s, coef, Ks[q], NULL, img, NULL));
        double e_exact = 0, e_wav = 0, e_albedo = 0;
        for (size_t i = 0; i < p.vals; i++) {
            e_exact = fmax(e_exact, fabs(img[i] - 0.8 * sumT) / (0.8 * sumT));
            e_wav = fmax(e_wav, fabs(img[i] - wav[i]) / wav[i]);
            e_albedo = fmax(e_albedo, fabs(img[i] - 0.8) / 0.8);
        }
        printf("constant sky, white plane, SH K = %3zu: max rel. deviation from 0.8 sum T %.2e, "
               "from the wavelet image %.2e, from the albedo %.2e\n", Ks[q], e_exact, e_wav, e_albedo);
        /* From l = 4 on, the bands' texel sums are the midpoint rule's error (measured 1.0e-3). */
        CHECK(e_exact <= (Ks[q] <= 9 ? 2e-6 : 2e-3));
        CHECK(e_wav <= (Ks[q] <= 9 ? 2e-4 : 2e-3)); /* the wavelet image carries half quantization */
        CHECK(e_albedo <= 3e-3);
    }
    wl_sh_basis_release(b);
    free(wav);
    free(img);
    wl_cubemap_release(cube);
    wl_environment_release(env);
    pair_close(&p);
    capture_free(&c);
    wl_scene_release(s);
}

/* sphere_cube_const.xml's geometry (occlusion, a GGX cube, coloured albedos) under a smooth
 * environment: a broad lobe (exp(3 (d.a - 1))) over a tinted constant. Its SH coefficients fall
 * fast, so the SH image approaches the wavelet image with all terms as K grows; both are compared
 * with the exact product of the traced rows (texel basis, double). */
static void test_smooth_environment(void)
{
    const unsigned n = 16, K = 400;
    wl_define defs[] = {{"res", "24"}};
    wl_scene s = load("sphere_cube_const.xml", defs, 1);
    capture c;
    wl_precompute_options o = opts(n, 1, K, &c);
    char out[1200];
    tmp_path(out, sizeof out, "smooth.wlt");
    CHECK_OK(ctx, wl_precompute(s, out, &o, NULL));
    pair p;
    pair_open(&p, out);
    wl_cubemap cube = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &cube));
    float *d = wl_cubemap_data(cube);
    const double a[3] = {0.3 / 0.9899, 0.8 / 0.9899, 0.5 / 0.9899};
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double dir[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, dir);
                double lobe = exp(3.0 * (dir[0] * a[0] + dir[1] * a[1] + dir[2] * a[2] - 1.0));
                float *px = d + 3 * (((size_t)f * n + j) * n + i);
                px[0] = (float)(0.3 + 2.0 * lobe);
                px[1] = (float)(0.4 + 1.6 * lobe);
                px[2] = (float)(0.5 + 1.0 * lobe);
            }
    float *wav = wavelet_all(&p, cube), *img = malloc(p.vals * sizeof *img);
    float *exact = calloc(p.vals, sizeof *exact);
    for (size_t r = 0; r < c.rows; r++)
        for (int ch = 0; ch < 3; ch++) {
            double acc = 0;
            for (size_t t = 0; t < c.N; t++) acc += (double)c.texels[r * c.N + t] * d[3 * t + ch];
            exact[3 * c.info[r].pixel + ch] += (float)(c.info[r].albedo[ch] * acc);
        }
    float coef[3 * 400];
    wl_sh_basis b = NULL;
    CHECK_OK(ctx, wl_sh_basis_create(ctx, n, K, &b));
    CHECK_OK(ctx, wl_sh_basis_project(b, cube, coef));
    const double e_wav = rel_l2(wav, exact, p.vals);
    printf("smooth environment: wavelet image (all %u terms) vs the exact product %.3e\n", 6 * n * n,
           e_wav);
    CHECK(e_wav <= 1e-3); /* threshold 0.0015 and half quantization (docs/TRANSPORT.md) */
    const size_t Ks[] = {1, 4, 9, 25, 49, 100, 225, 400};
    double e[8];
    for (size_t q = 0; q < 8; q++) {
        wl_relight_stats stats;
        memset(&stats, 0, sizeof stats);
        stats.size = sizeof stats;
        CHECK_OK(ctx, wl_relight_sh(p.t, p.s, coef, Ks[q], NULL, img, &stats));
        e[q] = rel_l2(img, wav, p.vals);
        printf("smooth environment, SH K = %3zu: image rel. L2 vs the wavelet image %.3e, vs the "
               "exact product %.3e\n", Ks[q], e[q], rel_l2(img, exact, p.vals));
        CHECK(stats.terms == Ks[q] && stats.nnz_touched == c.rows * Ks[q]);
    }
    for (size_t q = 3; q < 8; q++) CHECK(e[q] <= e[q - 1] * 1.05); /* no growth past band 4 */
    CHECK(e[7] <= 5e-4); /* measured 1.96e-4 */
    CHECK(e[0] > 100 * e[7]); /* the test sees the environment's structure */
    wl_sh_basis_release(b);
    free(wav);
    free(img);
    free(exact);
    wl_cubemap_release(cube);
    pair_close(&p);
    capture_free(&c);
    wl_scene_release(s);
}

/* Vertex mode: rows are vertices; the .sh follows. */
static void test_vertex(void)
{
    wl_scene s = load("plane.xml", NULL, 0);
    wl_precompute_options o = opts(4, 1, 4, NULL);
    o.mode = WL_TRANSPORT_VERTEX;
    char out[1200];
    tmp_path(out, sizeof out, "vertex.wlt");
    CHECK_OK(ctx, wl_precompute(s, out, &o, NULL));
    pair p;
    pair_open(&p, out);
    CHECK(p.info.mode == WL_TRANSPORT_VERTEX && wl_sh_transport_terms(p.s) == 4);
    float c[12] = {3.5449077f, 3.5449077f, 3.5449077f}; /* radiance 1: c_00 = sqrt(4 pi) */
    float img[12];
    CHECK_OK(ctx, wl_relight_sh(p.t, p.s, c, 4, NULL, img, NULL));
    for (int i = 0; i < 12; i++) CHECK(fabs(img[i] - 0.8) < 0.8 * 3e-2); /* cosine sum at n = 4 */
    pair_close(&p);
    wl_scene_release(s);
}

int main(void)
{
    if (!wl_test_dirs(e2e, sizeof e2e, tmp, sizeof tmp, "sh-precompute-tests")) return 1;
    ctx = wl_test_context();
    test_projection_of_traced_rows();
    test_resume();
    test_constant_plane();
    test_smooth_environment();
    test_vertex();
    wl_context_release(ctx);
    return wl_test_finish("test_sh_precompute");
}
