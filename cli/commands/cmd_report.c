/* relight report: speed against error of every method (wavelets by magnitude, transport and area,
 * linear wavelets, SH) under several environments, as a self-contained folder: per environment the
 * sweep of cli/bench_sweep.c as CSV, the brute-force reference (with --scene), the images at k
 * terms, then tools/report.py draws the plots and writes report.md. The folder is built as
 * DIR.partial and renamed to DIR only when complete, so DIR is never half a report. */
#define _POSIX_C_SOURCE 200809L
#define _XOPEN_SOURCE 700
#include <dirent.h>
#include <errno.h>
#include <ftw.h>
#include <math.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "bench_sweep.h"

extern char **environ;

#ifndef WL_PYTHON_DEFAULT
#define WL_PYTHON_DEFAULT ""
#endif
#ifndef WL_REPORT_SCRIPT_SOURCE
#define WL_REPORT_SCRIPT_SOURCE ""
#endif

static const char *USAGE =
    "relight report T.wlt --env ENV [ENV...] -o DIR [--scene SCENE.xml [-D name=value ...]]\n"
    "       [--terms K,K,...|all] [--sh-terms K,...] [--select M,M,...] [--k 100] [--reps R]\n"
    "       [--threads T] [--preamble FILE.md] [--device SEL]";

#define REPORT_MAX_ENVS 32
#define MARKER "relight-report.partial"

/* The methods the image grid shows, in its order (those the plan has). */
static const char *const GRID_METHODS[] = {"magnitude", "transport", "sh", "linear"};

typedef struct report_image {
    char method[16];
    size_t terms;
    char png[192], npy[192];
} report_image;

typedef struct report_env {
    const char *path;
    char stem[128];
    double exposure;
    report_image images[8];
    size_t image_count;
} report_env;

/* ---- Files ------------------------------------------------------------------------------- */

static int is_dir(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int exists(const char *p)
{
    struct stat st;
    return lstat(p, &st) == 0;
}

static int rm_entry(const char *p, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(p);
}

/* Removes a folder this command made (or a report it replaces) with everything in it. */
static int rm_tree(const char *p) { return nftw(p, rm_entry, 16, FTW_DEPTH | FTW_PHYS); }

static int dir_is_empty(const char *p)
{
    DIR *d = opendir(p);
    if (!d) return 0;
    int empty = 1;
    for (struct dirent *e; empty && (e = readdir(d));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) empty = 0;
    closedir(d);
    return empty;
}

/* Joins dir and name into out; 0 when it does not fit. */
static int join(char *out, size_t cap, const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    if (a + 1 + b >= cap) return 0;
    memcpy(out, dir, a);
    out[a] = '/';
    memcpy(out + a + 1, name, b + 1);
    return 1;
}

/* Writes an RGB float image as a NumPy .npy array (H, W, 3) of float32, for the plotting script. */
static int write_npy(const char *path, const float *rgb, unsigned w, unsigned h)
{
    const uint16_t one = 1;
    int little = *(const unsigned char *)&one == 1;
    char dict[128];
    int len = snprintf(dict, sizeof dict, "{'descr': '%sf4', 'fortran_order': False, 'shape': (%u, %u, 3), }",
                       little ? "<" : ">", h, w);
    /* magic (6) + version (2) + header length (2) + dict + spaces + '\n', a multiple of 64 */
    size_t pad = 64 - (10 + (size_t)len + 1) % 64;
    if (pad == 64) pad = 0;
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    uint16_t hl = (uint16_t)((size_t)len + pad + 1);
    unsigned char head[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)(hl & 0xff),
                              (unsigned char)(hl >> 8)};
    int ok = fwrite(head, 1, 10, f) == 10 && fwrite(dict, 1, (size_t)len, f) == (size_t)len;
    for (size_t i = 0; ok && i < pad; i++) ok = fputc(' ', f) != EOF;
    ok = ok && fputc('\n', f) != EOF;
    size_t count = (size_t)w * h * 3;
    ok = ok && fwrite(rgb, sizeof *rgb, count, f) == count;
    return (fclose(f) == 0 && ok) ? 0 : -1;
}

/* ---- JSON -------------------------------------------------------------------------------- */

static void json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)(s ? s : ""); *p; p++) {
        if (*p == '"' || *p == '\\') fprintf(f, "\\%c", *p);
        else if (*p == '\n') fputs("\\n", f);
        else if (*p < 0x20) fprintf(f, "\\u%04x", *p);
        else fputc(*p, f);
    }
    fputc('"', f);
}

/* "relight " and the arguments as a shell would take them back, quoted where they need it. */
static void shell_words(int argc, char **argv, char *buf, size_t cap)
{
    size_t at = (size_t)snprintf(buf, cap, "relight");
    for (int i = 0; i < argc && at + 4 < cap; i++) {
        const char *a = argv[i];
        int plain = *a != 0;
        for (const char *p = a; *p; p++)
            if (!strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=,:+%@", *p)) plain = 0;
        buf[at++] = ' ';
        if (!plain) buf[at++] = '\'';
        for (const char *p = a; *p && at + 6 < cap; p++) {
            if (*p == '\'' && !plain) {
                memcpy(buf + at, "'\\''", 4);
                at += 4;
            } else {
                buf[at++] = *p;
            }
        }
        if (!plain) buf[at++] = '\'';
        buf[at] = 0;
    }
}

/* ---- The scene's reference ---------------------------------------------------------------- */

/* The camera ray of the precompute's camera as the .wlt stores it (wl_scene_camera_ray's model). */
static void wlt_camera_ray(const wl_transport_info *in, double px, double py, double o[3], double d[3])
{
    double aspect = (double)in->width / (double)in->height, t = tan(0.5 * in->fov_x_degrees * M_PI / 180.0);
    double sx = px / in->width + in->principal_offset[0], sy = py / in->height + in->principal_offset[1];
    double c[3] = {(1.0 - 2.0 * sx) * t, (1.0 - 2.0 * sy) * t / aspect, 1.0};
    double len = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    for (int k = 0; k < 3; k++) c[k] /= len;
    const double *m = in->camera_to_world;
    for (int r = 0; r < 3; r++) d[r] = m[4 * r] * c[0] + m[4 * r + 1] * c[1] + m[4 * r + 2] * c[2];
    for (int r = 0; r < 3; r++) o[r] = m[4 * r + 3] + d[r] * in->near_clip / c[2];
}

/* Refuses a scene whose film or camera is not the one the transport was precomputed with: the
 * film size, and the camera rays through the centre and the four corners. */
static int check_scene(const char *scene_path, wl_scene scene, const char *wlt_path, const wl_transport_info *info)
{
    wl_scene_info si;
    memset(&si, 0, sizeof si);
    si.size = sizeof si;
    if (wl_scene_get_info(scene, &si) != WL_OK) return -1;
    if (si.width != info->width || si.height != info->height) {
        fprintf(stderr, "relight report: %s has a %ux%u film, %s was precomputed at %ux%u (check -D)\n", scene_path,
                si.width, si.height, wlt_path, info->width, info->height);
        return -1;
    }
    const double pos[5][2] = {{0.5, 0.5}, {0, 0}, {1, 0}, {0, 1}, {1, 1}};
    double scale = 1;
    for (int r = 0; r < 3; r++) scale = fmax(scale, fabs(info->camera_to_world[4 * r + 3]));
    for (int p = 0; p < 5; p++) {
        double px = pos[p][0] * info->width, py = pos[p][1] * info->height, o1[3], d1[3], o2[3], d2[3];
        if (wl_scene_camera_ray(scene, px, py, o1, d1) != WL_OK) return -1;
        wlt_camera_ray(info, px, py, o2, d2);
        for (int k = 0; k < 3; k++)
            if (fabs(d1[k] - d2[k]) > 1e-9 || fabs(o1[k] - o2[k]) > 1e-9 * scale) {
                fprintf(stderr,
                        "relight report: the camera of %s is not the one %s was precomputed with (the rays through "
                        "film point (%g, %g) differ); check the scene and its -D values\n",
                        scene_path, wlt_path, px, py);
                return -1;
            }
    }
    return 0;
}

/* Exposure (in stops, for wl_image_write) that puts the 99th percentile of the image's luminance
 * at 0.8, in quarter stops; 0 for a black image. */
static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double auto_exposure(const float *rgb, size_t pixels)
{
    double *y = malloc((pixels ? pixels : 1) * sizeof *y);
    if (!y) return 0;
    for (size_t p = 0; p < pixels; p++)
        y[p] = 0.2126 * rgb[3 * p] + 0.7152 * rgb[3 * p + 1] + 0.0722 * rgb[3 * p + 2];
    qsort(y, pixels, sizeof *y, cmp_double);
    double p99 = pixels ? y[(size_t)(0.99 * (double)(pixels - 1))] : 0;
    free(y);
    if (!(p99 > 0) || !isfinite(p99)) return 0;
    return floor(4.0 * log2(0.8 / p99) + 0.5) / 4.0;
}

/* ---- Python ------------------------------------------------------------------------------ */

static const char *python_path(void)
{
    const char *p = getenv("WAVELIGHT_PYTHON");
    if (p && *p) return p;
    if (*WL_PYTHON_DEFAULT) return WL_PYTHON_DEFAULT;
    return "python3";
}

/* tools/report.py installed beside the binary (PREFIX/share/wavelight), else in the source tree
 * the binary was configured from. */
static int script_path(char *out, size_t cap)
{
    char exe[4096];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        exe[n] = 0;
        char *slash = strrchr(exe, '/');
        if (slash) {
            *slash = 0;
            snprintf(out, cap, "%s/../share/wavelight/report.py", exe);
            if (access(out, R_OK) == 0) return 0;
        }
    }
    snprintf(out, cap, "%s", WL_REPORT_SCRIPT_SOURCE);
    return *out && access(out, R_OK) == 0 ? 0 : -1;
}

/* Runs PYTHON SCRIPT ARG; returns the exit status, or -1 when it could not start. */
static int run_python(const char *python, const char *script, const char *arg)
{
    char *argv[] = {(char *)python, (char *)script, (char *)arg, NULL};
    pid_t pid;
    fflush(stdout);
    fflush(stderr);
    int err = posix_spawnp(&pid, python, NULL, NULL, argv, environ);
    if (err) {
        errno = err;
        return -1;
    }
    int status;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) return -1;
    if (WIFEXITED(status)) return WEXITSTATUS(status) == 127 ? -1 : WEXITSTATUS(status);
    return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

/* ---- The command -------------------------------------------------------------------------- */

typedef struct report_args {
    const char *wlt, *out, *scene, *terms, *sh_terms, *select, *device, *preamble;
    const char *envs[REPORT_MAX_ENVS];
    size_t env_count;
    unsigned long long k, reps;
    cli_scene_args sa;
} report_args;

static int parse(int argc, char **argv, report_args *a)
{
    int rc = CLI_OK;
    const cli_value_opt values[] = {{"-o", &a->out},           {"--scene", &a->scene},   {"--terms", &a->terms},
                                    {"--sh-terms", &a->sh_terms}, {"--select", &a->select}, {"--device", &a->device},
                                    {"--preamble", &a->preamble}};
    for (int i = 1; i < argc; i++) {
        const char *s = argv[i];
        int has = i + 1 < argc;
        int took = cli_scene_arg("report", USAGE, argc, argv, &i, &a->sa, &rc);
        if (took < 0) return rc;
        if (took || cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(s, "--help")) {
            printf("usage: %s\n"
                   "Sweeps every method (wavelets by magnitude, transport and area; linear wavelets; SH when\n"
                   "T.wlt.sh exists) over --terms (SH over --sh-terms) under each ENV, with --reps timed\n"
                   "frames per point, and writes DIR/report.md: image and lighting error against terms,\n"
                   "frame time against image error (the Pareto front), the images at --k terms with error\n"
                   "maps, every number, the machine and the device. --scene (the precompute's scene, with\n"
                   "the same -D values) adds the brute-force reference of each ENV; without it the images\n"
                   "are compared with --terms all. Python with numpy and matplotlib draws the plots:\n"
                   "$WAVELIGHT_PYTHON, else %s. --preamble puts a Markdown file at the top.\n"
                   "Defaults: --terms 5,10,20,50,100,200,500,1000,2000,all, --sh-terms 9,25,49,100,225,400 (up\n"
                   "to what T.wlt.sh stores), --k 100, --reps 10.\n",
                   USAGE, *WL_PYTHON_DEFAULT ? WL_PYTHON_DEFAULT : "python3");
            return -1;
        } else if (!strcmp(s, "--env") && has) {
            while (i + 1 < argc && argv[i + 1][0] != '-') {
                if (a->env_count == REPORT_MAX_ENVS)
                    return cli_usage("report", USAGE, "more than %d environments", REPORT_MAX_ENVS);
                a->envs[a->env_count++] = argv[++i];
            }
        } else if (!strcmp(s, "--k") && has) {
            if (cli_parse_uint(argv[++i], 1u << 30, &a->k) || a->k == 0)
                return cli_usage("report", USAGE, "--k wants a positive number of terms, not \"%s\"", argv[i]);
        } else if (!strcmp(s, "--reps") && has) {
            if (cli_parse_uint(argv[++i], 10000, &a->reps) || a->reps == 0)
                return cli_usage("report", USAGE, "--reps wants 1 to 10000, not \"%s\"", argv[i]);
        } else if (s[0] == '-') return cli_usage("report", USAGE, "unknown option \"%s\" (or it needs a value)", s);
        else if (a->wlt) return cli_usage("report", USAGE, "more than one transport (\"%s\", \"%s\")", a->wlt, s);
        else a->wlt = s;
    }
    if (!a->wlt) return cli_usage("report", USAGE, "no transport file given");
    if (!a->out) return cli_usage("report", USAGE, "-o DIR is required");
    if (a->sa.cube || a->sa.samples)
        return cli_usage("report", USAGE, "--cube and --samples come from the transport file; leave them out");
    if (a->sa.define_count && !a->scene) return cli_usage("report", USAGE, "-D applies to --scene; give the scene");
    if (a->preamble && access(a->preamble, R_OK) != 0) {
        fprintf(stderr, "relight report: cannot read --preamble %s: %s\n", a->preamble, strerror(errno));
        return CLI_FAIL;
    }
    return CLI_OK;
}

/* Makes DIR.partial afresh (refusing a folder that this command did not make) and checks that DIR
 * is absent, empty or an earlier report. */
static int prepare_dirs(const char *out, const char *partial)
{
    char probe[4200];
    if (exists(out)) {
        if (!is_dir(out)) {
            fprintf(stderr, "relight report: -o %s exists and is not a folder\n", out);
            return CLI_FAIL;
        }
        if (!join(probe, sizeof probe, out, "report.md") || (!exists(probe) && !dir_is_empty(out))) {
            fprintf(stderr, "relight report: -o %s is a folder that holds no report.md; it would be replaced, "
                            "so name an empty or new folder\n", out);
            return CLI_FAIL;
        }
    }
    if (exists(partial)) {
        if (!join(probe, sizeof probe, partial, MARKER) || !exists(probe)) {
            fprintf(stderr, "relight report: %s exists and was not made by relight report; remove it\n", partial);
            return CLI_FAIL;
        }
        if (rm_tree(partial) != 0) {
            fprintf(stderr, "relight report: cannot remove the earlier %s: %s\n", partial, strerror(errno));
            return CLI_FAIL;
        }
    }
    FILE *m = NULL;
    if (mkdir(partial, 0777) != 0 || !join(probe, sizeof probe, partial, MARKER) || !(m = fopen(probe, "w"))) {
        fprintf(stderr, "relight report: cannot make %s: %s\n", partial, strerror(errno));
        return CLI_FAIL;
    }
    fputs("relight report writes here; the folder is renamed when the report is complete.\n", m);
    fclose(m);
    return CLI_OK;
}

/* Renames the finished DIR.partial over DIR (an earlier report there is removed). */
static int publish(const char *out, const char *partial)
{
    char old[4200], marker[4200];
    join(marker, sizeof marker, partial, MARKER);
    remove(marker);
    if (exists(out)) {
        snprintf(old, sizeof old, "%s.old-%ld", out, (long)getpid());
        if (rename(out, old) != 0) {
            fprintf(stderr, "relight report: cannot move the earlier %s aside: %s\n", out, strerror(errno));
            return CLI_FAIL;
        }
        if (rename(partial, out) != 0) {
            fprintf(stderr, "relight report: cannot rename %s to %s: %s\n", partial, out, strerror(errno));
            rename(old, out);
            return CLI_FAIL;
        }
        rm_tree(old);
        return CLI_OK;
    }
    if (rename(partial, out) != 0) {
        fprintf(stderr, "relight report: cannot rename %s to %s: %s\n", partial, out, strerror(errno));
        return CLI_FAIL;
    }
    return CLI_OK;
}

/* A file-name stem for the environment ("sunset" for data/hdri/sunset.exr), unique in the report. */
static void env_stem(report_env *envs, size_t i)
{
    const char *base = sweep_base_name(envs[i].path);
    const char *dot = strrchr(base, '.');
    size_t len = dot && dot != base ? (size_t)(dot - base) : strlen(base);
    if (len > 100) len = 100;
    char s[128];
    for (size_t c = 0; c < len; c++) {
        char ch = base[c];
        s[c] = (ch == ',' || ch == '"' || ch == '\'' || ch == ' ' || ch == '/' || ch == '\\') ? '_' : ch;
    }
    s[len] = 0;
    snprintf(envs[i].stem, sizeof envs[i].stem, "%s", s);
    for (unsigned n = 2;; n++) {
        int clash = 0;
        for (size_t j = 0; j < i; j++) clash |= !strcmp(envs[j].stem, envs[i].stem);
        if (!clash) return;
        snprintf(envs[i].stem, sizeof envs[i].stem, "%.100s-%u", s, n);
    }
}

static void write_meta(FILE *f, const report_args *a, const char *command, const cli_frame_inputs *fi,
                       size_t sh_stored, const wl_device_desc *dev, double gbps, unsigned S, int with_ref,
                       const sweep_plan *plan, const report_env *envs, size_t env_count)
{
    const wl_transport_info *in = &fi->info;
    fprintf(f, "{\n  \"command\": ");
    json_str(f, command);
    fprintf(f, ",\n  \"transport\": {\"path\": ");
    json_str(f, a->wlt);
    fprintf(f, ", \"width\": %u, \"height\": %u, \"cube\": %u, \"terms\": %zu, \"rows\": %zu, \"nnz\": %llu, "
               "\"bytes\": %llu, \"threshold\": %.6g, \"sh_terms\": %zu, \"samples\": %u},\n",
            in->width, in->height, in->n, 6 * (size_t)in->n * in->n, in->rows, (unsigned long long)in->nnz,
            (unsigned long long)in->bytes, in->threshold, sh_stored, S);
    fprintf(f, "  \"scene\": ");
    if (a->scene) json_str(f, a->scene);
    else fputs("null", f);
    fprintf(f, ",\n  \"defines\": [");
    for (size_t i = 0; i < a->sa.define_count; i++) {
        char d[1024];
        snprintf(d, sizeof d, "%s=%s", a->sa.defines[i].name, a->sa.defines[i].value);
        fputs(i ? ", " : "", f);
        json_str(f, d);
    }
    fprintf(f, "],\n  \"device\": {\"index\": %u, \"platform\": ", dev->index);
    json_str(f, dev->platform);
    fputs(", \"name\": ", f);
    json_str(f, dev->name);
    fputs(", \"version\": ", f);
    json_str(f, dev->version);
    fprintf(f, ", \"compute_units\": %u, \"triad_gbps\": %.3f},\n", dev->compute_units, gbps);
    fprintf(f, "  \"reps\": %u, \"k\": %llu, \"reference\": \"%s\",\n  \"methods\": [", plan->reps, a->k,
            with_ref ? "brute force" : "all terms");
    for (size_t m = 0; m < plan->method_count; m++) {
        fputs(m ? ", " : "", f);
        json_str(f, plan->methods[m].name);
    }
    fputs("],\n  \"preamble\": ", f);
    if (a->preamble) json_str(f, a->preamble);
    else fputs("null", f);
    fputs(",\n  \"envs\": [\n", f);
    for (size_t e = 0; e < env_count; e++) {
        const report_env *v = &envs[e];
        fputs("    {\"path\": ", f);
        json_str(f, v->path);
        fputs(", \"name\": ", f);
        json_str(f, sweep_base_name(v->path));
        fputs(", \"stem\": ", f);
        json_str(f, v->stem);
        fprintf(f, ", \"exposure\": %.2f, \"images\": [", v->exposure);
        for (size_t i = 0; i < v->image_count; i++) {
            const report_image *im = &v->images[i];
            fprintf(f, "%s\n      {\"method\": \"%s\", \"terms\": %zu, \"png\": ", i ? "," : "", im->method, im->terms);
            json_str(f, im->png);
            fputs(", \"npy\": ", f);
            json_str(f, im->npy);
            fputc('}', f);
        }
        fprintf(f, "]}%s\n", e + 1 < env_count ? "," : "");
    }
    fputs("  ]\n}\n", f);
}

/* Writes one image of the grid: PNG (tone-mapped by wl_image_write, the env's exposure) and .npy. */
static int save_image(wl_context ctx, const char *dir, report_env *v, const char *method, size_t terms,
                      const float *rgb, const wl_transport_info *info)
{
    report_image *im = &v->images[v->image_count];
    snprintf(im->method, sizeof im->method, "%s", method);
    im->terms = terms;
    if (!strcmp(method, "reference") || !strcmp(method, "all")) {
        snprintf(im->png, sizeof im->png, "%s-%s.png", v->stem, method);
        snprintf(im->npy, sizeof im->npy, "%s-%s.npy", v->stem, method);
    } else {
        snprintf(im->png, sizeof im->png, "%s-%s-%zu.png", v->stem, method, terms);
        snprintf(im->npy, sizeof im->npy, "%s-%s-%zu.npy", v->stem, method, terms);
    }
    char p[4200];
    wl_result r;
    if (!join(p, sizeof p, dir, im->png) ||
        (r = wl_image_write(ctx, p, rgb, info->width, info->height, (float)v->exposure)) != WL_OK)
        return cli_fail(ctx, WL_ERROR_IO, "writing the report's images");
    if (!join(p, sizeof p, dir, im->npy) || write_npy(p, rgb, info->width, info->height) != 0) {
        fprintf(stderr, "relight report: cannot write %s: %s\n", p, strerror(errno));
        return CLI_FAIL;
    }
    v->image_count++;
    return CLI_OK;
}

int cmd_report(int argc, char **argv)
{
    report_args a;
    memset(&a, 0, sizeof a);
    a.terms = "5,10,20,50,100,200,500,1000,2000,all";
    a.k = 100;
    a.reps = 10;
    int rc = parse(argc, argv, &a);
    if (rc != CLI_OK) {
        cli_scene_args_free(&a.sa);
        return rc < 0 ? CLI_OK : rc;
    }
    rc = CLI_FAIL;
    char partial[4200], miss_path[4200], path[4200], command[8192], script[4200];
    snprintf(partial, sizeof partial, "%s.partial", a.out);
    snprintf(miss_path, sizeof miss_path, "%s.miss", a.wlt);
    shell_words(argc, argv, command, sizeof command);
    const char *python = python_path();
    int have_script = script_path(script, sizeof script) == 0;

    report_env envs[REPORT_MAX_ENVS];
    memset(envs, 0, sizeof envs);
    size_t env_count = a.env_count ? a.env_count : 1;
    wl_context ctx = NULL;
    cli_frame_inputs fi;
    memset(&fi, 0, sizeof fi);
    sweep_state sw;
    memset(&sw, 0, sizeof sw);
    sweep_files files;
    memset(&files, 0, sizeof files);
    wl_scene scene = NULL;
    float *ref = NULL, *img = NULL;
    FILE *csv = NULL;
    unsigned S = 0;
    int adaptive = 0;
    double aa_tolerance = -1.0;
    if (!have_script) {
        fprintf(stderr, "relight report: cannot find report.py (looked beside the binary in ../share/wavelight and "
                        "at \"%s\")\n", WL_REPORT_SCRIPT_SOURCE);
        goto done;
    }
    /* Python is needed only at the end; asking now saves a long sweep from a surprise. */
    int python_st = run_python(python, script, "--check"), python_ok = python_st == 0;
    int python_errno = errno;
    if (!python_ok)
        fprintf(stderr, "relight report: \"%s\" cannot run %s (Python with numpy and matplotlib; set "
                        "WAVELIGHT_PYTHON): the sweep runs, but only its CSVs and images will be kept, in %s\n",
                python, script, partial);
    if (cli_context(a.device, &ctx) != CLI_OK) goto done;
    if (cli_frame_inputs_open(ctx, "report", a.wlt, a.envs[0], &fi) != CLI_OK) goto done;
    const wl_transport_info *info = &fi.info;
    size_t pixels = (size_t)info->width * info->height, total = 6 * (size_t)info->n * info->n;
    if (sweep_files_open(ctx, a.wlt, a.select, &files) != CLI_OK) goto done;
    sweep_plan plan;
    if ((rc = sweep_plan_parse("report", a.select, a.terms, a.sh_terms, total, &files, (unsigned)a.reps,
                               &plan)) != CLI_OK)
        goto done;
    rc = CLI_FAIL;
    for (size_t e = 0; e < env_count; e++) {
        envs[e].path = a.env_count ? a.envs[e] : (*info->envmap ? info->envmap : "scene-environment");
        env_stem(envs, e);
    }

    if (a.scene) {
        wl_miss_info mi = {.size = sizeof mi};
        if (wl_miss_info_read(ctx, miss_path, &mi) != WL_OK) {
            fprintf(stderr, "relight report: cannot read the samples per pixel (the precompute writes "
                            "them beside the .wlt): %s\n", wl_last_error_message(ctx));
            goto done;
        }
        S = mi.samples;
        adaptive = mi.adaptive;
        aa_tolerance = mi.aa_tolerance;
        if (mi.job_hash != info->job_hash) {
            fprintf(stderr, "relight report: %s belongs to another precompute than %s\n", miss_path, a.wlt);
            goto done;
        }
        wl_result r = cli_scene_load(ctx, a.scene, &a.sa, &scene);
        if (r != WL_OK) {
            cli_fail(ctx, r, "loading the scene");
            goto done;
        }
        if (check_scene(a.scene, scene, a.wlt, info) != 0) goto done;
    }
    if (prepare_dirs(a.out, partial) != CLI_OK) goto done;
    if (!(ref = malloc(pixels * 3 * sizeof *ref)) || !(img = malloc(pixels * 3 * sizeof *img))) {
        fprintf(stderr, "relight report: out of memory\n");
        goto done;
    }
    printf("relight report\ncommand: %s\n", command);
    wl_device_desc dev;
    double gbps = 0;
    if (wl_context_device(ctx, &dev) != WL_OK || sweep_print_setup(ctx, &fi, stdout, &gbps) != CLI_OK) goto done;
    if (sweep_open(ctx, &fi, &files, (unsigned)a.reps, &sw) != CLI_OK) goto done;
    sw.triad_gbps = gbps;

    for (size_t e = 0; e < env_count; e++) {
        report_env *v = &envs[e];
        if (e > 0 && cli_frame_inputs_env(ctx, "report", a.wlt, v->path, &fi) != CLI_OK) goto done;
        if (sweep_set_env(&sw) != CLI_OK) goto done;
        printf("\n== %s\n", v->path);
        if (scene) {
            wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
            ro.cube = info->n;
            ro.samples = adaptive ? 0 : S; /* the precompute's pattern, as its .miss records it */
            ro.aa_max = adaptive ? S : 0;
            ro.aa_tolerance = adaptive ? aa_tolerance : -1.0;
            ro.env = fi.env;
            ro.lighting = fi.cube; /* the very cubemap the relighting uses */
            if (a.sa.threads) ro.threads = a.sa.threads;
            double t0 = cli_now();
            wl_result r = wl_reference_render(scene, &ro, ref);
            if (r != WL_OK) {
                cli_fail(ctx, r, "the reference");
                goto done;
            }
            if (adaptive)
                printf("reference: %ux%u, cube %u, adaptive samples (%ux%u grid, tolerance %g), %.1f s\n",
                       info->width, info->height, info->n, S, S, aa_tolerance, cli_now() - t0);
            else
                printf("reference: %ux%u, cube %u, %u samples/pixel, %.1f s\n", info->width, info->height,
                       info->n, S * S, cli_now() - t0);
        } else {
            memcpy(ref, sw.all, pixels * 3 * sizeof *ref);
        }
        if (!join(path, sizeof path, partial, v->stem) || strlen(path) + 5 >= sizeof path) goto done;
        strcat(path, ".csv");
        if (!(csv = fopen(path, "w"))) {
            fprintf(stderr, "relight report: cannot write %s: %s\n", path, strerror(errno));
            goto done;
        }
        fputs(SWEEP_CSV_HEADER, csv);
        if (sweep_run(&sw, &plan, sweep_base_name(v->path), scene ? ref : NULL, stdout, csv) != CLI_OK) goto done;
        if (cli_fclose(&csv) != 0) {
            fprintf(stderr, "relight report: cannot write %s\n", path);
            goto done;
        }

        v->exposure = auto_exposure(ref, pixels);
        if (save_image(ctx, partial, v, scene ? "reference" : "all", scene ? 0 : total, ref, info) != CLI_OK)
            goto done;
        for (size_t g = 0; g < sizeof GRID_METHODS / sizeof GRID_METHODS[0]; g++)
            for (size_t m = 0; m < plan.method_count; m++) {
                if (strcmp(plan.methods[m].name, GRID_METHODS[g])) continue;
                size_t used = 0;
                if (sweep_frame(&sw, &plan.methods[m], (size_t)a.k, img, &used) != CLI_OK ||
                    save_image(ctx, partial, v, plan.methods[m].name, used, img, info) != CLI_OK)
                    goto done;
            }
    }

    if (!join(path, sizeof path, partial, "meta.json") || !(csv = fopen(path, "w"))) {
        fprintf(stderr, "relight report: cannot write %s/meta.json\n", partial);
        goto done;
    }
    write_meta(csv, &a, command, &fi, sweep_file_terms(&files, SWEEP_FILE_SH), &dev, gbps, S, scene != NULL, &plan,
               envs, env_count);
    if (cli_fclose(&csv) != 0) {
        fprintf(stderr, "relight report: cannot write %s\n", path);
        goto done;
    }

    printf("\nplotting: %s %s %s\n", python, script, partial);
    int st = python_ok ? run_python(python, script, partial) : python_st;
    if (python_ok) python_errno = errno;
    if (st != 0) {
        if (st == 3)
            fprintf(stderr, "relight report: Python \"%s\" lacks numpy or matplotlib; set WAVELIGHT_PYTHON to a "
                            "Python with both (tools/setup.sh makes .venv)\n", python);
        else if (st < 0)
            fprintf(stderr, "relight report: cannot run Python \"%s\" (%s); set WAVELIGHT_PYTHON to a Python with "
                            "numpy and matplotlib (tools/setup.sh makes .venv)\n", python, strerror(python_errno));
        else
            fprintf(stderr, "relight report: %s %s failed (exit %d)\n", python, script, st);
        fprintf(stderr, "relight report: no report; the CSVs and images are in %s (%s %s %s writes report.md "
                        "there)\n", partial, python, script, partial);
        goto done;
    }
    /* The arrays were for the error maps only. */
    for (size_t e = 0; e < env_count; e++)
        for (size_t i = 0; i < envs[e].image_count; i++)
            if (join(path, sizeof path, partial, envs[e].images[i].npy)) remove(path);
    if (!join(path, sizeof path, partial, "report.md") || !exists(path)) {
        fprintf(stderr, "relight report: %s wrote no report.md\n", script);
        goto done;
    }
    if (publish(a.out, partial) != CLI_OK) goto done;
    printf("wrote %s/report.md\n", a.out);
    rc = CLI_OK;
done:
    if (csv) fclose(csv);
    free(ref);
    free(img);
    sweep_close(&sw);
    sweep_files_close(&files);
    wl_scene_release(scene);
    cli_frame_inputs_close(&fi);
    wl_context_release(ctx);
    cli_scene_args_free(&a.sa);
    return rc;
}
