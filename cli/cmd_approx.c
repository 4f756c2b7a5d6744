/* relight approx: non-linear wavelet approximation of one environment, and its lighting error.
 * The last line of standard output is "lighting_rel_l2=<value>" for scripts and tests. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE =
    "relight approx ENV --cube N --terms K|P% [--select magnitude|transport|area] [--normal X,Y,Z]\n"
    "       [-o OUT.exr] [--clamp] [--device SEL]";

int cmd_approx(int argc, char **argv)
{
    const char *env = NULL, *out = NULL, *device = NULL, *terms = NULL, *select = "magnitude";
    unsigned long long n = 0;
    int clamp = 0;
    double normal[3] = {0, 1, 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nKeeps the K largest Haar coefficients of ENV's cubemap (K may be a percentage\n"
                   "of the 6 N^2 terms) and prints the solid-angle-weighted relative L2 lighting error.\n"
                   "--select transport weights by the transport of an unoccluded diffuse receiver\n"
                   "facing --normal (default 0,1,0: up); a scene's own transport comes with precompute.\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &n)) return cli_usage("approx", USAGE, "bad --cube \"%s\"", argv[i]);
        } else if (!strcmp(a, "--terms") && has) terms = argv[++i];
        else if (!strcmp(a, "--select") && has) select = argv[++i];
        else if (!strcmp(a, "-o") && has) out = argv[++i];
        else if (!strcmp(a, "--device") && has) device = argv[++i];
        else if (!strcmp(a, "--clamp")) clamp = 1;
        else if (!strcmp(a, "--normal") && has) {
            if (sscanf(argv[++i], "%lf,%lf,%lf", &normal[0], &normal[1], &normal[2]) != 3)
                return cli_usage("approx", USAGE, "bad --normal \"%s\" (want X,Y,Z)", argv[i]);
        }
        else if (a[0] == '-' || env) return cli_usage("approx", USAGE, "unexpected argument \"%s\"", a);
        else env = a;
    }
    if (!env) return cli_usage("approx", USAGE, "no environment image given");
    if (!n) return cli_usage("approx", USAGE, "--cube N is required");
    if (!terms) return cli_usage("approx", USAGE, "--terms K is required");
    wl_select_scheme scheme;
    if (wl_select_scheme_parse(select, &scheme) != WL_OK)
        return cli_usage("approx", USAGE, "--select must be magnitude, transport or area, not \"%s\"", select);
    size_t total = 6 * (size_t)n * (size_t)n, k = 0;
    if (cli_parse_terms(terms, total, &k)) return cli_usage("approx", USAGE, "bad --terms \"%s\"", terms);

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    wl_cubemap cube = NULL, approx = NULL;
    float *weights = NULL;
    wl_sparse_light sparse = {0};
    wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
    opts.clamp = clamp;
    wl_env_report rep;
    wl_result r = wl_cubemap_load_latlong(ctx, env, (unsigned)n, &opts, &cube, &rep);
    if (r != WL_OK) {
        cli_fail(ctx, r, "loading the environment");
        goto done;
    }
    cli_env_warnings(env, &rep);
    double err = 0;
    if (scheme == WL_SELECT_TRANSPORT) {
        if (!(weights = malloc(total * sizeof *weights))) {
            fprintf(stderr, "relight: out of memory\n");
            goto done;
        }
        if ((r = wl_receiver_importance(ctx, (unsigned)n, normal, weights)) != WL_OK) {
            cli_fail(ctx, r, "--normal");
            goto done;
        }
    }
    if ((r = wl_light_select(ctx, cube, k, scheme, weights, &sparse)) != WL_OK ||
        (r = wl_light_reconstruct(ctx, &sparse, (unsigned)n, &approx)) != WL_OK ||
        (r = wl_cubemap_rel_l2(cube, approx, &err)) != WL_OK) {
        cli_fail(ctx, r, "approximating the lighting");
        goto done;
    }
    if (out && (r = wl_cubemap_save_latlong(approx, out, 4 * (unsigned)n)) != WL_OK) {
        cli_fail(ctx, r, "writing the approximation");
        goto done;
    }
    printf("env=%s cube=%llu select=%s terms=%zu of %zu (%.3g%%)%s%s\n", env, n,
           wl_select_scheme_name(scheme), sparse.count, total, 100.0 * (double)sparse.count / (double)total,
           out ? " written=" : "", out ? out : "");
    printf("lighting_rel_l2=%.6g\n", err);
    rc = CLI_OK;
done:
    free(weights);
    wl_sparse_light_free(&sparse);
    wl_cubemap_release(approx);
    wl_cubemap_release(cube);
    wl_context_release(ctx);
    return rc;
}
