/* Shared by the relight subcommands: argument helpers, the device, progress and error reporting.
 * Each subcommand lives in cli/commands/cmd_<name>.c and has the signature of wl_cmd_fn. */
#ifndef RELIGHT_CLI_H
#define RELIGHT_CLI_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "wavelight.h"

typedef int (*wl_cmd_fn)(int argc, char **argv);

/* Exit codes: 0 success, 1 runtime failure (bad file, device error), 2 usage error. */
enum { CLI_OK = 0, CLI_FAIL = 1, CLI_USAGE = 2 };

/* Prints "relight: <what>: <message of ctx>" to stderr and returns CLI_FAIL. */
int cli_fail(wl_context ctx, wl_result r, const char *what);
/* Prints "relight <cmd>: <message>" and the usage hint to stderr, returns CLI_USAGE. */
int cli_usage(const char *cmd, const char *usage, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Parses an unsigned integer; returns 0 on success. */
int cli_parse_uint(const char *s, unsigned long long max, unsigned long long *out);
int cli_parse_double(const char *s, double *out);
/* Terms: "K" (a count) or "P%" (a percentage of total), rounded to nearest, at least 0. */
int cli_parse_terms(const char *s, size_t total, size_t *out);
/* An option that takes one value, kept as given: {"--env", &env_path}. */
typedef struct cli_value_opt {
    const char *name;
    const char **value;
} cli_value_opt;
#define CLI_COUNT(a) (sizeof(a) / sizeof((a)[0]))
/* Takes argv[*i] and its value if it is one of the count opts and a value follows (advancing *i
 * past the value) and returns 1; returns 0 otherwise (without a value it is the caller's unknown
 * argument). */
int cli_value_arg(const cli_value_opt *opts, size_t count, int argc, char **argv, int *i);
/* The end of an argument loop with one positional argument (what: "scene", "input"): an option
 * nobody took is an error, so is a second positional; else *slot takes arg. CLI_OK or CLI_USAGE
 * after printing why. */
int cli_positional(const char *cmd, const char *usage, const char *arg, const char **slot, const char *what);

/* Closes *f and sets it to NULL; nonzero when the close failed (what was written may be lost). */
int cli_fclose(FILE **f);

/* Creates the context for --device (NULL: $WAVELIGHT_DEVICE or device 0), printing errors. */
int cli_context(const char *device, wl_context *out);
/* "device: [index] platform / name (version, N compute units)", the line benchmarks start with. */
void cli_print_device(FILE *out, const wl_device_desc *dev);
/* Prints the warnings a loaded environment's report carries (negatives clamped, NaN/Inf replaced). */
void cli_env_warnings(const char *path, const wl_env_report *rep);
/* One line saying how the report's image was brought into linear Rec. 709 / D65 ("colour: ..."). */
void cli_env_color(FILE *out, const wl_env_report *rep);

/* A progress bar with rate and ETA on stderr, drawn only when stderr is a terminal, for the
 * library's wl_progress_fn. Init also makes SIGINT and SIGTERM stop the run at the next callback
 * (the library then returns WL_ERROR_CANCELLED and keeps what can be resumed). */
typedef struct cli_progress {
    int tty, drawn;
    double t0;
    uint64_t first; /* rows already done at the first call (a resumed run) */
} cli_progress;

void cli_progress_init(cli_progress *p);
/* Inits p and makes it po's progress callback. */
void cli_progress_precompute(cli_progress *p, wl_precompute_options *po);
int cli_progress_cb(void *user, uint64_t done, uint64_t total);
void cli_progress_end(cli_progress *p); /* ends the bar's line */
int cli_interrupted(void);
/* Benchmark helpers: a monotonic clock in seconds; the median of v (sorts v); the relative L2
 * error of a against ref over count floats, in double (0 when both are zero). */
double cli_now(void);
double cli_median(double *v, size_t n);
double cli_image_rel_l2(const float *a, const float *ref, size_t count);

/* What every frame of a precomputed image needs: the transport, its environment (the scene's own,
 * or env_path's image with the scene's to_world and scale, or the constant environment the file
 * records), the environment's world-frame cubemap and the background seen through each pixel's
 * missed samples (the T.wlt.miss file). */
typedef struct cli_frame_inputs {
    wl_transport t;
    wl_transport_info info;
    wl_environment env;
    wl_cubemap cube;
    float *background; /* width x height x 3; NULL for a vertex-mode transport */
} cli_frame_inputs;

/* CLI_OK, or CLI_FAIL after printing why (cmd names the subcommand). Close it either way. */
int cli_frame_inputs_open(wl_context ctx, const char *cmd, const char *wlt_path, const char *env_path,
                          cli_frame_inputs *f);
/* The same, also taking a vertex-mode transport when allow_vertex (then background stays NULL). */
int cli_frame_inputs_open_any(wl_context ctx, const char *cmd, const char *wlt_path, const char *env_path,
                              int allow_vertex, cli_frame_inputs *f);
void cli_frame_inputs_close(cli_frame_inputs *f); /* releases everything, zeroes f */
/* Replaces the environment of open inputs (env_path NULL: the scene's), keeping the transport. */
int cli_frame_inputs_env(wl_context ctx, const char *cmd, const char *wlt_path, const char *env_path,
                         cli_frame_inputs *f);

/* The options of the commands that read a scene: --cube N, --samples S, --aa-max S,
 * --aa-tolerance T, --threads T and -D name=value (as Mitsuba's), with the same checks and
 * messages everywhere. */
#define CLI_MAX_DEFINES 64
typedef struct cli_scene_args {
    unsigned cube, samples, threads, aa_max; /* 0: not given */
    double aa_tolerance;                     /* < 0 or 0 with aa_tolerance_set 0: not given */
    int aa_tolerance_set;
    wl_define defines[CLI_MAX_DEFINES];
    size_t define_count;
} cli_scene_args;

/* Takes argv[*i] and its value if it is one of those options (advancing *i past the value) and
 * returns 1; returns 0 for any other argument; on a bad value prints the usage error, sets *rc
 * and returns -1. */
int cli_scene_arg(const char *cmd, const char *usage, int argc, char **argv, int *i, cli_scene_args *s, int *rc);
void cli_scene_args_free(cli_scene_args *s);

/* Prints the scene's notes (elements ignored because they do not change the image) to stderr. */
void cli_scene_notes(wl_scene scene);
/* Loads the scene at path with the -D values of sa and prints its notes; the caller reports a
 * failure (the context has the message). */
wl_result cli_scene_load(wl_context ctx, const char *path, const cli_scene_args *sa, wl_scene *out);

int cmd_devices(int argc, char **argv);
int cmd_env(int argc, char **argv);
int cmd_approx(int argc, char **argv);
int cmd_demo(int argc, char **argv);
int cmd_bench_lighting(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_bench(int argc, char **argv);
int cmd_bench_sh(int argc, char **argv);
int cmd_precompute(int argc, char **argv);
int cmd_reference(int argc, char **argv);
int cmd_report(int argc, char **argv);

#endif
