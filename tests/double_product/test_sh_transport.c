/* The relighting baselines on a transport, against double-precision references: the SH
 * projection of dense rows (lib/double_product/sh_transport.c, kernels/sphere/sh.cl wl_sh_project_rows) at cube sizes
 * 1 to 8 and K up to 1024, independent of the group size and the chunking; the ".sh" journal
 * (resume, torn and extra records, another job's journal); the loader's refusals; the dense
 * product wl_relight_sh; and linear-wavelet selection (WL_SELECT_LINEAR) through the lighting
 * pipeline and the sparse product. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "container_edit.h"
#include "double_product/sh_transport.h"
#include "wl_test.h"
#include "formats/wlt.h"

#define U (1.0 / 16777216.0) /* 2^-24: the unit roundoff of float */

static char dir[512];
static wl_context ctx;

/* ---- Synthetic transport --------------------------------------------------------------- */

typedef struct synth {
    unsigned n, width, height;
    size_t N, pixels, rows;
    float *T;                /* rows x N, texel basis, times the solid angle */
    wl_precompute_row *info; /* rows */
    float *bg;               /* pixels x 3 */
} synth;

/* Rows like real transport: a clamped cosine and a glossy lobe, cut by a disc occluder (a sharp
 * edge), times the texel solid angle. Columns x < 2 have no rows (background only), the middle
 * column two (a material edge), column 2 a partial coverage; one row is all zero. */
static void synth_make(synth *s, unsigned n, unsigned width, unsigned height)
{
    memset(s, 0, sizeof *s);
    s->n = n;
    s->width = width;
    s->height = height;
    s->N = 6ull * n * n;
    s->pixels = (size_t)width * height;
    s->T = calloc(2 * s->pixels * s->N + 1, sizeof *s->T);
    s->info = calloc(2 * s->pixels + 1, sizeof *s->info);
    s->bg = malloc(3 * s->pixels * sizeof *s->bg);
    unsigned long long st = 1234;
    for (unsigned y = 0; y < height; y++)
        for (unsigned x = 0; x < width; x++) {
            size_t p = (size_t)y * width + x;
            for (int c = 0; c < 3; c++) s->bg[3 * p + c] = (float)(0.5 + wl_test_rand(&st));
            if (x < 2) continue;
            int count = x == width / 2 ? 2 : 1;
            for (int r = 0; r < count; r++) {
                size_t row = s->rows++;
                double u = (x + 0.5) / width - 0.5, v = (y + 0.5) / height - 0.5;
                double nrm[3] = {u, 1.0, v + 0.3 * r}, occ[3] = {0.8, 0.5, -0.3 + v};
                double ln = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
                double lo = sqrt(occ[0] * occ[0] + occ[1] * occ[1] + occ[2] * occ[2]);
                size_t t = 0;
                for (unsigned f = 0; f < 6; f++)
                    for (unsigned j = 0; j < n; j++)
                        for (unsigned i = 0; i < n; i++, t++) {
                            double d[3];
                            wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                            double c = (d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2]) / ln;
                            double o = (d[0] * occ[0] + d[1] * occ[1] + d[2] * occ[2]) / lo;
                            double lobe = c > 0 ? c / 3.14159265358979 + (r ? 0.0 : 2.0 * pow(c, 24.0)) : 0.0;
                            double val = o > 0.9 - 0.2 * u ? 0.0 : lobe * wl_cube_texel_solid_angle(n, i, j);
                            if (x == width - 1 && y == 1) val = 0.0;
                            s->T[row * s->N + t] = (float)val;
                        }
                wl_precompute_row *in = &s->info[row];
                in->pixel = (uint32_t)p;
                in->albedo[0] = r ? 0.8f : 0.3f + 0.4f * (float)wl_test_rand(&st);
                in->albedo[1] = r ? 0.2f : 0.5f;
                in->albedo[2] = r ? 0.1f : 0.7f;
                in->coverage = count == 2 ? 0.5f : (x == 2 ? 0.6f : 1.0f);
            }
        }
}

static void synth_free(synth *s)
{
    free(s->T);
    free(s->info);
    free(s->bg);
}

static void path_in_dir(char *out, size_t cap, const char *name)
{
    snprintf(out, cap, "%s/%s", dir, name);
}

static void write_all(const char *path, const uint8_t *b, size_t size)
{
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(b, 1, size, f) == size);
    if (f) fclose(f);
}

static int file_exists(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0;
}

static wl_sht_meta sh_meta(const synth *s, unsigned K, unsigned chunk, uint64_t job)
{
    wl_sht_meta m = {K, s->n, WL_TRANSPORT_IMAGE, s->width, s->height, chunk, s->rows, job};
    return m;
}

/* Rows [from, to) in chunks of the meta's size, as the precompute hands them. */
static void sh_add(wl_sht_writer w, const synth *s, unsigned chunk, size_t from, size_t to)
{
    for (size_t r0 = from; r0 < to; r0 += chunk) {
        size_t r1 = r0 + chunk < to ? r0 + chunk : to;
        CHECK_OK(ctx, wl_sht_writer_add(w, r0, r1 - r0, s->T + r0 * s->N, s->info + r0));
    }
}

static void sh_write(const synth *s, const char *path, unsigned K, unsigned chunk, uint64_t job)
{
    wl_sht_meta m = sh_meta(s, K, chunk, job);
    wl_sht_writer w = NULL;
    uint64_t done = 7;
    CHECK_OK(ctx, wl_sht_writer_open(ctx, path, &m, 0, 0, &w, &done));
    CHECK(done == 0);
    sh_add(w, s, chunk, 0, s->rows);
    CHECK_OK(ctx, wl_sht_writer_finish(w));
}

/* The same rows through the real encoder into a .wlt of the same job. */
static void wlt_write(const synth *s, const char *path, uint64_t job)
{
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = WL_TRANSPORT_IMAGE;
    m.n = s->n;
    m.width = s->width;
    m.height = s->height;
    m.tile_rows = 16;
    m.chunk_rows = 37;
    m.threshold = 0.0015f;
    m.job_hash = job;
    wl_wlt_writer w = NULL;
    size_t done = 0;
    CHECK_OK(ctx, wl_wlt_writer_open(ctx, path, &m, 0, &w, &done));
    wl_wlt_row_info *wi = malloc((s->rows + 1) * sizeof *wi);
    for (size_t r = 0; r < s->rows; r++) {
        wi[r].pixel = s->info[r].pixel;
        memcpy(wi[r].albedo, s->info[r].albedo, sizeof wi[r].albedo);
        wi[r].coverage = s->info[r].coverage;
    }
    for (size_t r0 = 0; r0 < s->rows; r0 += 37) {
        size_t r1 = r0 + 37 < s->rows ? r0 + 37 : s->rows;
        CHECK_OK(ctx, wl_wlt_writer_add(w, r1 - r0, s->T + r0 * s->N, wi + r0));
    }
    free(wi);
    CHECK_OK(ctx, wl_wlt_writer_finish(w));
}

/* Y_i(d_t) in double at every texel centre, K per texel. */
static double *sh_table(unsigned n, unsigned K)
{
    unsigned L = 1;
    while (L * L < K) L++;
    size_t N = 6ull * n * n;
    double *y = malloc(N * (size_t)L * L * sizeof *y);
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                CHECK_OK(NULL, wl_sh_eval(L, d, y + (((size_t)f * n + j) * n + i) * L * L));
            }
    return y;
}

/* ---- The projection ------------------------------------------------------------------- */

/* Every coefficient of the file against sum_t T_r(t) Y_i(d_t) in double: within the rounding
 * bound of a blocked float sum (blocks of B = 256 texels, then the ceil(N / B) blocks) of float
 * products of float-rounded factors, (min(N, B) + ceil(N / B) + 3) u sum |T Y|. */
static double projection_bound(size_t N)
{
    const size_t B = 256;
    return (double)((N < B ? N : B) + (N + B - 1) / B + 3) * U;
}

static void check_projection(unsigned n, unsigned K, unsigned chunk)
{
    synth s;
    synth_make(&s, n, 9, 5);
    char path[700];
    snprintf(path, sizeof path, "%s/proj-%u-%u.sh", dir, n, K);
    sh_write(&s, path, K, chunk, 42);
    size_t size = 0;
    uint8_t *b = wl_test_read_file(path, &size);
    wl_sht_view view;
    wl_io_error pe;
    CHECK(b && wl_sht_parse(b, size, &view, &pe) == WL_OK);
    if (!b || wl_sht_parse(b, size, &view, &pe) != WL_OK || view.meta.rows != s.rows ||
        view.meta.K != K) {
        CHECK(0);
        free(b);
        synth_free(&s);
        return;
    }
    unsigned L = 1;
    while (L * L < K) L++;
    double *y = sh_table(n, K);
    const float *alb = view.albedo, *got = view.coef;
    double worst = 0;
    int bad = 0, albedo_ok = 1;
    for (size_t r = 0; r < s.rows; r++) {
        for (int c = 0; c < 3; c++) albedo_ok &= alb[3 * r + c] == s.info[r].albedo[c];
        for (unsigned i = 0; i < K; i++) {
            double ref = 0, mag = 0;
            for (size_t t = 0; t < s.N; t++) {
                double v = (double)s.T[r * s.N + t] * y[t * L * L + i];
                ref += v;
                mag += fabs(v);
            }
            double e = fabs(got[r * K + i] - ref);
            if (mag > 0) worst = fmax(worst, e / mag);
            if (!(e <= projection_bound(s.N) * mag + 1e-37)) {
                if (bad++ < 5)
                    fprintf(stderr, "n %u K %u row %zu term %u: %.9g vs %.9g (sum |TY| %.3g)\n", n, K,
                            r, i, (double)got[r * K + i], ref, mag);
            }
        }
    }
    CHECK(bad == 0);
    CHECK(albedo_ok);
    printf("projection n = %u, K = %u: %zu rows, worst |error| / sum |T Y| = %.2e (bound %.2e)\n", n,
           K, s.rows, worst, projection_bound(s.N));
    free(y);
    free(b);
    synth_free(&s);
}

/* The file is the same whatever the group size, and its sections whatever the chunking. */
static void test_projection_invariance(void)
{
    synth s;
    synth_make(&s, 8, 11, 6);
    char a[700], b[700];
    path_in_dir(a, sizeof a, "inv-a.sh");
    path_in_dir(b, sizeof b, "inv-b.sh");
    sh_write(&s, a, 49, 37, 5);
    size_t na = 0, nb = 0;
    uint8_t *fa = wl_test_read_file(a, &na);
    const char *sizes[] = {"1", "7", "64"};
    for (int k = 0; k < 3; k++) {
        setenv("WAVELIGHT_LOCAL_SIZE", sizes[k], 1);
        sh_write(&s, b, 49, 37, 5);
        uint8_t *fb = wl_test_read_file(b, &nb);
        CHECK(fa && fb && na == nb && memcmp(fa, fb, na) == 0);
        free(fb);
    }
    unsetenv("WAVELIGHT_LOCAL_SIZE");
    sh_write(&s, b, 49, 256, 5); /* one chunk: only META's chunk_rows differs */
    uint8_t *fb = wl_test_read_file(b, &nb);
    CHECK(fa && fb && na == nb);
    size_t albd = fa ? wl_test_section(fa, na, "ALBD", NULL) : WL_TEST_NO_SECTION;
    CHECK(albd != WL_TEST_NO_SECTION && fb && memcmp(fa + albd, fb + albd, na - albd) == 0);
    free(fa);
    free(fb);
    synth_free(&s);
}

/* ---- The journal ------------------------------------------------------------------------ */

static void test_journal(void)
{
    synth s;
    synth_make(&s, 4, 8, 8); /* 6 x 8 + 8 = 56 rows */
    const unsigned K = 16, C = 16;
    CHECK(s.rows == 56);
    char a[700], b[700], part[800];
    path_in_dir(a, sizeof a, "j-oneshot.wlt.sh");
    path_in_dir(b, sizeof b, "j-resumed.wlt.sh");
    snprintf(part, sizeof part, "%s.partial", b);
    sh_write(&s, a, K, C, 9);
    size_t na = 0, nb = 0;
    uint8_t *fa = wl_test_read_file(a, &na);
    wl_sht_meta m = sh_meta(&s, K, C, 9);
    wl_sht_writer w = NULL;
    uint64_t done = 0;

    /* Three chunks, then "killed"; the .wlt journal kept only two: the third is cut off. */
    remove(b);
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 0, 0, &w, &done));
    sh_add(w, &s, C, 0, 48);
    wl_sht_writer_abort(w);
    CHECK(file_exists(part) && !file_exists(b));
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 1, 32, &w, &done));
    CHECK(done == 32);
    sh_add(w, &s, C, 32, s.rows);
    CHECK_OK(ctx, wl_sht_writer_finish(w));
    uint8_t *fb = wl_test_read_file(b, &nb);
    CHECK(fa && fb && na == nb && memcmp(fa, fb, na) == 0);
    free(fb);
    CHECK(!file_exists(part));

    /* A torn tail (killed mid-write) is dropped; a corrupt record and all after it too. */
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 0, 0, &w, &done));
    sh_add(w, &s, C, 0, 48);
    wl_sht_writer_abort(w);
    size_t nj = 0;
    uint8_t *j = wl_test_read_file(part, &nj);
    size_t rec = 24 + (size_t)C * (3 + K) * 4;
    const size_t jh = WL_JOURNAL_HEADER_BYTES(WL_SHT_META_BYTES);
    CHECK(j && nj == jh + 3 * rec);
    write_all(part, j, nj - 5);
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 1, s.rows, &w, &done));
    CHECK(done == 32);
    wl_sht_writer_abort(w);
    j[jh + rec + 24 + 100] ^= 1; /* the second record's payload */
    write_all(part, j, nj);
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 1, s.rows, &w, &done));
    CHECK(done == 16);
    sh_add(w, &s, C, 16, s.rows);
    CHECK_OK(ctx, wl_sht_writer_finish(w));
    fb = wl_test_read_file(b, &nb);
    CHECK(fa && fb && na == nb && memcmp(fa, fb, na) == 0);
    free(fb);
    free(j);

    /* Another job's journal (here: another K) is refused; rows must follow on; a short job cannot
     * finish (and keeps its journal). */
    remove(b);
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 0, 0, &w, &done));
    sh_add(w, &s, C, 0, 16);
    wl_sht_writer_abort(w);
    wl_sht_meta m2 = sh_meta(&s, 25, C, 9);
    CHECK_ERR(ctx, wl_sht_writer_open(ctx, b, &m2, 1, s.rows, &w, &done), WL_ERROR_BAD_DATA);
    CHECK(w == NULL && strstr(wl_last_error_message(ctx), "belongs to another job") != NULL);
    CHECK_OK(ctx, wl_sht_writer_open(ctx, b, &m, 1, s.rows, &w, &done));
    CHECK(done == 16);
    CHECK_ERR(ctx, wl_sht_writer_add(w, 32, C, s.T + 32 * s.N, s.info + 32), WL_ERROR_INVALID_ARGUMENT);
    sh_add(w, &s, C, 16, 32);
    CHECK_ERR(ctx, wl_sht_writer_finish(w), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "holds 32 rows, the job has 56") != NULL);
    CHECK(file_exists(part) && !file_exists(b));
    wl_sht_meta m3 = sh_meta(&s, 10, C, 9);
    CHECK_ERR(ctx, wl_sht_writer_open(ctx, b, &m3, 0, 0, &w, &done), WL_ERROR_INVALID_ARGUMENT);
    remove(part);
    free(fa);
    synth_free(&s);
}

/* ---- The loader ------------------------------------------------------------------------- */

static void expect_refused(const char *path, const uint8_t *b, size_t size, wl_result code,
                           const char *words)
{
    write_all(path, b, size);
    wl_sh_transport s = (wl_sh_transport)1;
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, path, &s), code);
    CHECK(s == NULL);
    const char *msg = wl_last_error_message(ctx);
    if (!strstr(msg, path) || !strstr(msg, words)) {
        fprintf(stderr, "message \"%s\" lacks \"%s\" or the path\n", msg, words);
        wl_test_failures++;
    }
}

static void test_loader(void)
{
    synth s;
    synth_make(&s, 2, 6, 4);
    char good[700], bad[700];
    path_in_dir(good, sizeof good, "good.sh");
    path_in_dir(bad, sizeof bad, "bad.sh");
    sh_write(&s, good, 9, 8, 77);
    wl_sh_transport st = NULL;
    CHECK_OK(ctx, wl_sh_transport_load(ctx, good, &st));
    CHECK(wl_sh_transport_terms(st) == 9);
    wl_sh_transport_release(st);
    wl_sh_transport_release(NULL);
    CHECK(wl_sh_transport_terms(NULL) == 0);

    size_t size = 0;
    uint8_t *f = wl_test_read_file(good, &size), *m = malloc(size);
    uint64_t albd_bytes = 0;
    const size_t c0 = wl_test_section(f, size, "COEF", NULL),
                 a0 = wl_test_section(f, size, "ALBD", &albd_bytes),
                 m0 = wl_test_section(f, size, "META", NULL);
    CHECK(c0 != WL_TEST_NO_SECTION && a0 != WL_TEST_NO_SECTION && m0 != WL_TEST_NO_SECTION);
    expect_refused(bad, f, size - 1, WL_ERROR_BAD_DATA, "truncated");
    expect_refused(bad, f, 100, WL_ERROR_BAD_DATA, "truncated");
    expect_refused(bad, f, 0, WL_ERROR_BAD_DATA, "too short");
#define MUTATE(stmt, code, words)                                                        \
    do {                                                                                 \
        memcpy(m, f, size);                                                              \
        stmt;                                                                            \
        expect_refused(bad, m, size, code, words);                                       \
    } while (0)
    MUTATE(m[0] = 'X', WL_ERROR_BAD_DATA, "no WLSHROWS magic");
    MUTATE(memcpy(m, WL_JOURNAL_MAGIC, 8), WL_ERROR_BAD_DATA, "unfinished");
    MUTATE(m[20] ^= 1, WL_ERROR_BAD_DATA, "header checksum");
    MUTATE(m[c0 + 5] ^= 4, WL_ERROR_BAD_DATA, "section COEF: checksum mismatch");
    MUTATE(m[a0 + 2] ^= 4, WL_ERROR_BAD_DATA, "section ALBD: checksum mismatch");
    MUTATE(m[m0 + 1] ^= 4, WL_ERROR_BAD_DATA, "section META: checksum mismatch");
    uint32_t v = 3;
    MUTATE((memcpy(m + 8, &v, 4), wl_test_reseal(m, size)), WL_ERROR_UNSUPPORTED, "format version 3");
    v = 1; /* version 1: the same magic, no container */
    MUTATE((memcpy(m + 8, &v, 4), wl_test_reseal(m, size)), WL_ERROR_UNSUPPORTED,
           "format version 1; this library reads version 2: precompute the scene again with --sh");
    v = 10;
    MUTATE((memcpy(m + m0, &v, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "K is not a square");
    v = 0xFFFFFFFFu; /* the square test once counted L up to sqrt(K) on 32 bits, forever */
    MUTATE((memcpy(m + m0, &v, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "K is not a square");
    v = 65537u * 65537u; /* wraps to 131073 on 32 bits: not a square, not in range */
    MUTATE((memcpy(m + m0, &v, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "K is not a square");
    v = 3;
    MUTATE((memcpy(m + m0 + 4, &v, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "cube size");
    v = 4;
    MUTATE((memcpy(m + m0, &v, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "section COEF: 720 bytes, expected 320");
    MUTATE((m[m0 + 50] = 1, wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "reserved byte 50");
    float x = NAN;
    MUTATE((memcpy(m + c0 + 4 * 13, &x, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "row 1, term 4: value is not finite");
    x = INFINITY;
    MUTATE((memcpy(m + c0 + 4 * 9, &x, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "row 1, term 0");
    x = -0.5f;
    MUTATE((memcpy(m + a0 + 4 * 7, &x, 4), wl_test_reseal(m, size)), WL_ERROR_BAD_DATA,
           "row 2: albedo -0.5");
    CHECK(a0 + albd_bytes < c0);
    MUTATE((m[c0 - 1] = 1, wl_test_reseal(m, size)), WL_ERROR_BAD_DATA, "padding before section COEF");
#undef MUTATE
    char missing[700];
    path_in_dir(missing, sizeof missing, "missing.sh");
    remove(missing);
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, missing, &st), WL_ERROR_IO);
    CHECK(strstr(wl_last_error_message(ctx), missing) != NULL);
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, dir, &st), WL_ERROR_IO);
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, NULL, &st), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, good, NULL), WL_ERROR_INVALID_ARGUMENT);
    free(f);
    free(m);
    synth_free(&s);
}

/* ---- The product --------------------------------------------------------------------------- */

/* B_p = sum over p's rows of albedo sum_{i<K} t_ri c_i + (1 - coverage)+ bg, in double over the
 * file's coefficients; bound gets the same sum of magnitudes. */
static void sh_reference(const synth *s, const float *t, unsigned Kst, const float *c, size_t K,
                         const float *bg, double *out, double *bound)
{
    double *cov = calloc(s->pixels, sizeof *cov);
    memset(out, 0, 3 * s->pixels * sizeof *out);
    memset(bound, 0, 3 * s->pixels * sizeof *bound);
    for (size_t r = 0; r < s->rows; r++) {
        size_t p = s->info[r].pixel;
        for (int ch = 0; ch < 3; ch++) {
            double acc = 0, mag = 0;
            for (size_t i = 0; i < K; i++) {
                acc += (double)t[r * Kst + i] * c[3 * i + ch];
                mag += fabs((double)t[r * Kst + i] * c[3 * i + ch]);
            }
            out[3 * p + ch] += s->info[r].albedo[ch] * acc;
            bound[3 * p + ch] += s->info[r].albedo[ch] * mag;
        }
        cov[p] += s->info[r].coverage;
    }
    for (size_t p = 0; bg && p < s->pixels; p++)
        for (int ch = 0; ch < 3; ch++) {
            double w = fmax(0.0, 1.0 - cov[p]);
            out[3 * p + ch] += w * bg[3 * p + ch];
            bound[3 * p + ch] += w * bg[3 * p + ch];
        }
    free(cov);
}

static int frame_matches(const float *img, const double *ref, const double *bound, size_t vals,
                         size_t K, const char *what)
{
    int bad = 0;
    for (size_t i = 0; i < vals; i++)
        if (!(fabs(img[i] - ref[i]) <= (K + 32) * U * bound[i] + 1e-37))
            if (bad++ < 5)
                fprintf(stderr, "%s K %zu value %zu: %.9g vs %.9g (bound %.3g)\n", what, K, i,
                        (double)img[i], ref[i], bound[i]);
    return bad == 0;
}

/* wl_relight_sh against the double product over the stored coefficients, for K from 1 to the
 * stored terms (partial blocks of 16 and bands included), with and without a background, for
 * every group size; then the refusals. */
static void check_relight_sh(unsigned n, unsigned Kst, const size_t *Ks, size_t nK)
{
    synth s;
    synth_make(&s, n, 13, 7);
    char wp[700], sp[800];
    snprintf(wp, sizeof wp, "%s/pair-%u.wlt", dir, n);
    snprintf(sp, sizeof sp, "%s.sh", wp);
    wlt_write(&s, wp, 0xabc0u + n);
    sh_write(&s, sp, Kst, 37, 0xabc0u + n);
    size_t fs = 0;
    uint8_t *file = wl_test_read_file(sp, &fs);
    size_t coef_at = file ? wl_test_section(file, fs, "COEF", NULL) : WL_TEST_NO_SECTION;
    CHECK(coef_at != WL_TEST_NO_SECTION);
    const float *tcoef = (const float *)(const void *)(file + coef_at);
    wl_transport t = NULL;
    wl_sh_transport st = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, wp, &t));
    CHECK_OK(ctx, wl_sh_transport_load(ctx, sp, &st));
    /* A lighting with a strong constant term and signed higher bands. */
    float *c = malloc(3 * Kst * sizeof *c);
    unsigned long long rs = 99 + n;
    for (size_t i = 0; i < 3 * Kst; i++) c[i] = (float)(i < 3 ? 3.0 : (2.0 * wl_test_rand(&rs) - 1.0) / (1 + i / 12));
    size_t vals = 3 * s.pixels;
    float *img = malloc(vals * sizeof *img), *img2 = malloc(vals * sizeof *img2);
    double *ref = malloc(vals * sizeof *ref), *bound = malloc(vals * sizeof *bound);
    for (size_t q = 0; q < nK; q++) {
        size_t K = Ks[q];
        wl_relight_stats stats;
        memset(&stats, 0, sizeof stats);
        stats.size = sizeof stats;
        CHECK_OK(ctx, wl_relight_sh(t, st, c, K, s.bg, img, &stats));
        sh_reference(&s, tcoef, Kst, c, K, s.bg, ref, bound);
        CHECK(frame_matches(img, ref, bound, vals, K, "with background"));
        CHECK(stats.terms == K && stats.nnz_touched == s.rows * K);
        CHECK(stats.product_ms >= 0 && stats.resolve_ms >= 0 && stats.total_ms >= stats.product_ms);
        CHECK(stats.bytes_streamed == s.rows * (4 * K + 32));
        CHECK_OK(ctx, wl_relight_sh(t, st, c, K, NULL, img2, NULL));
        sh_reference(&s, tcoef, Kst, c, K, NULL, ref, bound);
        CHECK(frame_matches(img2, ref, bound, vals, K, "black background"));
        CHECK(img2[0] == 0.0f && img2[5] == 0.0f); /* pixels (0, 0) and (1, 0) have no rows */
        const char *sizes[] = {"1", "7", "64"};
        for (int k = 0; k < 3; k++) {
            setenv("WAVELIGHT_LOCAL_SIZE", sizes[k], 1);
            CHECK_OK(ctx, wl_relight_sh(t, st, c, K, s.bg, img2, NULL));
            CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
        }
        unsetenv("WAVELIGHT_LOCAL_SIZE");
    }
    /* Refusals. */
    CHECK_ERR(ctx, wl_relight_sh(t, st, c, 0, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_relight_sh(t, st, c, Kst + 1, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), sp) != NULL);
    CHECK_ERR(ctx, wl_relight_sh(t, NULL, c, 1, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_relight_sh(NULL, st, c, 1, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_relight_sh(t, st, NULL, 1, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_relight_sh(t, st, c, 1, NULL, NULL, NULL), WL_ERROR_INVALID_ARGUMENT);
    wl_relight_stats bad_stats;
    memset(&bad_stats, 0, sizeof bad_stats);
    bad_stats.size = 8;
    CHECK_ERR(ctx, wl_relight_sh(t, st, c, 1, NULL, img, &bad_stats), WL_ERROR_INVALID_ARGUMENT);
    float keep = c[4];
    c[4] = NAN;
    CHECK_ERR(ctx, wl_relight_sh(t, st, c, 2, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "coeffs_rgb[4]") != NULL);
    c[4] = keep;
    wl_sh_transport_release(st);
    wl_transport_release(t);
    free(c);
    free(img);
    free(img2);
    free(ref);
    free(bound);
    free(file);
    synth_free(&s);
}

/* A .sh of another job: beside its .wlt the loader names both files; elsewhere it loads, and the
 * product refuses the pair naming the .sh. */
static void test_pairing(void)
{
    synth s;
    synth_make(&s, 2, 5, 3);
    char wp[700], sp[800], lone[700];
    path_in_dir(wp, sizeof wp, "mismatch.wlt");
    snprintf(sp, sizeof sp, "%s.sh", wp);
    path_in_dir(lone, sizeof lone, "lone.sh");
    wlt_write(&s, wp, 1000);
    sh_write(&s, sp, 4, 8, 1001);
    wl_sh_transport st = NULL;
    CHECK_ERR(ctx, wl_sh_transport_load(ctx, sp, &st), WL_ERROR_BAD_DATA);
    const char *msg = wl_last_error_message(ctx);
    char both[1700];
    snprintf(both, sizeof both, "%s does not belong to %s", sp, wp);
    CHECK(strstr(msg, both) != NULL);
    sh_write(&s, lone, 4, 8, 1001);
    CHECK_OK(ctx, wl_sh_transport_load(ctx, lone, &st));
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, wp, &t));
    float c[12] = {1, 1, 1};
    float img[45];
    CHECK_ERR(ctx, wl_relight_sh(t, st, c, 4, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), lone) != NULL &&
          strstr(wl_last_error_message(ctx), "not the SH companion") != NULL);
    wl_sh_transport_release(st);
    sh_write(&s, sp, 4, 8, 1000); /* the right job: accepted */
    CHECK_OK(ctx, wl_sh_transport_load(ctx, sp, &st));
    CHECK_OK(ctx, wl_relight_sh(t, st, c, 4, NULL, img, NULL));
    wl_sh_transport_release(st);
    wl_transport_release(t);
    synth_free(&s);
}

/* ---- Linear wavelets -------------------------------------------------------------------- */

static wl_cubemap random_env(unsigned n, unsigned long long seed)
{
    wl_cubemap env = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, n, &env));
    float *d = wl_cubemap_data(env);
    for (size_t i = 0; i < 18ull * n * n; i++) d[i] = (float)(wl_test_rand(&seed) * 4.0);
    d[5] = 900.0f; /* a "sun": magnitude selection would want it first */
    return env;
}

static int same_light(const wl_sparse_light *a, const wl_sparse_light *b)
{
    return a->count == b->count && (!a->count || (memcmp(a->index, b->index, a->count * 4) == 0 &&
                                                  memcmp(a->rgb, b->rgb, a->count * 12) == 0));
}

/* WL_SELECT_LINEAR through the pipeline equals wl_light_select_linear bit for bit, for any k and
 * after other schemes or other k on the same pipeline (the cached index set follows k). */
static void test_linear_select(void)
{
    wl_select_scheme sc;
    CHECK_OK(NULL, wl_select_scheme_parse("linear", &sc));
    CHECK(sc == WL_SELECT_LINEAR && strcmp(wl_select_scheme_name(WL_SELECT_LINEAR), "linear") == 0);
    CHECK_ERR(NULL, wl_select_scheme_parse("linear-wavelet", &sc), WL_ERROR_INVALID_ARGUMENT);
    const unsigned ns[] = {1, 2, 16};
    for (size_t q = 0; q < 3; q++) {
        unsigned n = ns[q];
        size_t total = 6ull * n * n;
        wl_cubemap env = random_env(n, 5 + n);
        wl_lighting l = NULL;
        CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
        CHECK_OK(ctx, wl_lighting_set_env(l, env));
        const size_t ks[] = {0, 1, 5, 6, 7, 24, 100, total, total + 3, 24, 6};
        for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
            size_t k = ks[i];
            wl_sparse_light want, got, once;
            CHECK_OK(ctx, wl_light_select_linear(ctx, env, k, &want));
            if (i % 3 == 1) CHECK_OK(ctx, wl_lighting_select(l, 3, WL_SELECT_MAGNITUDE, NULL));
            CHECK_OK(ctx, wl_lighting_select(l, k, WL_SELECT_LINEAR, NULL));
            CHECK_OK(ctx, wl_lighting_get(l, &got));
            CHECK_OK(ctx, wl_light_select(ctx, env, k, WL_SELECT_LINEAR, NULL, &once));
            CHECK(want.count == (k < total ? k : total));
            CHECK(same_light(&want, &got));
            CHECK(same_light(&want, &once));
            wl_sparse_light_free(&want);
            wl_sparse_light_free(&got);
            wl_sparse_light_free(&once);
        }
        float *w = calloc(total, sizeof *w);
        CHECK_ERR(ctx, wl_lighting_select(l, 4, WL_SELECT_LINEAR, w), WL_ERROR_INVALID_ARGUMENT);
        CHECK_ERR(ctx, wl_lighting_select(l, 4, (wl_select_scheme)4, NULL), WL_ERROR_INVALID_ARGUMENT);
        free(w);
        /* A new environment invalidates the selection, not the cached index set. */
        wl_cubemap env2 = random_env(n, 77 + n);
        CHECK_OK(ctx, wl_lighting_set_env(l, env2));
        wl_sparse_light want, got;
        CHECK_OK(ctx, wl_light_select_linear(ctx, env2, 6, &want));
        CHECK_OK(ctx, wl_lighting_select(l, 6, WL_SELECT_LINEAR, NULL));
        CHECK_OK(ctx, wl_lighting_get(l, &got));
        CHECK(same_light(&want, &got));
        wl_sparse_light_free(&want);
        wl_sparse_light_free(&got);
        wl_cubemap_release(env2);
        wl_lighting_release(l);
        wl_cubemap_release(env);
    }
}

/* wl_relight with a linear selection equals the double product over the same coefficients. The
 * rows are written already encoded (known halves and scales), so the reference needs no parser;
 * each row holds every coarse coefficient and a random third of the rest. */
static void test_linear_relight(void)
{
    const unsigned n = 8, W = 9, H = 5;
    const size_t N = 6ull * n * n, P = (size_t)W * H;
    size_t rows = 0;
    wl_wlt_row_info info[2 * 9 * 5];
    float scale[2 * 9 * 5];
    uint32_t nnz[2 * 9 * 5];
    uint32_t *index = malloc(2 * P * N * sizeof *index);
    uint16_t *value = malloc(2 * P * N * sizeof *value);
    double *deq = calloc(2 * P * N, sizeof *deq); /* rows x N: half value, 0 where absent */
    double *imp = calloc(N, sizeof *imp);
    unsigned long long rs = 31;
    size_t at = 0;
    for (uint32_t p = 0; p < P; p++) {
        int count = p % W == 0 ? 0 : p % W == 4 ? 2 : 1;
        for (int k = 0; k < count; k++, rows++) {
            info[rows].pixel = p;
            info[rows].albedo[0] = 0.9f;
            info[rows].albedo[1] = 0.4f + 0.1f * k;
            info[rows].albedo[2] = 0.2f;
            info[rows].coverage = count == 2 ? 0.5f : 1.0f;
            scale[rows] = (float)(0.5 + wl_test_rand(&rs));
            nnz[rows] = 0;
            for (uint32_t i = 0; i < N; i++) {
                uint32_t li = i % (n * n), y = li / n, x = li % n;
                if (!(x < 2 && y < 2) && wl_test_rand(&rs) > 0.33) continue;
                uint16_t h = wl_half_from_float((float)(2.0 * wl_test_rand(&rs) - 1.0));
                if ((h & 0x7fffu) == 0) continue;
                index[at] = i;
                value[at] = h;
                deq[rows * N + i] = wl_half_to_float(h);
                at++;
                nnz[rows]++;
            }
        }
    }
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = WL_TRANSPORT_IMAGE;
    m.n = n;
    m.width = W;
    m.height = H;
    m.tile_rows = 16;
    m.chunk_rows = (uint32_t)rows;
    char path[700];
    path_in_dir(path, sizeof path, "linear.wlt");
    wl_wlt_writer w = NULL;
    size_t done = 0;
    CHECK_OK(ctx, wl_wlt_writer_open(ctx, path, &m, 0, &w, &done));
    wl_wlt_chunk chunk = {rows, info, scale, nnz, index, value, imp};
    CHECK_OK(ctx, wl_wlt_writer_add_encoded(w, &chunk));
    CHECK_OK(ctx, wl_wlt_writer_finish(w));
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, path, &t));
    wl_cubemap env = random_env(n, 3);
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    float img[3 * 9 * 5];
    const size_t ks[] = {1, 6, 24, 100, N};
    for (size_t q = 0; q < sizeof ks / sizeof ks[0]; q++) {
        CHECK_OK(ctx, wl_lighting_select(l, ks[q], WL_SELECT_LINEAR, NULL));
        wl_relight_stats stats;
        memset(&stats, 0, sizeof stats);
        stats.size = sizeof stats;
        CHECK_OK(ctx, wl_relight(t, l, NULL, img, &stats));
        wl_sparse_light sl;
        CHECK_OK(ctx, wl_lighting_get(l, &sl));
        CHECK(stats.terms == sl.count && sl.count == ks[q]);
        double ref[3 * 9 * 5] = {0}, bound[3 * 9 * 5] = {0};
        for (size_t r = 0; r < rows; r++)
            for (int c = 0; c < 3; c++) {
                double acc = 0, mag = 0;
                for (size_t j = 0; j < sl.count; j++) {
                    double v = deq[r * N + sl.index[j]] * sl.rgb[3 * j + c];
                    acc += v;
                    mag += fabs(v);
                }
                double f = (double)(scale[r] * info[r].albedo[c]);
                ref[3 * info[r].pixel + c] += f * acc;
                bound[3 * info[r].pixel + c] += f * mag;
            }
        CHECK(frame_matches(img, ref, bound, 3 * P, sl.count, "linear wavelets"));
        wl_sparse_light_free(&sl);
    }
    wl_lighting_release(l);
    wl_cubemap_release(env);
    wl_transport_release(t);
    free(index);
    free(value);
    free(deq);
    free(imp);
}

int main(void)
{
    const char *bin = getenv("WL_BINARY_DIR");
    snprintf(dir, sizeof dir, "%s/test_sh_transport_files", bin ? bin : ".");
    mkdir(dir, 0755);
    unsetenv("WAVELIGHT_LOCAL_SIZE");
    ctx = wl_test_context();
    check_projection(1, 9, 5);
    check_projection(2, 25, 37);
    check_projection(8, 400, 37);
    check_projection(4, 1024, 16);
    check_projection(8, 1, 256);
    check_projection(32, 100, 16); /* N = 6144: 24 blocks, where the blocked bound matters */
    test_projection_invariance();
    test_journal();
    test_loader();
    const size_t k1[] = {1, 4, 9}, k2[] = {1, 9, 25}, k8[] = {1, 9, 17, 100, 400};
    check_relight_sh(1, 9, k1, 3);
    check_relight_sh(2, 25, k2, 3);
    check_relight_sh(8, 400, k8, 5);
    test_pairing();
    test_linear_select();
    test_linear_relight();
    wl_context_release(ctx);
    return wl_test_finish("test_sh_transport");
}
