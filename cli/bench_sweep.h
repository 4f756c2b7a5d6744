/* The speed-against-error sweep that `relight bench` and `relight report` share: for each method
 * (a wavelet selection scheme, linear wavelets, or SH) and number of terms, a frame timed stage by
 * stage (medians of repeated runs), its image error against every wavelet term (and against a
 * brute-force reference when there is one), its lighting error and the transport it streamed. */
#ifndef RELIGHT_BENCH_SWEEP_H
#define RELIGHT_BENCH_SWEEP_H

#include <stdio.h>

#include "cli.h"

#define SWEEP_MAX_METHODS 8
#define SWEEP_MAX_TERMS 64

/* One method of the sweep: its CSV name ("magnitude", "transport", "area", "linear", "sh"). */
typedef struct sweep_method {
    char name[16];
    int sh;                  /* 1: the SH transport (T.wlt.sh), dense K-term product */
    wl_select_scheme scheme; /* the wavelet selection otherwise (WL_SELECT_LINEAR: linear) */
} sweep_method;

/* What to sweep. The term lists are counts already resolved against the cube size. */
typedef struct sweep_plan {
    sweep_method methods[SWEEP_MAX_METHODS];
    size_t method_count;
    size_t terms[SWEEP_MAX_TERMS];    /* wavelet and linear terms */
    size_t term_count;
    size_t sh_terms[SWEEP_MAX_TERMS]; /* SH K = L^2 */
    size_t sh_term_count;
    unsigned reps;
    int has_sh; /* some method is sh */
} sweep_plan;

/* Parses the shared options into plan. select: a comma list or NULL (the default: magnitude,
 * transport, area, linear, and sh when sh_stored > 0); terms: "10,20,50%,all,..." (counts above
 * total become total; repeats are dropped); sh_terms: squares, NULL for the default
 * 9,25,49,100,225,400 (those above sh_stored are left out; given explicitly, one above it is an
 * error). total = 6 n^2; sh_stored: the terms of T.wlt.sh, 0 when there is none (then an explicit
 * sh is an error naming sh_path). Prints why and returns CLI_USAGE or CLI_FAIL on failure. */
int sweep_plan_parse(const char *cmd, const char *select, const char *terms, const char *sh_terms,
                     size_t total, size_t sh_stored, const char *sh_path, unsigned reps,
                     sweep_plan *plan);

/* What the frames of one transport share across environments. */
typedef struct sweep_state {
    wl_context ctx;
    cli_frame_inputs *fi;       /* the transport and the current environment */
    wl_sh_transport sh;         /* NULL without one */
    wl_lighting light;
    float *all;                 /* the current environment with every term: image_rel_l2's target */
    float *img;                 /* scratch frame */
    double *times;              /* 5 x reps: frame, transform, select, relight, product */
    double triad_gbps;          /* the measured bandwidth (0: not known): the table's "triad" column */
    unsigned reps;
    size_t pixels, total;
    wl_sh_basis bases[SWEEP_MAX_TERMS]; /* one per K, made on first use, kept across envs */
    size_t basis_k[SWEEP_MAX_TERMS];
    size_t basis_count;
} sweep_state;

/* Sets up the lighting pipeline for fi's transport; sh: a loaded wl_sh_transport or NULL.
 * CLI_OK or CLI_FAIL after printing why; close it either way. */
int sweep_open(wl_context ctx, cli_frame_inputs *fi, wl_sh_transport sh, unsigned reps, sweep_state *s);
void sweep_close(sweep_state *s);

/* Recomputes the target image of fi's current environment (call after changing it). */
int sweep_set_env(sweep_state *s);

/* Runs plan on the current environment: one line per (method, terms) to table (NULL: none) and
 * one CSV row to csv (NULL: none) with env_name; reference (width x height RGB, NULL: none) gives
 * image_rel_l2_ref. */
int sweep_run(sweep_state *s, const sweep_plan *plan, const char *env_name, const float *reference,
              FILE *table, FILE *csv);

/* One untimed frame of method m at k terms (SH: K = the largest square <= min(k, stored)) into
 * out (width x height RGB); *used gets the terms actually used. */
int sweep_frame(sweep_state *s, const sweep_method *m, size_t k, float *out, size_t *used);

/* The CSV header line sweep_run's rows follow (with its newline). */
extern const char *const SWEEP_CSV_HEADER;

/* Writes the device, bandwidth and transport lines that benchmarks start with; *gbps gets the
 * measured triad bandwidth. */
int sweep_print_setup(wl_context ctx, const cli_frame_inputs *fi, FILE *out, double *gbps);

/* Loads path (T.wlt.sh) when it exists and select is NULL or names sh; *out stays NULL otherwise.
 * CLI_OK, or CLI_FAIL after printing why (a file that is there but does not load). */
int sweep_sh_open(wl_context ctx, const char *cmd, const char *path, const char *select, wl_sh_transport *out);
size_t sweep_sh_terms(wl_sh_transport sh); /* 0 for NULL */
void sweep_sh_close(wl_sh_transport sh);   /* NULL ok */

/* Reads a reference image (relight reference's EXR) that must be the transport's width x height;
 * *out: RGB floats, freed with wl_image_free. CLI_OK, or CLI_FAIL after printing why. */
int sweep_read_reference(wl_context ctx, const char *cmd, const char *path, const wl_transport_info *info,
                         float **out);

/* The file name of path without its folders ("sunset.exr"). */
const char *sweep_base_name(const char *path);

#endif
