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

/* The term lists a method runs over: --terms (counts of the 6 n^2 wavelet terms, resolved against
 * the cube) and --sh-terms (SH squares K = L^2, bounded by what T.wlt.sh stores). */
typedef enum { SWEEP_TERMS_WAVELET, SWEEP_TERMS_SH, SWEEP_TERM_LISTS } sweep_term_list;

/* The files beside T.wlt that a method needs: none, or the SH transport T.wlt.sh. */
typedef enum { SWEEP_FILE_NONE, SWEEP_FILE_SH, SWEEP_FILES } sweep_file;

/* A row of the method table (bench_sweep.c): its name, term list, file and how a frame of it is
 * prepared and run. A new method is one more row there. */
typedef struct sweep_method_row sweep_method_row;

/* One method of a plan: its CSV name as --select gave it ("magnitude", "transport", "area",
 * "linear", "sh") and its row. */
typedef struct sweep_method {
    char name[16];
    const sweep_method_row *row;
} sweep_method;

/* What to sweep. The term lists are counts already resolved (against the cube size, or checked
 * against the file that the list's methods read). */
typedef struct sweep_plan {
    sweep_method methods[SWEEP_MAX_METHODS];
    size_t method_count;
    size_t terms[SWEEP_TERM_LISTS][SWEEP_MAX_TERMS];
    size_t term_count[SWEEP_TERM_LISTS];
    int uses[SWEEP_TERM_LISTS]; /* some method runs over the list */
    unsigned reps;
} sweep_plan;

/* The files beside T.wlt that the plan's methods read, loaded by sweep_files_open. */
typedef struct sweep_files {
    char path[SWEEP_FILES][4200]; /* T.wlt + the file's suffix */
    wl_sh_transport sh;           /* NULL without one */
} sweep_files;

/* Loads each file beside wlt_path that a method of select needs (select NULL: of the default
 * methods) when it exists; the others stay unloaded. CLI_OK, or CLI_FAIL after printing why (a
 * file that is there but does not load). Close it either way. */
int sweep_files_open(wl_context ctx, const char *wlt_path, const char *select, sweep_files *f);
void sweep_files_close(sweep_files *f);
/* The terms the file stores (0: not loaded, or SWEEP_FILE_NONE: 0). */
size_t sweep_file_terms(const sweep_files *f, sweep_file file);

/* Parses the shared options into plan. select: a comma list or NULL (the default: magnitude,
 * transport, area, linear, and sh when T.wlt.sh is loaded); terms: "10,20,50%,all,..." (counts
 * above total become total; repeats are dropped), read even when no method runs over it;
 * sh_terms: squares, NULL for the default 9,25,49,100,225,400 (those above what T.wlt.sh stores
 * are left out; given explicitly, one above it is an error). total = 6 n^2; a method whose file
 * is not loaded is an error naming the file. Prints why and returns CLI_USAGE or CLI_FAIL on
 * failure. */
int sweep_plan_parse(const char *cmd, const char *select, const char *terms, const char *sh_terms,
                     size_t total, const sweep_files *files, unsigned reps, sweep_plan *plan);

/* The options of the term lists other than --terms that the plan uses, as a command line would
 * give them (" --sh-terms 9,25"), into buf. */
void sweep_plan_options(const sweep_plan *plan, char *buf, size_t cap);

/* What the frames of one transport share across environments. */
typedef struct sweep_state {
    wl_context ctx;
    cli_frame_inputs *fi;       /* the transport and the current environment */
    const sweep_files *files;   /* what the methods read beside the transport */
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

/* Sets up the lighting pipeline for fi's transport; files: what sweep_files_open loaded (kept,
 * not copied). CLI_OK or CLI_FAIL after printing why; close it either way. */
int sweep_open(wl_context ctx, cli_frame_inputs *fi, const sweep_files *files, unsigned reps, sweep_state *s);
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

/* Reads a reference image (relight reference's EXR) that must be the transport's width x height;
 * *out: RGB floats, freed with wl_image_free. CLI_OK, or CLI_FAIL after printing why. */
int sweep_read_reference(wl_context ctx, const char *cmd, const char *path, const wl_transport_info *info,
                         float **out);

/* The file name of path without its folders ("sunset.exr"). */
const char *sweep_base_name(const char *path);

#endif
