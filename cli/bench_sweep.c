/* The speed-against-error sweep of `relight bench` and `relight report` (cli/bench_sweep.h): one
 * code path times every (method, terms) frame and measures its errors. A benchmark, never a
 * timed test. */
#define _POSIX_C_SOURCE 200809L
#include "bench_sweep.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const char *const SWEEP_CSV_HEADER =
    "select,terms,frame_ms,transform_ms,select_ms,relight_ms,image_rel_l2,lighting_rel_l2,nnz_touched,"
    "relight_gbps,dense_ratio,env,image_rel_l2_ref\n";

static const size_t DEFAULT_SH_TERMS[] = {9, 25, 49, 100, 225, 400};

/* The largest square <= k (0 if k == 0). */
static size_t square_below(size_t k)
{
    size_t l = (size_t)sqrt((double)k);
    while (l * l > k) l--;
    while ((l + 1) * (l + 1) <= k) l++;
    return l * l;
}

/* K = L^2 with 1 <= L <= WL_SH_MAX_ORDER. */
static int is_sh_count(size_t k)
{
    return k >= 1 && k <= WL_SH_MAX_ORDER * WL_SH_MAX_ORDER && square_below(k) == k;
}

/* Copies list into buf and splits it at commas in place; returns the count, or SIZE_MAX when
 * there are more than cap entries or an empty one. */
static size_t split(const char *list, char *buf, size_t bufsize, char **out, size_t cap)
{
    if (strlen(list) >= bufsize) return SIZE_MAX;
    memcpy(buf, list, strlen(list) + 1);
    size_t n = 0;
    char *p = buf;
    for (;;) {
        char *comma = strchr(p, ',');
        if (comma) *comma = 0;
        if (!*p || n == cap) return SIZE_MAX;
        out[n++] = p;
        if (!comma) return n;
        p = comma + 1;
    }
}

static int add_method(const char *cmd, sweep_plan *plan, const char *name, size_t sh_stored, const char *sh_path)
{
    sweep_method m;
    memset(&m, 0, sizeof m);
    if (plan->method_count == SWEEP_MAX_METHODS)
        return cli_usage(cmd, "--select magnitude,transport,area,linear,sh", "more than %d methods in --select",
                         SWEEP_MAX_METHODS);
    if (!strcmp(name, "sh")) {
        if (!sh_stored) {
            fprintf(stderr,
                    "relight %s: --select sh needs the SH transport %s, which is missing "
                    "(make it with relight precompute --sh K)\n",
                    cmd, sh_path);
            return CLI_FAIL;
        }
        m.sh = 1;
        plan->has_sh = 1;
    } else if (wl_select_scheme_parse(name, &m.scheme) != WL_OK) {
        return cli_usage(cmd, "--select magnitude,transport,area,linear,sh",
                         "--select takes magnitude, transport, area, linear and sh, not \"%s\"", name);
    }
    snprintf(m.name, sizeof m.name, "%s", name);
    for (size_t i = 0; i < plan->method_count; i++)
        if (!strcmp(plan->methods[i].name, m.name)) return CLI_OK; /* named twice: once */
    plan->methods[plan->method_count++] = m;
    return CLI_OK;
}

int sweep_plan_parse(const char *cmd, const char *select, const char *terms, const char *sh_terms,
                     size_t total, size_t sh_stored, const char *sh_path, unsigned reps, sweep_plan *plan)
{
    memset(plan, 0, sizeof *plan);
    plan->reps = reps;
    char buf[1024], *tok[SWEEP_MAX_TERMS];
    int rc;
    if (select) {
        size_t n = split(select, buf, sizeof buf, tok, SWEEP_MAX_METHODS);
        if (n == SIZE_MAX) return cli_usage(cmd, "--select a,b,...", "bad --select \"%s\"", select);
        for (size_t i = 0; i < n; i++)
            if ((rc = add_method(cmd, plan, tok[i], sh_stored, sh_path)) != CLI_OK) return rc;
    } else {
        const char *defaults[] = {"magnitude", "transport", "area", "linear"};
        for (size_t i = 0; i < sizeof defaults / sizeof defaults[0]; i++)
            if ((rc = add_method(cmd, plan, defaults[i], 0, sh_path)) != CLI_OK) return rc;
        if (sh_stored && (rc = add_method(cmd, plan, "sh", sh_stored, sh_path)) != CLI_OK) return rc;
    }

    size_t n = split(terms, buf, sizeof buf, tok, SWEEP_MAX_TERMS);
    if (n == SIZE_MAX) return cli_usage(cmd, "--terms K,K,...", "bad --terms \"%s\" (at most %d entries)", terms,
                                        SWEEP_MAX_TERMS);
    for (size_t i = 0; i < n; i++) {
        size_t k;
        if (!strcmp(tok[i], "all")) k = total;
        else if (cli_parse_terms(tok[i], total, &k))
            return cli_usage(cmd, "--terms K,P%,all,...", "bad --terms entry \"%s\" (a count, a percentage or all)",
                             tok[i]);
        if (k > total) k = total; /* a list made for a larger cube */
        int seen = 0;
        for (size_t j = 0; j < plan->term_count; j++) seen |= plan->terms[j] == k;
        if (!seen) plan->terms[plan->term_count++] = k;
    }

    if (!plan->has_sh) return CLI_OK;
    if (!sh_terms) {
        for (size_t i = 0; i < sizeof DEFAULT_SH_TERMS / sizeof DEFAULT_SH_TERMS[0]; i++)
            if (DEFAULT_SH_TERMS[i] <= sh_stored) plan->sh_terms[plan->sh_term_count++] = DEFAULT_SH_TERMS[i];
        if (!plan->sh_term_count) plan->sh_terms[plan->sh_term_count++] = square_below(sh_stored);
        return CLI_OK;
    }
    n = split(sh_terms, buf, sizeof buf, tok, SWEEP_MAX_TERMS);
    if (n == SIZE_MAX) return cli_usage(cmd, "--sh-terms K,K,...", "bad --sh-terms \"%s\"", sh_terms);
    for (size_t i = 0; i < n; i++) {
        unsigned long long k;
        if (cli_parse_uint(tok[i], 1024, &k) || !is_sh_count((size_t)k))
            return cli_usage(cmd, "--sh-terms K,K,...",
                             "--sh-terms wants squares K = L^2 from 1 to %d, not \"%s\"",
                             WL_SH_MAX_ORDER * WL_SH_MAX_ORDER, tok[i]);
        if (k > sh_stored) {
            fprintf(stderr, "relight %s: --sh-terms %llu: %s stores only %zu SH terms\n", cmd, k, sh_path, sh_stored);
            return CLI_FAIL;
        }
        plan->sh_terms[plan->sh_term_count++] = (size_t)k;
    }
    return CLI_OK;
}

int sweep_open(wl_context ctx, cli_frame_inputs *fi, wl_sh_transport sh, unsigned reps, sweep_state *s)
{
    memset(s, 0, sizeof *s);
    s->ctx = ctx;
    s->fi = fi;
    s->sh = sh;
    s->reps = reps;
    s->pixels = (size_t)fi->info.width * fi->info.height;
    s->total = 6 * (size_t)fi->info.n * fi->info.n;
    s->all = malloc(s->pixels * 3 * sizeof *s->all);
    s->img = malloc(s->pixels * 3 * sizeof *s->img);
    s->times = calloc(5 * (size_t)reps, sizeof *s->times);
    if (!s->all || !s->img || !s->times) {
        fprintf(stderr, "relight: out of memory for the benchmark's frames\n");
        return CLI_FAIL;
    }
    wl_result r = wl_lighting_create(ctx, fi->info.n, &s->light);
    if (r != WL_OK) return cli_fail(ctx, r, "preparing the lighting");
    return CLI_OK;
}

void sweep_close(sweep_state *s)
{
    for (size_t i = 0; i < s->basis_count; i++) wl_sh_basis_release(s->bases[i]);
    wl_lighting_release(s->light);
    free(s->all);
    free(s->img);
    free(s->times);
    memset(s, 0, sizeof *s);
}

int sweep_set_env(sweep_state *s)
{
    wl_result r;
    if ((r = wl_lighting_set_env(s->light, s->fi->cube)) != WL_OK ||
        (r = wl_lighting_select(s->light, s->total, WL_SELECT_MAGNITUDE, NULL)) != WL_OK ||
        (r = wl_relight(s->fi->t, s->light, s->fi->background, s->all, NULL)) != WL_OK)
        return cli_fail(s->ctx, r, "relighting with every term");
    return CLI_OK;
}

/* The basis of K terms at the transport's cube size, made once (its table is built by the first
 * projection, which the callers run untimed). */
static wl_result basis_for(sweep_state *s, size_t K, wl_sh_basis *out)
{
    for (size_t i = 0; i < s->basis_count; i++)
        if (s->basis_k[i] == K) {
            *out = s->bases[i];
            return WL_OK;
        }
    if (s->basis_count == SWEEP_MAX_TERMS) {
        wl_sh_basis_release(s->bases[0]);
        memmove(s->bases, s->bases + 1, (SWEEP_MAX_TERMS - 1) * sizeof s->bases[0]);
        memmove(s->basis_k, s->basis_k + 1, (SWEEP_MAX_TERMS - 1) * sizeof s->basis_k[0]);
        s->basis_count--;
    }
    wl_result r = wl_sh_basis_create(s->ctx, s->fi->info.n, K, out);
    if (r != WL_OK) return r;
    s->bases[s->basis_count] = *out;
    s->basis_k[s->basis_count++] = K;
    return WL_OK;
}

typedef struct sweep_row {
    const char *method;
    size_t terms;
    double frame_ms, transform_ms, select_ms, relight_ms;
    double image_rel_l2, lighting_rel_l2, image_rel_l2_ref;
    uint64_t nnz_touched;
    double relight_gbps, dense_ratio;
} sweep_row;

/* One (wavelet or linear scheme, k) point: a warm-up frame, then reps of the whole frame and of
 * each stage alone; img keeps the last frame. */
static wl_result time_wavelet(sweep_state *s, const sweep_method *m, size_t k, sweep_row *row,
                              wl_relight_stats *st)
{
    const cli_frame_inputs *fi = s->fi;
    unsigned reps = s->reps;
    double *tf = s->times, *tt = s->times + reps, *ts = s->times + 2 * reps, *tr = s->times + 3 * reps;
    const float *w = m->scheme == WL_SELECT_TRANSPORT ? wl_transport_importance(fi->t) : NULL;
    /* Weights go up once; later frames reuse them (NULL). */
    wl_result r = wl_lighting_set_env(s->light, fi->cube);
    if (r == WL_OK) r = wl_lighting_select(s->light, k, m->scheme, w);
    if (r == WL_OK) r = wl_relight(fi->t, s->light, fi->background, s->img, NULL);
    for (unsigned i = 0; r == WL_OK && i < reps; i++) {
        /* A whole frame, queued as an application would: one wait at the end. */
        double t0 = cli_now();
        r = wl_lighting_set_env(s->light, fi->cube);
        if (r == WL_OK) r = wl_lighting_select(s->light, k, m->scheme, NULL);
        if (r == WL_OK) r = wl_relight(fi->t, s->light, fi->background, s->img, NULL);
        tf[i] = cli_now() - t0;
        /* The same stages, each waited for. */
        if (r == WL_OK) {
            t0 = cli_now();
            r = wl_lighting_set_env(s->light, fi->cube);
        }
        if (r == WL_OK) r = wl_finish(s->ctx);
        tt[i] = cli_now() - t0;
        if (r == WL_OK) {
            t0 = cli_now();
            r = wl_lighting_select(s->light, k, m->scheme, NULL);
        }
        if (r == WL_OK) r = wl_finish(s->ctx);
        ts[i] = cli_now() - t0;
        if (r == WL_OK) r = wl_relight(fi->t, s->light, fi->background, s->img, st);
        tr[i] = 1e-3 * (st->product_ms + st->resolve_ms);
        s->times[4 * reps + i] = 1e-3 * st->product_ms;
    }
    wl_sparse_light sparse = {0};
    wl_cubemap approx = NULL;
    if (r == WL_OK) r = wl_lighting_get(s->light, &sparse);
    if (r == WL_OK) r = wl_light_reconstruct(s->ctx, &sparse, fi->info.n, &approx);
    if (r == WL_OK) r = wl_cubemap_rel_l2(fi->cube, approx, &row->lighting_rel_l2);
    wl_sparse_light_free(&sparse);
    wl_cubemap_release(approx);
    row->select_ms = 1e3 * cli_median(ts, reps);
    return r;
}

/* One SH point: projection of the cubemap onto K harmonics (transform), no selection, the dense
 * K-term product (relight). */
static wl_result time_sh(sweep_state *s, size_t K, sweep_row *row, wl_relight_stats *st)
{
    const cli_frame_inputs *fi = s->fi;
    unsigned reps = s->reps;
    double *tf = s->times, *tt = s->times + reps, *tr = s->times + 3 * reps;
    float *c = malloc(3 * K * sizeof *c);
    if (!c) return WL_ERROR_OUT_OF_MEMORY;
    wl_sh_basis b = NULL;
    wl_result r = basis_for(s, K, &b);
    /* Warm-up: builds the basis table and the kernels outside the timing. */
    if (r == WL_OK) r = wl_sh_basis_project(b, fi->cube, c);
    if (r == WL_OK) r = wl_relight_sh(fi->t, s->sh, c, K, fi->background, s->img, NULL);
    for (unsigned i = 0; r == WL_OK && i < reps; i++) {
        double t0 = cli_now();
        r = wl_sh_basis_project(b, fi->cube, c);
        if (r == WL_OK) r = wl_relight_sh(fi->t, s->sh, c, K, fi->background, s->img, NULL);
        tf[i] = cli_now() - t0;
        if (r == WL_OK) {
            t0 = cli_now();
            r = wl_sh_basis_project(b, fi->cube, c);
        }
        tt[i] = cli_now() - t0;
        if (r == WL_OK) r = wl_relight_sh(fi->t, s->sh, c, K, fi->background, s->img, st);
        tr[i] = 1e-3 * (st->product_ms + st->resolve_ms);
        s->times[4 * reps + i] = 1e-3 * st->product_ms;
    }
    wl_cubemap approx = NULL;
    if (r == WL_OK) r = wl_sh_basis_reconstruct(b, c, &approx);
    if (r == WL_OK) r = wl_cubemap_rel_l2(fi->cube, approx, &row->lighting_rel_l2);
    wl_cubemap_release(approx);
    free(c);
    row->select_ms = 0;
    return r;
}

/* Writes s as one CSV field, quoted when it holds a comma, quote or newline. */
static void csv_field(FILE *f, const char *s)
{
    if (!strpbrk(s, ",\"\n\r")) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"') fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

int sweep_run(sweep_state *s, const sweep_plan *plan, const char *env_name, const float *reference,
              FILE *table, FILE *csv)
{
    const wl_transport_info *info = &s->fi->info;
    unsigned reps = s->reps;
    if (table) {
        fprintf(table, "%-10s %6s %9s %9s %9s %9s %12s %12s %12s %8s %6s %9s", "select", "terms", "frame_ms",
                "transf_ms", "select_ms", "relight_ms", "image_l2", "lighting_l2", "nnz_touched", "GB/s", "triad",
                "dense/x");
        fprintf(table, reference ? " %12s\n" : "\n", "image_l2_ref");
    }
    for (size_t mi = 0; mi < plan->method_count; mi++) {
        const sweep_method *m = &plan->methods[mi];
        size_t count = m->sh ? plan->sh_term_count : plan->term_count;
        for (size_t ti = 0; ti < count; ti++) {
            size_t k = m->sh ? plan->sh_terms[ti] : plan->terms[ti];
            sweep_row row;
            memset(&row, 0, sizeof row);
            row.method = m->name;
            wl_relight_stats st;
            memset(&st, 0, sizeof st);
            st.size = sizeof st;
            wl_result r = m->sh ? time_sh(s, k, &row, &st) : time_wavelet(s, m, k, &row, &st);
            if (r != WL_OK) {
                char what[96];
                snprintf(what, sizeof what, "benchmarking %s with %zu terms", m->name, k);
                return cli_fail(s->ctx, r, what);
            }
            row.terms = m->sh ? k : st.terms;
            row.frame_ms = 1e3 * cli_median(s->times, reps);
            row.transform_ms = 1e3 * cli_median(s->times + reps, reps);
            row.relight_ms = 1e3 * cli_median(s->times + 3 * reps, reps);
            row.nnz_touched = st.nnz_touched;
            /* the bytes of one frame (the same every repetition) over the median product time */
            double product_s = cli_median(s->times + 4 * reps, reps);
            row.relight_gbps = product_s > 0 ? (double)st.bytes_streamed / product_s * 1e-9 : 0;
            row.dense_ratio = st.nnz_touched ? (double)info->rows * (double)s->total / (double)st.nnz_touched : INFINITY;
            row.image_rel_l2 = cli_image_rel_l2(s->img, s->all, s->pixels * 3);
            row.image_rel_l2_ref = reference ? cli_image_rel_l2(s->img, reference, s->pixels * 3) : NAN;
            if (table) {
                fprintf(table, "%-10s %6zu %9.3f %9.3f %9.3f %9.3f %12.4g %12.4g %12llu %8.2f", row.method,
                        row.terms, row.frame_ms, row.transform_ms, row.select_ms, row.relight_ms, row.image_rel_l2,
                        row.lighting_rel_l2, (unsigned long long)row.nnz_touched, row.relight_gbps);
                if (s->triad_gbps > 0) fprintf(table, " %5.0f%%", 100.0 * row.relight_gbps / s->triad_gbps);
                else fprintf(table, " %6s", "-");
                fprintf(table, " %9.0f", row.dense_ratio);
                if (reference) fprintf(table, " %12.4g", row.image_rel_l2_ref);
                fputc('\n', table);
                fflush(table);
            }
            if (csv) {
                fprintf(csv, "%s,%zu,%.4f,%.4f,%.4f,%.4f,%.6g,%.6g,%llu,%.3f,%.1f,", row.method, row.terms,
                        row.frame_ms, row.transform_ms, row.select_ms, row.relight_ms, row.image_rel_l2,
                        row.lighting_rel_l2, (unsigned long long)row.nnz_touched, row.relight_gbps, row.dense_ratio);
                csv_field(csv, env_name);
                if (reference) fprintf(csv, ",%.6g\n", row.image_rel_l2_ref);
                else fputs(",\n", csv);
            }
        }
    }
    return CLI_OK;
}

int sweep_frame(sweep_state *s, const sweep_method *m, size_t k, float *out, size_t *used)
{
    const cli_frame_inputs *fi = s->fi;
    wl_result r;
    if (m->sh) {
        size_t K = square_below(k < wl_sh_transport_terms(s->sh) ? k : wl_sh_transport_terms(s->sh));
        float *c = malloc(3 * (K ? K : 1) * sizeof *c);
        wl_sh_basis b = NULL;
        r = c ? basis_for(s, K, &b) : WL_ERROR_OUT_OF_MEMORY;
        if (r == WL_OK) r = wl_sh_basis_project(b, fi->cube, c);
        if (r == WL_OK) r = wl_relight_sh(fi->t, s->sh, c, K, fi->background, out, NULL);
        free(c);
        *used = K;
    } else {
        wl_relight_stats st;
        memset(&st, 0, sizeof st);
        st.size = sizeof st;
        r = wl_lighting_set_env(s->light, fi->cube);
        if (r == WL_OK)
            r = wl_lighting_select(s->light, k, m->scheme,
                                   m->scheme == WL_SELECT_TRANSPORT ? wl_transport_importance(fi->t) : NULL);
        if (r == WL_OK) r = wl_relight(fi->t, s->light, fi->background, out, &st);
        *used = st.terms;
    }
    if (r != WL_OK) {
        char what[96];
        snprintf(what, sizeof what, "relighting with %zu terms of %s", k, m->name);
        return cli_fail(s->ctx, r, what);
    }
    return CLI_OK;
}

int sweep_print_setup(wl_context ctx, const cli_frame_inputs *fi, FILE *out, double *gbps)
{
    const wl_transport_info *info = &fi->info;
    size_t total = 6 * (size_t)info->n * info->n;
    wl_device_desc dev;
    wl_result r = wl_context_device(ctx, &dev);
    if (r == WL_OK) r = wl_measure_bandwidth(ctx, (size_t)128 << 20, 10, gbps);
    if (r != WL_OK) return cli_fail(ctx, r, "measuring bandwidth");
    fprintf(out, "device: [%u] %s / %s (%s, %u compute units)\n", dev.index, dev.platform, dev.name, dev.version,
            dev.compute_units);
    fprintf(out,
            "transport: %ux%u pixels, %zu rows, cube 6x%ux%u (%zu terms), %llu stored coefficients (%.2f%% of dense), "
            "%.1f MiB\n",
            info->width, info->height, info->rows, info->n, info->n, total, (unsigned long long)info->nnz,
            100.0 * (double)info->nnz / ((double)info->rows * (double)total), (double)info->bytes / (1 << 20));
    fprintf(out, "bandwidth: triad over 3 x 128 MiB, median of 10: %.2f GB/s\n", *gbps);
    return CLI_OK;
}

/* Does the comma list name sh? */
static int names_sh(const char *select)
{
    for (const char *p = select; p && *p;) {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len == 2 && !strncmp(p, "sh", 2)) return 1;
        p = end ? end + 1 : NULL;
    }
    return 0;
}

int sweep_sh_open(wl_context ctx, const char *cmd, const char *path, const char *select, wl_sh_transport *out)
{
    (void)cmd;
    *out = NULL;
    if ((select && !names_sh(select)) || access(path, F_OK) != 0) return CLI_OK;
    wl_result r = wl_sh_transport_load(ctx, path, out);
    if (r != WL_OK) return cli_fail(ctx, r, "loading the SH transport");
    return CLI_OK;
}

size_t sweep_sh_terms(wl_sh_transport sh) { return sh ? wl_sh_transport_terms(sh) : 0; }

void sweep_sh_close(wl_sh_transport sh) { wl_sh_transport_release(sh); }

int sweep_read_reference(wl_context ctx, const char *cmd, const char *path, const wl_transport_info *info,
                         float **out)
{
    *out = NULL;
    float *rgb = NULL;
    unsigned w = 0, h = 0;
    wl_result r = wl_image_read(ctx, path, &rgb, &w, &h);
    if (r != WL_OK) return cli_fail(ctx, r, "reading the reference");
    if (w != info->width || h != info->height) {
        fprintf(stderr, "relight %s: the reference %s is %ux%u, the transport's image %ux%u\n", cmd, path, w, h,
                info->width, info->height);
        wl_image_free(rgb);
        return CLI_FAIL;
    }
    *out = rgb;
    return CLI_OK;
}

const char *sweep_base_name(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}
