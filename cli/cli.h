/* Shared by the relight subcommands: argument helpers and error reporting. Each subcommand
 * lives in cli/cmd_<name>.c and has the signature of wl_cmd_fn. */
#ifndef RELIGHT_CLI_H
#define RELIGHT_CLI_H

#include <stddef.h>
#include <stdint.h>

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
/* Creates the context for --device (NULL: $WAVELIGHT_DEVICE or device 0), printing errors. */
int cli_context(const char *device, wl_context *out);
/* Prints the warnings a loaded environment's report carries (negatives clamped, NaN/Inf replaced). */
void cli_env_warnings(const char *path, const wl_env_report *rep);

/* A progress bar with rate and ETA on stderr, drawn only when stderr is a terminal, for the
 * library's wl_progress_fn. Init also makes SIGINT and SIGTERM stop the run at the next callback
 * (the library then returns WL_ERROR_CANCELLED and keeps what can be resumed). */
typedef struct cli_progress {
    int tty, drawn;
    double t0;
    uint64_t first; /* rows already done at the first call (a resumed run) */
} cli_progress;

void cli_progress_init(cli_progress *p);
int cli_progress_cb(void *user, uint64_t done, uint64_t total);
void cli_progress_end(cli_progress *p); /* ends the bar's line */
int cli_interrupted(void);
/* Benchmark helpers: a monotonic clock in seconds; the median of v (sorts v); the relative L2
 * error of a against ref over count floats, in double (0 when both are zero). */
double cli_now(void);
double cli_median(double *v, size_t n);
double cli_image_rel_l2(const float *a, const float *ref, size_t count);

/* Prints the scene's notes (elements ignored because they do not change the image) to stderr. */
void cli_scene_notes(wl_scene scene);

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

#endif
