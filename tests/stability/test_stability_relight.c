/* Numerical stability of the transport encoder (lib/wavelet/encode.c) and the sparse relighting product
 * (lib/double_product/transport.c, kernels/double_product/sparse_product.cl) on hard cases (docs/STABILITY.md): receivers at grazing
 * angles to a 1e6 sun, normals along cube edges and corners, fully occluded pixels (all-zero
 * rows), rows far below half precision (1e-13) and rows spanning 1e-8, a single-texel row, for
 * cube sizes 1 to 16 (and 64 under the real HDRIs); frames under every scheme with k = 0, 1, 2%
 * and N. The stored rows are checked against the double Haar of the dense rows (threshold and
 * half-quantization bounds),
 * each frame against a double product over the same stored coefficients (accumulation bound),
 * and every file and frame must have the same bits for all group sizes and both kernels.
 * Usage: test_stability_relight [HDRI_DIR]  (with HDRI_DIR: lit by the Blender HDRIs) */
#include "test_stability.h"

#include <unistd.h>

#include "core/wl_internal.h"
#include "formats/wlt.h"

#define TINY_EXP (-40) /* the tiny rows are 2^-40 times a regular row */

static wl_context ctx;
static wl_context size_ctx[STAB_SIZES];
static char dir[512];

typedef struct synth {
    unsigned n, width, height;
    size_t N, pixels, rows;
    float *T;              /* rows x N, texel basis, as handed to the encoder */
    wl_wlt_row_info *info; /* rows */
    float *bg;             /* pixels x 3 */
    int *twin;             /* rows: for a tiny row, the regular row it is 2^-40 times; else -1 */
    int *kind;
} synth;

enum { ROW_LOBE, ROW_GRAZING, ROW_EDGE, ROW_CORNER, ROW_OCCLUDED, ROW_TINY, ROW_RANGE, ROW_SINGLE };

static void unit3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; k++) v[k] /= l;
}

/* The direction of the suns of the environments (stab_sun_texel: face centre of +Z). */
static void sun_dir(unsigned n, double d[3])
{
    size_t s = stab_sun_texel(STAB_ENV_SUN_CENTRE, n), nn = (size_t)n * n;
    wl_cube_texel_dir(n, (unsigned)(s / nn), (unsigned)(s % n), (unsigned)(s % nn / n), 0.5, 0.5, d);
}

static void synth_make(synth *s, unsigned n, unsigned width, unsigned height)
{
    memset(s, 0, sizeof *s);
    s->n = n;
    s->width = width;
    s->height = height;
    s->N = 6ull * n * n;
    s->pixels = (size_t)width * height;
    size_t cap = 2 * s->pixels;
    s->T = calloc(cap * s->N, sizeof *s->T);
    s->info = calloc(cap, sizeof *s->info);
    s->twin = malloc(cap * sizeof *s->twin);
    s->kind = malloc(cap * sizeof *s->kind);
    s->bg = malloc(3 * s->pixels * sizeof *s->bg);
    unsigned long long st = 4711;
    double sun[3];
    sun_dir(n, sun);
    int last_lobe = -1;
    for (size_t p = 0; p < s->pixels; p++) {
        for (int c = 0; c < 3; c++) s->bg[3 * p + c] = (float)(0.25 + wl_test_rand(&st));
        if (p % 13 == 12) continue; /* no rows: background only */
        int count = p % 11 == 5 ? 2 : 1;
        for (int q = 0; q < count; q++) {
            size_t r = s->rows++;
            int kind = q ? ROW_LOBE : (int)(p % 8);
            if (kind == ROW_TINY && last_lobe < 0) kind = ROW_LOBE;
            float *row = s->T + r * s->N;
            double u = wl_test_rand(&st) - 0.5, v = wl_test_rand(&st) - 0.5;
            double nrm[3] = {u, 1.0, v}, occ[3] = {0.7, 0.5, -0.4 + v};
            unit3(nrm);
            unit3(occ);
            s->twin[r] = -1;
            switch (kind) {
            case ROW_GRAZING: {
                /* 89.99 degrees from the sun: a unit vector perpendicular to it, tilted 1.7e-4. */
                double p3[3] = {sun[1] - sun[2] + 0.3, sun[2] - sun[0], sun[0] - sun[1]};
                double dp = p3[0] * sun[0] + p3[1] * sun[1] + p3[2] * sun[2];
                for (int k = 0; k < 3; k++) p3[k] -= dp * sun[k];
                unit3(p3);
                for (int k = 0; k < 3; k++) nrm[k] = p3[k] + 1.745e-4 * sun[k];
                unit3(nrm);
                wl_test_lobe_row(n, nrm, occ, 2.0, 1.0, NULL, row); /* no occluder */
                break;
            }
            case ROW_EDGE:
            case ROW_CORNER: {
                double e[3] = {1.0, 1.0, kind == ROW_CORNER ? 1.0 : 0.0};
                unit3(e);
                wl_test_lobe_row(n, e, occ, 0.95, 0.5, NULL, row);
                break;
            }
            case ROW_OCCLUDED: break; /* all zero */
            case ROW_TINY:
                for (size_t t = 0; t < s->N; t++) row[t] = ldexpf(s->T[(size_t)last_lobe * s->N + t], TINY_EXP);
                s->twin[r] = last_lobe;
                break;
            case ROW_RANGE:
                wl_test_lobe_row(n, nrm, occ, 0.8, 0.0, NULL, row);
                /* the shadowed texels keep 1e-8 of the row's largest value */
                {
                    float mx = 0;
                    for (size_t t = 0; t < s->N; t++) mx = fmaxf(mx, row[t]);
                    for (size_t t = 0; t < s->N; t++)
                        if (row[t] == 0.0f) row[t] = 1e-8f * mx * (float)(0.5 + wl_test_rand(&st));
                }
                break;
            case ROW_SINGLE: row[stab_sun_texel(STAB_ENV_SUN_CENTRE, n)] = 0.02f; break;
            default: wl_test_lobe_row(n, nrm, occ, 0.9 - 0.1 * u, q ? 0.0 : 2.0, NULL, row); last_lobe = (int)r;
            }
            s->kind[r] = kind;
            wl_wlt_row_info *in = &s->info[r];
            in->pixel = (uint32_t)p;
            in->albedo[0] = 0.2f + 0.6f * (float)wl_test_rand(&st);
            in->albedo[1] = 0.5f;
            in->albedo[2] = q ? 0.9f : 0.3f;
            /* occluded rows: full coverage (black) or 0.6 (the rest is background) */
            in->coverage = count == 2 ? 0.5f : kind == ROW_OCCLUDED && p % 16 >= 8 ? 0.6f : 1.0f;
            if (kind == ROW_TINY) {
                /* the same factors as the twin, so the frame is exactly 2^-40 times its row */
                *in = s->info[last_lobe];
                in->pixel = (uint32_t)p;
                in->coverage = 1.0f;
            }
        }
    }
}

static void synth_free(synth *s)
{
    free(s->T);
    free(s->info);
    free(s->twin);
    free(s->kind);
    free(s->bg);
}

static void synth_write(wl_context c, const synth *s, const char *path)
{
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = WL_TRANSPORT_IMAGE;
    m.n = s->n;
    m.width = s->width;
    m.height = s->height;
    m.tile_rows = 32;
    m.chunk_rows = 48;
    m.threshold = WL_WLT_DEFAULT_THRESHOLD;
    wl_wlt_writer w = NULL;
    CHECK_OK(c, wl_wlt_writer_open(c, path, &m, 0, &w, NULL));
    for (size_t r0 = 0; r0 < s->rows; r0 += m.chunk_rows) {
        size_t r1 = r0 + m.chunk_rows < s->rows ? r0 + m.chunk_rows : s->rows;
        CHECK_OK(c, wl_wlt_writer_add(w, r1 - r0, s->T + r0 * s->N, s->info + r0));
    }
    CHECK_OK(c, wl_wlt_writer_finish(w));
}

/* The stored rows from the file's blocks: half bits (0 = absent) and per-row factors. */
typedef struct stored {
    size_t rows, N;
    uint16_t *half; /* rows x N */
    float *scale, *albedo, *cov; /* rows, rows x 3, rows */
    float *importance;
} stored;

static void stored_read(const char *path, stored *out)
{
    size_t size = 0;
    uint8_t *b = wl_test_read_file(path, &size);
    wl_wlt_view v;
    wl_io_error e;
    CHECK(b && wl_wlt_parse(b, size, &v, &e) == WL_OK);
    memset(out, 0, sizeof *out);
    out->rows = (size_t)v.rows;
    out->N = 6ull * v.meta.n * v.meta.n;
    out->half = calloc(out->rows * out->N + 1, sizeof *out->half);
    out->scale = malloc((out->rows + 1) * sizeof(float));
    out->albedo = malloc((3 * out->rows + 1) * sizeof(float));
    out->cov = malloc((out->rows + 1) * sizeof(float));
    out->importance = malloc(out->N * sizeof(float));
    memcpy(out->importance, v.importance_data, out->N * sizeof(float));
    for (size_t r = 0; r < out->rows; r++) {
        memcpy(out->albedo + 3 * r, v.rows_data + 24 * r + 4, 12);
        memcpy(out->cov + r, v.rows_data + 24 * r + 16, 4);
        memcpy(out->scale + r, v.rows_data + 24 * r + 20, 4);
    }
    for (uint32_t t = 0; t < v.tiles; t++) {
        wl_wlt_tile tl;
        wl_wlt_tile_get(&v, t, &tl);
        for (uint32_t c = 0; c < tl.columns; c++) {
            uint32_t col, begin, end;
            int dense = wl_wlt_tile_column(&tl, c, &col, &begin, &end);
            for (uint32_t k = 0; k < (dense ? tl.rows : end - begin); k++) {
                uint16_t h;
                uint32_t r = k;
                if (dense) {
                    memcpy(&h, tl.payload + 4 * (size_t)begin + 2 * (size_t)k, 2);
                } else {
                    uint32_t w;
                    memcpy(&w, tl.payload + 4 * (size_t)(begin + k), 4);
                    r = w >> 16;
                    h = (uint16_t)w;
                }
                out->half[((size_t)t * v.meta.tile_rows + r) * out->N + col] = h;
            }
        }
    }
    free(b);
}

static void stored_free(stored *s)
{
    free(s->half);
    free(s->scale);
    free(s->albedo);
    free(s->cov);
    free(s->importance);
}

/* ---- The encoder ---------------------------------------------------------------------------- */

/* Per row, with c^ the device's float Haar of the row (the encoder's input) and c the double Haar:
 *   scale = max |c^| and each stored half = half(c^ / scale), bit for bit;
 *   threshold: the dropped energy (absent entries whose half is not 0) <= eps^2 |c^|^2;
 *   a stored value: |h scale - c| <= (2^-11 + u + 2^-11 u) |c^| + 2^-25 scale + g A (half
 *   rounding, normal or subnormal; the division; the float Haar, g = gamma_{2l});
 *   the row: |stored - c|_2 <= sqrt(eps^2 |c^|^2 + sum_zeroed c^2 + sum_kept q^2) + |g A|_2;
 *   tiny rows: the same halves as their twin and 2^-40 its scale; all-zero rows: nothing stored;
 *   importance: |w_float - sum_r lum_r |c_ri|| <= u w + sum_r lum_r g A_ri (+ double sums). */
static void check_encoder(const synth *s, const stored *st, const char *label)
{
    size_t N = s->N;
    unsigned L = stab_log2(s->n);
    float *ch = malloc(s->rows * N * sizeof *ch);
    memcpy(ch, s->T, s->rows * N * sizeof *ch);
    CHECK_OK(ctx, wl_haar_forward(ctx, s->n, s->rows, ch));
    double *x = malloc(N * sizeof *x), *c = malloc(N * sizeof *c), *A = malloc(N * sizeof *A);
    double *wref = calloc(N, sizeof *wref), *wbound = calloc(N, sizeof *wbound);
    unsigned char *lev = malloc(N);
    size_t exact_bad = 0, energy_bad = 0, twin_bad = 0, zero_bad = 0;
    stab_worst entry = {0}, rowerr = {0};
    double gd = stab_gamma_d(2.0 * L + 8), worst_drop = 0;
    for (size_t r = 0; r < s->rows; r++) {
        const float *cr = ch + r * N;
        const uint16_t *hr = st->half + r * N;
        for (size_t t = 0; t < N; t++) x[t] = s->T[r * N + t];
        stab_haar_forward_d(s->n, x, c, A, lev);
        float mx = 0;
        double e2 = 0, dropped = 0, zeroed = 0, q2 = 0, g2 = 0, err2 = 0, c2 = 0;
        for (size_t i = 0; i < N; i++) {
            mx = fmaxf(mx, fabsf(cr[i]));
            e2 += (double)cr[i] * cr[i];
        }
        exact_bad += memcmp(&mx, &st->scale[r], sizeof mx) != 0;
        const float *a = s->info[r].albedo;
        double lum = 0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2];
        for (size_t i = 0; i < N; i++) {
            double g = (stab_gamma(2.0 * lev[i]) + gd) * A[i] + 2.0 * L * STAB_ETA;
            wref[i] += lum * fabs(c[i]);
            wbound[i] += lum * g;
            g2 += g * g;
            c2 += c[i] * c[i];
            uint16_t want = mx > 0 && cr[i] != 0 ? wl_half_from_float(cr[i] / mx) : 0;
            if ((want & 0x7fffu) == 0) want = 0;
            double deq = hr[i] ? (double)wl_half_to_float(hr[i]) * st->scale[r] : 0.0;
            err2 += (deq - c[i]) * (deq - c[i]);
            if (hr[i]) {
                exact_bad += hr[i] != want;
                double q = (0x1p-11 + STAB_U + 0x1p-35) * fabs(cr[i]) + 0x1p-25 * mx;
                q2 += q * q;
                stab_worst_add(&entry, fabs(deq - c[i]), q + g);
            } else if (want) {
                dropped += (double)cr[i] * cr[i]; /* by the threshold */
            } else {
                zeroed += (double)cr[i] * cr[i]; /* rounds to a zero half */
            }
        }
        double eps = WL_WLT_DEFAULT_THRESHOLD;
        if (e2 > 0) worst_drop = fmax(worst_drop, sqrt(dropped / e2));
        energy_bad += !(dropped <= (double)eps * eps * e2 * (1 + stab_gamma_d((double)N + 4)));
        if (c2 > 0) {
            double bound = sqrt((double)eps * eps * e2 + zeroed + q2) + sqrt(g2);
            stab_worst_add(&rowerr, sqrt(err2 / c2), bound / sqrt(c2));
        }
        if (s->kind[r] == ROW_OCCLUDED) {
            size_t nz = 0;
            for (size_t i = 0; i < N; i++) nz += hr[i] != 0;
            zero_bad += nz != 0 || st->scale[r] != 0.0f;
        }
        if (s->twin[r] >= 0) {
            size_t q = (size_t)s->twin[r];
            twin_bad += memcmp(hr, st->half + q * N, N * sizeof *hr) != 0 ||
                        st->scale[r] != ldexpf(st->scale[q], TINY_EXP) || st->scale[r] == 0.0f;
        }
    }
    stab_worst imp = {0};
    for (size_t i = 0; i < N; i++)
        stab_worst_add(&imp, fabs(st->importance[i] - wref[i]),
                       STAB_U * wref[i] + (1 + STAB_U) * wbound[i] +
                           stab_gamma_d((double)s->rows + 4) * wref[i]);
    char what[512];
    snprintf(what, sizeof what, "encoder: scale and halves = documented rule %s", label);
    stab_exact(what, exact_bad);
    snprintf(what, sizeof what, "encoder: dropped energy <= eps^2 (worst %.3g of eps) %s",
             worst_drop / WL_WLT_DEFAULT_THRESHOLD, label);
    stab_exact(what, energy_bad);
    snprintf(what, sizeof what, "encoder: stored value vs double Haar %s", label);
    stab_worst_report(what, &entry);
    snprintf(what, sizeof what, "encoder: row rel. L2 vs double Haar %s", label);
    stab_worst_report(what, &rowerr);
    snprintf(what, sizeof what, "encoder: 2^-40 rows = their twins, all-zero rows empty %s", label);
    stab_exact(what, twin_bad + zero_bad);
    snprintf(what, sizeof what, "encoder: importance vs double %s", label);
    stab_worst_report(what, &imp);
    free(ch);
    free(x);
    free(c);
    free(A);
    free(wref);
    free(wbound);
    free(lev);
}

/* ---- Frames ----------------------------------------------------------------------------------- */

/* B_p = sum over p's rows of f_r acc_r + w bg, f_r = scale albedo, acc_r = sum_j deq_rj L_j. The
 * device rounds f_r to float, multiplies each term (v L_j) once and adds the m_r matched terms in
 * order, multiplies by f_r, adds the R rows, then w bg with w = max(0, 1 - sum cov) in float:
 *   |B_float - B| <= gamma_{m + R + 3} sum_r |f_r| S_r + |bg| ((1 + g2) gamma_R (sum cov +
 *   |1 - sum cov|) + g2 w),   S_r = sum_j |deq_rj L_j|, m the most terms of a row, g2 = gamma_2.
 * Returns the worst |B_float - B| / sum_r |f_r| S_r (the accumulation alone) through *norm. */
static void check_frame(const synth *s, const stored *st, const wl_sparse_light *sl,
                        const float *img, int with_bg, stab_worst *w, double *norm, size_t *exact_bad)
{
    size_t N = s->N;
    double *L = calloc(3 * N, sizeof *L);
    char *sel = calloc(N, 1);
    for (size_t q = 0; q < sl->count; q++) {
        sel[sl->index[q]] = 1;
        for (int c = 0; c < 3; c++) L[3 * sl->index[q] + c] = sl->rgb[3 * q + c];
    }
    double *B = calloc(3 * s->pixels, sizeof *B), *S = calloc(3 * s->pixels, sizeof *S);
    double *cov = calloc(s->pixels, sizeof *cov);
    float *fcov = calloc(s->pixels, sizeof *fcov);
    size_t *R = calloc(s->pixels, sizeof *R), *m = calloc(s->pixels, sizeof *m);
    for (size_t r = 0; r < st->rows; r++) {
        size_t p = s->info[r].pixel, terms = 0;
        double acc[3] = {0, 0, 0}, mag[3] = {0, 0, 0};
        for (size_t j = 0; j < N; j++) {
            uint16_t h = st->half[r * N + j];
            if (!h || !sel[j]) continue;
            terms++;
            double v = wl_half_to_float(h);
            for (int c = 0; c < 3; c++) {
                acc[c] += v * L[3 * j + c];
                mag[c] += fabs(v * L[3 * j + c]);
            }
        }
        for (int c = 0; c < 3; c++) {
            double f = (double)st->scale[r] * st->albedo[3 * r + c];
            B[3 * p + c] += f * acc[c];
            S[3 * p + c] += fabs(f) * mag[c];
        }
        cov[p] += st->cov[r];
        fcov[p] = fcov[p] + st->cov[r];
        R[p]++;
        if (terms > m[p]) m[p] = terms;
    }
    for (size_t p = 0; p < s->pixels; p++)
        for (int c = 0; c < 3; c++) {
            double bg = with_bg ? s->bg[3 * p + c] : 0.0, wt = fmax(0.0, 1.0 - cov[p]);
            double ref = B[3 * p + c] + wt * bg;
            double g2 = stab_gamma(2), gr = stab_gamma((double)R[p]);
            double bound = stab_gamma((double)(m[p] + R[p] + 3)) * S[3 * p + c] +
                           bg * ((1 + g2) * gr * (cov[p] + fabs(1.0 - cov[p])) + g2 * wt) +
                           (m[p] + R[p] + 3) * STAB_ETA + stab_gamma_d((double)(m[p] + R[p] + 4)) * (S[3 * p + c] + bg);
            double got = img[3 * p + c];
            stab_worst_add(w, fabs(got - ref), bound);
            if (S[3 * p + c] > 0) *norm = fmax(*norm, fabs(got - ref) / S[3 * p + c]);
            /* No term: exactly the background part, as the resolve computes it in float. */
            if (S[3 * p + c] == 0) {
                float fw = fmaxf(0.0f, 1.0f - fcov[p]);
                float want = with_bg ? 0.0f + fw * s->bg[3 * p + c] : 0.0f;
                *exact_bad += !(img[3 * p + c] == want);
            }
        }
    free(L);
    free(sel);
    free(B);
    free(S);
    free(cov);
    free(fcov);
    free(R);
    free(m);
}

typedef struct frames {
    stab_worst w;
    double norm;
    size_t exact_bad, nonfinite, tiny_bad;
} frames;

/* All frames of one environment on context c (verify: against the references); every output
 * hashed into *h. */
static void run_frames(wl_context c, const char *path, const synth *s, const stored *st,
                       const float *env_rgb, int verify, frames *fr, uint64_t *h)
{
    size_t N = s->N;
    wl_transport t = NULL;
    CHECK_OK(c, wl_transport_load(c, path, &t));
    wl_cubemap env = NULL;
    CHECK_OK(c, wl_cubemap_create(c, s->n, &env));
    memcpy(wl_cubemap_data(env), env_rgb, 3 * N * sizeof(float));
    wl_lighting l = NULL;
    CHECK_OK(c, wl_lighting_create(c, s->n, &l));
    CHECK_OK(c, wl_lighting_set_env(l, env));
    float *img = malloc(3 * s->pixels * sizeof *img);
    size_t ks[4] = {0, 1, N / 50 + 1, N};
    for (int sc = 0; sc <= WL_SELECT_AREA; sc++)
        for (int q = 0; q < 4; q++)
            for (int with_bg = 0; with_bg < 2; with_bg++) {
                if (with_bg && q != 0 && q != 3) continue;
                const float *w = sc == WL_SELECT_TRANSPORT ? wl_transport_importance(t) : NULL;
                CHECK_OK(c, wl_lighting_select(l, ks[q], (wl_select_scheme)sc, w));
                CHECK_OK(c, wl_relight(t, l, with_bg ? s->bg : NULL, img, NULL));
                *h = stab_hash(*h, img, 3 * s->pixels * sizeof *img);
                if (!verify) continue;
                wl_sparse_light sl;
                CHECK_OK(c, wl_lighting_get(l, &sl));
                fr->nonfinite += stab_nonfinite(img, 3 * s->pixels);
                check_frame(s, st, &sl, img, with_bg, &fr->w, &fr->norm, &fr->exact_bad);
                /* The tiny rows' pixels (coverage 1) are exactly 2^-40 their twins'. */
                for (size_t r = 0; r < s->rows; r++) {
                    if (s->twin[r] < 0) continue;
                    size_t p = s->info[r].pixel, p2 = s->info[s->twin[r]].pixel;
                    int single = (r + 1 == s->rows || s->info[r + 1].pixel != p) &&
                                 (r == 0 || s->info[r - 1].pixel != p);
                    int single2 = ((size_t)s->twin[r] + 1 == s->rows || s->info[s->twin[r] + 1].pixel != p2) &&
                                  (s->twin[r] == 0 || s->info[s->twin[r] - 1].pixel != p2);
                    if (!single || !single2 || s->info[s->twin[r]].coverage != 1.0f) continue;
                    for (int ch = 0; ch < 3; ch++)
                        fr->tiny_bad += img[3 * p + ch] != ldexpf(img[3 * p2 + ch], TINY_EXP);
                }
                wl_sparse_light_free(&sl);
            }
    free(img);
    wl_lighting_release(l);
    wl_cubemap_release(env);
    wl_transport_release(t);
}

/* One transport under several environments, on every group size and both product kernels. */
static void run_transport(unsigned n, unsigned width, unsigned height, float *const *envs,
                          const char *const *env_names, size_t env_count, const char *tag)
{
    synth s;
    synth_make(&s, n, width, height);
    char path[700], label[320], what[400];
    snprintf(path, sizeof path, "%s/%s_n%u.wlt", dir, tag, n);
    stab_use(NULL);
    synth_write(ctx, &s, path);
    stored st;
    stored_read(path, &st);
    snprintf(label, sizeof label, "[%zu rows, n=%u]", s.rows, n);
    check_encoder(&s, &st, label);
    /* The encoder on the device: the same file, byte for byte, for every group size. */
    size_t size0 = 0, differ = 0;
    uint8_t *bytes0 = wl_test_read_file(path, &size0);
    for (int z = 0; z < STAB_SIZES; z++) {
        char p2[760];
        snprintf(p2, sizeof p2, "%s.size%s", path, stab_sizes[z]);
        stab_use(stab_sizes[z]);
        synth_write(size_ctx[z], &s, p2);
        size_t size = 0;
        uint8_t *b = wl_test_read_file(p2, &size);
        differ += size != size0 || !b || memcmp(b, bytes0, size0) != 0;
        free(b);
        unlink(p2);
    }
    stab_use(NULL);
    free(bytes0);
    snprintf(what, sizeof what, "encoder: same file bytes, local sizes 1/7/64 %s", label);
    stab_exact(what, differ);

    static const char *const kernels[] = {"chunks", "rows"};
    for (size_t e = 0; e < env_count; e++) {
        frames fr;
        memset(&fr, 0, sizeof fr);
        uint64_t h0 = STAB_HASH0;
        setenv("WAVELIGHT_RELIGHT_KERNEL", "chunks", 1);
        run_frames(ctx, path, &s, &st, envs[e], 1, &fr, &h0);
        differ = 0;
        for (int kz = 0; kz < 2; kz++)
            for (int z = -1; z < STAB_SIZES; z++) {
                if (kz == 0 && z < 0) continue; /* the verified run */
                setenv("WAVELIGHT_RELIGHT_KERNEL", kernels[kz], 1);
                stab_use(z < 0 ? NULL : stab_sizes[z]);
                uint64_t h = STAB_HASH0;
                run_frames(z < 0 ? ctx : size_ctx[z], path, &s, &st, envs[e], 0, &fr, &h);
                if (h != h0) {
                    fprintf(stderr, "%s: frames differ with the %s kernel, local size %s\n",
                            env_names[e], kernels[kz], z < 0 ? "default" : stab_sizes[z]);
                    differ++;
                }
            }
        unsetenv("WAVELIGHT_RELIGHT_KERNEL");
        stab_use(NULL);
        snprintf(label, sizeof label, "[%s, n=%u, k=0/1/2%%/N x 3 schemes]", env_names[e], n);
        snprintf(what, sizeof what, "relight vs double product of stored rows %s", label);
        stab_worst_report(what, &fr.w);
        printf("[info] relight %s: worst |error| / sum |terms| %.3g (gamma_m for m = k = N: %.3g)\n",
               label, fr.norm, stab_gamma((double)s.N));
        snprintf(what, sizeof what, "relight: no NaN/Inf; no term = background exactly %s", label);
        stab_exact(what, fr.nonfinite + fr.exact_bad);
        snprintf(what, sizeof what, "relight: 2^-40 rows give 2^-40 pixels exactly %s", label);
        stab_exact(what, fr.tiny_bad);
        snprintf(what, sizeof what, "relight: same bits, chunks/rows x local sizes %s", label);
        stab_exact(what, differ);
    }
    unlink(path);
    stored_free(&st);
    synth_free(&s);
}

static void test_synthetic(void)
{
    for (unsigned n = 1; n <= 16; n *= 2) {
        size_t N = (size_t)6 * n * n;
        float *envs[STAB_ENV_COUNT];
        for (int c = 0; c < STAB_ENV_COUNT; c++) {
            envs[c] = malloc(3 * N * sizeof(float));
            stab_fill_env(c, n, envs[c]);
        }
        run_transport(n, 16, 12, envs, stab_env_names, STAB_ENV_COUNT, "synthetic");
        for (int c = 0; c < STAB_ENV_COUNT; c++) free(envs[c]);
    }
}

/* Real lighting has dense wavelet coefficients, so a row's product really sums up to N terms:
 * n = 16 on a 16 x 12 image and n = 64 (N = 24576 terms per row at k = N) on a 4 x 4 one. */
static int test_real(const char *hdri_dir)
{
    static const char *names[] = {"city", "courtyard", "forest", "interior",
                                  "night", "studio", "sunrise", "sunset"};
    static const unsigned sizes[2][3] = {{16, 16, 12}, {64, 4, 4}};
    size_t found = 0;
    for (int z = 0; z < 2; z++) {
        unsigned n = sizes[z][0];
        float *envs[16];
        const char *found_names[16];
        static char sun_names[8][64];
        found = 0;
        for (size_t q = 0; q < 8; q++) {
            char path[1024];
            snprintf(path, sizeof path, "%s/%s.exr", hdri_dir, names[q]);
            FILE *f = fopen(path, "rb");
            if (!f) continue;
            fclose(f);
            wl_cubemap cube = NULL;
            wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
            CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path, n, &opts, &cube, NULL));
            size_t m = 3 * wl_cubemap_texel_count(cube);
            envs[found] = malloc(m * sizeof(float));
            memcpy(envs[found], wl_cubemap_data(cube), m * sizeof(float));
            found_names[found++] = names[q];
            /* At n = 64, the same with a sun of 1e6 in the +X face's centre texel: its terms come
             * first in index order, so all the image's small terms are added to a large sum. */
            if (n != 64) {
                wl_cubemap_release(cube);
                continue;
            }
            envs[found] = malloc(m * sizeof(float));
            memcpy(envs[found], envs[found - 1], m * sizeof(float));
            size_t sun = (size_t)(n / 2) * n + n / 2;
            for (int c = 0; c < 3; c++) envs[found][3 * sun + c] = stab_sun[c];
            snprintf(sun_names[q], sizeof sun_names[q], "%s + sun 1e6 on +X", names[q]);
            found_names[found++] = sun_names[q];
            wl_cubemap_release(cube);
        }
        if (found) run_transport(n, sizes[z][1], sizes[z][2], envs, found_names, found, "real");
        for (size_t q = 0; q < found; q++) free(envs[q]);
    }
    return (int)found;
}

int main(int argc, char **argv)
{
    printf("[stability] POCL_WORK_GROUP_METHOD=%s\n", stab_method());
    const char *bin = getenv("WL_BINARY_DIR");
    snprintf(dir, sizeof dir, "%s/test_stability_files-%s", bin ? bin : ".", stab_method());
    char cmd[600];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    if (system(cmd) != 0) return 1;
    unsetenv("WAVELIGHT_RELIGHT_KERNEL");
    for (int z = 0; z < STAB_SIZES; z++) size_ctx[z] = stab_context(stab_sizes[z]);
    ctx = stab_context(NULL);
    int rc = 0;
    if (argc > 1) {
        if (!test_real(argv[1])) {
            printf("no HDRIs in %s (data/fetch.sh): skipped\n", argv[1]);
            rc = 77;
        }
    } else {
        test_synthetic();
    }
    for (int z = 0; z < STAB_SIZES; z++) wl_context_release(size_ctx[z]);
    wl_context_release(ctx);
    return rc ? rc : wl_test_finish("test_stability_relight");
}
