/* Argument parsing, the device, progress and error printing shared by the relight subcommands. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"

int cli_fail(wl_context ctx, wl_result r, const char *what)
{
    const char *msg = wl_last_error_message(ctx);
    fprintf(stderr, "relight: %s: %s\n", what, (msg && *msg) ? msg : wl_result_name(r));
    return CLI_FAIL;
}

int cli_usage(const char *cmd, const char *usage, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "relight %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\nusage: %s\n", usage);
    va_end(ap);
    return CLI_USAGE;
}

int cli_parse_uint(const char *s, unsigned long long max, unsigned long long *out)
{
    if (!s || !*s || *s == '-') return -1;
    char *end = NULL;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end || v > max) return -1;
    *out = v;
    return 0;
}

int cli_parse_double(const char *s, double *out)
{
    if (!s || !*s) return -1;
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

int cli_parse_terms(const char *s, size_t total, size_t *out)
{
    size_t len = s ? strlen(s) : 0;
    if (len > 1 && s[len - 1] == '%') {
        char buf[64];
        if (len >= sizeof buf) return -1;
        memcpy(buf, s, len - 1);
        buf[len - 1] = 0;
        double p;
        if (cli_parse_double(buf, &p) || p < 0 || p > 100) return -1;
        *out = (size_t)llround(p / 100.0 * (double)total);
        return 0;
    }
    unsigned long long v;
    if (cli_parse_uint(s, (unsigned long long)SIZE_MAX, &v)) return -1;
    *out = (size_t)v;
    return 0;
}

int cli_value_arg(const cli_value_opt *opts, size_t count, int argc, char **argv, int *i)
{
    if (*i + 1 >= argc) return 0;
    for (size_t o = 0; o < count; o++)
        if (!strcmp(argv[*i], opts[o].name)) {
            *opts[o].value = argv[++*i];
            return 1;
        }
    return 0;
}

int cli_positional(const char *cmd, const char *usage, const char *arg, const char **slot, const char *what)
{
    if (arg[0] == '-' && arg[1]) return cli_usage(cmd, usage, "unknown option \"%s\" (or it needs a value)", arg);
    if (*slot) return cli_usage(cmd, usage, "more than one %s (\"%s\", \"%s\")", what, *slot, arg);
    *slot = arg;
    return CLI_OK;
}

int cli_fclose(FILE **f)
{
    int bad = fclose(*f) != 0;
    *f = NULL;
    return bad;
}

int cli_context(const char *device, wl_context *out)
{
    wl_context_options opts = WL_CONTEXT_OPTIONS_DEFAULT;
    opts.device = device;
    wl_result r = wl_context_create(&opts, out);
    if (r != WL_OK) return cli_fail(NULL, r, "opening the OpenCL device");
    return CLI_OK;
}

void cli_print_device(FILE *out, const wl_device_desc *dev)
{
    fprintf(out, "device: [%u] %s / %s (%s, %u compute units)\n", dev->index, dev->platform, dev->name,
            dev->version, dev->compute_units);
}

/* Prints the warnings that loading left in the report (the library itself never prints). */
void cli_env_warnings(const char *path, const wl_env_report *rep)
{
    if (rep->negative_clamped)
        fprintf(stderr, "relight: warning: %s: clamped %zu negative values to 0\n", path, rep->negative_clamped);
    if (rep->nonfinite_clamped)
        fprintf(stderr, "relight: warning: %s: replaced %zu NaN/Inf values (--clamp)\n", path, rep->nonfinite_clamped);
}

void cli_env_color(FILE *out, const wl_env_report *rep)
{
    const char *transfer = rep->transfer == WL_TRANSFER_SRGB ? "sRGB transfer decoded" : "linear";
    const float *c = rep->chromaticities;
    if (rep->has_chromaticities)
        fprintf(out, "colour: %s, chromaticities red %.4f %.4f, green %.4f %.4f, blue %.4f %.4f, "
                "white %.4f %.4f", transfer, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]);
    else
        fprintf(out, "colour: %s, no chromaticities", transfer);
    if (rep->color_conversion == WL_COLOR_NONE) {
        fprintf(out, " -> working space (Rec. 709 / D65) as stored\n");
        return;
    }
    const double *m = rep->color_matrix;
    fprintf(out, " -> Rec. 709 / D65 by %s, matrix [%.6f %.6f %.6f; %.6f %.6f %.6f; %.6f %.6f %.6f]\n",
            rep->color_conversion == WL_COLOR_XYZ ? "Mitsuba's XYZ to sRGB"
                                                   : "XYZ, no white-point adaptation (as Mitsuba 3)",
            m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
}

static volatile sig_atomic_t interrupted = 0;

static void on_signal(int sig)
{
    (void)sig;
    interrupted = 1;
}

int cli_interrupted(void) { return interrupted; }

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void fmt_time(double s, char *out, size_t cap)
{
    if (!(s >= 0) || s > 1e7) {
        snprintf(out, cap, "--");
        return;
    }
    unsigned long t = (unsigned long)(s + 0.5);
    if (t >= 3600)
        snprintf(out, cap, "%luh%02lum", t / 3600, t / 60 % 60);
    else
        snprintf(out, cap, "%lum%02lus", t / 60, t % 60);
}

void cli_progress_init(cli_progress *p)
{
    memset(p, 0, sizeof *p);
    p->tty = isatty(2);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

void cli_progress_precompute(cli_progress *p, wl_precompute_options *po)
{
    cli_progress_init(p);
    po->progress = cli_progress_cb;
    po->progress_user = p;
}

int cli_progress_cb(void *user, uint64_t done, uint64_t total)
{
    cli_progress *p = user;
    if (p->t0 == 0) {
        p->t0 = mono_s();
        p->first = done;
    }
    if (p->tty) {
        double el = mono_s() - p->t0, rate = el > 0 ? (double)(done - p->first) / el : 0;
        double frac = total ? (double)done / (double)total : 1.0;
        char eta[32], bar[31];
        fmt_time(rate > 0 ? (double)(total - done) / rate : -1, eta, sizeof eta);
        int fill = (int)(frac * 30);
        for (int i = 0; i < 30; i++) bar[i] = i < fill ? '#' : '.';
        bar[30] = 0;
        fprintf(stderr, "\r[%s] %5.1f%%  %llu/%llu rows  %.0f rows/s  ETA %s  ", bar, 100 * frac,
                (unsigned long long)done, (unsigned long long)total, rate, eta);
        fflush(stderr);
        p->drawn = 1;
    }
    return interrupted;
}

void cli_progress_end(cli_progress *p)
{
    if (p->drawn) fputc('\n', stderr);
    p->drawn = 0;
}

void cli_scene_notes(wl_scene scene)
{
    size_t n = wl_scene_note_count(scene);
    for (size_t i = 0; i < n; i++) fprintf(stderr, "relight: note: %s\n", wl_scene_note(scene, i));
}

wl_result cli_scene_load(wl_context ctx, const char *path, const cli_scene_args *sa, wl_scene *out)
{
    wl_scene_options so = WL_SCENE_OPTIONS_DEFAULT;
    so.defines = sa->defines;
    so.define_count = sa->define_count;
    wl_result r = wl_scene_load(ctx, path, &so, out);
    if (r == WL_OK) cli_scene_notes(*out);
    return r;
}

double cli_now(void) { return mono_s(); }

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double cli_median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double cli_image_rel_l2(const float *a, const float *ref, size_t count)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < count; i++) {
        double d = (double)a[i] - ref[i];
        num += d * d;
        den += (double)ref[i] * ref[i];
    }
    return den > 0 ? sqrt(num / den) : (num > 0 ? INFINITY : 0);
}

int cli_frame_inputs_open(wl_context ctx, const char *cmd, const char *wlt_path, const char *env_path,
                          cli_frame_inputs *f)
{
    return cli_frame_inputs_open_any(ctx, cmd, wlt_path, env_path, 0, f);
}

int cli_frame_inputs_open_any(wl_context ctx, const char *cmd, const char *wlt_path, const char *env_path,
                              int allow_vertex, cli_frame_inputs *f)
{
    memset(f, 0, sizeof *f);
    f->info.size = sizeof f->info;
    wl_result r;
    if ((r = wl_transport_load(ctx, wlt_path, &f->t)) != WL_OK || (r = wl_transport_get_info(f->t, &f->info)) != WL_OK)
        return cli_fail(ctx, r, "loading the transport");
    if (f->info.mode != WL_TRANSPORT_IMAGE && !allow_vertex) {
        fprintf(stderr, "relight %s: %s is a vertex-mode transport; only image-mode ones are relit into images\n",
                cmd, wlt_path);
        return CLI_FAIL;
    }
    return cli_frame_inputs_env(ctx, cmd, wlt_path, env_path, f);
}

int cli_frame_inputs_env(wl_context ctx, const char *cmd, const char *wlt_path, const char *env_path,
                         cli_frame_inputs *f)
{
    wl_result r;
    free(f->background);
    wl_cubemap_release(f->cube);
    wl_environment_release(f->env);
    f->background = NULL;
    f->cube = NULL;
    f->env = NULL;
    /* env_path, else the scene's envmap, else the constant environment the file records. */
    const char *envp = env_path ? env_path : f->info.envmap;
    int constant = (!envp || !*envp) && f->info.has_constant;
    if ((!envp || !*envp) && !constant) {
        fprintf(stderr, "relight %s: %s was precomputed without an envmap; give --env ENV\n", cmd, wlt_path);
        return CLI_FAIL;
    }
    int vertex = f->info.mode == WL_TRANSPORT_VERTEX; /* rows are vertices: no background */
    size_t pix = (size_t)f->info.width * f->info.height;
    if (!vertex && !(f->background = malloc(pix * 3 * sizeof *f->background))) {
        fprintf(stderr, "relight %s: out of memory\n", cmd);
        return CLI_FAIL;
    }
    char miss[4096];
    snprintf(miss, sizeof miss, "%s.miss", wlt_path);
    if (constant)
        r = wl_environment_constant(ctx, f->info.constant_radiance, &f->env);
    else
        r = wl_environment_load(ctx, envp, f->info.envmap_scale, f->info.envmap_to_world, &f->env);
    if (r != WL_OK) return cli_fail(ctx, r, "loading the environment");
    if ((r = wl_environment_cubemap(f->env, f->info.n, &f->cube)) != WL_OK ||
        (!vertex && (r = wl_background_from_misses(f->env, miss, f->info.width, f->info.height,
                                                   f->background)) != WL_OK))
        return cli_fail(ctx, r, "preparing the lighting");
    return CLI_OK;
}

void cli_frame_inputs_close(cli_frame_inputs *f)
{
    free(f->background);
    wl_cubemap_release(f->cube);
    wl_environment_release(f->env);
    wl_transport_release(f->t);
    memset(f, 0, sizeof *f);
}

int cli_scene_arg(const char *cmd, const char *usage, int argc, char **argv, int *i, cli_scene_args *s, int *rc)
{
    const char *arg = argv[*i];
    if (*i + 1 >= argc) return 0;
    const char *val = argv[*i + 1];
    unsigned long long v;
    if (!strcmp(arg, "--cube")) {
        if (cli_parse_uint(val, WL_CUBE_MAX, &v) || v == 0 || (v & (v - 1))) {
            *rc = cli_usage(cmd, usage, "--cube wants a power of two up to %d, not \"%s\"", WL_CUBE_MAX, val);
            return -1;
        }
        s->cube = (unsigned)v;
    } else if (!strcmp(arg, "--samples")) {
        if (cli_parse_uint(val, WL_MAX_SAMPLES, &v) || v == 0) {
            *rc = cli_usage(cmd, usage, "--samples wants 1 to %d, not \"%s\"", WL_MAX_SAMPLES, val);
            return -1;
        }
        s->samples = (unsigned)v;
    } else if (!strcmp(arg, "--aa-max")) {
        if (cli_parse_uint(val, WL_MAX_SAMPLES, &v) || v < 2) {
            *rc = cli_usage(cmd, usage, "--aa-max wants 2 to %d, not \"%s\"", WL_MAX_SAMPLES, val);
            return -1;
        }
        s->aa_max = (unsigned)v;
    } else if (!strcmp(arg, "--aa-tolerance")) {
        char *end;
        double t = strtod(val, &end);
        if (end == val || *end || !(t >= 0 && t < 1e30)) {
            *rc = cli_usage(cmd, usage, "--aa-tolerance wants a number >= 0, not \"%s\"", val);
            return -1;
        }
        s->aa_tolerance = t;
        s->aa_tolerance_set = 1;
    } else if (!strcmp(arg, "--threads")) {
        if (cli_parse_uint(val, 64, &v) || v == 0) {
            *rc = cli_usage(cmd, usage, "--threads wants 1 to 64, not \"%s\"", val);
            return -1;
        }
        s->threads = (unsigned)v;
    } else if (!strcmp(arg, "-D")) {
        const char *eq = strchr(val, '=');
        if (!eq || eq == val || s->define_count == CLI_MAX_DEFINES) {
            *rc = cli_usage(cmd, usage, "-D wants name=value, not \"%s\"", val);
            return -1;
        }
        char *copy = strdup(val);
        if (!copy) {
            *rc = CLI_FAIL;
            return -1;
        }
        copy[eq - val] = 0; /* one allocation holds "name\0value" */
        s->defines[s->define_count].name = copy;
        s->defines[s->define_count].value = copy + (eq - val) + 1;
        s->define_count++;
    } else {
        return 0;
    }
    (*i)++;
    return 1;
}

void cli_scene_args_free(cli_scene_args *s)
{
    for (size_t i = 0; i < s->define_count; i++) free((char *)s->defines[i].name);
    s->define_count = 0;
}
