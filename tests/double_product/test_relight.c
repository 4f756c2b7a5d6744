/* Relighting (lib/double_product/transport.c, kernels/double_product/sparse_product.cl) against double-precision references: synthetic
 * transports (smooth lobes with sharp occlusion edges, pixels with two rows or none) go through
 * the device encoder and the writer; frames must match the product of the stored rows, approach
 * the unthresholded product within the threshold budget, and not depend on the group size. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "wl_test.h"
#include "formats/wlt.h"


static char dir[512];
static uint32_t g_quant; /* the files synth_write writes: WL_WLT_QUANT_*, 0 the default */

typedef struct synth {
    unsigned n, width, height, mode;
    size_t N, pixels, rows;
    double *T;             /* rows x N, texel basis */
    wl_wlt_row_info *info; /* rows */
    double *bg;            /* pixels x 3 */
    float *bgf;
} synth;

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; k++) v[k] /= l;
}

static void synth_make(synth *s, unsigned n, unsigned width, unsigned height, unsigned mode)
{
    memset(s, 0, sizeof *s);
    s->n = n;
    s->width = width;
    s->height = height;
    s->mode = mode;
    s->N = 6ull * n * n;
    s->pixels = (size_t)width * height;
    s->T = calloc(2 * s->pixels * s->N, sizeof *s->T);
    s->info = calloc(2 * s->pixels, sizeof *s->info);
    s->bg = malloc(3 * s->pixels * sizeof *s->bg);
    s->bgf = malloc(3 * s->pixels * sizeof *s->bgf);
    unsigned long long st = 99;
    for (unsigned y = 0; y < height; y++)
        for (unsigned x = 0; x < width; x++) {
            size_t p = (size_t)y * width + x;
            for (int c = 0; c < 3; c++) {
                s->bgf[3 * p + c] = (float)(0.5 + wl_test_rand(&st));
                s->bg[3 * p + c] = s->bgf[3 * p + c];
            }
            if (x < 2 && mode == WL_TRANSPORT_IMAGE) continue; /* background only */
            int count = x == width / 2 ? 2 : 1;                /* a material edge */
            for (int r = 0; r < count; r++) {
                size_t row = s->rows++;
                double u = (x + 0.5) / width - 0.5, v = (y + 0.5) / height - 0.5;
                double nrm[3] = {u, 1.0, v + 0.3 * r}, occ[3] = {0.8, 0.5, -0.3 + v};
                normalize3(nrm);
                normalize3(occ);
                wl_test_lobe_row(n, nrm, occ, 0.9 - 0.2 * u, r ? 0.0 : 2.0, s->T + row * s->N, NULL);
                if (x == width - 1 && y == 1) memset(s->T + row * s->N, 0, s->N * sizeof *s->T);
                wl_wlt_row_info *in = &s->info[row];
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
    free(s->bgf);
}

static void synth_write(wl_context ctx, const synth *s, const char *path, float eps,
                        unsigned tile_rows, unsigned chunk_rows)
{
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = s->mode;
    m.n = s->n;
    m.width = s->width;
    m.height = s->height;
    m.tile_rows = tile_rows;
    m.chunk_rows = chunk_rows;
    m.threshold = eps;
    m.quantization = g_quant;
    wl_wlt_writer w = NULL;
    size_t done = 1;
    CHECK_OK(ctx, wl_wlt_writer_open(ctx, path, &m, 0, &w, &done));
    CHECK(done == 0);
    float *chunk = malloc(chunk_rows * s->N * sizeof *chunk);
    for (size_t r0 = 0; r0 < s->rows; r0 += chunk_rows) {
        size_t r1 = r0 + chunk_rows < s->rows ? r0 + chunk_rows : s->rows;
        for (size_t i = 0; i < (r1 - r0) * s->N; i++) chunk[i] = (float)s->T[r0 * s->N + i];
        CHECK_OK(ctx, wl_wlt_writer_add(w, r1 - r0, chunk, s->info + r0));
    }
    free(chunk);
    CHECK_OK(ctx, wl_wlt_writer_finish(w));
}

/* The stored rows, dequantized, from the file's blocks (not through the kernel's code). */
typedef struct stored {
    size_t rows, N;
    double *deq;   /* rows x N: value * scale */
    char *present; /* rows x N */
    double *factor;/* rows x 3: scale * albedo, as the file holds them */
    double *cov;
    uint64_t nnz;
    size_t dense_columns;
    uint32_t tiles, tile_rows;
    uint32_t *words; /* tiles x N: a column's payload words in the tile + 1; 0 = not stored */
} stored;

static void stored_read(const char *path, stored *out)
{
    size_t size;
    uint8_t *b = wl_test_read_file(path, &size);
    CHECK(b != NULL);
    wl_wlt_view v;
    wl_io_error e;
    CHECK(wl_wlt_parse(b, size, &v, &e) == WL_OK);
    memset(out, 0, sizeof *out);
    out->rows = (size_t)v.rows;
    out->N = 6ull * v.meta.n * v.meta.n;
    out->nnz = v.nnz;
    out->deq = calloc(out->rows * out->N + 1, sizeof *out->deq);
    out->present = calloc(out->rows * out->N + 1, 1);
    out->factor = malloc((out->rows * 3 + 1) * sizeof *out->factor);
    out->cov = malloc((out->rows + 1) * sizeof *out->cov);
    out->tiles = v.tiles;
    out->tile_rows = v.meta.tile_rows;
    out->words = calloc((size_t)v.tiles * out->N + 1, sizeof *out->words);
    for (size_t r = 0; r < out->rows; r++) {
        float a[3], cov, sc;
        memcpy(a, v.rows_data + 24 * r + 4, 12);
        memcpy(&cov, v.rows_data + 24 * r + 16, 4);
        memcpy(&sc, v.rows_data + 24 * r + 20, 4);
        for (int c = 0; c < 3; c++) out->factor[3 * r + c] = (double)sc * a[c];
        out->cov[r] = cov;
    }
    /* a dense column streams every row of its tile (absent ones are zeros in the slab) */
    for (uint32_t t = 0; t < v.tiles; t++) {
        wl_wlt_tile tl;
        wl_wlt_tile_get(&v, t, &tl);
        for (uint32_t c = 0; c < tl.columns; c++) {
            uint32_t col, begin, end;
            int dense = wl_wlt_tile_column(&tl, c, &col, &begin, &end);
            out->dense_columns += dense;
            out->words[(size_t)t * out->N + col] = end - begin + 1;
            for (uint32_t k = 0; k < (dense ? tl.rows : end - begin); k++) {
                uint32_t r = k;
                double x;
                if (dense) {
                    x = wl_wlt_slab_value(&tl, begin, end, k);
                } else {
                    uint32_t w;
                    memcpy(&w, tl.payload + 4 * (size_t)(begin + k), 4);
                    r = w >> 16;
                    x = wl_half_to_float((uint16_t)w);
                }
                size_t row = (size_t)t * v.meta.tile_rows + r;
                out->deq[row * out->N + col] = x;
                out->present[row * out->N + col] = 1;
            }
        }
    }
    free(b);
}

static void stored_free(stored *s)
{
    free(s->words);
    free(s->deq);
    free(s->present);
    free(s->factor);
    free(s->cov);
}

/* B_p = sum over p's rows of factor * sum_j deq_rj L_j + (1 - coverage) bg, in double; bound
 * receives the same sum over absolute values (the scale of float rounding). */
static void reference_frame(const synth *s, const stored *st, const wl_sparse_light *l,
                            const double *bg, double *out, double *bound, uint64_t *touched)
{
    memset(out, 0, 3 * s->pixels * sizeof *out);
    memset(bound, 0, 3 * s->pixels * sizeof *bound);
    double *cov = calloc(s->pixels, sizeof *cov);
    *touched = 0;
    for (size_t r = 0; r < st->rows; r++) {
        size_t p = s->info[r].pixel;
        double acc[3] = {0, 0, 0}, mag[3] = {0, 0, 0};
        for (size_t k = 0; k < l->count; k++) {
            size_t j = l->index[k];
            if (!st->present[r * st->N + j]) continue;
            (*touched)++;
            double d = st->deq[r * st->N + j];
            for (int c = 0; c < 3; c++) {
                acc[c] += d * l->rgb[3 * k + c];
                mag[c] += fabs(d * l->rgb[3 * k + c]);
            }
        }
        for (int c = 0; c < 3; c++) {
            out[3 * p + c] += st->factor[3 * r + c] * acc[c];
            bound[3 * p + c] += st->factor[3 * r + c] * mag[c];
        }
        cov[p] += st->cov[r];
    }
    for (size_t p = 0; p < s->pixels; p++)
        for (int c = 0; c < 3; c++) {
            double w = bg ? fmax(0.0, 1.0 - cov[p]) : 0.0;
            out[3 * p + c] += bg ? w * bg[3 * p + c] : 0.0;
            bound[3 * p + c] += bg ? w * bg[3 * p + c] : 0.0;
        }
    free(cov);
}

/* The unthresholded, unquantized product in the texel basis. */
static void exact_frame(const synth *s, wl_cubemap env, const double *bg, double *out)
{
    const float *L = wl_cubemap_data(env);
    memset(out, 0, 3 * s->pixels * sizeof *out);
    double *cov = calloc(s->pixels, sizeof *cov);
    for (size_t r = 0; r < s->rows; r++) {
        size_t p = s->info[r].pixel;
        for (int c = 0; c < 3; c++) {
            double acc = 0;
            for (size_t t = 0; t < s->N; t++) acc += s->T[r * s->N + t] * L[3 * t + c];
            out[3 * p + c] += s->info[r].albedo[c] * acc;
        }
        cov[p] += s->info[r].coverage;
    }
    for (size_t p = 0; p < s->pixels; p++)
        for (int c = 0; c < 3; c++)
            if (bg) out[3 * p + c] += fmax(0.0, 1.0 - cov[p]) * bg[3 * p + c];
    free(cov);
}

static double rel_l2(const float *a, const double *ref, size_t count)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < count; i++) {
        num += (a[i] - ref[i]) * (a[i] - ref[i]);
        den += ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static double rel_l2d(const double *a, const double *ref, size_t count)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < count; i++) {
        num += (a[i] - ref[i]) * (a[i] - ref[i]);
        den += ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : sqrt(num);
}

static wl_cubemap sky_cube(wl_context ctx, unsigned n)
{
    unsigned w = 256;
    float *ll = malloc((size_t)w * (w / 2) * 3 * sizeof *ll);
    CHECK_OK(ctx, wl_procedural_sky(w, ll));
    wl_cubemap cube = NULL;
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, ll, w, w / 2, n, &cube));
    free(ll);
    return cube;
}

/* One frame on the device and its reference; returns the image error vs the stored rows. */
static double frame(wl_context ctx, wl_transport t, wl_lighting l, const synth *s,
                    const stored *st, size_t k, int with_bg, float *img, double *ref)
{
    CHECK_OK(ctx, wl_lighting_select(l, k, WL_SELECT_MAGNITUDE, NULL));
    wl_relight_stats stats;
    memset(&stats, 0, sizeof stats);
    stats.size = sizeof stats;
    CHECK_OK(ctx, wl_relight(t, l, with_bg ? s->bgf : NULL, img, &stats));
    wl_sparse_light sl;
    CHECK_OK(ctx, wl_lighting_get(l, &sl));
    double *bound = malloc(3 * s->pixels * sizeof *bound);
    uint64_t touched = 0;
    reference_frame(s, st, &sl, with_bg ? s->bg : NULL, ref, bound, &touched);
    CHECK(stats.terms == sl.count);
    CHECK(stats.nnz_touched == touched);
    /* the payload a frame streams is what the selected columns hold in the file: their slabs or
     * entries and their descriptors */
    uint64_t payload = 0, lists = 0, rows_bytes = 0, want = 0;
    wl_transport_streamed(t, &payload, &lists, &rows_bytes);
    for (uint32_t tt = 0; tt < st->tiles; tt++)
        for (size_t i = 0; i < sl.count; i++) {
            uint32_t w = st->words[(size_t)tt * st->N + sl.index[i]];
            if (w) want += 4ull * (w - 1) + 4;
        }
    CHECK(payload == want && stats.bytes_streamed == payload + rows_bytes);
    int bad = 0;
    for (size_t i = 0; i < 3 * s->pixels; i++)
        if (!(fabs(img[i] - ref[i]) <= 2e-6 * bound[i] + 1e-30)) {
            if (bad++ < 5)
                fprintf(stderr, "k %zu, value %zu: %.9g vs reference %.9g (bound %.3g)\n", k, i,
                        (double)img[i], ref[i], bound[i]);
        }
    CHECK(bad == 0);
    free(bound);
    wl_sparse_light_free(&sl);
    return rel_l2(img, ref, 3 * s->pixels);
}

/* quant: the files' values (WL_WLT_QUANT_HALF or _BYTE); every check holds for both, the byte
 * file's error against the unthresholded product within its own bound. */
static void test_image(wl_context ctx, uint32_t quant)
{
    const unsigned n = 8;
    const int bytes8 = quant == WL_WLT_QUANT_BYTE;
    g_quant = quant;
    synth s;
    synth_make(&s, n, 21, 13, WL_TRANSPORT_IMAGE);
    char path[600];
    snprintf(path, sizeof path, "%s/image%s.wlt", dir, bytes8 ? "8" : "");
    const float eps = 0.003f;
    synth_write(ctx, &s, path, eps, 16, 37);
    stored st;
    stored_read(path, &st);
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, path, &t));
    wl_transport_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    CHECK_OK(ctx, wl_transport_get_info(t, &info));
    CHECK(info.rows == s.rows && info.pixels == s.pixels && info.nnz == st.nnz);
    CHECK(info.quantization == (bytes8 ? WL_QUANT_BYTE : WL_QUANT_HALF));
    CHECK(info.pixels_with_rows == s.pixels - 2 * s.height);
    CHECK(info.nnz < (uint64_t)s.rows * s.N); /* the threshold dropped something */

    /* importance: sum over rows |T~_ri| luminance(albedo) */
    float *coef = malloc(s.N * sizeof *coef);
    double *w = calloc(s.N, sizeof *w);
    for (size_t r = 0; r < s.rows; r++) {
        for (size_t i = 0; i < s.N; i++) coef[i] = (float)s.T[r * s.N + i];
        CHECK_OK(ctx, wl_haar_forward(ctx, n, 1, coef));
        const float *a = s.info[r].albedo;
        double lum = 0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2];
        for (size_t i = 0; i < s.N; i++) w[i] += fabs((double)coef[i]) * lum;
    }
    const float *imp = wl_transport_importance(t);
    int bad = 0;
    for (size_t i = 0; i < s.N; i++)
        if (!(fabs(imp[i] - w[i]) <= 1e-5 * w[i] + 1e-12)) bad++;
    CHECK(bad == 0);
    free(coef);
    free(w);

    wl_cubemap env = sky_cube(ctx, n);
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    size_t vals = 3 * s.pixels;
    float *img = malloc(vals * sizeof *img), *img2 = malloc(vals * sizeof *img2);
    double *ref = malloc(vals * sizeof *ref), *full = malloc(vals * sizeof *full),
           *exact = malloc(vals * sizeof *exact);

    /* all terms: the product of the stored rows, and near the unthresholded product */
    frame(ctx, t, l, &s, &st, s.N, 1, img, full);
    exact_frame(&s, env, s.bg, exact);
    double err_all = rel_l2(img, exact, vals);
    printf("%s: image error at k = N vs the unthresholded product: %.3g (threshold %g)\n",
           bytes8 ? "8-bit" : "16-bit", err_all, (double)eps);
    /* a byte's step is 1/254 of its slab's largest value: at most 0.4% of it per entry */
    CHECK(err_all <= (bytes8 ? eps + 0.004 : eps));
    /* pixels without rows show the background; the all-zero row (coverage 1) is black */
    for (unsigned y = 0; y < s.height; y++)
        for (unsigned c = 0; c < 3; c++) {
            size_t p = (size_t)y * s.width;
            CHECK(img[3 * p + c] == s.bgf[3 * p + c] && img[3 * (p + 1) + c] == s.bgf[3 * (p + 1) + c]);
        }
    size_t zp = (size_t)1 * s.width + s.width - 1;
    CHECK(img[3 * zp] == 0.0f && img[3 * zp + 1] == 0.0f && img[3 * zp + 2] == 0.0f);

    /* error against the full product falls as k grows */
    const size_t ks[] = {4, 16, 64, 256};
    double prev = INFINITY;
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
        frame(ctx, t, l, &s, &st, ks[i], 1, img, ref);
        double e = rel_l2d(ref, full, vals);
        printf("k = %zu: error vs all terms %.3g\n", ks[i], e);
        CHECK(e <= prev);
        prev = e;
    }
    CHECK(prev < 0.05);
    frame(ctx, t, l, &s, &st, 12, 0, img, ref); /* no background */

    /* both product kernels (CPU chunks, GPU rows) and group sizes 1, 7, 64 give the same bits,
     * on both merge paths (k < and > columns) */
    CHECK(st.dense_columns > 0);
    const char *sizes[] = {"1", "7", "64"}, *kernels[] = {"chunks", "rows"};
    const size_t kk[] = {s.N, 20};
    for (size_t q = 0; q < 2; q++) {
        for (size_t i = 0; i < 6; i++) {
            setenv("WAVELIGHT_RELIGHT_KERNEL", kernels[i / 3], 1);
            setenv("WAVELIGHT_LOCAL_SIZE", sizes[i % 3], 1);
            frame(ctx, t, l, &s, &st, kk[q], 1, i ? img2 : img, ref);
            if (i) CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
        }
        unsetenv("WAVELIGHT_LOCAL_SIZE");
        unsetenv("WAVELIGHT_RELIGHT_KERNEL");
        frame(ctx, t, l, &s, &st, kk[q], 1, img2, ref);
        CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
    }
    /* with and without the rank table (lib/double_product/transport.c, build_rank): the same matches, the same
     * bits, for both kernels */
    for (int rank = 0; rank < 2; rank++) {
        setenv("WAVELIGHT_RELIGHT_RANK", rank ? "1" : "0", 1);
        wl_transport t2 = NULL;
        CHECK_OK(ctx, wl_transport_load(ctx, path, &t2));
        for (size_t q = 0; q < 2; q++)
            for (size_t kern = 0; kern < 2; kern++) {
                setenv("WAVELIGHT_RELIGHT_KERNEL", kernels[kern], 1);
                frame(ctx, t, l, &s, &st, kk[q], 1, img, ref);
                frame(ctx, t2, l, &s, &st, kk[q], 1, img2, ref);
                CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
            }
        unsetenv("WAVELIGHT_RELIGHT_KERNEL");
        wl_transport_release(t2);
    }
    unsetenv("WAVELIGHT_RELIGHT_RANK");
    /* Pixels finished by the product kernels or all left to the resolve (WAVELIGHT_RELIGHT_FUSE),
     * in tiles of 16 rows and of 13 (where the two-row pixel of line 8, rows 168 and 169, straddles
     * two tiles and goes through the resolve): the same bits every way, both kernels. */
    {
        size_t straddle = 0, first = 0;
        for (size_t r = 1; r <= s.rows; r++)
            if (r == s.rows || s.info[r].pixel != s.info[first].pixel) {
                straddle += first / 13 != (r - 1) / 13;
                first = r;
            }
        CHECK(straddle > 0);
        char path13[640];
        snprintf(path13, sizeof path13, "%s/image13%s.wlt", dir, bytes8 ? "8" : "");
        synth_write(ctx, &s, path13, eps, 13, 37);
        stored st13;
        stored_read(path13, &st13);
        /* bytes: other tiles make other slab scales, so the 13-row file is compared with itself
         * (loaded with the default fusion) */
        wl_transport t13 = NULL;
        CHECK_OK(ctx, wl_transport_load(ctx, path13, &t13));
        for (int fuse = 0; fuse < 2; fuse++)
            for (int tiles13 = 0; tiles13 < 2; tiles13++) {
                setenv("WAVELIGHT_RELIGHT_FUSE", fuse ? "1" : "0", 1);
                wl_transport t2 = NULL, base = bytes8 && tiles13 ? t13 : t;
                const stored *sb = bytes8 && tiles13 ? &st13 : &st;
                CHECK_OK(ctx, wl_transport_load(ctx, tiles13 ? path13 : path, &t2));
                for (size_t q = 0; q < 2; q++)
                    for (size_t kern = 0; kern < 2; kern++) {
                        setenv("WAVELIGHT_RELIGHT_KERNEL", kernels[kern], 1);
                        setenv("WAVELIGHT_LOCAL_SIZE", sizes[kern ? 2 : 1], 1);
                        frame(ctx, base, l, &s, sb, kk[q], 1, img, ref);
                        frame(ctx, t2, l, &s, tiles13 ? &st13 : &st, kk[q], 1, img2, ref);
                        CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
                        frame(ctx, base, l, &s, sb, kk[q], 0, img, ref); /* no background */
                        frame(ctx, t2, l, &s, tiles13 ? &st13 : &st, kk[q], 0, img2, ref);
                        CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
                    }
                unsetenv("WAVELIGHT_RELIGHT_KERNEL");
                unsetenv("WAVELIGHT_LOCAL_SIZE");
                wl_transport_release(t2);
            }
        unsetenv("WAVELIGHT_RELIGHT_FUSE");
        wl_transport_release(t13);
        stored_free(&st13);
        frame(ctx, t, l, &s, &st, kk[1], 1, img, ref); /* the frame the next check repeats */
    }

    /* device buffers */
    wl_buffer bgb = NULL, outb = NULL;
    CHECK_OK(ctx, wl_buffer_create(ctx, vals * sizeof(float), &bgb));
    CHECK_OK(ctx, wl_buffer_create(ctx, vals * sizeof(float), &outb));
    CHECK_OK(ctx, wl_buffer_write(bgb, 0, vals * sizeof(float), s.bgf));
    CHECK_OK(ctx, wl_relight_buffer(t, l, bgb, outb, NULL));
    CHECK_OK(ctx, wl_buffer_read(outb, 0, vals * sizeof(float), img2));
    CHECK(memcmp(img, img2, vals * sizeof *img) == 0);
    wl_buffer_release(bgb);
    wl_buffer_release(outb);

    /* misuse */
    wl_lighting l4 = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, 4, &l4));
    CHECK_ERR(ctx, wl_relight(t, l4, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "cube size") != NULL);
    wl_lighting_release(l4);
    CHECK_OK(ctx, wl_lighting_set_env(l, env)); /* a new environment has no selection yet */
    CHECK_ERR(ctx, wl_relight(t, l, NULL, img, NULL), WL_ERROR_INVALID_ARGUMENT);

    wl_lighting_release(l);
    wl_cubemap_release(env);
    wl_transport_release(t);
    free(img);
    free(img2);
    free(ref);
    free(full);
    free(exact);
    stored_free(&st);
    synth_free(&s);
    g_quant = 0;
}

/* The thresholding budget on rows like real transport: the image error at k = N against the
 * unthresholded product, for several thresholds; the default must stay under 0.1%. */
static void test_threshold_budget(wl_context ctx)
{
    const unsigned n = 16;
    synth s;
    synth_make(&s, n, 12, 8, WL_TRANSPORT_IMAGE);
    wl_cubemap env = sky_cube(ctx, n);
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    CHECK_OK(ctx, wl_lighting_select(l, s.N, WL_SELECT_MAGNITUDE, NULL));
    size_t vals = 3 * s.pixels;
    float *img = malloc(vals * sizeof *img);
    double *exact = malloc(vals * sizeof *exact);
    exact_frame(&s, env, NULL, exact);
    const float eps[] = {0.0f, 0.001f, 0.002f, 0.003f, WL_WLT_DEFAULT_THRESHOLD, 0.03f, 0.1f};
    double err16[2] = {0, 0}; /* at eps 0 and the default, half and byte files */
    double err8[2] = {0, 0};
    for (size_t i = 0; i < 2 * sizeof eps / sizeof eps[0]; i++) {
        const size_t ie = i % (sizeof eps / sizeof eps[0]);
        const int bytes8 = i >= sizeof eps / sizeof eps[0];
        g_quant = bytes8 ? WL_WLT_QUANT_BYTE : WL_WLT_QUANT_HALF;
        char path[600];
        snprintf(path, sizeof path, "%s/budget.wlt", dir);
        synth_write(ctx, &s, path, eps[ie], 64, 64);
        wl_transport t = NULL;
        CHECK_OK(ctx, wl_transport_load(ctx, path, &t));
        wl_transport_info info;
        memset(&info, 0, sizeof info);
        info.size = sizeof info;
        CHECK_OK(ctx, wl_transport_get_info(t, &info));
        CHECK_OK(ctx, wl_relight(t, l, NULL, img, NULL));
        double e = rel_l2(img, exact, vals);
        printf("%s, threshold %g: %.1f%% of coefficients kept, image error %.3g, %llu bytes\n",
               bytes8 ? "8-bit" : "16-bit", (double)eps[ie],
               100.0 * (double)info.nnz / ((double)info.rows * s.N), e,
               (unsigned long long)info.bytes);
        CHECK(e <= eps[ie] + (bytes8 ? 3e-3 : 1e-3)); /* + the quantization */
        if (eps[ie] == 0.0f) (bytes8 ? err8 : err16)[0] = e;
        if (eps[ie] == WL_WLT_DEFAULT_THRESHOLD) {
            (bytes8 ? err8 : err16)[1] = e;
            if (!bytes8) CHECK(e < 1e-3);
        }
        wl_transport_release(t);
    }
    g_quant = 0;
    /* bytes add an error of their own (docs/TRANSPORT.md, "8-bit slabs", has the figures),
     * within 3x the default threshold's */
    printf("quantization error alone (threshold 0): 16-bit %.3g, 8-bit %.3g; at the default "
           "threshold %.3g and %.3g\n", err16[0], err8[0], err16[1], err8[1]);
    CHECK(err8[0] > err16[0] && err8[0] < 3 * err16[1] && err8[1] < 3 * err16[1]);
    wl_lighting_release(l);
    wl_cubemap_release(env);
    free(img);
    free(exact);
    synth_free(&s);
}

static void test_vertex(wl_context ctx)
{
    synth s;
    synth_make(&s, 4, 10, 1, WL_TRANSPORT_VERTEX);
    char path[600];
    snprintf(path, sizeof path, "%s/vertex.wlt", dir);
    synth_write(ctx, &s, path, 0.0f, 3, 4);
    stored st;
    stored_read(path, &st);
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, path, &t));
    wl_transport_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    CHECK_OK(ctx, wl_transport_get_info(t, &info));
    CHECK(info.mode == WL_TRANSPORT_VERTEX && info.width == 10 && info.height == 1);
    wl_cubemap env = sky_cube(ctx, 4);
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, 4, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    float img[30];
    double ref[30], exact[30];
    frame(ctx, t, l, &s, &st, s.N, 0, img, ref);
    exact_frame(&s, env, NULL, exact);
    /* threshold 0: only the half quantization remains */
    CHECK(rel_l2(img, exact, 30) < 1e-3);
    wl_lighting_release(l);
    wl_cubemap_release(env);
    wl_transport_release(t);
    stored_free(&st);
    synth_free(&s);
}

/* The dense/sparse split at its boundaries: tiles of 40 rows and a last tile of 13 (fewer than
 * tile_rows, slab padded to 16), columns with exactly rows / D entries (sparse), one more (dense),
 * full, and single entries. The layout must follow the rule, frames must match the double
 * reference, and every divisor (D = 1: no slabs) must give the same bits: a slab's zeros add
 * exact zeros. */
static void test_split(wl_context ctx)
{
    const unsigned n = 4, R = 40;
    synth s;
    memset(&s, 0, sizeof s);
    s.n = n;
    s.N = 6ull * n * n;
    s.width = 53;
    s.height = 1;
    s.mode = WL_TRANSPORT_IMAGE;
    s.pixels = s.rows = 53;
    s.info = calloc(s.rows, sizeof *s.info);
    s.bg = calloc(3 * s.pixels, sizeof *s.bg);
    s.bgf = calloc(3 * s.pixels, sizeof *s.bgf);
    unsigned long long seed = 7;
    for (size_t r = 0; r < s.rows; r++) {
        s.info[r].pixel = (uint32_t)r;
        s.info[r].albedo[0] = 0.9f;
        s.info[r].albedo[1] = 0.5f;
        s.info[r].albedo[2] = 0.25f;
        s.info[r].coverage = 1.0f;
    }
    /* per tile: column -> rows that hold it (t0: 40 rows, break-even 10; t1: 13 rows, 3) */
    float *scale = malloc(s.rows * sizeof *scale);
    uint32_t *nnz = calloc(s.rows, sizeof *nnz), *idx = malloc(s.rows * s.N * sizeof *idx);
    uint16_t *val = malloc(s.rows * s.N * sizeof *val);
    double *imp = calloc(s.N, sizeof *imp);
    size_t at = 0;
    for (size_t r = 0; r < s.rows; r++) {
        size_t lr = r % R;
        int t1 = r >= R;
        scale[r] = 0.5f;
        for (uint32_t j = 0; j < s.N; j++) {
            int keep = 0;
            switch (j) {
            case 0: keep = 1; break;                        /* full: dense */
            case 5: keep = lr < (t1 ? 3u : 10u); break;     /* exactly rows / D: sparse */
            case 6: keep = lr < (t1 ? 4u : 11u); break;     /* one more: dense */
            case 9: keep = lr == 7; break;                  /* one entry: sparse */
            case 17: keep = lr % 2 == 0; break;             /* half the rows: dense */
            case 40: keep = lr >= (t1 ? 9u : 29u); break;   /* the last rows: dense */
            case 23: keep = lr < (t1 ? 4u : 11u); break;    /* one more, one tiny: dense in */
                                                            /* halves, sparse in bytes */
            default: keep = wl_test_rand(&seed) < 0.05;     /* scattered: sparse */
            }
            if (!keep) continue;
            idx[at] = j;
            val[at] = wl_half_from_float((float)(wl_test_rand(&seed) * 2 - 1) + 0.001f);
            if (j == 23) val[at] = wl_half_from_float(lr == 0 ? 1e-3f : 0.5f + 0.01f * (float)lr);
            at++;
            nnz[r]++;
        }
    }
    wl_cubemap env = sky_cube(ctx, n);
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_lighting_create(ctx, n, &l));
    CHECK_OK(ctx, wl_lighting_set_env(l, env));
    size_t vals = 3 * s.pixels;
    float *img = malloc(vals * sizeof *img), *img0 = malloc(2 * vals * sizeof *img0);
    double *ref = malloc(vals * sizeof *ref);
    /* halves, then bytes: D = 1 stores no slabs, so its byte file must give the half file's bits;
     * with slabs the bytes are other values, so each byte file is compared with itself */
    const unsigned divisors[] = {4, 1, 2, 256, 4, 1, 256};
    float *img1 = malloc(2 * vals * sizeof *img1); /* the half file's at D = 1 */
    for (size_t d = 0; d < sizeof divisors / sizeof divisors[0]; d++) {
        const int bytes8 = d >= 4;
        char path[600];
        snprintf(path, sizeof path, "%s/split_%u%s.wlt", dir, divisors[d], bytes8 ? "_8" : "");
        wl_wlt_meta m;
        memset(&m, 0, sizeof m);
        m.mode = s.mode;
        m.n = n;
        m.width = s.width;
        m.height = 1;
        m.tile_rows = R;
        m.chunk_rows = 64;
        m.dense_divisor = divisors[d];
        m.quantization = bytes8 ? WL_WLT_QUANT_BYTE : WL_WLT_QUANT_HALF;
        wl_wlt_writer w = NULL;
        CHECK_OK(ctx, wl_wlt_writer_open(ctx, path, &m, 0, &w, NULL));
        wl_wlt_chunk c = {s.rows, s.info, scale, nnz, idx, val, imp};
        CHECK_OK(ctx, wl_wlt_writer_add_encoded(w, &c));
        CHECK_OK(ctx, wl_wlt_writer_finish(w));
        if (divisors[d] == 4) { /* the layout follows the rule at its boundaries */
            size_t size;
            uint8_t *b = wl_test_read_file(path, &size);
            CHECK(b != NULL);
            wl_wlt_view v;
            wl_io_error e;
            CHECK(wl_wlt_parse(b, size, &v, &e) == WL_OK);
            CHECK(v.tiles == 2 && (bytes8 ? v.nnz < at : v.nnz == at)); /* bytes drop zeros */
            for (uint32_t t = 0; t < 2; t++) {
                wl_wlt_tile tl;
                wl_wlt_tile_get(&v, t, &tl);
                CHECK(tl.rows == (t ? 13u : 40u) && tl.slab_halves == (t ? 16u : 48u));
                for (uint32_t k = 0; k < tl.columns; k++) {
                    uint32_t col, bg, en;
                    int dense = wl_wlt_tile_column(&tl, k, &col, &bg, &en);
                    if (col == 0 || col == 6 || col == 17 || col == 40) CHECK(dense);
                    if (col == 5 || col == 9) CHECK(!dense);
                    if (col == 5) CHECK(en - bg == (t ? 3u : 10u));
                    /* the tiny entry's byte is 0, so the rule counts one fewer */
                    if (col == 23) CHECK(dense == !bytes8);
                    if (col == 0 && bytes8) { /* the slab's largest value is +-127 x scale */
                        double mx = 0, sc = 0;
                        for (uint32_t r = 0; r < tl.rows; r++)
                            mx = fmax(mx, fabs(wl_wlt_slab_value(&tl, bg, en, r)));
                        float fs;
                        memcpy(&fs, tl.payload + 4 * (size_t)bg, 4);
                        sc = fs;
                        CHECK(mx == 127.0 * sc);
                    }
                }
            }
            free(b);
        }
        stored st;
        stored_read(path, &st);
        wl_transport t = NULL;
        const size_t ks[] = {s.N, 7};
        for (int rank = 0; rank < 2; rank++) { /* without and with the rank table */
            setenv("WAVELIGHT_RELIGHT_RANK", rank ? "1" : "0", 1);
            if (rank) wl_transport_release(t);
            CHECK_OK(ctx, wl_transport_load(ctx, path, &t));
            for (size_t q = 0; q < 2; q++) {
                for (size_t kern = 0; kern < 2; kern++) {
                    setenv("WAVELIGHT_RELIGHT_KERNEL", kern ? "rows" : "chunks", 1);
                    setenv("WAVELIGHT_LOCAL_SIZE", kern ? "64" : "3", 1);
                    frame(ctx, t, l, &s, &st, ks[q], 1, img, ref);
                    if ((d == 0 || (bytes8 && divisors[d] != 1)) && kern == 0 && rank == 0)
                        memcpy(img0 + q * vals, img, vals * sizeof *img);
                    else if (bytes8 && divisors[d] == 1)
                        CHECK(memcmp(img1 + q * vals, img, vals * sizeof *img) == 0);
                    else CHECK(memcmp(img0 + q * vals, img, vals * sizeof *img) == 0);
                    if (!bytes8 && divisors[d] == 1) memcpy(img1 + q * vals, img, vals * sizeof *img);
                }
            }
        }
        unsetenv("WAVELIGHT_RELIGHT_RANK");
        unsetenv("WAVELIGHT_RELIGHT_KERNEL");
        unsetenv("WAVELIGHT_LOCAL_SIZE");
        if (divisors[d] == 1) CHECK(st.dense_columns == 0);
        else CHECK(st.dense_columns > 0);
        wl_transport_release(t);
        stored_free(&st);
    }
    wl_lighting_release(l);
    wl_cubemap_release(env);
    free(img);
    free(img0);
    free(img1);
    free(ref);
    free(scale);
    free(nnz);
    free(idx);
    free(val);
    free(imp);
    synth_free(&s);
}

int main(void)
{
    const char *bin = getenv("WL_BINARY_DIR");
    snprintf(dir, sizeof dir, "%s/test_relight_files", bin ? bin : ".");
    char cmd[600];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    if (system(cmd) != 0) return 1;
    unsetenv("WAVELIGHT_LOCAL_SIZE");
    wl_context ctx = wl_test_context();
    test_image(ctx, WL_WLT_QUANT_HALF);
    test_image(ctx, WL_WLT_QUANT_BYTE);
    test_vertex(ctx);
    test_split(ctx);
    test_threshold_budget(ctx);
    wl_context_release(ctx);
    return wl_test_finish("test_relight");
}
