/* relight bench-sh: projection of one RGB cubemap onto K spherical harmonics on the device (the
 * linear baseline's lighting step), against the device's triad bandwidth, which bounds it: the
 * projection streams the whole basis table once. A benchmark, never a timed test. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"

static const char *USAGE = "relight bench-sh [--cube N] [--terms K] [--reps R] [--device SEL]";

int cmd_bench_sh(int argc, char **argv)
{
    const char *device = NULL;
    unsigned long long n = 64, K = 400, reps = 50;
    const cli_value_opt values[] = {{"--device", &device}};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nDefaults: --cube 64 --terms 400 --reps 50\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &n)) return cli_usage("bench-sh", USAGE, "bad --cube");
        } else if (!strcmp(a, "--terms") && has) {
            if (cli_parse_uint(argv[++i], WL_SH_MAX_ORDER * WL_SH_MAX_ORDER, &K))
                return cli_usage("bench-sh", USAGE, "bad --terms (at most %d)", WL_SH_MAX_ORDER * WL_SH_MAX_ORDER);
        } else if (!strcmp(a, "--reps") && has) {
            if (cli_parse_uint(argv[++i], 100000, &reps) || reps == 0) return cli_usage("bench-sh", USAGE, "bad --reps");
        } else return cli_usage("bench-sh", USAGE, "unexpected argument \"%s\"", a);
    }
    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    wl_cubemap cube = NULL, back = NULL;
    wl_sh_basis b = NULL;
    double *times = calloc(reps, sizeof *times), *rtimes = calloc(reps, sizeof *rtimes);
    float *c = malloc(3 * (size_t)K * sizeof *c);
    wl_device_desc dev;
    wl_result r;
    if (!times || !rtimes || !c) {
        fprintf(stderr, "relight: out of memory\n");
        goto done;
    }
    if ((r = wl_context_device(ctx, &dev)) != WL_OK || (r = wl_cubemap_create(ctx, (unsigned)n, &cube)) != WL_OK ||
        (r = wl_sh_basis_create(ctx, (unsigned)n, (size_t)K, &b)) != WL_OK) {
        cli_fail(ctx, r, "setting up");
        goto done;
    }
    float *d = wl_cubemap_data(cube);
    for (size_t i = 0; i < wl_cubemap_texel_count(cube) * 3; i++) d[i] = (float)((i * 2654435761u) % 1000) * 1e-3f;
    /* The first projection builds the table and compiles the work-group functions. */
    double t0 = cli_now();
    if ((r = wl_sh_basis_project(b, cube, c)) != WL_OK) {
        cli_fail(ctx, r, "projecting");
        goto done;
    }
    double first = cli_now() - t0;
    for (unsigned long long k = 0; k < reps; k++) {
        t0 = cli_now();
        if ((r = wl_sh_basis_project(b, cube, c)) != WL_OK) {
            cli_fail(ctx, r, "projecting");
            goto done;
        }
        times[k] = cli_now() - t0;
        t0 = cli_now();
        if ((r = wl_sh_basis_reconstruct(b, c, &back)) != WL_OK) {
            cli_fail(ctx, r, "reconstructing");
            goto done;
        }
        rtimes[k] = cli_now() - t0;
        wl_cubemap_release(back);
        back = NULL;
    }
    double gbps = 0;
    if ((r = wl_measure_bandwidth(ctx, (size_t)64 << 20, 10, &gbps)) != WL_OK) {
        cli_fail(ctx, r, "measuring bandwidth");
        goto done;
    }
    double med = cli_median(times, reps), rmed = cli_median(rtimes, reps);
    double table = (double)wl_sh_basis_table_bytes(b);
    double texel_bytes = 6.0 * (double)n * (double)n * 3.0 * 4.0;
    printf("command: relight bench-sh --cube %llu --terms %llu --reps %llu\n", n, K, reps);
    printf("device: %s / %s (%u compute units)\n", dev.platform, dev.name, dev.compute_units);
    printf("first projection (builds the %.1f MB table): %.2f ms\n", table * 1e-6, first * 1e3);
    printf("projection, median of %llu: %.3f ms (upload %.2f MB + table %.1f MB streamed: %.2f GB/s)\n",
           reps, med * 1e3, texel_bytes * 1e-6, table * 1e-6, (table + texel_bytes) / med * 1e-9);
    printf("reconstruction, median of %llu: %.3f ms\n", reps, rmed * 1e3);
    printf("triad bandwidth: %.2f GB/s; bound for the table stream: %.3f ms; projection at %.0f%% of it\n",
           gbps, (table + texel_bytes) / (gbps * 1e9) * 1e3, 100.0 * (table + texel_bytes) / (gbps * 1e9) / med);
    rc = CLI_OK;
done:
    wl_cubemap_release(back);
    wl_cubemap_release(cube);
    wl_sh_basis_release(b);
    free(times);
    free(rtimes);
    free(c);
    wl_context_release(ctx);
    return rc;
}
