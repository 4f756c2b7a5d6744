/* relight bench-lighting: the lighting half of a frame on the device (upload + forward Haar +
 * selection of one RGB cubemap), the device's triad bandwidth, and a batched Haar transform of
 * transport rows as a fraction of that bandwidth. A benchmark, never a timed test. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"

static const char *USAGE =
    "relight bench-lighting [--cube N] [--terms K|P%] [--select S] [--reps R] [--rows M] "
    "[--row-cube N] [--device SEL]";

int cmd_bench_lighting(int argc, char **argv)
{
    const char *device = NULL, *terms = "1%", *select = "magnitude";
    unsigned long long n = 64, reps = 200, rows = 16384, row_n = 32;
    const cli_value_opt values[] = {{"--terms", &terms}, {"--select", &select}, {"--device", &device}};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nDefaults: --cube 64 --terms 1%% --select magnitude --reps 200 --rows 16384 --row-cube 32\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &n)) return cli_usage("bench-lighting", USAGE, "bad --cube");
        } else if (!strcmp(a, "--reps") && has) {
            if (cli_parse_uint(argv[++i], 100000, &reps) || reps == 0) return cli_usage("bench-lighting", USAGE, "bad --reps");
        } else if (!strcmp(a, "--rows") && has) {
            if (cli_parse_uint(argv[++i], 1u << 24, &rows)) return cli_usage("bench-lighting", USAGE, "bad --rows");
        } else if (!strcmp(a, "--row-cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &row_n)) return cli_usage("bench-lighting", USAGE, "bad --row-cube");
        } else return cli_usage("bench-lighting", USAGE, "unexpected argument \"%s\"", a);
    }
    wl_select_scheme scheme;
    if (wl_select_scheme_parse(select, &scheme) != WL_OK || scheme == WL_SELECT_TRANSPORT)
        return cli_usage("bench-lighting", USAGE, "--select must be magnitude or area");
    size_t total = 6 * (size_t)n * n, k;
    if (cli_parse_terms(terms, total, &k)) return cli_usage("bench-lighting", USAGE, "bad --terms");

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    wl_device_desc dev;
    wl_context_device(ctx, &dev);
    printf("relight bench-lighting\n");
    printf("command: relight bench-lighting --cube %llu --terms %s --select %s --reps %llu --rows %llu --row-cube %llu%s%s\n",
           n, terms, select, reps, rows, row_n, device ? " --device " : "", device ? device : "");
    cli_print_device(stdout, &dev);

    int rc = CLI_FAIL;
    const unsigned sky_w = 1024;
    float *sky = malloc((size_t)sky_w * (sky_w / 2) * 3 * sizeof(float));
    double *t = calloc(reps, sizeof *t);
    wl_cubemap cube = NULL;
    wl_lighting light = NULL;
    wl_buffer in = NULL, out = NULL, up = NULL;
    wl_sparse_light sparse = {0};
    wl_result r = (sky && t) ? WL_OK : WL_ERROR_OUT_OF_MEMORY;
    if (r == WL_OK) r = wl_procedural_sky(sky_w, sky);
    if (r == WL_OK) r = wl_cubemap_from_latlong(ctx, sky, sky_w, sky_w / 2, (unsigned)n, &cube);
    if (r == WL_OK) r = wl_lighting_create(ctx, (unsigned)n, &light);
    /* Warm-up: builds the programs and the work-group functions for these launch shapes. */
    for (int w = 0; r == WL_OK && w < 3; w++) {
        r = wl_lighting_set_env(light, cube);
        if (r == WL_OK) r = wl_lighting_select(light, k, scheme, NULL);
        if (r == WL_OK) r = wl_finish(ctx);
    }
    if (r != WL_OK) {
        cli_fail(ctx, r, "preparing the lighting benchmark");
        goto done;
    }

    /* 1. Upload + forward Haar + selection of one RGB cubemap, as a frame does it. */
    for (unsigned long long i = 0; i < reps && r == WL_OK; i++) {
        double t0 = cli_now();
        r = wl_lighting_set_env(light, cube);
        if (r == WL_OK) r = wl_lighting_select(light, k, scheme, NULL);
        if (r == WL_OK) r = wl_finish(ctx);
        t[i] = cli_now() - t0;
    }
    double frame_ms = 1e3 * cli_median(t, reps);
    /* The upload alone, so the device-side share can be read off. */
    size_t cube_bytes = total * 3 * sizeof(float);
    if (r == WL_OK) r = wl_buffer_create(ctx, cube_bytes, &up);
    for (unsigned long long i = 0; i < reps && r == WL_OK; i++) {
        double t0 = cli_now();
        r = wl_buffer_write(up, 0, cube_bytes, wl_cubemap_data(cube));
        t[i] = cli_now() - t0;
    }
    double upload_ms = 1e3 * cli_median(t, reps);
    if (r == WL_OK) r = wl_lighting_get(light, &sparse);
    if (r != WL_OK) {
        cli_fail(ctx, r, "timing the lighting");
        goto done;
    }
    printf("lighting: 6x%llux%llu RGB cubemap, keep %zu of %zu terms (%s): upload + Haar + select "
           "median %.3f ms over %llu runs (upload alone %.3f ms); target <= 1 ms: %s\n",
           n, n, sparse.count, total, select, frame_ms, reps, upload_ms, frame_ms <= 1.0 ? "met" : "NOT met");

    /* 2. Device bandwidth by triad. */
    double gbps = 0;
    if ((r = wl_measure_bandwidth(ctx, (size_t)128 << 20, 10, &gbps)) != WL_OK) {
        cli_fail(ctx, r, "measuring bandwidth");
        goto done;
    }
    printf("bandwidth: triad over 3 x 128 MiB, median of 10: %.2f GB/s\n", gbps);

    /* 3. Batched forward Haar of transport rows, out of place. */
    size_t row_floats = 6 * (size_t)row_n * row_n;
    size_t bytes = (size_t)rows * row_floats * sizeof(float);
    if ((r = wl_buffer_create(ctx, bytes, &in)) == WL_OK) r = wl_buffer_create(ctx, bytes, &out);
    if (r == WL_OK) {
        /* Fill with a non-trivial pattern, chunk by chunk to stay within host memory. */
        size_t chunk = row_floats * 256;
        float *h = malloc(chunk * sizeof *h);
        if (!h) r = WL_ERROR_OUT_OF_MEMORY;
        for (size_t i = 0; h && i < chunk; i++) h[i] = (float)((i * 2654435761u) % 1000) * 1e-3f;
        for (size_t off = 0; r == WL_OK && off < bytes; off += chunk * sizeof *h) {
            size_t len = bytes - off < chunk * sizeof *h ? bytes - off : chunk * sizeof *h;
            r = wl_buffer_write(in, off, len, h);
        }
        free(h);
    }
    unsigned batch_reps = 10;
    for (unsigned i = 0; r == WL_OK && i <= batch_reps; i++) {
        double t0 = cli_now();
        r = wl_haar_forward_buffer(ctx, (unsigned)row_n, rows, in, out);
        if (r == WL_OK) r = wl_finish(ctx);
        if (i > 0) t[i - 1] = cli_now() - t0; /* run 0 is warm-up */
    }
    if (r != WL_OK) {
        cli_fail(ctx, r, "timing the batched transform");
        goto done;
    }
    double batch_s = cli_median(t, batch_reps);
    double batch_gbps = 2.0 * (double)bytes / batch_s * 1e-9; /* each row read once, written once */
    printf("batched Haar: %llu rows of 6x%llux%llu (%.0f MiB in, %.0f MiB out), median of %u: %.2f ms, "
           "%.2f GB/s = %.0f%% of triad; target >= 50%%: %s\n",
           rows, row_n, row_n, (double)bytes / (1 << 20), (double)bytes / (1 << 20), batch_reps,
           1e3 * batch_s, batch_gbps, 100 * batch_gbps / gbps, batch_gbps >= 0.5 * gbps ? "met" : "NOT met");
    rc = CLI_OK;
done:
    wl_sparse_light_free(&sparse);
    wl_buffer_release(in);
    wl_buffer_release(out);
    wl_buffer_release(up);
    wl_lighting_release(light);
    wl_cubemap_release(cube);
    wl_context_release(ctx);
    free(sky);
    free(t);
    return rc;
}
