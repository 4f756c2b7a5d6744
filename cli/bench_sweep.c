/* The speed-against-error sweep of `relight bench` and `relight report` (cli/bench_sweep.h): one
 * code path times every (method, terms) frame and measures its errors. What differs between
 * methods is in three tables: METHODS (one row a method), TERM_LISTS (--terms, --sh-terms) and
 * FILES (what a method reads beside T.wlt); a new method is a row. A benchmark, never a timed test. */
#define _POSIX_C_SOURCE 200809L
#include "bench_sweep.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

const char *const SWEEP_CSV_HEADER =
    "select,terms,frame_ms,transform_ms,select_ms,relight_ms,image_rel_l2,lighting_rel_l2,nnz_touched,"
    "relight_gbps,dense_ratio,env,image_rel_l2_ref\n";

/* ---- Term lists ------------------------------------------------------------------------- */

/* What a term list is checked against: the cube's term count, and the file its methods read. */
typedef struct term_bounds {
    const char *cmd;
    size_t total;        /* 6 n^2 */
    size_t stored;       /* the terms the list's file stores (0: none) */
    const char *path;    /* that file */
} term_bounds;

typedef struct term_list_row {
    const char *option;  /* the command-line option that gives it */
    sweep_file file;     /* the file whose stored terms bound it */
    int always;          /* read even when no method runs over it (a bad list fails whatever --select says) */
    /* Parses list (NULL: the default) into out (at most SWEEP_MAX_TERMS); CLI_OK or the exit code. */
    int (*parse)(const term_bounds *b, const char *list, size_t *out, size_t *count);
} term_list_row;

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

/* --terms: counts, percentages of total or all; counts above total become total (a list made for
 * a larger cube), repeats are dropped. */
static int parse_wavelet_terms(const term_bounds *b, const char *list, size_t *out, size_t *count)
{
    char buf[1024], *tok[SWEEP_MAX_TERMS];
    size_t n = split(list, buf, sizeof buf, tok, SWEEP_MAX_TERMS);
    if (n == SIZE_MAX)
        return cli_usage(b->cmd, "--terms K,K,...", "bad --terms \"%s\" (at most %d entries)", list, SWEEP_MAX_TERMS);
    *count = 0;
    for (size_t i = 0; i < n; i++) {
        size_t k;
        if (!strcmp(tok[i], "all")) k = b->total;
        else if (cli_parse_terms(tok[i], b->total, &k))
            return cli_usage(b->cmd, "--terms K,P%,all,...",
                             "bad --terms entry \"%s\" (a count, a percentage or all)", tok[i]);
        if (k > b->total) k = b->total;
        int seen = 0;
        for (size_t j = 0; j < *count; j++) seen |= out[j] == k;
        if (!seen) out[(*count)++] = k;
    }
    return CLI_OK;
}

/* --sh-terms: squares up to what the SH transport stores; the default keeps those of
 * DEFAULT_SH_TERMS it stores (else its largest square). */
static int parse_sh_terms(const term_bounds *b, const char *list, size_t *out, size_t *count)
{
    *count = 0;
    if (!list) {
        for (size_t i = 0; i < sizeof DEFAULT_SH_TERMS / sizeof DEFAULT_SH_TERMS[0]; i++)
            if (DEFAULT_SH_TERMS[i] <= b->stored) out[(*count)++] = DEFAULT_SH_TERMS[i];
        if (!*count) out[(*count)++] = square_below(b->stored);
        return CLI_OK;
    }
    char buf[1024], *tok[SWEEP_MAX_TERMS];
    size_t n = split(list, buf, sizeof buf, tok, SWEEP_MAX_TERMS);
    if (n == SIZE_MAX) return cli_usage(b->cmd, "--sh-terms K,K,...", "bad --sh-terms \"%s\"", list);
    for (size_t i = 0; i < n; i++) {
        unsigned long long k;
        if (cli_parse_uint(tok[i], 1024, &k) || !is_sh_count((size_t)k))
            return cli_usage(b->cmd, "--sh-terms K,K,...", "--sh-terms wants squares K = L^2 from 1 to %d, not \"%s\"",
                             WL_SH_MAX_ORDER * WL_SH_MAX_ORDER, tok[i]);
        if (k > b->stored) {
            fprintf(stderr, "relight %s: --sh-terms %llu: %s stores only %zu SH terms\n", b->cmd, k, b->path,
                    b->stored);
            return CLI_FAIL;
        }
        out[(*count)++] = (size_t)k;
    }
    return CLI_OK;
}

static const term_list_row TERM_LISTS[SWEEP_TERM_LISTS] = {
    [SWEEP_TERMS_WAVELET] = {"--terms", SWEEP_FILE_NONE, 1, parse_wavelet_terms},
    [SWEEP_TERMS_SH] = {"--sh-terms", SWEEP_FILE_SH, 0, parse_sh_terms},
};

/* ---- Files beside the transport ---------------------------------------------------------- */

typedef struct file_row {
    const char *suffix; /* T.wlt + suffix; NULL: no file */
    const char *what;   /* for messages: "the SH transport" */
    const char *make;   /* the command that makes it */
    wl_result (*load)(wl_context ctx, const char *path, sweep_files *f);
    size_t (*terms)(const sweep_files *f); /* 0: not loaded */
    void (*release)(sweep_files *f);
} file_row;

static wl_result sh_file_load(wl_context ctx, const char *path, sweep_files *f)
{
    return wl_sh_transport_load(ctx, path, &f->sh);
}

static size_t sh_file_terms(const sweep_files *f) { return f->sh ? wl_sh_transport_terms(f->sh) : 0; }

static void sh_file_release(sweep_files *f)
{
    wl_sh_transport_release(f->sh);
    f->sh = NULL;
}

static const file_row FILES[SWEEP_FILES] = {
    [SWEEP_FILE_NONE] = {NULL, NULL, NULL, NULL, NULL, NULL},
    [SWEEP_FILE_SH] = {".sh", "SH transport", "relight precompute --sh K", sh_file_load, sh_file_terms,
                       sh_file_release},
};

/* ---- Methods ------------------------------------------------------------------------------ */

/* One (method, terms) point while it runs: what its stages share. */
typedef struct sweep_point {
    size_t k;               /* the terms it uses */
    wl_select_scheme scheme; /* wavelets: the selection */
    const float *weights;   /* wavelets: the selection's weights, uploaded by the first selection */
    float *coeffs;          /* SH: 3 K coefficients */
    wl_sh_basis basis;      /* SH: the basis of K terms (the state's cache holds it) */
} sweep_point;

/* A row of the method table. A frame is transform, then select (none when NULL), then relight;
 * the timing runs each stage alone too, and the lighting error follows the last frame. */
struct sweep_method_row {
    const char *name;       /* for --select and the CSV */
    int any_case;           /* --select matches it ignoring case (the library's scheme names) */
    int by_default;         /* in the sweep without --select (when its file is loaded) */
    sweep_term_list terms;  /* the list it runs over */
    sweep_file file;        /* what it reads beside T.wlt */
    wl_select_scheme scheme; /* the wavelet rows' selection (the others ignore it) */
    /* Sets up a point asking for k terms (p->k: what it will use); release undoes it. */
    wl_result (*prepare)(sweep_state *s, const sweep_method_row *m, size_t k, sweep_point *p);
    wl_result (*transform)(sweep_state *s, sweep_point *p);
    wl_result (*select)(sweep_state *s, sweep_point *p, int first);
    wl_result (*relight)(sweep_state *s, sweep_point *p, float *out, wl_relight_stats *st);
    wl_result (*lighting_error)(sweep_state *s, sweep_point *p, double *err);
    void (*release)(sweep_point *p);
};

static wl_result wavelet_prepare(sweep_state *s, const sweep_method_row *m, size_t k, sweep_point *p)
{
    p->k = k;
    p->scheme = m->scheme;
    p->weights = m->scheme == WL_SELECT_TRANSPORT ? wl_transport_importance(s->fi->t) : NULL;
    return WL_OK;
}

static wl_result wavelet_transform(sweep_state *s, sweep_point *p)
{
    (void)p;
    return wl_lighting_set_env(s->light, s->fi->cube);
}

/* Weights go up with the first selection; later frames reuse them (NULL). */
static wl_result wavelet_select(sweep_state *s, sweep_point *p, int first)
{
    return wl_lighting_select(s->light, p->k, p->scheme, first ? p->weights : NULL);
}

static wl_result wavelet_relight(sweep_state *s, sweep_point *p, float *out, wl_relight_stats *st)
{
    (void)p;
    return wl_relight(s->fi->t, s->light, s->fi->background, out, st);
}

static wl_result wavelet_error(sweep_state *s, sweep_point *p, double *err)
{
    (void)p;
    wl_sparse_light sparse = {0};
    wl_cubemap approx = NULL;
    wl_result r = wl_lighting_get(s->light, &sparse);
    if (r == WL_OK) r = wl_light_reconstruct(s->ctx, &sparse, s->fi->info.n, &approx);
    if (r == WL_OK) r = wl_cubemap_rel_l2(s->fi->cube, approx, err);
    wl_sparse_light_free(&sparse);
    wl_cubemap_release(approx);
    return r;
}

static void nothing_to_release(sweep_point *p) { (void)p; }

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

/* SH: K = the largest square <= min(k, stored); projection onto K harmonics (transform), no
 * selection, the dense K-term product (relight). */
static wl_result sh_prepare(sweep_state *s, const sweep_method_row *m, size_t k, sweep_point *p)
{
    (void)m;
    size_t stored = wl_sh_transport_terms(s->files->sh);
    p->k = square_below(k < stored ? k : stored);
    p->coeffs = malloc(3 * (p->k ? p->k : 1) * sizeof *p->coeffs);
    if (!p->coeffs) return WL_ERROR_OUT_OF_MEMORY;
    return basis_for(s, p->k, &p->basis);
}

static wl_result sh_transform(sweep_state *s, sweep_point *p)
{
    return wl_sh_basis_project(p->basis, s->fi->cube, p->coeffs);
}

static wl_result sh_relight(sweep_state *s, sweep_point *p, float *out, wl_relight_stats *st)
{
    const cli_frame_inputs *fi = s->fi;
    return wl_relight_sh(fi->t, s->files->sh, p->coeffs, p->k, fi->background, out, st);
}

static wl_result sh_error(sweep_state *s, sweep_point *p, double *err)
{
    wl_cubemap approx = NULL;
    wl_result r = wl_sh_basis_reconstruct(p->basis, p->coeffs, &approx);
    if (r == WL_OK) r = wl_cubemap_rel_l2(s->fi->cube, approx, err);
    wl_cubemap_release(approx);
    return r;
}

static void sh_release(sweep_point *p) { free(p->coeffs); }

#define WAVELET_ROW(name, scheme)                                                                           \
    {name, 1, 1, SWEEP_TERMS_WAVELET, SWEEP_FILE_NONE, scheme, wavelet_prepare, wavelet_transform,          \
     wavelet_select, wavelet_relight, wavelet_error, nothing_to_release}

/* The methods, in the order of the default sweep. */
static const sweep_method_row METHODS[] = {
    WAVELET_ROW("magnitude", WL_SELECT_MAGNITUDE),
    WAVELET_ROW("transport", WL_SELECT_TRANSPORT),
    WAVELET_ROW("area", WL_SELECT_AREA),
    WAVELET_ROW("linear", WL_SELECT_LINEAR), /* the coarsest terms, whatever the lighting */
    {"sh", 0, 1, SWEEP_TERMS_SH, SWEEP_FILE_SH, WL_SELECT_MAGNITUDE, sh_prepare, sh_transform, NULL, sh_relight,
     sh_error, sh_release},
};
#define METHOD_COUNT (sizeof METHODS / sizeof METHODS[0])

static const sweep_method_row *find_method(const char *name)
{
    for (size_t i = 0; i < METHOD_COUNT; i++)
        if (METHODS[i].any_case ? !strcasecmp(METHODS[i].name, name) : !strcmp(METHODS[i].name, name))
            return &METHODS[i];
    return NULL;
}

/* "--select a,b,c" and "a, b and c": the names of the table, for messages. */
static void method_names(char *usage, size_t usage_cap, char *prose, size_t prose_cap)
{
    size_t u = (size_t)snprintf(usage, usage_cap, "--select "), p = 0;
    prose[0] = 0;
    for (size_t i = 0; i < METHOD_COUNT; i++) {
        if (u < usage_cap) u += (size_t)snprintf(usage + u, usage_cap - u, "%s%s", i ? "," : "", METHODS[i].name);
        const char *sep = !i ? "" : i + 1 == METHOD_COUNT ? " and " : ", ";
        if (p < prose_cap) p += (size_t)snprintf(prose + p, prose_cap - p, "%s%s", sep, METHODS[i].name);
    }
}

/* ---- The plan ----------------------------------------------------------------------------- */

static int add_method(const char *cmd, sweep_plan *plan, const char *name, const sweep_files *files)
{
    char usage[256], names[256];
    method_names(usage, sizeof usage, names, sizeof names);
    if (plan->method_count == SWEEP_MAX_METHODS)
        return cli_usage(cmd, usage, "more than %d methods in --select", SWEEP_MAX_METHODS);
    const sweep_method_row *row = find_method(name);
    if (!row) return cli_usage(cmd, usage, "--select takes %s, not \"%s\"", names, name);
    if (row->file != SWEEP_FILE_NONE && !sweep_file_terms(files, row->file)) {
        fprintf(stderr, "relight %s: --select %s needs the %s %s, which is missing (make it with %s)\n", cmd,
                row->name, FILES[row->file].what, files->path[row->file], FILES[row->file].make);
        return CLI_FAIL;
    }
    sweep_method m;
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "%s", name);
    m.row = row;
    for (size_t i = 0; i < plan->method_count; i++)
        if (!strcmp(plan->methods[i].name, m.name)) return CLI_OK; /* named twice: once */
    plan->methods[plan->method_count++] = m;
    plan->uses[row->terms] = 1;
    return CLI_OK;
}

int sweep_plan_parse(const char *cmd, const char *select, const char *terms, const char *sh_terms,
                     size_t total, const sweep_files *files, unsigned reps, sweep_plan *plan)
{
    memset(plan, 0, sizeof *plan);
    plan->reps = reps;
    int rc;
    if (select) {
        char buf[1024], *tok[SWEEP_MAX_METHODS];
        size_t n = split(select, buf, sizeof buf, tok, SWEEP_MAX_METHODS);
        if (n == SIZE_MAX) return cli_usage(cmd, "--select a,b,...", "bad --select \"%s\"", select);
        for (size_t i = 0; i < n; i++)
            if ((rc = add_method(cmd, plan, tok[i], files)) != CLI_OK) return rc;
    } else {
        for (size_t i = 0; i < METHOD_COUNT; i++) {
            const sweep_method_row *m = &METHODS[i];
            if (!m->by_default || (m->file != SWEEP_FILE_NONE && !sweep_file_terms(files, m->file))) continue;
            if ((rc = add_method(cmd, plan, m->name, files)) != CLI_OK) return rc;
        }
    }
    const char *given[SWEEP_TERM_LISTS] = {[SWEEP_TERMS_WAVELET] = terms, [SWEEP_TERMS_SH] = sh_terms};
    for (int l = 0; l < SWEEP_TERM_LISTS; l++) {
        const term_list_row *tl = &TERM_LISTS[l];
        if (!tl->always && !plan->uses[l]) continue;
        term_bounds b = {cmd, total, sweep_file_terms(files, tl->file), files->path[tl->file]};
        if ((rc = tl->parse(&b, given[l], plan->terms[l], &plan->term_count[l])) != CLI_OK) return rc;
    }
    return CLI_OK;
}

void sweep_plan_options(const sweep_plan *plan, char *buf, size_t cap)
{
    size_t at = 0;
    buf[0] = 0;
    for (int l = 0; l < SWEEP_TERM_LISTS; l++) {
        if (TERM_LISTS[l].always || !plan->uses[l] || at + 8 >= cap) continue;
        at += (size_t)snprintf(buf + at, cap - at, " %s ", TERM_LISTS[l].option);
        for (size_t i = 0; i < plan->term_count[l] && at + 8 < cap; i++)
            at += (size_t)snprintf(buf + at, cap - at, "%s%zu", i ? "," : "", plan->terms[l][i]);
    }
}

/* ---- Files -------------------------------------------------------------------------------- */

/* Does the comma list name a method that reads file (select NULL: the default methods)? */
static int file_wanted(const char *select, sweep_file file)
{
    for (size_t i = 0; !select && i < METHOD_COUNT; i++)
        if (METHODS[i].by_default && METHODS[i].file == file) return 1;
    for (const char *p = select; p && *p;) {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        char name[32];
        if (len < sizeof name) {
            memcpy(name, p, len);
            name[len] = 0;
            const sweep_method_row *m = find_method(name);
            if (m && m->file == file) return 1;
        }
        p = end ? end + 1 : NULL;
    }
    return 0;
}

int sweep_files_open(wl_context ctx, const char *wlt_path, const char *select, sweep_files *f)
{
    memset(f, 0, sizeof *f);
    for (int i = 0; i < SWEEP_FILES; i++) {
        const file_row *fr = &FILES[i];
        if (!fr->suffix) continue;
        snprintf(f->path[i], sizeof f->path[i], "%s%s", wlt_path, fr->suffix);
        if (!file_wanted(select, (sweep_file)i) || access(f->path[i], F_OK) != 0) continue;
        wl_result r = fr->load(ctx, f->path[i], f);
        if (r != WL_OK) {
            char what[96];
            snprintf(what, sizeof what, "loading the %s", fr->what);
            return cli_fail(ctx, r, what);
        }
    }
    return CLI_OK;
}

void sweep_files_close(sweep_files *f)
{
    for (int i = 0; i < SWEEP_FILES; i++)
        if (FILES[i].release) FILES[i].release(f);
}

size_t sweep_file_terms(const sweep_files *f, sweep_file file)
{
    return FILES[file].terms ? FILES[file].terms(f) : 0;
}

/* ---- The sweep ---------------------------------------------------------------------------- */

int sweep_open(wl_context ctx, cli_frame_inputs *fi, const sweep_files *files, unsigned reps, sweep_state *s)
{
    memset(s, 0, sizeof *s);
    s->ctx = ctx;
    s->fi = fi;
    s->files = files;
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

typedef struct sweep_row {
    const char *method;
    size_t terms;
    double frame_ms, transform_ms, select_ms, relight_ms;
    double image_rel_l2, lighting_rel_l2, image_rel_l2_ref;
    uint64_t nnz_touched;
    double relight_gbps, dense_ratio;
} sweep_row;

/* One (method, k) point: a warm-up frame (tables, kernels, the selection's weights), then reps of
 * the whole frame, queued as an application would (one wait at the end), and of each stage alone,
 * waited for; img keeps the last frame. */
static wl_result time_point(sweep_state *s, const sweep_method_row *m, size_t k, sweep_row *row,
                            wl_relight_stats *st)
{
    unsigned reps = s->reps;
    double *tf = s->times, *tt = s->times + reps, *ts = s->times + 2 * reps, *tr = s->times + 3 * reps;
    sweep_point p;
    memset(&p, 0, sizeof p);
    wl_result r = m->prepare(s, m, k, &p);
    if (r == WL_OK) r = m->transform(s, &p);
    if (r == WL_OK && m->select) r = m->select(s, &p, 1);
    if (r == WL_OK) r = m->relight(s, &p, s->img, NULL);
    for (unsigned i = 0; r == WL_OK && i < reps; i++) {
        double t0 = cli_now();
        r = m->transform(s, &p);
        if (r == WL_OK && m->select) r = m->select(s, &p, 0);
        if (r == WL_OK) r = m->relight(s, &p, s->img, NULL);
        tf[i] = cli_now() - t0;
        if (r == WL_OK) {
            t0 = cli_now();
            r = m->transform(s, &p);
        }
        if (r == WL_OK) r = wl_finish(s->ctx);
        tt[i] = cli_now() - t0;
        if (m->select) {
            if (r == WL_OK) {
                t0 = cli_now();
                r = m->select(s, &p, 0);
            }
            if (r == WL_OK) r = wl_finish(s->ctx);
            ts[i] = cli_now() - t0;
        }
        if (r == WL_OK) r = m->relight(s, &p, s->img, st);
        tr[i] = 1e-3 * (st->product_ms + st->resolve_ms);
        s->times[4 * reps + i] = 1e-3 * st->product_ms;
    }
    if (r == WL_OK) r = m->lighting_error(s, &p, &row->lighting_rel_l2);
    m->release(&p);
    row->select_ms = m->select ? 1e3 * cli_median(ts, reps) : 0;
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
        fprintf(table, "%-10s %6s %9s %9s %9s %9s %12s %12s %12s %8s %8s %6s %9s", "select", "terms",
                "frame_ms", "transf_ms", "select_ms", "relight_ms", "image_l2", "lighting_l2", "nnz_touched",
                "MB", "GB/s", "triad", "dense/x");
        fprintf(table, reference ? " %12s\n" : "\n", "image_l2_ref");
    }
    for (size_t mi = 0; mi < plan->method_count; mi++) {
        const sweep_method *m = &plan->methods[mi];
        sweep_term_list list = m->row->terms;
        for (size_t ti = 0; ti < plan->term_count[list]; ti++) {
            size_t k = plan->terms[list][ti];
            sweep_row row;
            memset(&row, 0, sizeof row);
            row.method = m->name;
            wl_relight_stats st;
            memset(&st, 0, sizeof st);
            st.size = sizeof st;
            wl_result r = time_point(s, m->row, k, &row, &st);
            if (r != WL_OK) {
                char what[96];
                snprintf(what, sizeof what, "benchmarking %s with %zu terms", m->name, k);
                return cli_fail(s->ctx, r, what);
            }
            row.terms = st.terms;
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
                fprintf(table, "%-10s %6zu %9.3f %9.3f %9.3f %9.3f %12.4g %12.4g %12llu %8.2f %8.2f", row.method,
                        row.terms, row.frame_ms, row.transform_ms, row.select_ms, row.relight_ms, row.image_rel_l2,
                        row.lighting_rel_l2, (unsigned long long)row.nnz_touched,
                        (double)st.bytes_streamed * 1e-6, row.relight_gbps);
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
    const sweep_method_row *row = m->row;
    wl_relight_stats st;
    memset(&st, 0, sizeof st);
    st.size = sizeof st;
    sweep_point p;
    memset(&p, 0, sizeof p);
    wl_result r = row->prepare(s, row, k, &p);
    if (r == WL_OK) r = row->transform(s, &p);
    if (r == WL_OK && row->select) r = row->select(s, &p, 1);
    if (r == WL_OK) r = row->relight(s, &p, out, &st);
    row->release(&p);
    if (r != WL_OK) {
        char what[96];
        snprintf(what, sizeof what, "relighting with %zu terms of %s", k, m->name);
        return cli_fail(s->ctx, r, what);
    }
    *used = st.terms;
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
    cli_print_device(out, &dev);
    fprintf(out,
            "transport: %ux%u pixels, %zu rows, cube 6x%ux%u (%zu terms), %llu stored coefficients (%.2f%% of dense), "
            "%.1f MiB\n",
            info->width, info->height, info->rows, info->n, info->n, total, (unsigned long long)info->nnz,
            100.0 * (double)info->nnz / ((double)info->rows * (double)total), (double)info->bytes / (1 << 20));
    fprintf(out, "bandwidth: triad over 3 x 128 MiB, median of 10: %.2f GB/s\n", *gbps);
    return CLI_OK;
}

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
