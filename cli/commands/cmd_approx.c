/* relight approx: approximation of one environment by K terms of non-linear wavelets, spherical
 * harmonics or linear wavelets, and its lighting error. The last line of standard output is
 * "lighting_rel_l2=<value>" for scripts and tests. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE =
    "relight approx ENV --cube N --terms K|P% [--basis wavelet|sh|linear-wavelet]\n"
    "       [--select magnitude|transport|area|linear] [--normal X,Y,Z] [-o OUT.exr] [--clamp] [--device SEL]";

enum { BASIS_WAVELET, BASIS_SH, BASIS_LINEAR };

/* SH approximation: projection onto K = L^2 harmonics and its reconstruction at texel centres. */
static wl_result approx_sh(wl_context ctx, wl_cubemap cube, size_t k, wl_cubemap *approx)
{
    float *c = malloc(3 * k * sizeof *c);
    if (!c) return WL_ERROR_OUT_OF_MEMORY;
    wl_sh_basis b = NULL;
    wl_result r = wl_sh_basis_create(ctx, wl_cubemap_size(cube), k, &b);
    if (r == WL_OK) r = wl_sh_basis_project(b, cube, c);
    if (r == WL_OK) r = wl_sh_basis_reconstruct(b, c, approx);
    wl_sh_basis_release(b);
    free(c);
    return r;
}

int cmd_approx(int argc, char **argv)
{
    const char *env = NULL, *out = NULL, *device = NULL, *terms = NULL, *select = NULL;
    const char *basis_name = "wavelet";
    unsigned long long n = 0;
    int clamp = 0;
    double normal[3] = {0, 1, 0};
    const cli_value_opt values[] = {{"--terms", &terms}, {"--select", &select}, {"--basis", &basis_name},
                                    {"-o", &out},         {"--device", &device}};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nKeeps the K largest Haar coefficients of ENV's cubemap (K may be a percentage\n"
                   "of the 6 N^2 terms) and prints the solid-angle-weighted relative L2 lighting error.\n"
                   "--basis sh projects onto K = L^2 real spherical harmonics (K a perfect square, L <= %d);\n"
                   "--basis linear-wavelet keeps the K coarsest Haar coefficients, whatever the lighting.\n"
                   "--select transport weights by the transport of an unoccluded diffuse receiver\n"
                   "facing --normal (default 0,1,0: up); a scene's own transport comes with precompute.\n", USAGE,
                   WL_SH_MAX_ORDER);
            return CLI_OK;
        } else if (!strcmp(a, "--cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &n)) return cli_usage("approx", USAGE, "bad --cube \"%s\"", argv[i]);
        } else if (!strcmp(a, "--clamp")) clamp = 1;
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
    int basis;
    if (!strcmp(basis_name, "wavelet")) basis = BASIS_WAVELET;
    else if (!strcmp(basis_name, "sh")) basis = BASIS_SH;
    else if (!strcmp(basis_name, "linear-wavelet")) basis = BASIS_LINEAR;
    else return cli_usage("approx", USAGE, "--basis must be wavelet, sh or linear-wavelet, not \"%s\"", basis_name);
    if (select && basis != BASIS_WAVELET)
        return cli_usage("approx", USAGE, "--select chooses among wavelet terms; it does not apply to --basis %s",
                         basis_name);
    wl_select_scheme scheme;
    if (wl_select_scheme_parse(select ? select : "magnitude", &scheme) != WL_OK)
        return cli_usage("approx", USAGE, "--select must be magnitude, transport, area or linear, not \"%s\"", select);
    size_t total = 6 * (size_t)n * (size_t)n, k = 0;
    if (cli_parse_terms(terms, total, &k)) return cli_usage("approx", USAGE, "bad --terms \"%s\"", terms);
    if (basis == BASIS_SH) {
        size_t l = (size_t)sqrt((double)k);
        while (l * l > k) l--;
        while ((l + 1) * (l + 1) <= k) l++;
        if (l * l != k || l < 1 || l > WL_SH_MAX_ORDER)
            return cli_usage("approx", USAGE,
                             "--basis sh needs --terms K = L^2, a perfect square from 1 to %d (got %zu)",
                             WL_SH_MAX_ORDER * WL_SH_MAX_ORDER, k);
    }

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    wl_cubemap cube = NULL, approx = NULL;
    float *weights = NULL;
    wl_sparse_light sparse = {0};
    wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
    opts.clamp = clamp;
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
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
    if (basis == BASIS_SH) r = approx_sh(ctx, cube, k, &approx);
    else if (basis == BASIS_LINEAR) r = wl_light_select_linear(ctx, cube, k, &sparse);
    else r = wl_light_select(ctx, cube, k, scheme, weights, &sparse);
    if (r == WL_OK && basis != BASIS_SH) r = wl_light_reconstruct(ctx, &sparse, (unsigned)n, &approx);
    if (r == WL_OK) r = wl_cubemap_rel_l2(cube, approx, &err);
    if (r != WL_OK) {
        cli_fail(ctx, r, "approximating the lighting");
        goto done;
    }
    if (out && (r = wl_cubemap_save_latlong(approx, out, 4 * (unsigned)n)) != WL_OK) {
        cli_fail(ctx, r, "writing the approximation");
        goto done;
    }
    size_t kept = basis == BASIS_SH ? k : sparse.count;
    if (basis == BASIS_WAVELET)
        printf("env=%s cube=%llu select=%s terms=%zu of %zu (%.3g%%)%s%s\n", env, n,
               wl_select_scheme_name(scheme), kept, total, 100.0 * (double)kept / (double)total,
               out ? " written=" : "", out ? out : "");
    else
        printf("env=%s cube=%llu basis=%s terms=%zu%s%s\n", env, n, basis_name, kept,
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
