/* relight bench: speed against error of sparse relighting. For each (method, number of terms):
 * the stages of a frame on the device (medians of repeated runs), the image error against
 * --terms all (and a brute-force reference), the lighting error, and the transport entries
 * touched (the sweep of cli/bench_sweep.c, which relight report runs too); beside them the
 * device's triad bandwidth and the dense pixel-basis product (OpenBLAS sgemv) for the same image.
 * A benchmark, never a timed test. */
#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_sweep.h"

static const char *USAGE =
    "relight bench T.wlt [--env ENV] [--terms 10,20,50,...] [--select magnitude,transport,area,linear,sh]\n"
    "       [--sh-terms 9,25,...] [--reference REF.exr] [--reps R] [--csv OUT.csv] [--device SEL]";

/* Median seconds of y = A x for a dense rows x cols float matrix (OpenBLAS, all cores). */
static double time_sgemv(size_t rows, size_t cols, unsigned reps)
{
    float *a = malloc(rows * cols * sizeof *a), *x = malloc(cols * sizeof *x), *y = malloc(rows * sizeof *y);
    double *t = malloc(reps * sizeof *t);
    double med = -1;
    if (a && x && y && t) {
        for (size_t i = 0; i < rows * cols; i++) a[i] = (float)((i * 2654435761u) % 1000) * 1e-3f;
        for (size_t i = 0; i < cols; i++) x[i] = 1.0f / (float)(i + 1);
        cblas_sgemv(CblasRowMajor, CblasNoTrans, (int)rows, (int)cols, 1.0f, a, (int)cols, x, 1, 0.0f, y, 1);
        for (unsigned r = 0; r < reps; r++) {
            double t0 = cli_now();
            cblas_sgemv(CblasRowMajor, CblasNoTrans, (int)rows, (int)cols, 1.0f, a, (int)cols, x, 1, 0.0f, y, 1);
            t[r] = cli_now() - t0;
        }
        med = cli_median(t, reps);
    }
    free(a);
    free(x);
    free(y);
    free(t);
    return med;
}

int cmd_bench(int argc, char **argv)
{
    const char *path = NULL, *env_path = NULL, *csv_path = NULL, *device = NULL, *select = NULL, *sh_terms = NULL;
    const char *ref_path = NULL, *terms = "10,20,50,100,200,500,1000";
    unsigned long long reps = 20;
    const cli_value_opt values[] = {{"--env", &env_path},   {"--csv", &csv_path},      {"--device", &device},
                                    {"--terms", &terms},    {"--select", &select},     {"--sh-terms", &sh_terms},
                                    {"--reference", &ref_path}};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\n"
                   "Without --select: magnitude, transport, area and linear (the coarsest terms), and sh\n"
                   "when T.wlt.sh exists (relight precompute --sh K); sh uses --sh-terms (squares, default\n"
                   "9,25,49,100,225,400 up to what T.wlt.sh stores). image_rel_l2 is against every wavelet\n"
                   "term; --reference REF.exr (relight reference) adds image_rel_l2_ref against it.\n",
                   USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--reps") && i + 1 < argc) {
            if (cli_parse_uint(argv[++i], 10000, &reps) || reps == 0) return cli_usage("bench", USAGE, "bad --reps");
        } else if (a[0] == '-' || path) return cli_usage("bench", USAGE, "unexpected argument \"%s\"", a);
        else path = a;
    }
    if (!path) return cli_usage("bench", USAGE, "no transport file given");

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    cli_frame_inputs fi;
    sweep_state sw;
    memset(&sw, 0, sizeof sw);
    sweep_files files;
    memset(&files, 0, sizeof files);
    float *ref = NULL;
    FILE *csv = NULL;
    char tmp[4200] = "";
    if (cli_frame_inputs_open(ctx, "bench", path, env_path, &fi) != CLI_OK) goto done;
    const wl_transport_info info = fi.info;
    size_t total = 6 * (size_t)info.n * info.n;
    if ((rc = sweep_files_open(ctx, path, select, &files)) != CLI_OK) goto done;
    rc = CLI_FAIL;
    sweep_plan plan;
    int prc = sweep_plan_parse("bench", select, terms, sh_terms, total, &files, (unsigned)reps, &plan);
    if (prc != CLI_OK) {
        rc = prc;
        goto done;
    }
    if (ref_path && sweep_read_reference(ctx, "bench", ref_path, &info, &ref) != CLI_OK) goto done;
    if (sweep_open(ctx, &fi, &files, (unsigned)reps, &sw) != CLI_OK || sweep_set_env(&sw) != CLI_OK) goto done;

    const char *envp = env_path ? env_path : info.envmap;
    char lists[512];
    sweep_plan_options(&plan, lists, sizeof lists);
    printf("relight bench\ncommand: relight bench %s --env %s --terms %s%s%s%s --reps %llu%s%s%s%s%s%s\n", path,
           envp, terms, select ? " --select " : "", select ? select : "", lists, reps, ref_path ? " --reference " : "",
           ref_path ? ref_path : "", csv_path ? " --csv " : "", csv_path ? csv_path : "", device ? " --device " : "",
           device ? device : "");
    double gbps = 0;
    if (sweep_print_setup(ctx, &fi, stdout, &gbps) != CLI_OK) goto done;
    sw.triad_gbps = gbps;

    /* Dense pixel-basis product: sgemv over unthresholded rows (rows x 6 n^2 floats), measured on
     * as many rows as fit in 512 MiB and extrapolated linearly to all rows. */
    size_t fit = ((size_t)512 << 20) / (total * sizeof(float));
    if (fit > info.rows) fit = info.rows;
    if (fit < 1) fit = 1;
    double dense_s = time_sgemv(fit, total, 5);
    double dense_all_ms = 1e3 * dense_s * (double)info.rows / (double)fit;
    printf("dense product (OpenBLAS sgemv, pixel basis): %zu x %zu measured %.2f ms; extrapolated to %zu rows: %.1f ms, %.3g multiply-adds\n",
           fit, total, 1e3 * dense_s, info.rows, dense_all_ms, (double)info.rows * (double)total);

    if (csv_path) {
        snprintf(tmp, sizeof tmp, "%s.tmp", csv_path);
        if (!(csv = fopen(tmp, "w"))) {
            fprintf(stderr, "relight bench: cannot write %s\n", tmp);
            goto done;
        }
        fputs(SWEEP_CSV_HEADER, csv);
    }
    if (sweep_run(&sw, &plan, sweep_base_name(envp), ref, stdout, csv) != CLI_OK) goto done;
    printf("MB: the bytes one frame's product streams (the selected columns' slabs, sparse entries and\n"
           "descriptors as the file holds them, and the rows' factors and sums), in 10^6 bytes.\n");
    printf("relight_gbps: bytes the product streamed (dense slabs, sparse entries, matched column descriptors,\n"
           "row factors and sums; docs/TRANSPORT.md) over the product kernel's median time; triad: that as a share\n"
           "of the triad's %.2f GB/s measured above;\n"
           "dense/x: the dense product's multiply-adds over the entries touched.\n", gbps);
    if (csv) {
        if (cli_fclose(&csv) != 0 || rename(tmp, csv_path) != 0) {
            fprintf(stderr, "relight bench: cannot write %s\n", csv_path);
            remove(tmp);
            goto done;
        }
        printf("wrote %s\n", csv_path);
    }
    rc = CLI_OK;
done:
    if (csv) {
        fclose(csv);
        remove(tmp);
    }
    wl_image_free(ref);
    sweep_close(&sw);
    sweep_files_close(&files);
    cli_frame_inputs_close(&fi);
    wl_context_release(ctx);
    return rc;
}
