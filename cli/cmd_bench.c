/* relight bench: speed against error of sparse relighting. For each (selection scheme, number of
 * terms): the stages of a frame on the device (medians of repeated runs), the image error
 * against --terms all, the lighting error, and the transport entries touched; beside them the
 * device's triad bandwidth and the dense pixel-basis product (OpenBLAS sgemv) for the same image.
 * A benchmark, never a timed test. */
#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"

static const char *USAGE =
    "relight bench T.wlt [--env ENV] [--terms 10,20,50,...] [--select magnitude,transport,area]\n"
    "       [--reps R] [--csv OUT.csv] [--device SEL]";

/* Splits "a,b,c" in place; returns the count (at most cap). */
static size_t split(char *s, char **out, size_t cap)
{
    size_t n = 0;
    for (char *tok = strtok(s, ","); tok && n < cap; tok = strtok(NULL, ",")) out[n++] = tok;
    return n;
}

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
    const char *path = NULL, *env_path = NULL, *csv_path = NULL, *device = NULL;
    char terms_arg[512] = "10,20,50,100,200,500,1000", select_arg[128] = "magnitude,transport,area";
    unsigned long long reps = 20;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--env") && has) env_path = argv[++i];
        else if (!strcmp(a, "--csv") && has) csv_path = argv[++i];
        else if (!strcmp(a, "--device") && has) device = argv[++i];
        else if (!strcmp(a, "--terms") && has) snprintf(terms_arg, sizeof terms_arg, "%s", argv[++i]);
        else if (!strcmp(a, "--select") && has) snprintf(select_arg, sizeof select_arg, "%s", argv[++i]);
        else if (!strcmp(a, "--reps") && has) {
            if (cli_parse_uint(argv[++i], 10000, &reps) || reps == 0) return cli_usage("bench", USAGE, "bad --reps");
        } else if (a[0] == '-' || path) return cli_usage("bench", USAGE, "unexpected argument \"%s\"", a);
        else path = a;
    }
    if (!path) return cli_usage("bench", USAGE, "no transport file given");
    char terms_shown[512], select_shown[128]; /* split() cuts the lists in place */
    snprintf(terms_shown, sizeof terms_shown, "%s", terms_arg);
    snprintf(select_shown, sizeof select_shown, "%s", select_arg);
    char *term_list[64], *select_list[8];
    size_t nterms = split(terms_arg, term_list, 64), nselect = split(select_arg, select_list, 8);
    wl_select_scheme schemes[8];
    for (size_t s = 0; s < nselect; s++)
        if (wl_select_scheme_parse(select_list[s], &schemes[s]) != WL_OK)
            return cli_usage("bench", USAGE, "unknown scheme \"%s\"", select_list[s]);

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    cli_frame_inputs fi;
    wl_cubemap approx = NULL;
    wl_lighting light = NULL;
    float *ref = NULL, *img = NULL;
    double *times = calloc(4 * reps, sizeof *times);
    FILE *csv = NULL;
    wl_result r;
    if (cli_frame_inputs_open(ctx, "bench", path, env_path, &fi) != CLI_OK) goto done;
    /* Short names for what every stage below reads. */
    wl_transport t = fi.t;
    const wl_transport_info info = fi.info;
    wl_cubemap cube = fi.cube;
    const float *bg = fi.background;
    const char *envp = env_path ? env_path : info.envmap;
    size_t pix = (size_t)info.width * info.height, total = 6 * (size_t)info.n * info.n;
    ref = malloc(pix * 3 * sizeof *ref);
    img = malloc(pix * 3 * sizeof *img);
    if (!times || !ref || !img) {
        fprintf(stderr, "relight bench: out of memory\n");
        goto done;
    }
    if ((r = wl_lighting_create(ctx, info.n, &light)) != WL_OK) {
        cli_fail(ctx, r, "preparing the lighting");
        goto done;
    }
    /* The target of image_rel_l2: every lighting coefficient. */
    if ((r = wl_lighting_set_env(light, cube)) != WL_OK ||
        (r = wl_lighting_select(light, total, WL_SELECT_MAGNITUDE, NULL)) != WL_OK ||
        (r = wl_relight(t, light, bg, ref, NULL)) != WL_OK) {
        cli_fail(ctx, r, "relighting with every term");
        goto done;
    }

    wl_device_desc dev;
    wl_context_device(ctx, &dev);
    double gbps = 0;
    if ((r = wl_measure_bandwidth(ctx, (size_t)128 << 20, 10, &gbps)) != WL_OK) {
        cli_fail(ctx, r, "measuring bandwidth");
        goto done;
    }
    printf("relight bench\ncommand: relight bench %s --env %s --terms %s --select %s --reps %llu%s%s%s%s\n",
           path, envp, terms_shown, select_shown, reps, csv_path ? " --csv " : "", csv_path ? csv_path : "",
           device ? " --device " : "", device ? device : "");
    printf("device: [%u] %s / %s (%s, %u compute units)\n", dev.index, dev.platform, dev.name, dev.version,
           dev.compute_units);
    printf("transport: %ux%u pixels, %zu rows, cube 6x%ux%u (%zu terms), %llu stored coefficients (%.2f%% of dense), %.1f MiB\n",
           info.width, info.height, info.rows, info.n, info.n, total, (unsigned long long)info.nnz,
           100.0 * (double)info.nnz / ((double)info.rows * (double)total), (double)info.bytes / (1 << 20));
    printf("bandwidth: triad over 3 x 128 MiB, median of 10: %.2f GB/s\n", gbps);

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
        char tmp[4200];
        snprintf(tmp, sizeof tmp, "%s.tmp", csv_path);
        if (!(csv = fopen(tmp, "w"))) {
            fprintf(stderr, "relight bench: cannot write %s\n", tmp);
            goto done;
        }
        fprintf(csv, "select,terms,frame_ms,transform_ms,select_ms,relight_ms,image_rel_l2,lighting_rel_l2,"
                     "nnz_touched,relight_gbps,dense_ratio\n");
    }
    printf("%-10s %6s %9s %9s %9s %9s %12s %12s %12s %8s %9s\n", "select", "terms", "frame_ms", "transf_ms",
           "select_ms", "relight_ms", "image_l2", "lighting_l2", "nnz_touched", "GB/s", "dense/x");
    const float *importance = wl_transport_importance(t);
    for (size_t s = 0; s < nselect; s++) {
        const float *w = schemes[s] == WL_SELECT_TRANSPORT ? importance : NULL;
        for (size_t ti = 0; ti < nterms; ti++) {
            size_t k;
            if (!strcmp(term_list[ti], "all")) k = total;
            else if (cli_parse_terms(term_list[ti], total, &k)) {
                fprintf(stderr, "relight bench: bad --terms entry \"%s\"\n", term_list[ti]);
                goto done;
            }
            wl_relight_stats st = {0};
    st.size = sizeof st;
            double *tf = times, *tt = times + reps, *ts = times + 2 * reps, *tr = times + 3 * reps;
            /* Weights go up once; later frames reuse them (NULL). */
            r = wl_lighting_set_env(light, cube);
            if (r == WL_OK) r = wl_lighting_select(light, k, schemes[s], w);
            if (r == WL_OK) r = wl_relight(t, light, bg, img, NULL);
            for (unsigned long long i = 0; r == WL_OK && i < reps; i++) {
                /* A whole frame, queued as an application would: one wait at the end. */
                double t0 = cli_now();
                r = wl_lighting_set_env(light, cube);
                if (r == WL_OK) r = wl_lighting_select(light, k, schemes[s], NULL);
                if (r == WL_OK) r = wl_relight(t, light, bg, img, NULL);
                tf[i] = cli_now() - t0;
                /* The same stages, each waited for. */
                if (r == WL_OK) { t0 = cli_now(); r = wl_lighting_set_env(light, cube); }
                if (r == WL_OK) r = wl_finish(ctx);
                tt[i] = cli_now() - t0;
                if (r == WL_OK) { t0 = cli_now(); r = wl_lighting_select(light, k, schemes[s], NULL); }
                if (r == WL_OK) r = wl_finish(ctx);
                ts[i] = cli_now() - t0;
                if (r == WL_OK) r = wl_relight(t, light, bg, img, &st);
                tr[i] = 1e-3 * (st.product_ms + st.resolve_ms);
            }
            wl_sparse_light sparse = {0};
            double light_err = 0;
            if (r == WL_OK) r = wl_lighting_get(light, &sparse);
            if (r == WL_OK) r = wl_light_reconstruct(ctx, &sparse, info.n, &approx);
            if (r == WL_OK) r = wl_cubemap_rel_l2(cube, approx, &light_err);
            wl_sparse_light_free(&sparse);
            wl_cubemap_release(approx);
            approx = NULL;
            if (r != WL_OK) {
                cli_fail(ctx, r, "benchmarking a frame");
                goto done;
            }
            double frame = 1e3 * cli_median(tf, reps), transform = 1e3 * cli_median(tt, reps);
            double sel = 1e3 * cli_median(ts, reps), rel = 1e3 * cli_median(tr, reps);
            double prod_gbps = st.product_ms > 0 ? (double)st.bytes_streamed / (st.product_ms * 1e-3) * 1e-9 : 0;
            double ratio = st.nnz_touched ? (double)info.rows * (double)total / (double)st.nnz_touched : INFINITY;
            double err = cli_image_rel_l2(img, ref, pix * 3);
            printf("%-10s %6zu %9.3f %9.3f %9.3f %9.3f %12.4g %12.4g %12llu %8.2f %9.0f\n", select_list[s], st.terms,
                   frame, transform, sel, rel, err, light_err, (unsigned long long)st.nnz_touched, prod_gbps, ratio);
            if (csv)
                fprintf(csv, "%s,%zu,%.4f,%.4f,%.4f,%.4f,%.6g,%.6g,%llu,%.3f,%.1f\n", select_list[s], st.terms, frame,
                        transform, sel, rel, err, light_err, (unsigned long long)st.nnz_touched, prod_gbps, ratio);
        }
    }
    printf("relight_gbps: bytes the product streamed (dense slabs, sparse entries, matched column descriptors,\n"
           "row factors and sums; docs/TRANSPORT.md) over the product kernel's time, against the triad's %.2f GB/s;\n"
           "dense/x: the dense product's multiply-adds over the entries touched.\n", gbps);
    if (csv) {
        char tmp[4200];
        snprintf(tmp, sizeof tmp, "%s.tmp", csv_path);
        int bad = fclose(csv) != 0;
        csv = NULL;
        if (bad || rename(tmp, csv_path) != 0) {
            fprintf(stderr, "relight bench: cannot write %s\n", csv_path);
            remove(tmp);
            goto done;
        }
        printf("wrote %s\n", csv_path);
    }
    rc = CLI_OK;
done:
    if (csv) {
        char tmp[4200];
        fclose(csv);
        snprintf(tmp, sizeof tmp, "%s.tmp", csv_path);
        remove(tmp);
    }
    free(times);
    free(ref);
    free(img);
    wl_lighting_release(light);
    cli_frame_inputs_close(&fi);
    wl_context_release(ctx);
    return rc;
}
